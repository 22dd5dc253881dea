"""Speeds that move: a speed known as a function of time (docs/method.md §4).

A :class:`SpeedSeries` is a true or measured speed w(t) sampled at times t (s, rev/s). Its
angle is the running integral of w, so the mean speed over any interval is
``(angle(t1) - angle(t0)) / (t1 - t0)``: the figure every estimate is compared with over its
own measurement interval. It comes from a file (:func:`read_series`: a CSV of time and speed,
or the ``.truth.json`` of a simulated capture) or from the capture's own edges
(:func:`track`: a smoothing spline of angle against time, differentiated).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from dataclasses import dataclass

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.spline import smoothing_slopes
from encspeed_cli.units import SPEED_UNITS, is_number

#: Header words naming a speed column's unit, lower case, to rev/s.
UNIT_WORDS = {"rpm": "rpm", "rev/min": "rpm", "rev/s": "rev/s", "rps": "rev/s", "hz": "rev/s",
              "rad/s": "rad/s"}
#: Edges a track's smoothing bandwidth holds at least, and samples it spans at least.
TRACK_EDGES, TRACK_SAMPLES = 8, 25
#: An estimate whose reference mean is under this fraction of the reference's peak |speed|
#: is near rest: a relative error there grows without bound, and it is not scored.
NEAR_REST = 0.02


@dataclass(frozen=True)
class SpeedSeries:
    """A speed against time.

    Attributes
    ----------
    t : numpy.ndarray
        Times, s, increasing.
    w : numpy.ndarray
        Speeds, rev/s (signed).
    source : str
        Where it came from, for the report.
    uncertainty_rel : float or None
        The stated relative uncertainty of the series (a track's; None for a file).
    span : tuple of float or None
        The times (s) between which it is trusted: estimates are compared with it only there
        (default: all of it).
    """

    t: np.ndarray
    w: np.ndarray
    source: str
    uncertainty_rel: float | None = None
    span: tuple | None = None

    def __post_init__(self):
        if self.t.size < 2 or not np.all(np.diff(self.t) > 0) or not np.all(np.isfinite(self.w)):
            raise InputError(f"{self.source}: a speed series needs two or more increasing "
                             f"times and finite speeds")
        angle = np.concatenate([[0.0], np.cumsum(0.5 * (self.w[1:] + self.w[:-1]) *
                                                np.diff(self.t))])
        object.__setattr__(self, "_angle", angle)
        if self.span is None:
            object.__setattr__(self, "span", (float(self.t[0]), float(self.t[-1])))
        object.__setattr__(self, "peak", float(np.abs(self.w).max()))

    def shifted(self, by: float) -> "SpeedSeries":
        """The same series with every time moved by ``by`` s."""
        if not by:
            return self
        return SpeedSeries(self.t + by, self.w, self.source, self.uncertainty_rel,
                           (self.span[0] + by, self.span[1] + by))

    def at(self, t) -> np.ndarray:
        """The speed at times ``t`` (s), rev/s (linear between samples)."""
        return np.interp(t, self.t, self.w)

    def mean_over(self, t0, t1) -> np.ndarray:
        """The mean speed over each interval ``[t0, t1]`` (s), rev/s; the speed at ``t0`` where
        the interval is empty."""
        t0, t1 = np.asarray(t0, np.float64), np.asarray(t1, np.float64)
        a0, a1 = self.angle(t0), self.angle(t1)
        span = t1 - t0
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(span > 0, (a1 - a0) / np.where(span > 0, span, 1.0), self.at(t0))

    def angle(self, t) -> np.ndarray:
        """The angle turned from the first time to ``t`` (s), rev: the exact integral of the
        speed taken linear between samples (constant beyond the ends)."""
        t = np.clip(np.asarray(t, np.float64), self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        tau, span = t - self.t[i], self.t[i + 1] - self.t[i]
        slope = (self.w[i + 1] - self.w[i]) / span
        return self._angle[i] + self.w[i] * tau + 0.5 * slope * tau * tau

    def mean(self) -> float:
        """The mean speed over the whole series, rev/s."""
        return float(self._angle[-1] / (self.t[-1] - self.t[0]))

    def covers(self, t0: float, t1: float) -> bool:
        return self.t[0] <= t0 and t1 <= self.t[-1]


def read_series(path: str, units: str | None = None) -> SpeedSeries:
    """A speed series from a file.

    Parameters
    ----------
    path : str
        A ``.truth.json`` written by ``encspeed simulate`` (its capture's stored truth is
        read: ``t`` and ``speed_rev_s``), or a CSV whose first two columns are time (s) and
        speed, the speed's unit taken from its header (``RPM``, ``rpm``, ``rev/s``, ``rad/s``,
        as in MATLAB tachorpm's ``Time,RPM``) or from ``units``.
    units : {"rev/s", "rpm", "rad/s"}, optional
        The speed column's unit, when the header does not say.
    """
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such reference file")
    if path.endswith(".json"):
        return _truth_series(path)
    return _csv_series(path, units)


def _truth_series(path: str) -> SpeedSeries:
    try:
        with open(path) as f:
            doc = json.load(f)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: not a readable JSON file ({exc})") from None
    if doc.get("schema") != "encspeed.truth/1":
        raise InputError(f"{path}: not the .truth.json of a simulated capture")
    if "speed_rev_s" in doc and "t" in doc:
        return SpeedSeries(np.asarray(doc["t"], float), np.asarray(doc["speed_rev_s"], float),
                           path)
    from encspeed_cli.io import read_capture

    capture = os.path.join(os.path.dirname(path), doc.get("capture", ""))
    truth = read_capture(capture, fs=1.0).metadata.get("truth") if os.path.isfile(capture) \
        else None
    if not truth or "speed_rev_s" not in truth:
        raise InputError(f"{path}: its capture {capture} holds no true speed series (only MAT "
                         f"and HDF5 captures store one)")
    return SpeedSeries(np.asarray(truth["t"], float), np.asarray(truth["speed_rev_s"], float),
                       f"{path} (the truth stored in {os.path.basename(capture)})")


def _csv_series(path: str, units: str | None) -> SpeedSeries:
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            text = f.read()
    except (OSError, UnicodeError) as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    if not text.strip():
        raise InputError(f"{path}: an empty reference file")
    first = next((line for line in text.splitlines() if line.strip()), "")
    delimiter = next((d for d in (",", ";", "\t") if d in first), ",")  # Time;RPM, Time\tRPM
    rows = [r for r in csv.reader(io.StringIO(text), delimiter=delimiter)
            if r and not r[0].lstrip().startswith("#")]
    header = rows[0] if rows and not is_number(rows[0][0]) else None
    unit = units or (_unit_of(header[1]) if header and len(header) > 1 else None)
    if unit is None:
        raise InputError(f"{path}: the speed column's unit is not in its header ("
                         f"{', '.join(UNIT_WORDS)}): give reference_units=")
    try:
        data = np.array([[float(r[0]), float(r[1])] for r in rows[1 if header else 0:]])
    except (ValueError, IndexError):
        raise InputError(f"{path}: the rows are not all (time, speed) numbers") from None
    if data.ndim != 2 or data.shape[0] < 2:
        raise InputError(f"{path}: fewer than two (time, speed) rows")
    if header:  # "Time (ms)", "t [us]": the time column's unit
        m = re.search(r"(?:[\[(]\s*|_)(s|ms|us|µs|ns|min)\s*[\])]?$", header[0].strip().lower())
        data[:, 0] *= {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9,
                       "min": 60.0}[m.group(1)] if m else 1.0

    return SpeedSeries(data[:, 0], data[:, 1] / SPEED_UNITS[unit], f"{path} ({unit})")


#: A column named as encspeed names its own (``speed_rev_s`` in --series, ``_rpm``...).
SUFFIXES = {"_rev_s": "rev/s", "_rpm": "rpm", "_rad_s": "rad/s"}


def _unit_of(name: str) -> str | None:
    word = name.strip().lower()
    m = re.search(r"[\[(]([^\])]+)[\])]", word)  # "speed (rpm)", "w [rad/s]"
    found = UNIT_WORDS.get(m.group(1).strip() if m else word)
    return found or next((u for end, u in SUFFIXES.items() if word.endswith(end)), None)


def track(edges: np.ndarray, fs: float, angle: float, signs=None) -> SpeedSeries:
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
    bandwidth is about ``h = (lam / rho)^(1/4)`` at an edge rate rho per s. h is the larger of
    the time of TRACK_EDGES edges at the mean edge rate and TRACK_SAMPLES samples, so that a
    one-sample timing error and the edge-to-edge pitch error average out while curvature of
    the speed (a ramp's ends, a sine) stays followed.
    """
    t = np.asarray(edges, np.float64) / fs
    if t.size < 4:
        raise InputError(f"a track needs at least four edges, the capture has {t.size}")
    rho = (t.size - 1) / (t[-1] - t[0])
    h = max(TRACK_EDGES / rho, TRACK_SAMPLES / fs)
    steps = np.ones(t.size) if signs is None else np.asarray(signs, np.float64)
    times, speeds, rels = [], [], []
    for a, b in _runs(t):  # the shaft's runs between stops: a spline each, 0 while at rest
        theta = np.concatenate([[0.0], np.cumsum(steps[a + 1:b])]) * angle  # rev from a
        w, rel = _run_speed(t[a:b], theta, rho, h)
        if times:  # the stop before this run: at rest from 1.5 intervals after the last edge
            last, first = times[-1][-1], t[a]
            pace_before, pace_after = np.diff(times[-1][-2:]), np.diff(t[a:a + 2])
            rest = [last + 1.5 * float(pace_before[0]) if pace_before.size else last,
                    first - 1.5 * float(pace_after[0]) if pace_after.size else first]
            rest = [x for x in rest if last < x < first]
            if len(rest) == 2 and rest[0] < rest[1]:
                times.append(np.array(rest))
                speeds.append(np.zeros(2))
        times.append(t[a:b])
        speeds.append(w)
        rels.append(rel)
    rel = np.concatenate(rels)
    u = float(np.sqrt(np.nanmean(rel ** 2))) if np.isfinite(rel).any() else None
    return SpeedSeries(np.concatenate(times), np.concatenate(speeds),
                       f"bandwidth {h * 1e3:.3g} ms", u, (float(t[0] + 2 * h),
                                                          float(t[-1] - 2 * h)))


#: An interval this many times the local median interval is a stop: the track breaks there.
TRACK_STOP_RATIO = 4.5


def _runs(t: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[a, b)`` of the edges between stops (intervals much longer than the
    median of the 17 around them)."""
    from scipy.ndimage import median_filter

    iv = np.diff(t)
    local = median_filter(iv, size=17, mode="nearest")
    cuts = np.flatnonzero(iv > TRACK_STOP_RATIO * local) + 1
    bounds = [0, *cuts.tolist(), t.size]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _run_speed(t: np.ndarray, theta: np.ndarray, rho: float, h: float):
    """The spline speed at each edge of one run (angles ``theta``, rev), and its relative
    change at half bandwidth (a run of fewer than four edges: its mean speed)."""
    if t.size < 4:
        w = np.full(t.size, (theta[-1] - theta[0]) / (t[-1] - t[0]) if t.size > 1 else 0.0)
        return w, np.full(t.size, np.nan)
    tp, thp = _padded(t, theta, h)
    first = int(np.searchsorted(tp, t[0]))  # the padding before the edges

    def speed(bandwidth):
        return smoothing_slopes(tp, thp, rho * bandwidth ** 4)[first:first + t.size]

    w, w_half = speed(h), speed(h / 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        return w, (w_half - w) / np.where(w != 0, w, np.nan)


class MovingErrors:
    """The errors of one method's estimates against a :class:`SpeedSeries`, accumulated chunk
    by chunk (a Bank observer).

    Each estimate is compared with the reference's mean speed over its own measurement
    interval, from the sample after ``start`` to ``time``, and with the reference at ``time``
    (the speed a controller has when the estimate arrives). An estimate whose interval is not
    inside the reference's span (before a track's first edge, after a file's last time) is not
    compared (``outside`` counts them). Sums are block sums, so the statistics do not depend
    on the chunking.
    """

    def __init__(self, series: SpeedSeries, fs: float):
        from encspeed_cli.estimators.base import BlockSum

        self.series, self.fs = series, fs
        self.count, self.outside, self.max_abs, self.max_abs_known = 0, 0, 0.0, 0.0
        self.near_rest = 0
        self._spans = BlockSum()  # measurement spans of the scored estimates, s
        self._sum, self._squares = BlockSum(), BlockSum()

    def add(self, est) -> None:
        scored = relative_errors(self.series, est, self.fs)
        if scored is None:
            return
        t_known, e, known, outside, near_rest, t_start = scored
        self.outside += outside
        self.near_rest += near_rest
        self._spans.add(t_known - t_start)
        known = known[np.isfinite(known)]
        if not e.size:
            return
        self.count += int(e.size)
        self.max_abs = max(self.max_abs, float(np.abs(e).max()))
        if known.size:
            self.max_abs_known = max(self.max_abs_known, float(np.abs(known).max()))
        self._sum.add(e)
        self._squares.add(e * e)

    def row(self) -> dict:
        """``max_abs_rel_error``, ``mean_rel_error``, ``rms_rel_error`` and
        ``max_abs_rel_error_when_known``, fractions, and ``mean_delay_s``, half the mean
        measurement span of the estimates scored, s (None without estimates)."""
        if not self.count:
            return {"max_abs_rel_error": None, "mean_rel_error": None, "rms_rel_error": None,
                    "max_abs_rel_error_when_known": None, "mean_delay_s": None}
        return {"max_abs_rel_error": self.max_abs, "mean_rel_error": self._sum.value / self.count,
                "rms_rel_error": float(np.sqrt(self._squares.value / self.count)),
                "max_abs_rel_error_when_known": self.max_abs_known,
                "mean_delay_s": 0.5 * self._spans.value / self.count}


def relative_errors(series: SpeedSeries, est, fs: float):
    """Each estimate's relative error against the series (docs/method.md §4.5).

    Parameters
    ----------
    series : SpeedSeries
        On the estimates' clock (s from their first sample).
    est : Estimates
        With ``start`` (samples): the measurement interval runs from the sample after it to
        ``time``.
    fs : float
        Sample rate, Hz.

    Returns
    -------
    tuple or None
        ``(t_known, e, e_known, outside, near_rest, t_start)``: for every estimate scored, when it
        became known (s), its error against the series' mean over its interval and against
        the series at ``t_known`` (fractions; ``e_known`` NaN where the series is near rest
        then); how many estimates were outside the series' span, and how many were near rest
        (the series' mean over the interval under NEAR_REST of its peak |speed|): neither is
        scored; and when each scored estimate's measurement began (s). None when ``est`` is
        empty or has no starts.
    """
    if len(est) == 0 or est.start is None:
        return None
    t0, t1 = (est.start + 1) / fs, est.time / fs
    inside = (t0 >= series.span[0]) & (t1 <= series.span[1])
    outside = int(np.count_nonzero(~inside))
    t0, t1, speed = t0[inside], t1[inside], est.speed[inside]
    ref = series.mean_over(t0, t1)
    now = series.at(t1)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = speed / ref - 1
        known = speed / now - 1
    floor = NEAR_REST * series.peak
    ok = (np.abs(ref) >= floor) & np.isfinite(e)  # at rest: no relative error exists
    known = np.where(np.abs(now) >= floor, known, np.nan)
    return t1[ok], e[ok], known[ok], outside, int(np.count_nonzero(~ok)), t0[ok] - 1 / fs


def _padded(t: np.ndarray, theta: np.ndarray, h: float):
    """The edges with ``4 h`` of points added beyond each end, on the quadratic fitted to the
    last ``3 h`` of them, so that the spline's free ends (no curvature) fall outside the
    capture instead of bending the speed at its first and last edges."""
    step = (t[-1] - t[0]) / (t.size - 1)
    count = int(np.ceil(4 * h / step))
    pieces_t, pieces_th = [t], [theta]
    for side in (0, 1):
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
