"""Honest zero speed (docs/method.md §5): an estimate that cannot stay frozen while no pulse
arrives, and reads 0 once the shaft has stopped.

Every estimator but fixed-time reports only when pulses come; when the shaft slows down or
stops its last value would stand. In honest mode, at every tick (sample iD) at which the next
pulse is overdue, more than 1.5 times the last pulse interval after the last pulse, the
estimate is the last one or, if lower, the bound the elapsed time allows: one pulse angle over
the time since the last pulse, ``omega_lim * D / (t - e_last)`` rev/s; below ``min_speed`` the
shaft is reported as stopped (0). Once the gap is a stop by the rule of
:mod:`encspeed_cli.signal.stops` (``STOP_RATIO`` paces after the last pulse, the pace the median of
the three intervals before it within the run), the estimate is 0 and the bound is kept beside
it (``Estimates.bound``). This is that rule as a live observer applies it, chunk by chunk:
the one difference is a run's first interval, which :func:`~encspeed_cli.signal.stops.find_stops`
judges on the interval after it and a live observer cannot: here the gap after a lone edge
that follows a stop is never established as a stop, and the estimates keep what the methods
measured at that edge (one pulse over the rest before it, near 0). Overdue is judged on the
pulses, not on an estimate (an upper estimate may be twice the speed), so at steady speed
nothing is added.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import Estimates
from encspeed_cli.signal.stops import PACE_INTERVALS, STOP_RATIO

#: A pulse is overdue once this many of the last pulse intervals have passed since it.
OVERDUE = 1.5


class Overdue:
    """The ticks at which the next pulse of one edge stream is overdue, chunk by chunk.

    They depend on the edges and the ticks only, not on the method, so a Bank asks once per
    chunk and hands them to every method's Decay (the decay scan runs once per capture and
    (dt, k), not once per method).
    """

    def __init__(self, D: int):
        self.D = D
        self.last_edges = np.zeros(0, np.int64)  # the last edges of the run, up to four
        self.next_tick = 1

    def ticks(self, edges: np.ndarray, upto: int):
        """``(ticks, last edge before each, established)`` (samples, samples, bool) of the
        next chunk's overdue ticks, ``established`` where the gap is by then a stop: call once
        per chunk."""
        first_tick, last_tick = self.next_tick, (upto - 1) // self.D
        self.next_tick = max(self.next_tick, last_tick + 1)
        seen = np.concatenate([self.last_edges, edges])
        t, stopped, run_from = self._late_ticks(seen, first_tick * self.D, last_tick * self.D,
                                                upto)
        before = seen[np.searchsorted(seen, t, side="right") - 1] if t.size else t
        self.last_edges = seen[max(run_from, seen.size - PACE_INTERVALS - 1):]
        return t, before, stopped

    def _late_ticks(self, seen: np.ndarray, lo: int, hi: int, upto: int):
        """Tick samples in [lo, hi] at which the next pulse is overdue (inside a gap longer
        than 1.5 times the interval before it, past that point; found at edge level, so
        steady pulses cost nothing per tick), whether the gap is a stop by then, and the index
        in ``seen`` of the first edge of the run the last edge belongs to."""
        empty = np.zeros(0, np.int64)
        if seen.size < 2:
            return empty, np.zeros(0, bool), 0
        interval = np.diff(seen)
        ends = np.append(seen[2:], upto)  # each gap runs from seen[m] to the next edge
        after = np.append(interval[1:], upto - seen[-1])
        long_gap = np.flatnonzero(after > OVERDUE * interval)
        out, stopped, run_from = [], [], 0
        for m in long_gap.tolist():  # the long gaps only: rare
            a, b, prev = int(seen[m + 1]), int(ends[m]), int(interval[m])
            run = interval[max(run_from, m + 1 - PACE_INTERVALS):m + 1]  # within the run
            pace = float(np.median(run)) if run.size else np.inf
            first = max(lo, (int(a + OVERDUE * prev) // self.D + 1) * self.D)
            last = min(hi, ((b - 1) // self.D) * self.D)
            if last >= first:
                ticks = np.arange(first, last + 1, self.D, dtype=np.int64)
                out.append(ticks)
                stopped.append(ticks - a >= STOP_RATIO * pace)
            if b - a > STOP_RATIO * pace and m + 2 < seen.size:  # a stop: a new run
                run_from = m + 2
        if not out:
            return empty, np.zeros(0, bool), run_from
        return np.concatenate(out), np.concatenate(stopped), run_from


class Decay:
    """Adds decay estimates to one method's stream, chunk by chunk.

    Parameters
    ----------
    method : str
    D : int
        dt in samples (the ticks).
    omega_lim : float
        Limit speed, rev/s; ``omega_lim * D`` samples x rev/s is one pulse angle.
    min_speed : float or None
        Below this |speed| (rev/s) a decayed estimate is 0: stopped.
    """

    def __init__(self, method: str, D: int, omega_lim: float, min_speed: float | None = None):
        self.method, self.D, self.scale = method, D, omega_lim * D
        self.min_speed = min_speed
        self.overdue = Overdue(D)  # when not given the chunk's ticks
        self.last_value = np.nan
        self.added = 0
        self.keys: tuple = ()  # the method's counts, for the decay estimates too

    def __call__(self, parts: list, edges: np.ndarray, upto: int, late=None) -> list:
        """The chunk's estimates with the decay estimates added; ``late``, the chunk's
        ``Overdue.ticks`` when a Bank computed them once for all its methods."""
        if parts:
            self.keys = tuple(parts[0].counts)
        est = Estimates.join(self.method, parts)
        out = parts
        t, last_edge, stopped = late if late is not None else self.overdue.ticks(edges, upto)
        if t.size:
            times = np.concatenate([[-1], est.time])
            values = np.concatenate([[self.last_value], est.speed])
            last = values[np.searchsorted(times, t, side="right") - 1]
            gap = (t - last_edge).astype(np.float64)
            measured = np.isin(t, est.time)  # a tick with a measured estimate keeps only it
            late = np.isfinite(last) & (last != 0) & ~measured
            if late.any():
                bound = np.sign(last[late]) * np.minimum(np.abs(last[late]),
                                                         self.scale / gap[late])
                value = np.where(stopped[late], 0.0, bound)  # a stop: 0, its bound beside
                if self.min_speed:
                    value[np.abs(value) < self.min_speed] = 0.0
                decay = Estimates(self.method, t[late], value,
                                  {key: np.full(value.size, -1, np.int64) for key in self.keys},
                                  last_edge[late], bound)
                merged = Estimates.join(self.method, [*parts, decay])
                order = np.argsort(merged.time, kind="stable")
                out = [Estimates(self.method, merged.time[order], merged.speed[order],
                                 {key: v[order] for key, v in merged.counts.items()},
                                 merged.start[order] if merged.start is not None else None,
                                 merged.bound[order])]
                self.added += int(value.size)
        if len(est):
            self.last_value = float(est.speed[-1])
        return out
