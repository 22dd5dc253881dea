"""Error bounds of every estimator (SPEC section 3): the paper's and the sampled one.

Speeds are in rev/s. ``r = w / omega_lim`` is the speed in limit speeds, and
``P = D / r`` the pulse period in samples.
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-9


def _floor(x: float) -> int:
    """floor, with values within 1e-9 (relative) of an integer taken as that integer."""
    r = round(x)
    return int(r) if abs(x - r) <= _EPS * max(1.0, abs(x)) else math.floor(x)


def _ceil(x: float) -> int:
    r = round(x)
    return int(r) if abs(x - r) <= _EPS * max(1.0, abs(x)) else math.ceil(x)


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
    if not speed > 0:
        return None
    r = speed / omega_lim
    high = r >= 1 or _floor(r) >= 1
    n = _floor(r) if high else _floor(1.0 / r)
    if method == "fixed-time":
        return 1.0 / n if high else None
    if method == "fixed-space":
        return None if high else 1.0 / n
    if method == "sync-upper":
        return 1.0 / n
    if method == "sync-lower":
        return 1.0 / (n + 1)
    if method == "sync-harmonic":
        return 1.0 / (2 * n + 1)
    return None


def _lengths(x: float) -> set[int]:
    """Sampled lengths of a true interval of ``x`` samples: floor and ceil (one if integer)."""
    return {_floor(x), _ceil(x)}


def _window_counts(r: float) -> set[int]:
    """Pulses a fixed window of r pulse periods can hold: floor(r) and ceil(r)."""
    return {_floor(r), _ceil(r)}


def _sync_counts(delta: float, P: float, D: int) -> tuple[int, int]:
    """(Nep, Ndt) of a synchronised cycle whose first pulse is seen ``delta`` samples late."""
    nep = math.floor((D + delta) / P) + 1
    i_next = math.floor((delta + D - 1) / P) + 1
    return nep, math.ceil(i_next * P - delta) // D


def _sync_values(P: float, D: int):
    """Every (Nep, Ndt) a cycle can give, over every phase of the pulses against the samples."""
    cands = {0.0}
    for offset in (0, 1):  # where Nep's and the next sync pulse's floors step
        for q in range(math.floor((D - offset) / P), math.ceil((D + 1 - offset) / P) + 1):
            cands.add(q * P - D + offset)
    for i in range(max(1, math.floor((D - 1) / P)), math.ceil(D / P) + 2):
        cands.add((i * P) % 1.0)  # where the next sync pulse's sample steps
    points = sorted(c for c in cands if 0.0 <= c < 1.0) + [1.0]
    return {_sync_counts(0.5 * (a + b), P, D) for a, b in zip(points[:-1], points[1:]) if b > a}


def sync_value(method: str, nep: int, ndt: int) -> float:
    """A synchronized estimate in limit speeds from its counts."""
    upper = nep / ndt
    lower = (nep - 1) / ndt if nep >= 2 else 1.0 / (ndt + 1)
    if method == "sync-upper":
        return upper
    if method == "sync-lower":
        return lower
    return 2 * upper * lower / (upper + lower)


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
        None where the method gives no estimate at that speed (fixed-space above one pulse
        per dt) or the pulses are shorter than a sample.

    Notes
    -----
    Each edge is seen at the first sample at or after its true time. The estimate of every
    method is a function of a few integer counts, and those are piecewise constant in the
    phase, so the maximum is taken exactly over the pieces. A pulse period within 1e-9
    (relative) of a whole number of samples is taken as whole: speeds reach this function as
    rounded floats, and such a period would gain a sample once in 1e9 pulses.
    """
    if not speed > 0:
        return None
    r = speed / omega_lim
    P = D / r  # samples per pulse
    if P < 1:
        return None
    errors: list[float] = []
    if method == "fixed-time" or (method == "s-method" and _floor(r) >= 1):
        errors = [abs(c / r - 1) for c in _window_counts(r)]
    elif method in ("fixed-space", "s-method"):
        for L in _lengths(P):
            ticks = {L // D} if L % D == 0 else {L // D, L // D + 1}
            errors += [abs(P / (D * t) - 1) for t in ticks if t > 0]
    elif method == "period":
        errors = [abs(P / L - 1) for L in _lengths(P)]
    elif method == "mt":
        counts = _window_counts(r) - {0} if _floor(r) >= 1 else {1}
        errors = [abs(c * P / L - 1) for c in counts for L in _lengths(c * P) if L > 0]
    elif method.startswith("sync-"):
        errors = [abs(sync_value(method, nep, ndt) / r - 1) for nep, ndt in _sync_values(P, D)]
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
    edges = [n * omega_lim for n in range(max(1, math.ceil(lo / omega_lim)),
                                          math.floor(hi / omega_lim) + 1)][:limit]
    if lo < omega_lim:
        top = math.floor(omega_lim / lo)
        edges += [omega_lim / N for N in range(max(2, math.ceil(omega_lim / hi)), top + 1)][:limit]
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


def design(pul: int, lo: float, hi: float, target: float, fs: float, ks=None) -> list[dict]:
    """The smallest dt, for each k, that keeps sync-harmonic under ``target`` on [lo, hi].

    Parameters
    ----------
    pul : int
        Pulses per revolution.
    lo, hi : float
        Speed range, rev/s.
    target : float
        Largest relative error allowed (0.01 for 1 %), by both the paper's and the sampled
        bound.
    fs : float
        Sample rate, Hz (dt is a whole number of samples).
    ks : iterable of int, optional
        Decimations to try (default: the divisors of ``pul``).

    Returns
    -------
    list of dict
        Per k: ``k``, ``dt_s``, ``D``, ``regime`` (``high``: every speed above omega_lim,
        ``low``: every speed below), the worst ``paper`` and ``sampled`` bounds and
        ``delay_s``, the longest time from a window's start to its estimate (``dt`` plus one
        pulse period at ``lo`` at high speed; one pulse period at ``lo`` at low speed).

    Notes
    -----
    ``1/(2m+1) <= target`` needs ``m >= M = ceil((1/target - 1)/2)`` over the whole range,
    so either ``lo / omega_lim >= M`` (high) or ``omega_lim / hi >= M`` (low); the sampled
    bound then decides among the dt next to those limits.
    """
    if not (0 < lo < hi) or not 0 < target < 1:
        from encspeed_cli.errors import InputError

        raise InputError("--speeds needs 0 < lo < hi and --target a fraction below 100 %")
    M = math.ceil((1 / target - 1) / 2)
    ts = 1.0 / fs
    ks = list(ks) if ks else [k for k in range(1, pul + 1) if pul % k == 0]
    out = []
    for k in ks:
        angle = k / pul
        period_lo = angle / lo  # s per pulse at the slowest speed
        found = None
        D_low = math.floor(angle / (M * hi) / ts)
        tries = sorted({d for d in (1, 2, 4, 8, 16, 32, 64, 128, 256) if d <= D_low}
                       | set(range(max(1, D_low - 3), D_low + 1)))
        for D in tries:  # ascending: the first that holds is the smallest dt
            paper, sampled = worst_over("sync-harmonic", lo, hi, angle / (D * ts), D)
            if max(paper, sampled) <= target:
                found = (D, "low", paper, sampled, period_lo)
                break
        if found is None:
            D = math.ceil(M * angle / lo / ts - 1e-9)
            for _ in range(200):
                paper, sampled = worst_over("sync-harmonic", lo, hi, angle / (D * ts), D)
                if max(paper, sampled) <= target:
                    found = (D, "high", paper, sampled, D * ts + period_lo)
                    break
                D = max(D + 1, int(D * 1.01))
        if found:
            D, regime, paper, sampled, delay = found
            out.append({"k": k, "dt_s": D * ts, "D": D, "regime": regime, "paper": float(paper),
                        "sampled": float(sampled), "delay_s": float(delay)})
    return out
