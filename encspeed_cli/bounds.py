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
    phase, so the maximum is taken exactly over the pieces.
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
