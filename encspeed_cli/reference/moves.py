"""Moves and stops as a list (docs/method.md §4.8).

A machine that stops and goes is read as what it did: each **move** (a run of edges between
two stops, :mod:`encspeed_cli.signal.stops`) with its times, its distance, its peak and mean speed
and the plateaus inside it, and each **stop** between two moves, with the time it was established
(from then on the estimates read 0).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from encspeed_cli.reference.segments import plateaus


@dataclass(frozen=True)
class Plateau:
    """A cruise inside a move: ``start_s``, ``end_s`` (s) and ``speed_rev_s``, the edges'
    mean speed between its first and last edge (rev/s, signed with direction)."""

    start_s: float
    end_s: float
    speed_rev_s: float


@dataclass(frozen=True)
class Move:
    """One move.

    Attributes
    ----------
    start_s, end_s : float
        Its first and last edge, s on the capture's clock.
    edges : int
    distance_rev : float
        One pitch an edge, rev (net, signed, where the capture gives direction).
    peak_rev_s : float
        The track's largest |speed| inside it, rev/s.
    mean_rev_s : float
        The edges' mean speed from the first to the last, rev/s (signed); 0 for one edge.
    plateaus : tuple of Plateau
    """

    start_s: float
    end_s: float
    edges: int
    distance_rev: float
    peak_rev_s: float
    mean_rev_s: float
    plateaus: tuple = ()


@dataclass(frozen=True)
class Stop:
    """A stop between two moves: from the last edge of one (``start_s``) to the first of the
    next (``end_s``), s; ``established_s``, when the stop rule decided it (the estimates read
    0 from then); ``bound_rev_s``, the most the shaft can have turned on average meanwhile,
    one pitch over the stop (rev/s)."""

    start_s: float
    end_s: float
    established_s: float
    bound_rev_s: float


@dataclass(frozen=True)
class Motion:
    """The moves of a capture and the stops between them."""

    moves: tuple
    stops: tuple

    def as_json(self) -> dict:
        return {"moves": [asdict(m) for m in self.moves],
                "stops": [asdict(s) for s in self.stops]}


def motion(series, t: np.ndarray, angle: float, signs=None) -> Motion:
    """The moves and stops of a capture from its track and its edges.

    Parameters
    ----------
    series : SpeedSeries
        The capture's track (with its ``runs``).
    t : numpy.ndarray
        Every edge, s, increasing (the edges the track was made of).
    angle : float
        rev an edge.
    signs : numpy.ndarray, optional
        Each edge's direction (+1 / -1).
    """
    net = np.cumsum(np.ones(t.size) if signs is None else np.asarray(signs, np.float64))
    runs = series.runs or ()
    if not runs:
        return Motion((), ())
    starts = np.array([r.start_s for r in runs])
    ends = np.array([r.end_s for r in runs])
    first = np.searchsorted(t, starts, side="left")  # each run's edges: first .. last
    last = np.searchsorted(t, ends, side="left") + 1
    lo = np.searchsorted(series.t, starts, side="left")  # its points of the track
    hi = np.searchsorted(series.t, ends, side="right")
    speeds = np.abs(series.w)
    owner = {}  # plateau -> the run it lies in (plateaus are found inside runs)
    for c0, c1 in plateaus(series):
        owner.setdefault(int(np.searchsorted(starts, c0, side="right")) - 1, []).append((c0, c1))
    moves, stops = [], []
    for i, run in enumerate(runs):
        peak = float(speeds[lo[i]:hi[i]].max()) if hi[i] > lo[i] else 0.0
        mine = tuple(_plateau(t, net, angle, c0, c1) for c0, c1 in owner.get(i, ()))
        moves.append(Move(run.start_s, run.end_s, run.edges, run.distance_rev, peak,
                          _mean(t, net, angle, int(first[i]), int(last[i])), mine))
        if run.rest_from_s is not None and i + 1 < len(runs):
            end = runs[i + 1].start_s
            stops.append(Stop(run.end_s, end, run.rest_from_s, angle / (end - run.end_s)))
    return Motion(tuple(moves), tuple(stops))


def _mean(t: np.ndarray, net: np.ndarray, angle: float, a: int, b: int) -> float:
    """The edges' mean speed from edge ``a`` to edge ``b - 1``, rev/s (0 for one edge)."""
    if b - a < 2:
        return 0.0
    return float((net[b - 1] - net[a]) * angle / (t[b - 1] - t[a]))


def _plateau(t, net, angle, t0: float, t1: float) -> Plateau:
    """A plateau from ``t0`` to ``t1`` (s), its speed that of the edges inside it."""
    a = int(np.searchsorted(t, t0, side="left"))
    b = int(np.searchsorted(t, t1, side="right"))
    return Plateau(float(t0), float(t1), _mean(t, net, angle, a, b))
