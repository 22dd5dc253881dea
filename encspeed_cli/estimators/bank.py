"""The Bank: the asked estimators at one (D, omega_lim), fed edge chunks in order."""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators import TABLE, method
from encspeed_cli.estimators.base import Accumulator, Estimates
from encspeed_cli.estimators.decay import Decay, Overdue


class Bank:
    """The asked estimators at one (D, omega_lim), fed edge chunks in order.

    Parameters
    ----------
    methods : iterable of str
    D : int
        dt in samples.
    omega_lim : float
        Limit speed, rev/s.
    keep : bool
        Keep every estimate (for series and plots); otherwise only the statistics.
    direction : Direction, optional
        Signed events (quadrature, step/direction): ``direction.signs_of(edges)`` gives the
        direction of each edge fed, which the up/down counters (a family with ``SIGNED``:
        fixed-time) count; ``direction.sign(estimates)`` signs every other method's
        estimates by their run and leaves out those spanning a reversal.
    honest : bool
        Honest zero speed (:mod:`~encspeed_cli.estimators.decay`) for every method whose row
        says it decays; ``min_speed`` (rev/s) is where a decaying estimate becomes 0.
    observe : callable, optional
        ``observe(method)`` makes an object whose ``add(estimates)`` sees every chunk of that
        method's measured estimates (not the decay bounds of honest zero speed) as they are
        counted (the errors against a moving reference).
    """

    def __init__(self, methods, D: int, omega_lim: float, keep: bool = True, direction=None,
                 honest: bool = False, min_speed: float | None = None, observe=None):
        rows = [method(m) for m in methods]
        self.direction = direction
        self.decay = {m.name: Decay(m.name, D, omega_lim, min_speed) for m in rows
                      if honest and m.decays}
        self.overdue = Overdue(D)  # one decay scan per chunk for every method
        self.methods = [m.name for m in rows]
        #: Estimates left out because their measurement spans a reversal, per method.
        self.left_out = {m: 0 for m in self.methods} if direction is not None else {}
        families = dict.fromkeys(m.family for m in TABLE if m.name in self.methods)
        self.families = [family(D, omega_lim) for family in families]
        self.stats = {m: Accumulator() for m in self.methods}
        self.observers = {m: [observe(m)] for m in self.methods} if observe else {}
        self.parts: dict[str, list] | None = {m: [] for m in self.methods} if keep else None

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> None:
        """Edges (int64 samples, increasing) of the samples before ``upto`` not fed before,
        and optionally their sub-sample times (float64 samples), which period and mt use."""
        signs = self.direction.signs_of(edges) if self.direction is not None else None
        late = self.overdue.ticks(edges, upto) if self.decay else None
        for family in self.families:
            signed = signs is not None and getattr(family, "SIGNED", False)
            out = family.feed(edges, upto, fine, signs) if signed else \
                family.feed(edges, upto, fine)
            for name, parts in out.items():
                if name not in self.stats:
                    continue
                if signs is not None and not signed:
                    signed_parts = [self.direction.sign(part) for part in parts]
                    self.left_out[name] += sum(len(a) - len(b)
                                               for a, b in zip(parts, signed_parts))
                    parts = signed_parts
                for part in parts:  # measured estimates only: a decay is a bound
                    for observer in self.observers.get(name, ()):
                        observer.add(part)
                if name in self.decay:
                    parts = self.decay[name](parts, edges, upto, late)
                for part in parts:
                    self.stats[name].add(part.speed, part.time, part.start)
                    if self.parts is not None:
                        self.parts[name].append(part)

    def decayed(self) -> dict[str, int]:
        """Decay estimates added per method (honest zero speed)."""
        return {m: d.added for m, d in self.decay.items()}

    def estimates(self) -> dict[str, Estimates]:
        """Every kept estimate, by method, in the asked order."""
        if self.parts is None:
            raise ValueError("this Bank was made with keep=False")
        return {m: Estimates.join(m, self.parts[m]) for m in self.methods}


def estimate_edges(methods, edges: np.ndarray, n: int, D: int, omega_lim: float,
                   fine=None) -> dict[str, Estimates]:
    """Run the named estimators over the kept edges of a whole capture.

    Parameters
    ----------
    methods : iterable of str
    edges : numpy.ndarray of int64
        Kept edge samples, increasing.
    n : int
        Capture length, samples.
    D : int
        dt in samples.
    omega_lim : float
        Limit speed ``k / (pul * dt)``, rev/s.
    fine : numpy.ndarray of float64, optional
        Sub-sample times of the same edges (samples), for period and mt.

    Returns
    -------
    dict of str -> Estimates
        Per method: ``time`` (samples) and ``speed`` (rev/s) of every estimate.

    Examples
    --------
    >>> est = estimate_edges(["period"], np.array([0, 10, 20]), 30, 10, 1.0)
    >>> est["period"].speed.tolist()
    [1.0, 1.0]
    """
    bank = Bank(methods, D, omega_lim)
    bank.feed(np.asarray(edges, dtype=np.int64), n, fine)
    return bank.estimates()
