"""Honest zero speed: an estimate that cannot stay frozen while no pulse arrives.

Every estimator but fixed-time reports only when pulses come; when the shaft slows down or
stops its last value would stand. In honest mode, at every tick (sample iD) at which the next
pulse is overdue, more than 1.5 times the last pulse interval after the last pulse, the
estimate is the last one or, if lower, the bound the elapsed time allows: one pulse angle over
the time since the last pulse, ``omega_lim * D / (t - e_last)`` rev/s; below ``min_speed`` the
shaft is reported as stopped (0). Overdue is judged on the pulses, not on an estimate (an
upper estimate may be twice the speed), so at steady speed nothing is added.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import Estimates

#: A pulse is overdue once this many of the last pulse intervals have passed since it.
OVERDUE = 1.5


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
        self.last_edges = np.zeros(0, np.int64)  # the last two edges
        self.last_value = np.nan
        self.next_tick = 1
        self.added = 0
        self.keys: tuple = ()  # the method's counts, for the decay estimates too

    def __call__(self, parts: list, edges: np.ndarray, upto: int) -> list:
        if parts:
            self.keys = tuple(parts[0].counts)
        est = Estimates.join(self.method, parts)
        last_tick = (upto - 1) // self.D
        t = np.arange(self.next_tick, last_tick + 1, dtype=np.int64) * self.D
        self.next_tick = max(self.next_tick, last_tick + 1)
        seen = np.concatenate([self.last_edges, edges])
        out = parts
        if t.size and seen.size >= 2:
            times = np.concatenate([[-1], est.time])
            values = np.concatenate([[self.last_value], est.speed])
            last = values[np.searchsorted(times, t, side="right") - 1]
            k = np.searchsorted(seen, t, side="right") - 1
            gap = (t - seen[np.maximum(k, 0)]).astype(np.float64)
            interval = (seen[np.maximum(k, 1)] - seen[np.maximum(k, 1) - 1]).astype(np.float64)
            with np.errstate(invalid="ignore"):
                late = (k >= 1) & np.isfinite(last) & (last != 0) & (gap > OVERDUE * interval)
            if late.any():
                value = np.sign(last[late]) * np.minimum(np.abs(last[late]),
                                                         self.scale / gap[late])
                if self.min_speed:
                    value[np.abs(value) < self.min_speed] = 0.0
                decay = Estimates(self.method, t[late], value,
                                  {key: np.full(value.size, -1, np.int64) for key in self.keys},
                                  seen[np.maximum(k, 0)][late])
                merged = Estimates.join(self.method, [*parts, decay])
                order = np.argsort(merged.time, kind="stable")
                out = [Estimates(self.method, merged.time[order], merged.speed[order],
                                 {key: v[order] for key, v in merged.counts.items()},
                                 merged.start[order] if merged.start is not None else None)]
                self.added += int(value.size)
        self.last_edges = seen[-2:]
        if len(est):
            self.last_value = float(est.speed[-1])
        return out
