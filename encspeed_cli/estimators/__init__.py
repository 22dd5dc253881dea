"""Every speed estimator of SPEC section 2 behind one interface: :class:`Bank` and :func:`run`.

Each estimator family is a streaming state machine over edge sample indices
(:mod:`~encspeed_cli.estimators.base`); a Bank feeds the families the asked methods need,
keeps each method's statistics and, if asked, every estimate.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.estimators.base import Accumulator, Estimates
from encspeed_cli.estimators.counting import ChangeTicks, FixedTime, Intervals
from encspeed_cli.estimators.sync import Sync

#: Method names in the order tables show them.
METHODS = ("fixed-time", "fixed-space", "period", "sync-upper", "sync-lower", "sync-harmonic",
           "s-method", "mt")
FAMILIES = (FixedTime, Intervals, Sync, ChangeTicks)


def parse_methods(text: str) -> list[str]:
    """``all`` or a comma list of method names, checked, in the order given."""
    if text.strip() == "all":
        return list(METHODS)
    names = [p.strip() for p in text.split(",") if p.strip()]
    unknown = [p for p in names if p not in METHODS]
    if unknown or not names:
        raise InputError(f"unknown method {', '.join(unknown) or repr(text)}: use all or any of "
                         f"{', '.join(METHODS)}")
    return list(dict.fromkeys(names))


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
    signer : callable, optional
        Applied to every chunk of estimates before it is counted (quadrature: signs them by
        direction and leaves out those spanning a reversal).
    honest : bool
        Honest zero speed (:mod:`~encspeed_cli.estimators.decay`) for every method but
        fixed-time; ``min_speed`` (rev/s) is where a decaying estimate becomes 0.
    """

    def __init__(self, methods, D: int, omega_lim: float, keep: bool = True, signer=None,
                 honest: bool = False, min_speed: float | None = None):
        from encspeed_cli.estimators.decay import Decay

        self.signer = signer
        self.decay = {m: Decay(m, D, omega_lim, min_speed) for m in methods
                      if honest and m != "fixed-time"}
        self.methods = list(methods)
        self.families = [f(D, omega_lim) for f in FAMILIES
                         if any(m in f.methods for m in self.methods)]
        self.stats = {m: Accumulator() for m in self.methods}
        self.parts: dict[str, list] | None = {m: [] for m in self.methods} if keep else None

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> None:
        """Edges (int64 samples, increasing) of the samples before ``upto`` not fed before,
        and optionally their sub-sample times (float64 samples), which period and mt use."""
        for family in self.families:
            for method, parts in family.feed(edges, upto, fine).items():
                if method not in self.stats:
                    continue
                if self.signer is not None:
                    parts = [self.signer(part) for part in parts]
                if method in self.decay:
                    parts = self.decay[method](parts, edges, upto)
                for part in parts:
                    self.stats[method].add(part.speed)
                    if self.parts is not None:
                        self.parts[method].append(part)

    def decayed(self) -> dict[str, int]:
        """Decay estimates added per method (honest zero speed)."""
        return {m: d.added for m, d in self.decay.items()}

    def estimates(self) -> dict[str, Estimates]:
        """Every kept estimate, by method, in the asked order."""
        if self.parts is None:
            raise ValueError("this Bank was made with keep=False")
        return {m: Estimates.join(m, self.parts[m]) for m in self.methods}


def run(methods, edges: np.ndarray, n: int, D: int, omega_lim: float,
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
    """
    bank = Bank(methods, D, omega_lim)
    bank.feed(np.asarray(edges, dtype=np.int64), n, fine)
    return bank.estimates()


__all__ = ["METHODS", "Bank", "Estimates", "parse_methods", "run"]
