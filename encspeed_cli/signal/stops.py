"""Stops found on the edges themselves (docs/method.md §4.8).

One rule decides where a shaft or an axis stood still, for every part that needs it (the
track, the moves list, the estimates that read 0 at rest): a **stop** is a gap between two
edges longer than ``STOP_RATIO`` times the **pace** before it, the median of the
``PACE_INTERVALS`` intervals that end at the gap's first edge (fewer at a capture's start). It
is **established** ``STOP_RATIO`` paces after that edge: from then on, an observer that sees
the edges as they come knows the shaft stopped, and the estimates read 0.

The rule looks only backwards, so a live observer could apply it, and it holds through ramps:
under a constant deceleration to rest the last interval is at most ``1 / (sqrt 3 - sqrt 2)``
(3.15) times the median of the three before it, and the first intervals of a start from rest
follow the rest itself, the longest interval there is. A step generator's jitter or a missed
pulse (twice the pace) is far from 4.5 paces.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np

#: A gap this many paces long is a stop.
STOP_RATIO = 4.5
#: The pace: the median of this many intervals before a gap.
PACE_INTERVALS = 3


@dataclass(frozen=True)
class Stops:
    """The stops of one edge stream.

    Attributes
    ----------
    after : numpy.ndarray of int64
        Index of the edge each stop follows (the gap runs from edge ``after[i]`` to edge
        ``after[i] + 1``), increasing.
    pace : numpy.ndarray of float64
        The pace before each stop, in the edges' unit (samples or s).
    """

    after: np.ndarray
    pace: np.ndarray

    def established(self, edges: np.ndarray) -> np.ndarray:
        """When each stop is established: ``STOP_RATIO`` paces after its first edge (the
        edges' unit)."""
        return np.asarray(edges, np.float64)[self.after] + STOP_RATIO * self.pace

    def runs(self, count: int) -> list[tuple[int, int]]:
        """Index ranges ``[a, b)`` of the edges between stops (the moves), of ``count``
        edges in all."""
        bounds = [0, *(self.after + 1).tolist(), count]
        return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def paces(intervals: np.ndarray) -> np.ndarray:
    """The pace before each interval: the median of the ``PACE_INTERVALS`` (3) intervals
    before it; of the two or the one there are at a stream's start; NaN before the first.

    Parameters
    ----------
    intervals : numpy.ndarray
        Edge-to-edge intervals, any unit.
    """
    iv = np.asarray(intervals, np.float64)
    out = np.full(iv.size, np.nan)
    if iv.size > 1:
        out[1] = iv[0]
    if iv.size > 2:
        out[2] = 0.5 * (iv[0] + iv[1])
    if iv.size > 3:
        a, b, c = iv[:-3], iv[1:-2], iv[2:-1]  # the three before interval 3, 4, ...
        out[3:] = np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))
    return out


def find_stops(edges: np.ndarray) -> Stops:
    """The stops between consecutive ``edges`` (increasing; samples or s).

    The pace never reaches back across a stop: the three intervals after one are judged on
    the intervals of their own run only, and the first interval of a run (the capture's first,
    or the first after a stop), which has none, on the interval after it (a lone edge between
    two rests is a move of its own; a slow first interval of a start is not a stop).
    """
    iv = np.diff(np.asarray(edges, np.float64))
    pace = paces(iv)
    if iv.size > 1:
        pace[0] = iv[1]
    with np.errstate(invalid="ignore"):
        candidates = np.flatnonzero(iv > STOP_RATIO * pace).tolist()  # increasing: a heap
    queued = set(candidates)
    found, paces_found, last = [], [], -1
    while candidates:
        i = heapq.heappop(candidates)
        p = _run_pace(iv, last, i) if last >= 0 and i - last <= PACE_INTERVALS else pace[i]
        if not iv[i] > STOP_RATIO * p:
            continue
        found.append(i)
        paces_found.append(p)
        last = i
        for j in range(i + 1, min(i + PACE_INTERVALS + 1, iv.size)):  # judged on the new run
            if j not in queued:
                queued.add(j)
                heapq.heappush(candidates, j)
    return Stops(np.asarray(found, np.int64), np.asarray(paces_found, np.float64))


def _run_pace(iv: np.ndarray, stop: int, i: int) -> float:
    """The pace before interval ``i`` from the intervals after the stop at ``stop`` only
    (the interval after ``i`` when there are none; NaN when there is none either)."""
    run = iv[stop + 1:i]
    if run.size:
        return float(np.median(run))
    return float(iv[i + 1]) if i + 1 < iv.size else np.nan
