"""Speeds that move: a speed known as a function of time (docs/method.md §4).

A :class:`SpeedSeries` is a true or measured speed w(t) sampled at times t (s, rev/s). Its
angle is the running integral of w, so the mean speed over any interval is
``(angle(t1) - angle(t0)) / (t1 - t0)``: the figure every estimate is compared with over its
own measurement interval. It comes from a file (:func:`read_series`: a CSV of time and speed,
or the ``.truth.json`` of a simulated capture) or from the capture's own edges
(:func:`encspeed_cli.reference.track.track`: a smoothing spline of angle against time,
differentiated).
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
from dataclasses import dataclass

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.units import ALL_SPEED_UNITS, SpeedUnit, is_number, speed_units

#: Header words naming a speed column's unit, lower case, to rev/s.
UNIT_WORDS = {"rpm": "rpm", "rev/min": "rpm", "rev/s": "rev/s", "rps": "rev/s", "hz": "rev/s",
              "rad/s": "rad/s", **{u: u for u in ALL_SPEED_UNITS}}
#: An estimate whose reference mean is under this fraction of the reference's peak |speed|
#: is near rest: a relative error there grows without bound, and it is not scored.
NEAR_REST = 0.02


@dataclass(frozen=True)
class Run:
    """One run of a track: the edges between two stops (docs/method.md §4.8).

    Attributes
    ----------
    start_s, end_s : float
        Its first and last edge, s.
    edges : int
    distance_rev : float
        The edges' net angle, rev: one pitch an edge (signed with direction).
    bandwidth_s : float
        Its track's smoothing bandwidth, s.
    rest_from_s : float or None
        When the stop after it is established (STOP_RATIO paces after its last edge), s;
        None for the capture's last run.
    """

    start_s: float
    end_s: float
    edges: int
    distance_rev: float
    bandwidth_s: float
    rest_from_s: float | None

    def shifted(self, by: float) -> "Run":
        return Run(self.start_s + by, self.end_s + by, self.edges, self.distance_rev,
                   self.bandwidth_s, None if self.rest_from_s is None else self.rest_from_s + by)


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
    runs : tuple of Run or None
        A track's runs between stops, in time order (None for a series from a file).

    The ``stops`` attribute holds, made once, the starts and the ends (s) of the stops between
    the runs (two empty arrays without runs).
    """

    t: np.ndarray
    w: np.ndarray
    source: str
    uncertainty_rel: float | None = None
    span: tuple | None = None
    runs: tuple | None = None

    def __post_init__(self):
        if self.t.size < 2 or not np.all(np.diff(self.t) > 0) or not np.all(np.isfinite(self.w)):
            raise InputError(f"{self.source}: a speed series needs two or more increasing "
                             f"times and finite speeds")
        angle = np.concatenate([[0.0], np.cumsum(0.5 * (self.w[1:] + self.w[:-1]) *
                                                np.diff(self.t))])
        object.__setattr__(self, "_angle", angle)
        object.__setattr__(self, "_slope", np.diff(self.w) / np.diff(self.t))  # per interval
        if self.span is None:
            object.__setattr__(self, "span", (float(self.t[0]), float(self.t[-1])))
        object.__setattr__(self, "peak", float(np.abs(self.w).max()))
        runs = self.runs or ()
        object.__setattr__(self, "stops", (np.array([r.end_s for r in runs[:-1]], np.float64),
                                           np.array([r.start_s for r in runs[1:]], np.float64)))

    def shifted(self, by: float) -> "SpeedSeries":
        """The same series with every time moved by ``by`` s."""
        if not by:
            return self
        return SpeedSeries(self.t + by, self.w, self.source, self.uncertainty_rel,
                           (self.span[0] + by, self.span[1] + by),
                           None if self.runs is None else tuple(r.shifted(by)
                                                                for r in self.runs))

    def at(self, t) -> np.ndarray:
        """The speed at times ``t`` (s), rev/s (linear between samples)."""
        return np.interp(t, self.t, self.w)

    def mean_over(self, t0, t1) -> np.ndarray:
        """The mean speed over each interval ``[t0, t1]`` (s), rev/s; the speed at ``t0`` where
        the interval is empty."""
        return self.mean_and_speed(t0, t1)[0]

    def mean_and_speed(self, t0, t1):
        """The mean speed over each interval ``[t0, t1]`` (s) and the speed at each ``t1``,
        rev/s (each ``t1`` found in the series once for both); the speed at ``t0`` where the
        interval is empty."""
        t0, t1 = np.asarray(t0, np.float64), np.asarray(t1, np.float64)
        i1, tau1 = self._place(t1)
        a0, a1 = self.angle(t0), self._angle_at(i1, tau1)
        now = self.w[i1] + self._slope[i1] * tau1
        span = t1 - t0
        empty = ~(span > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = (a1 - a0) / np.where(empty, 1.0, span)
        if empty.any():  # the speed at t0, read only there (not one interpolation per estimate)
            if out.ndim == 0:
                return np.asarray(self.at(t0), np.float64), now
            out[empty] = self.at(t0[empty])
        return out, now

    def angle(self, t) -> np.ndarray:
        """The angle turned from the first time to ``t`` (s), rev: the exact integral of the
        speed taken linear between samples (constant beyond the ends)."""
        return self._angle_at(*self._place(t))

    def _place(self, t):
        """The interval of the series each time falls in, and the time into it, s (the times
        clipped to the series' ends)."""
        t = np.clip(np.asarray(t, np.float64), self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2)
        return i, t - self.t[i]

    def _angle_at(self, i, tau) -> np.ndarray:
        return self._angle[i] + self.w[i] * tau + 0.5 * self._slope[i] * tau * tau

    def mean(self) -> float:
        """The mean speed over the whole series, rev/s."""
        return float(self._angle[-1] / (self.t[-1] - self.t[0]))

    def covers(self, t0: float, t1: float) -> bool:
        return self.t[0] <= t0 and t1 <= self.t[-1]


def read_series(path: str, units: str | None = None, per: str = "rev") -> SpeedSeries:
    """A speed series from a file.

    Parameters
    ----------
    path : str
        A ``.truth.json`` written by ``encspeed simulate`` (its capture's stored truth is
        read: ``t`` and ``speed_rev_s``), or a CSV whose first two columns are time (s) and
        speed, the speed's unit taken from its header (``RPM``, ``rpm``, ``rev/s``, ``rad/s``,
        as in MATLAB tachorpm's ``Time,RPM``) or from ``units``.
    units : {"rev/s", "rpm", "rad/s", ...}, optional
        The speed column's unit, when the header does not say.
    per : {"rev", "deg", "mm", "um", "in"}
        The unit of the series returned (rev/s: one ``per`` unit per second); the column's
        unit must be a speed of its kind (an angle's or a length's).
    """
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such reference file")
    if path.endswith(".json"):
        return _truth_series(path)
    return _csv_series(path, units, per)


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


def _csv_series(path: str, units: str | None, per: str = "rev") -> SpeedSeries:
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            text = f.read()
    except (OSError, UnicodeError) as exc:
        raise InputError(f"{path}: not a readable CSV file ({exc})") from None
    if not text.strip():
        raise InputError(f"{path}: an empty reference file")
    first = next((line for line in text.splitlines()  # a "# per = mm" line aside
                  if line.strip() and not line.lstrip().startswith("#")), "")
    delimiter = next((d for d in (",", ";", "\t") if d in first), ",")  # Time;RPM, Time\tRPM
    rows = [r for r in csv.reader(io.StringIO(text), delimiter=delimiter)
            if r and not r[0].lstrip().startswith("#")]
    header = rows[0] if rows and not is_number(rows[0][0]) else None
    unit = units or (_unit_of(header[1]) if header and len(header) > 1 else None)
    if unit is None:
        raise InputError(f"{path}: the speed column's unit is not in its header ("
                         f"{', '.join(UNIT_WORDS)}): give ", Param("reference_units"))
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

    if unit not in speed_units(per):
        raise InputError(f"{path}: its speed column is in {unit}, not a speed in {per} "
                         "(", Param("per"), f" {per}): give ", Param("reference_units"),
                         " or another ", Param("per"))
    return SpeedSeries(data[:, 0], data[:, 1] / SpeedUnit(unit, per).factor,
                       f"{path} ({unit})")


#: A column named as encspeed names its own (``speed_rev_s`` in --series, ``_rpm``...).
SUFFIXES = {"_rev_s": "rev/s", "_rpm": "rpm", "_rad_s": "rad/s"}


def _unit_of(name: str) -> str | None:
    word = name.strip().lower()
    m = re.search(r"[\[(]([^\])]+)[\])]", word)  # "speed (rpm)", "w [rad/s]"
    found = UNIT_WORDS.get(m.group(1).strip() if m else word)
    return found or next((u for end, u in SUFFIXES.items() if word.endswith(end)), None)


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
        e, known = scored.error, scored.error_known
        self.outside += scored.outside
        self.near_rest += scored.near_rest
        self._spans.add(scored.t_known - scored.t_start)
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


@dataclass(frozen=True)
class Scored:
    """The relative errors of a set of estimates against a moving reference.

    Attributes
    ----------
    t_known : ndarray
        When each estimate scored became known, s.
    error : ndarray
        Its error against the series' mean over its measurement interval (fraction).
    error_known : ndarray
        Its error against the series at ``t_known`` (fraction; NaN where the series is near
        rest then).
    t_start : ndarray
        When its measurement began, s.
    outside : int
        Estimates outside the series' span: not scored.
    near_rest : int
        Estimates whose interval's mean is under NEAR_REST of the peak |speed|, or that
        reach into a stop of a track: not scored.
    """

    t_known: np.ndarray
    error: np.ndarray
    error_known: np.ndarray
    t_start: np.ndarray
    outside: int
    near_rest: int


def relative_errors(series: SpeedSeries, est, fs: float) -> Scored | None:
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
    Scored or None
        None when ``est`` is empty or has no starts.
    """
    if len(est) == 0 or est.start is None:
        return None
    t0, t1 = (est.start + 1) / fs, est.time / fs
    inside = (t0 >= series.span[0]) & (t1 <= series.span[1])
    outside = int(np.count_nonzero(~inside))
    t0, t1, speed = t0[inside], t1[inside], est.speed[inside]
    ref, now = series.mean_and_speed(t0, t1)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = speed / ref - 1
        known = speed / now - 1
    floor = NEAR_REST * series.peak
    ok = (np.abs(ref) >= floor) & np.isfinite(e) & ~_at_a_stop(series, t0, t1)
    known = np.where(np.abs(now) >= floor, known, np.nan)
    return Scored(t1[ok], e[ok], known[ok], t0[ok] - 1 / fs, outside, int(np.count_nonzero(~ok)))


def _at_a_stop(series: SpeedSeries, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """Whether each interval ``[t0, t1]`` (s) reaches into a stop of a track (between a run's
    last edge and the next run's first), where the track knows the motion only to a pitch:
    no relative error there is measured against anything."""
    g0, g1 = series.stops
    if not g0.size:
        return np.zeros(t0.shape, bool)
    i = np.searchsorted(g0, t1, side="left") - 1  # the last stop that starts before t1
    return (i >= 0) & (g1[np.maximum(i, 0)] > t0)
