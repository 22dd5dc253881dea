"""Every speed estimator (docs/method.md §2) behind one table, :data:`METHODS`, and one
interface, :class:`Bank`.

Each estimator family is a streaming state machine over edge sample indices
(:mod:`~encspeed_cli.estimators.base`); a Bank feeds the families the asked methods need,
keeps each method's statistics and, if asked, every estimate. :data:`METHODS` is the one
table of methods: everything else (the Bank, the bounds, honest zero speed, the command
line's help) reads it. A new estimator is one new module (its family and its two bound
functions) and one row here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.estimators import counting, sync
from encspeed_cli.estimators.base import Accumulator, Estimates
from encspeed_cli.estimators.decay import Decay


@dataclass(frozen=True)
class Method:
    """One row of the method table.

    Attributes
    ----------
    name : str
    family : type
        The streaming state machine that makes this method's estimates (with others of its
        family): ``family(D, omega_lim).feed(edges, upto, fine)`` returns ``{name: [parts]}``.
    paper_bound : callable
        ``(high, n) -> float or None``: the paper's worst relative error over segment ``n``
        (``high``: above omega_lim), None where the paper gives none.
    sampled_errors : callable
        ``(r, P, D) -> list of float``: the relative errors the method can make at ``r`` limit
        speeds, ``P`` samples per pulse and ``D`` samples per dt (docs/method.md §3).
    decays : bool
        Whether honest zero speed adds decay estimates to it (fixed-time reports 0 by itself).
    """

    name: str
    family: type
    paper_bound: Callable
    sampled_errors: Callable
    decays: bool = True


#: The method table, in the order tables show the methods.
TABLE = (
    Method("fixed-time", counting.FixedTime, counting.fixed_time_paper,
           counting.fixed_time_errors, decays=False),
    Method("fixed-space", counting.Intervals, counting.fixed_space_paper,
           counting.fixed_space_errors),
    Method("period", counting.Intervals, counting.no_paper_bound, counting.period_errors),
    Method("sync-upper", sync.Sync, sync.sync_upper_paper, sync.sync_upper_errors),
    Method("sync-lower", sync.Sync, sync.sync_lower_paper, sync.sync_lower_errors),
    Method("sync-harmonic", sync.Sync, sync.sync_harmonic_paper, sync.sync_harmonic_errors),
    Method("s-method", counting.ChangeTicks, counting.no_paper_bound, counting.s_method_errors),
    Method("mt", counting.ChangeTicks, counting.no_paper_bound, counting.mt_errors),
)
#: Method names in table order.
METHODS = tuple(m.name for m in TABLE)
_BY_NAME = {m.name: m for m in TABLE}


def method(name: str) -> Method:
    """The table row of ``name``.

    Raises
    ------
    InputError
        For a name not in the table.
    """
    try:
        return _BY_NAME[name]
    except KeyError:
        raise InputError(f"unknown method {name!r}: use all or any of "
                         f"{', '.join(METHODS)}") from None


def parse_methods(methods) -> list[str]:
    """``"all"``, a comma list of method names, or a sequence of names: checked, in the
    order given, without repeats."""
    if isinstance(methods, str):
        if methods.strip() == "all":
            return list(METHODS)
        names = [p.strip() for p in methods.split(",") if p.strip()]
    else:
        names = list(methods)
    unknown = [p for p in names if p not in _BY_NAME]
    if unknown or not names:
        raise InputError(f"unknown method {', '.join(unknown) or repr(methods)}: use all or "
                         f"any of {', '.join(METHODS)}")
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
        Honest zero speed (:mod:`~encspeed_cli.estimators.decay`) for every method whose row
        says it decays; ``min_speed`` (rev/s) is where a decaying estimate becomes 0.
    """

    def __init__(self, methods, D: int, omega_lim: float, keep: bool = True, signer=None,
                 honest: bool = False, min_speed: float | None = None):
        rows = [method(m) for m in methods]
        self.signer = signer
        self.decay = {m.name: Decay(m.name, D, omega_lim, min_speed) for m in rows
                      if honest and m.decays}
        self.methods = [m.name for m in rows]
        families = dict.fromkeys(m.family for m in TABLE if m.name in self.methods)
        self.families = [family(D, omega_lim) for family in families]
        self.stats = {m: Accumulator() for m in self.methods}
        self.parts: dict[str, list] | None = {m: [] for m in self.methods} if keep else None

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> None:
        """Edges (int64 samples, increasing) of the samples before ``upto`` not fed before,
        and optionally their sub-sample times (float64 samples), which period and mt use."""
        for family in self.families:
            for name, parts in family.feed(edges, upto, fine).items():
                if name not in self.stats:
                    continue
                if self.signer is not None:
                    parts = [self.signer(part) for part in parts]
                if name in self.decay:
                    parts = self.decay[name](parts, edges, upto)
                for part in parts:
                    self.stats[name].add(part.speed)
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


__all__ = ["METHODS", "TABLE", "Bank", "Estimates", "Method", "estimate_edges", "method",
           "parse_methods"]
