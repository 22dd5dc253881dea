"""Error bounds of every estimator (docs/method.md §3): the paper's and the sampled one,
over a speed range, and the design answer of ``bounds --target``.

Speeds are in rev/s. ``r = w / omega_lim`` is the speed in limit speeds, and
``P = D / r`` the pulse period in samples. Each method's own bound formulas live beside its
estimator and are found through the method table (:data:`encspeed_cli.estimators.TABLE`);
this module holds what all methods share.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.limits import check
from encspeed_cli.estimators import method as method_row, parse_methods
from encspeed_cli.estimators.base import floor_
from encspeed_cli.base.units import MAX_VALUES, parse_range, samples_per


def paper_bound(method: str, speed: float, omega_lim: float) -> float | None:
    """The paper's worst relative error over the speed segment that holds ``speed``.

    Parameters
    ----------
    method : str
    speed : float
        True speed, rev/s (> 0).
    omega_lim : float
        Limit speed, rev/s.

    Returns
    -------
    float or None
        ``1/n``, ``1/(n+1)``, ``1/(2n+1)`` (high speed, ``n = floor(w / omega_lim)``) or the same
        in ``N = floor(omega_lim / w)`` below omega_lim; None where the paper gives no bound.

    Examples
    --------
    >>> round(paper_bound("sync-harmonic", 2.0, 1 / 320) * 100, 3)
    0.078
    """
    row = method_row(method)
    if not speed > 0:
        return None
    r = speed / omega_lim
    high = r >= 1 or floor_(r) >= 1
    return row.paper_bound(high, floor_(r) if high else floor_(1.0 / r))


def sampled_bound(method: str, speed: float, omega_lim: float, D: int) -> float | None:
    """The largest relative error ``method`` can make at ``speed`` on data sampled every
    ``dt / D`` seconds, over every phase of the pulse train against the sample grid.

    Parameters
    ----------
    method : str
    speed : float
        True speed, rev/s.
    omega_lim : float
        Limit speed, rev/s.
    D : int
        dt in samples.

    Returns
    -------
    float or None
        None where the method gives no estimate at that speed at any phase, or the pulses are
        shorter than a sample. (Above one pulse per dt fixed-space has a bound: an interval
        that holds a tick gives omega_lim.)

    Notes
    -----
    Each edge is seen at the first sample at or after its true time. The estimate of every
    method is a function of a few integer counts, and those are piecewise constant in the
    phase, so the maximum is taken exactly over the pieces. A pulse period within 1e-9
    (relative) of a whole number of samples is taken as whole: speeds reach this function as
    rounded floats, and such a period would gain a sample once in 1e9 pulses.
    """
    row = method_row(method)
    if not speed > 0:
        return None
    r = speed / omega_lim
    P = D / r  # samples per pulse
    if P < 1:
        return None
    errors = row.sampled_errors(r, P, D)
    return max(errors) if errors else None


def bound_table(methods, speeds, omega_lim: float, D: int) -> dict[str, dict[str, np.ndarray]]:
    """Paper's and sampled bounds of each method over an array of speeds (NaN where none)."""
    out = {}
    for m in methods:
        paper = [paper_bound(m, w, omega_lim) for w in speeds]
        sampled = [sampled_bound(m, w, omega_lim, D) for w in speeds]
        out[m] = {"paper": np.array([np.nan if b is None else b for b in paper]),
                  "sampled": np.array([np.nan if b is None else b for b in sampled])}
    return out


def segment_edges(lo: float, hi: float, omega_lim: float, limit: int = 2000) -> list[float]:
    """Speeds ``n omega_lim`` and ``omega_lim / N`` inside [lo, hi] (rev/s), at most ``limit``
    of each kind: where the estimators' counts step."""
    first = max(1, math.ceil(lo / omega_lim))
    edges = [n * omega_lim for n in range(first, min(math.floor(hi / omega_lim) + 1,
                                                     first + limit))]
    if lo < omega_lim:  # only the first ``limit`` are made, however wide the range
        top, low_n = math.floor(omega_lim / lo), max(2, math.ceil(omega_lim / hi))
        edges += [omega_lim / N for N in range(low_n, min(top + 1, low_n + limit))]
    return sorted(e for e in edges if lo <= e <= hi)


def worst_over(method: str, lo: float, hi: float, omega_lim: float, D: int) -> tuple[float, float]:
    """Worst paper and sampled bound of ``method`` over the speeds [lo, hi] (rev/s).

    The paper's is exact (its worst is at a segment's left end). The sampled bound is taken
    on 400 log-spaced speeds plus, below every segment edge, the band of relative width
    ``1.5 / D`` where it can exceed the paper's bound.
    """
    speeds = list(np.geomspace(lo, hi, 400))
    for edge in segment_edges(lo, hi, omega_lim):
        speeds += [edge * (1 - j / (8 * D)) for j in range(0, 13)] + [edge]
    speeds = [w for w in speeds if lo <= w <= hi]
    paper = [paper_bound(method, w, omega_lim) for w in speeds]
    sampled = [sampled_bound(method, w, omega_lim, D) for w in speeds]
    worst = lambda xs: max((x for x in xs if x is not None), default=float("nan"))  # noqa: E731
    return worst(paper), worst(sampled)


def omega_lim(pul: int, k: int, dt: float, edges_per_pulse: int = 1) -> float:
    """The limit speed ``k / (pul e dt)``, rev/s: one kept edge per dt.

    Parameters
    ----------
    pul : int
        Pulses (slots) per revolution.
    k : int
        Every k-th edge kept.
    dt : float
        Estimator sampling time, s.
    edges_per_pulse : int
        Edges counted per slot ``e``: 1 for rising or falling, 2 for both, 1/2/4 for
        quadrature x1/x2/x4.
    """
    return k / (pul * edges_per_pulse * dt)


@dataclass(frozen=True)
class BoundsTable:
    """What ``encspeed bounds`` reports: every method's bounds over a list of speeds.

    Attributes
    ----------
    pul, k : int
    dt : float
        s.
    fs : float
        Sample rate of the sampled bound, Hz.
    D : int
        dt in samples.
    omega_lim : float
        rev/s.
    methods : list of str
    speeds : list of float
        rev/s.
    table : dict
        method -> {"paper": array, "sampled": array} (NaN where none), over ``speeds``.
    segment_edges : list of float
        The segment edges (n omega_lim, omega_lim / N) inside the speed range, rev/s.
    """

    pul: int
    k: int
    dt: float
    fs: float
    D: int
    omega_lim: float
    methods: list
    speeds: list
    table: dict
    segment_edges: list

    def curves(self, points: int = 1200) -> tuple[np.ndarray, dict]:
        """The same bounds on ``points`` speeds spread evenly over the range (for figures)."""
        grid = np.linspace(min(self.speeds), max(self.speeds), points)
        return grid, bound_table(self.methods, grid, self.omega_lim, self.D)

    @property
    def title(self) -> str:
        """A one-line description, for figures."""
        return (f"pul {self.pul}, k {self.k}, dt {self.dt * 1e3:g} ms, "
                f"omega_lim {self.omega_lim:.4g} rev/s, fs {self.fs:g} Hz")


def bounds_over(pul: int, dt: float | None, speeds, k: int | None = 1, methods="all",
                fs: float = 100_000.0, edges_per_pulse: int = 1) -> BoundsTable:
    """Every asked method's paper and sampled bound at each speed.

    Parameters
    ----------
    pul : int
        Pulses per revolution.
    dt : float
        Estimator sampling time, s (a whole number of samples at ``fs``).
    speeds : str or sequence of float
        rev/s, positive (``start:stop:step`` or ``a,b,c`` as text).
    k : int, optional
        Default 1.
    methods : str or sequence of str
        ``"all"``, a comma list or names.
    fs : float
        Sample rate, Hz.
    edges_per_pulse : int
        See :func:`omega_lim`.

    Returns
    -------
    BoundsTable
    """
    if dt is None:
        raise InputError("give ", Param("dt"), " (or ", Param("target"), " to choose one)")
    checked(pul, k, fs, dt)
    speeds, k = positive_speeds(speeds), k or 1
    D = samples_per(dt, 1.0 / fs, "dt")
    limit = omega_lim(pul, k, dt, edges_per_pulse)
    names = parse_methods(methods)
    return BoundsTable(pul, k, dt, fs, D, limit, names, speeds,
                       bound_table(names, speeds, limit, D),
                       segment_edges(min(speeds), max(speeds), limit))



@dataclass(frozen=True)
class BoundsList:
    """What ``encspeed bounds`` reports for several (dt, k) pairs: a :class:`BoundsTable`
    per pair (same pul, speeds, methods and fs), every k of the first dt, then the next dt.

    Attributes
    ----------
    pul : int
    fs : float
        Sample rate of the sampled bounds, Hz.
    tables : list of BoundsTable
    """

    pul: int
    fs: float
    tables: list


def bounds_list(pul: int, dts, speeds, ks=None, methods="all", fs: float = 1e5) -> BoundsList:
    """:func:`bounds_over` for each pair of a dt of ``dts`` (s) and a k of ``ks`` (default [1]),
    dt by dt, each pair once; at most ``MAX_VALUES`` rows (pairs x speeds) in all."""
    pairs = list(dict.fromkeys((float(dt), int(k)) for dt in dts for k in (ks or [1])))
    rows = len(pairs) * len(positive_speeds(speeds))
    if not pairs or rows > MAX_VALUES:
        raise InputError(Param("dt"), " and ", Param("k"),
                         f" give {len(pairs)} (dt, k) pairs, {rows:,} rows with ",
                         Param("speeds"), f": give 1 to {MAX_VALUES:,} rows")
    return BoundsList(pul, fs, [bounds_over(pul, dt, speeds, k, methods, fs) for dt, k in pairs])


def positive_speeds(speeds) -> list[float]:
    """Speeds given as ``start:stop:step``, ``a,b,c`` or a sequence, checked positive, rev/s."""
    if isinstance(speeds, str):
        speeds = parse_range(speeds, Param("speeds", None))
    speeds = [float(w) for w in speeds]
    if not speeds or not all(w > 0 for w in speeds):
        raise InputError(Param("speeds", None), " must be positive rev/s")
    for w in speeds:
        check("speed", w, Param("speeds", None), open_low=True)
    return speeds


def checked(pul, k, fs, dt=None) -> None:
    """The numbers every table of bounds starts from, in their physical ranges."""
    check("pul", pul, Param("pul"))
    if k is not None:
        for one in (k if isinstance(k, (list, tuple)) else [k]):
            check("k", one, Param("k"))
    check("fs", fs, Param("fs"), open_low=True)
    if dt is not None:
        check("dt", dt, Param("dt"))


@dataclass(frozen=True)
class Design:
    """The answer of ``bounds --target``: per k the smallest dt keeping sync-harmonic under
    ``target`` over ``lo..hi`` rev/s (``candidates``), the smallest dt of all and the
    shortest delay (None when no k reaches the target)."""

    pul: int
    lo: float
    hi: float
    target: float
    fs: float
    candidates: list

    @property
    def smallest_dt(self) -> dict | None:
        return min(self.candidates, key=lambda r: (r["dt_s"], r["delay_s"])) \
            if self.candidates else None

    @property
    def shortest_delay(self) -> dict | None:
        return min(self.candidates, key=lambda r: r["delay_s"]) if self.candidates else None


def parse_target(text) -> float:
    """A target error: ``1%`` or ``0.01`` (or the number 0.01) as the fraction 0.01."""
    try:
        value = float(text) if not isinstance(text, str) else \
            float(text.rstrip("%")) / (100 if text.endswith("%") else 1)
    except (TypeError, ValueError):
        raise InputError(Param("target", None), f" {text!r} is not an error: write it like 1% or "
                         f"0.01") from None
    if not 0 < value < 1:
        raise InputError(Param("target", None), f" {text!r} must be an error between 0 and 100 %")
    return value


def design(pul: int, speeds, target, fs: float = 100_000.0, ks=None) -> Design:
    """The smallest dt, for each k, that keeps sync-harmonic under ``target`` on the range of
    ``speeds``.

    Parameters
    ----------
    pul : int
        Pulses per revolution.
    speeds : str or sequence of float
        Speeds, rev/s: their range ``lo..hi`` counts.
    target : float or str
        Largest relative error allowed (0.01, or ``"1%"``), by both the paper's and the
        sampled bound.
    fs : float
        Sample rate, Hz (dt is a whole number of samples).
    ks : int or iterable of int, optional
        The decimations to try (default: every divisor of ``pul``).

    Returns
    -------
    Design
        Its ``candidates`` per k: ``k``, ``dt_s``, ``D``, ``regime`` (``high``: every speed
        above omega_lim, ``low``: every speed below), the worst ``paper`` and ``sampled``
        bounds and ``delay_s``, the longest time from a window's start to its estimate
        (``dt`` plus one pulse period at ``lo`` at high speed; one pulse period at ``lo`` at
        low speed).

    Notes
    -----
    ``1/(2m+1) <= target`` needs ``m >= M = ceil((1/target - 1)/2)`` over the whole range,
    so either ``lo / omega_lim >= M`` (high) or ``omega_lim / hi >= M`` (low); the sampled
    bound then decides among the dt next to those limits.
    """
    checked(pul, ks if ks else None, fs)
    speeds, target = positive_speeds(speeds), parse_target(target)
    lo, hi = min(speeds), max(speeds)
    if not lo < hi:
        raise InputError(Param("speeds", None), f" needs 0 < lo < hi, got {lo:g}..{hi:g} rev/s")
    M = math.ceil((1 / target - 1) / 2)
    ks = [ks] if isinstance(ks, int) else list(ks) if ks else \
        [d for d in range(1, pul + 1) if pul % d == 0]
    found = [_smallest_dt(k_, pul, lo, hi, target, M, 1.0 / fs) for k_ in ks]
    return Design(pul, lo, hi, target, fs, [f for f in found if f is not None])


def _smallest_dt(k: int, pul: int, lo: float, hi: float, target: float, M: int,
                 ts: float) -> dict | None:
    """The smallest dt for one k: among the low-speed dt first, else the high-speed ones."""
    angle = k / pul
    period_lo = angle / lo  # s per pulse at the slowest speed

    def holds(D):
        paper, sampled = worst_over("sync-harmonic", lo, hi, angle / (D * ts), D)
        return (paper, sampled) if max(paper, sampled) <= target else None

    D_low = math.floor(angle / (M * hi) / ts)
    tries = sorted({d for d in (1, 2, 4, 8, 16, 32, 64, 128, 256) if d <= D_low}
                   | set(range(max(1, D_low - 3), D_low + 1)))
    for D in tries:  # ascending: the first that holds is the smallest dt
        worst = holds(D)
        if worst:
            return _candidate(k, D, ts, "low", worst, period_lo)
    D = math.ceil(M * angle / lo / ts - 1e-9)
    for _ in range(200):
        worst = holds(D)
        if worst:
            return _candidate(k, D, ts, "high", worst, D * ts + period_lo)
        D = max(D + 1, int(D * 1.01))
    return None


def _candidate(k, D, ts, regime, worst, delay) -> dict:
    return {"k": k, "dt_s": D * ts, "D": D, "regime": regime, "paper": float(worst[0]),
            "sampled": float(worst[1]), "delay_s": float(delay)}
