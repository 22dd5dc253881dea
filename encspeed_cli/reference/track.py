"""The track: the speed of a capture's own edges (docs/method.md §4.2).

A smoothing spline of angle against time, differentiated, one for each run of edges between
stops (:mod:`encspeed_cli.signal.stops`), each with the bandwidth of its own edge rate, and 0
through every stop.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.reference.moving import Run, SpeedSeries
from encspeed_cli.reference.spline import smoothing_slopes
from encspeed_cli.signal.stops import find_stops

#: Edges a track's smoothing bandwidth holds at least, and samples it spans at least.
TRACK_EDGES, TRACK_SAMPLES = 8, 25
#: A track's integral strays from its run's edges by at most this many pitches over any
#: stretch, or its bandwidth is halved.
DRIFT_PITCHES = 1.0
#: A run of more edges is smoothed in blocks of this many, each with this many more on
#: either side (hundreds of bandwidths: the spline's reach is a few).
BLOCK_EDGES, BLOCK_OVERLAP = 1 << 17, 1 << 12


def track(edges: np.ndarray, fs: float, angle: float, signs=None,
          steps_are_moves: bool = False) -> SpeedSeries:
    """The speed of the capture's own edges: a smoothing spline of angle against time,
    differentiated (docs/method.md §4).

    Parameters
    ----------
    edges : numpy.ndarray of int64 (or float64 sub-sample times)
        Every edge, samples, increasing; the shaft turns ``angle`` rev between edges.
    fs : float
        Sample rate, Hz.
    angle : float
        rev between consecutive edges (1 / (pul e)).
    signs : numpy.ndarray of int, optional
        The direction of each edge (+1 / -1, a quadrature event's): the angle then steps by
        ``sign * angle`` at each edge and the track is signed, through reversals.
    steps_are_moves : bool
        The events are steps of a step/direction drive, each a move of one increment (a
        backward step is at the count after it), not the crossings of a disc's edges (a
        backward crossing is at the edge crossed, the count before it).

    Returns
    -------
    SpeedSeries
        The derivative at every edge (and so at any time, linearly between edges), with
        ``uncertainty_rel`` the rms relative difference between this track and one of half
        its bandwidth (what a choice of bandwidth moves it by), and ``span`` leaving out two
        bandwidths at each end, where a spline is least sure.

    Notes
    -----
    The cubic smoothing spline minimises ``sum (theta_i - f(t_i))^2 + lam * int f''^2``; its
    bandwidth is about ``h = (lam / rho)^(1/4)`` at an edge rate rho per s. Each run between
    stops has its own: h is the larger of the time of TRACK_EDGES edges at the run's mean edge
    rate and TRACK_SAMPLES samples, so that a one-sample timing error and the edge-to-edge
    pitch error average out while curvature of the speed (a ramp's ends, a sine) stays
    followed; it is halved while the run's integral strays over DRIFT_PITCHES from its
    edges.
    """
    t = np.asarray(edges, np.float64) / fs
    if t.size < 4:
        raise InputError(f"a track needs at least four edges, the capture has {t.size}")
    stops = find_stops(t)
    steps = None if signs is None else np.asarray(signs, np.float64)  # None: all forward
    places = None if steps is None else np.cumsum(steps) if steps_are_moves else \
        _positions(steps)
    runs = stops.runs(t.size)
    rest_from = stops.established(t)  # s, each stop's
    pieces = [_run_track(t, places, steps, stops, i, a, b, angle, fs,
                         float(rest_from[i]) if i + 1 < len(runs) else None)
              for i, (a, b) in enumerate(runs)]  # a spline a run
    times = [part for piece in pieces for part in piece[0]]
    speeds = [part for piece in pieces for part in piece[1]]
    squares, counted = (sum(piece[2][k] for piece in pieces) for k in (0, 1))
    found = tuple(piece[3] for piece in pieces)
    u = float(np.sqrt(squares / counted)) if counted else None
    return SpeedSeries(np.concatenate(times), np.concatenate(speeds), _bandwidth_text(found),
                       u, (float(t[0] + 2 * found[0].bandwidth_s),
                           float(t[-1] - 2 * found[-1].bandwidth_s)), found)


def _run_track(t, places, steps, stops, i: int, a: int, b: int, angle: float, fs: float,
               rest_from: float | None):
    """One run's part of the track, edges ``[a, b)``: its times and speeds (and, when a stop
    follows, established at ``rest_from`` s, the rest after it), the sum of the squares of its
    relative changes at half bandwidth and how many were summed, its Run. ``places`` and
    ``steps`` None: every edge forward."""
    counts = np.arange(b - a, dtype=np.float64) if places is None else places[a:b] - places[a]
    theta = counts * angle  # rev from a
    del counts
    w, rel, h = _run_speed(t[a:b], theta, _bandwidth(t[a:b], fs), TRACK_SAMPLES / fs)
    times, speeds = [t[a:b]], [w]
    stop_after = rest_from is not None
    net = b - a if steps is None else np.sum(steps[a:b])
    run = Run(float(t[a]), float(t[b - 1]), b - a, float(net * angle), float(h), rest_from)
    if stop_after:  # the stop after this run: at rest, 0
        rest = _rest(t[b - 1], t[b], stops.pace[i], w[-1], angle, fs)
        if rest is not None:
            times.append(rest)
            speeds.append(np.zeros(2))
    return times, speeds, rel, run


def _positions(steps: np.ndarray) -> np.ndarray:
    """The place of each edge crossed, pitches: the count after a forward event, the count
    before a backward one (crossing an edge back is being at that edge again: a swing
    through one edge and back reads one place, not two)."""
    return np.cumsum(steps) + (steps < 0)


def _bandwidth(t: np.ndarray, fs: float) -> float:
    """A run's smoothing bandwidth, s: the time of TRACK_EDGES edges at its own mean edge rate,
    and at least TRACK_SAMPLES samples."""
    rho = (t.size - 1) / (t[-1] - t[0]) if t.size > 1 else 0.0
    return max(TRACK_EDGES / rho if rho else 0.0, TRACK_SAMPLES / fs)


def _bandwidth_text(runs) -> str:
    """``bandwidth 36 ms`` (one run), or the range over the runs that have a spline."""
    hs = [r.bandwidth_s for r in runs if r.edges >= 4] or [r.bandwidth_s for r in runs]
    lo, hi = min(hs), max(hs)
    if np.isclose(lo, hi, rtol=5e-3):
        return f"bandwidth {hi * 1e3:.3g} ms"
    return f"bandwidth {lo * 1e3:.3g}-{hi * 1e3:.3g} ms over {len(runs)} runs"


def _rest(last: float, first: float, pace: float, w_last: float, angle: float, fs: float):
    """The two times (s) of a stop's rest, between the last edge of a run (``last``) and the
    first of the next (``first``), or None when the gap is too short for one.

    The speed falls from ``w_last`` to 0 over 1.5 paces after the last edge, or sooner so that
    it covers at most one pitch ``angle`` (at most ``2 angle / |w_last|``), so that it never
    exceeds one pitch over the time since the last edge; it stays 0 until the sample before
    the next edge: no motion before an edge shows it.
    """
    fall = 1.5 * (pace if np.isfinite(pace) else first - last)
    if w_last:
        fall = min(fall, 2 * angle / abs(w_last))
    rest = (last + fall, first - 1.0 / fs)
    return np.array(rest) if last < rest[0] < rest[1] < first else None


def _run_speed(t: np.ndarray, theta: np.ndarray, h: float, floor: float):
    """The spline speed at each edge of one run (angles ``theta``, rev), the sum of the
    squares of its finite relative changes at half bandwidth and their count, and the
    bandwidth used (s); a run of fewer than four edges: its mean speed, uncertain by one pitch
    in the pitches it spans (a lone edge: wholly, 1).

    The bandwidth starts at ``h`` and is halved, down to ``floor``, while the track's
    integral strays from the edges by more than ``DRIFT_PITCHES`` somewhere in the run (a
    short move whose speed bends faster than its edge rate lets a wide spline follow)."""
    if t.size < 4:  # no spline: the mean speed, known to a pitch in its pitches (all of one)
        w = np.full(t.size, (theta[-1] - theta[0]) / (t[-1] - t[0]) if t.size > 1 else 0.0)
        return w, (t.size / max(t.size - 1, 1) ** 2, t.size), h
    rho = (t.size - 1) / (t[-1] - t[0])
    pitch = float(np.abs(np.diff(theta)).max())
    w = _blocked_speeds(t, theta, h, rho)
    while h / 2 >= floor and _drift(t, theta, w) > DRIFT_PITCHES * pitch:
        h /= 2
        w = _blocked_speeds(t, theta, h, rho)
    squares, counted = 0.0, 0
    for start, stop, half in _block_slopes(t, theta, h, rho, h / 2):  # block by block: no copy
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = (half - w[start:stop]) / np.where(w[start:stop] != 0, w[start:stop], np.nan)
        finite = rel[np.isfinite(rel)]
        squares, counted = squares + float(np.dot(finite, finite)), counted + finite.size
    return w, (squares, counted), h


def _blocked_speeds(t: np.ndarray, theta: np.ndarray, h: float, rho: float) -> np.ndarray:
    """The spline's slopes at bandwidth ``h`` at every edge of a run (:func:`_block_slopes`)."""
    w = np.empty(t.size)
    for start, stop, slopes in _block_slopes(t, theta, h, rho):
        w[start:stop] = slopes
    return w


def _block_slopes(t: np.ndarray, theta: np.ndarray, h: float, rho: float,
                  width: float | None = None):
    """The spline's slopes at bandwidth ``width`` (penalty ``rho width^4``; default ``h``),
    padded for bandwidth ``h`` (:func:`_padded`), at the edges of a run,
    yielded as ``(start, stop, slopes)`` for edges ``[start, stop)``: a run of more than
    BLOCK_EDGES edges in blocks of that many, each solved with BLOCK_OVERLAP edges of the run
    on either side (padded only at the run's own ends), so that memory stays that of one
    block: the spline's reach is a few bandwidths, so the blocks' slopes are the whole run's
    to rounding."""
    n = t.size
    for start in range(0, n, BLOCK_EDGES):
        stop = min(start + BLOCK_EDGES, n)
        lo, hi = (0, n) if n <= BLOCK_EDGES + 2 * BLOCK_OVERLAP else \
            (max(0, start - BLOCK_OVERLAP), min(n, stop + BLOCK_OVERLAP))
        if (lo, hi) == (0, n):
            start, stop = 0, n
        tp, thp = _padded(t[lo:hi], theta[lo:hi], h, (lo == 0, hi == n),
                          None if (lo, hi) == (0, n) else (t[-1] - t[0]) / (n - 1))
        first = int(np.searchsorted(tp, t[lo])) + start - lo  # the padding, the overlap
        yield start, stop, smoothing_slopes(tp, thp, rho * (width or h) ** 4)[first:first + stop
                                                                           - start]
        if stop == n:
            break


def _drift(t: np.ndarray, theta: np.ndarray, w: np.ndarray) -> float:
    """The range over a run's edges of the track's angle (trapezoids of ``w``) less the
    edges' own, rev: how far the track strays from the edges over any stretch."""
    low = high = 0.0  # the first edge's: theta 0, no angle yet
    carry = 0.0
    for a in range(0, t.size - 1, BLOCK_EDGES):  # a block at a time: memory of one block
        b = min(a + BLOCK_EDGES, t.size - 1)
        off = 0.5 * (w[a + 1:b + 1] + w[a:b]) * np.diff(t[a:b + 1])
        off[0] += carry  # the running sum carried on, as one cumsum adds it
        np.cumsum(off, out=off)
        carry = float(off[-1])
        off -= theta[a + 1:b + 1]
        low, high = min(low, float(off.min())), max(high, float(off.max()))
    return high - low


def _padded(t: np.ndarray, theta: np.ndarray, h: float, sides=(True, True),
            step: float | None = None):
    """The edges with ``4 h`` of points added beyond each end (of those ``sides`` says), on
    the quadratic fitted to the last ``3 h`` of them, so that the spline's free ends (no
    curvature) fall outside the capture instead of bending the speed at its first and last
    edges; the added points ``step`` s apart (default: the edges' mean interval)."""
    step = step or (t[-1] - t[0]) / (t.size - 1)
    count = int(np.ceil(4 * h / step))
    pieces_t, pieces_th = [t], [theta]
    for side in (0, 1):
        if not sides[side]:
            continue
        near = t <= t[0] + 3 * h if side == 0 else t >= t[-1] - 3 * h
        if np.count_nonzero(near) < 3:
            continue
        origin = t[0] if side == 0 else t[-1]
        fit = np.polyfit(t[near] - origin, theta[near], 2)
        dt = step * np.arange(1, count + 1) * (-1 if side == 0 else 1)
        pieces_t.insert(0 if side == 0 else len(pieces_t), origin + dt[::-1] if side == 0
                        else origin + dt)
        pieces_th.insert(0 if side == 0 else len(pieces_th),
                         np.polyval(fit, dt[::-1] if side == 0 else dt))
    return np.concatenate(pieces_t), np.concatenate(pieces_th)
