"""Plateaus: the steady stretches of a capture whose speed changes (docs/method.md §4.6).

A recording of a machine that runs a program of moves holds, between its ramps and stops,
the cruise phases at which the paper's experiment can be done; :func:`plateaus` finds them on
the capture's own track, inside each of its runs between stops (never across a stop, never in
one), and the estimate runs again on each. They depend on the edges only, not on the
estimator's dt: the same cruises are found at any dt.
"""

from __future__ import annotations

import numpy as np

#: A plateau's speed stays within this fraction of its median.
PLATEAU_TOLERANCE = 0.02
#: The shortest plateau, s; and the fewest edges it holds.
PLATEAU_MIN_S, PLATEAU_MIN_EDGES = 0.2, 20
#: The grid the track is read on: this many points over the shortest plateau.
GRID_PER_PLATEAU = 100


def plateaus(series) -> list[tuple[float, float]]:
    """The steady stretches of a track: ``(start_s, end_s)`` each, in time order.

    Parameters
    ----------
    series : SpeedSeries
        The capture's track (with its ``runs``), on the capture's clock.

    Notes
    -----
    In each run, away from its ends by two of its bandwidths, the track's mean speed over a
    tenth of the shortest plateau is read on a grid of a hundredth of it. A window of half the
    shortest plateau is flat where its largest and smallest means lie within
    ``PLATEAU_TOLERANCE`` of their middle; the flat windows' union, cut where a point strays
    from the stretch's median by more than the tolerance, gives the stretches. Those shorter
    than ``PLATEAU_MIN_S`` or holding fewer than ``PLATEAU_MIN_EDGES`` edges (at the run's
    own rate) are left out.
    """
    found = []
    for run in series.runs or ():
        lo, hi = run.start_s + 2 * run.bandwidth_s, run.end_s - 2 * run.bandwidth_s
        rate = (run.edges - 1) / (run.end_s - run.start_s) if run.end_s > run.start_s else 0
        if hi - lo < PLATEAU_MIN_S or rate * (hi - lo) < PLATEAU_MIN_EDGES:
            continue
        found += _in_run(series, lo, hi, rate)
    return found


def _in_run(series, lo: float, hi: float, rate: float) -> list[tuple[float, float]]:
    """The plateaus between ``lo`` and ``hi`` (s) of one run at ``rate`` edges per s."""
    step = PLATEAU_MIN_S / GRID_PER_PLATEAU
    grid = np.arange(lo, hi + 0.5 * step, step)
    half = PLATEAU_MIN_S / 20
    w = np.abs(series.mean_over(np.maximum(grid - half, lo), np.minimum(grid + half, hi)))
    width = GRID_PER_PLATEAU // 2
    if w.size < width:
        return []
    top, bottom = _running(w, width, np.maximum), _running(w, width, np.minimum)
    flat = (top - bottom) <= PLATEAU_TOLERANCE * (top + bottom)  # window i: points i..i+width-1
    covered = np.zeros(w.size + 1, np.int64)
    starts = np.flatnonzero(flat)
    np.add.at(covered, starts, 1)
    np.add.at(covered, starts + width, -1)
    inside = np.cumsum(covered[:-1]) > 0
    out = []
    for a, b in _stretches(inside):
        for c, d in _within_median(w, a, b):
            t0, t1 = float(grid[c]), float(grid[d - 1])
            if t1 - t0 >= PLATEAU_MIN_S and rate * (t1 - t0) >= PLATEAU_MIN_EDGES:
                out.append((t0, t1))
    return out


def _running(x: np.ndarray, width: int, pick) -> np.ndarray:
    """``pick`` (np.maximum or np.minimum) over every window of ``width`` points of ``x``
    (``x.size - width + 1`` of them), in linear time (van Herk / Gil-Werman)."""
    n = x.size
    blocks = -(-n // width)
    fill = -np.inf if pick is np.maximum else np.inf
    padded = np.full(blocks * width, fill)
    padded[:n] = x
    shaped = padded.reshape(blocks, width)
    forward = pick.accumulate(shaped, axis=1).ravel()  # from each block's start
    backward = pick.accumulate(shaped[:, ::-1], axis=1)[:, ::-1].ravel()  # to its end
    i = np.arange(n - width + 1)
    return pick(backward[i], forward[i + width - 1])


def _stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[a, b)`` of the True runs of ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _within_median(w: np.ndarray, a: int, b: int, depth: int = 0) -> list[tuple[int, int]]:
    """The parts of ``w[a:b]`` within the tolerance of their median (a slow drift that every
    window passes is cut where it strays), longest first taken, recursively."""
    part = w[a:b]
    m = float(np.median(part))
    near = np.abs(part - m) <= PLATEAU_TOLERANCE * m
    if near.all() or depth > 8:
        return [(a, b)] if near.all() else []
    out = []
    for c, d in _stretches(near):
        if d - c >= GRID_PER_PLATEAU:
            out += _within_median(w, a + c, a + d, depth + 1)
    return out
