"""Plateaus: the steady stretches of a capture whose speed changes (docs/method.md §4.6).

A recording of a machine that runs a program of moves holds, between its ramps and stops,
the cruise phases at which the paper's experiment can be done; :func:`plateaus` finds them on
a speed series (the track), and the estimate runs again on each.
"""

from __future__ import annotations

import numpy as np

#: A plateau's speed stays within this fraction of its running mean.
PLATEAU_TOLERANCE = 0.02
#: The shortest plateau, s (and at least this many estimator dt).
PLATEAU_MIN_S, PLATEAU_MIN_DT = 0.2, 20
#: Below this fraction of the capture's fastest plateau a stretch is a stop, not a plateau.
STOPPED_FRACTION = 0.02


def plateaus(series, dt: float, margin: float = 0.0) -> list[tuple[float, float]]:
    """The steady stretches of a speed series: ``(start_s, end_s)`` each.

    Parameters
    ----------
    series : SpeedSeries
        The speed against time (the capture's track), on the capture's clock.
    dt : float
        The estimator's dt, s: a plateau lasts at least ``PLATEAU_MIN_DT`` of them and
        ``PLATEAU_MIN_S``.
    margin : float
        Trimmed off each end of a plateau, s (the track's bandwidth: its transition).

    Notes
    -----
    The series' mean over a tenth of the shortest plateau is read on a grid of at most 1 ms; a
    stretch grows while every point stays within ``PLATEAU_TOLERANCE`` of its running mean and
    closes at the first that does not. Stretches shorter than the minimum (ramps) and those slower than
    ``STOPPED_FRACTION`` of the fastest (stops) are left out.
    """
    shortest = max(PLATEAU_MIN_S, PLATEAU_MIN_DT * dt)
    lo, hi = series.span
    step = min(1e-3, shortest / 10)
    grid = np.arange(lo, hi, step)
    if grid.size < 2:  # a track shorter than its own margins: nothing is steady for long
        return []
    half = shortest / 20  # the mean over a tenth of the shortest plateau: timing jitter out
    w = np.abs(series.mean_over(np.maximum(grid - half, lo), np.minimum(grid + half, hi)))
    found, start, total, count = [], 0, 0.0, 0
    for i, v in enumerate(w.tolist()):
        if count and abs(v - total / count) > PLATEAU_TOLERANCE * (total / count):
            found.append((start, i, total / count))
            start, total, count = i, 0.0, 0
        total, count = total + v, count + 1
    found.append((start, len(w), total / max(count, 1)))
    long = [(grid[a], grid[b - 1], m) for a, b, m in found if grid[b - 1] - grid[a] >= shortest]
    fastest = max((m for _, _, m in long), default=0.0)
    return [(float(a + margin), float(b - margin)) for a, b, m in long
            if m > STOPPED_FRACTION * fastest and b - a > 2 * margin]
