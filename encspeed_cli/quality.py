"""Data-quality diagnostics of an edge stream (docs/method.md §6), computed chunk by chunk
during the scan.

* **duty cycle**: high time over period, from every switch of the comparator;
* **suspected missed pulses**: an interval at least 1.5 times the median of the 8 before it
  (near twice its neighbours' for one missed pulse; ``round(ratio) - 1`` pulses missed);
* **suspected extra pulses**: a run of intervals under 0.6 times that median (an extra pulse
  splits one interval into one or two short ones);
* **per-slot pitch error**: with ``pul`` known, each interval divided by the mean of the
  ``pul`` intervals before it (one revolution), averaged per slot over the revolutions, minus
  one: the disc's own irregularity (a once-per-revolution eccentricity shows up here too: it
  repeats with the slots);
* **repair**: optionally, each missed pulse is put back, evenly spaced in its interval.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

NEIGHBOURS = 8
MISSED_RATIO = 1.5
EXTRA_RATIO = 0.6


class Quality:
    """Diagnostics of one channel's edges; optionally repairs missed pulses.

    Parameters
    ----------
    slots : int or None
        Edges per revolution (``pul``, or ``2 pul`` with both edges) for the pitch error.
    repair : bool
        Insert the suspected missed pulses into the edge stream.
    """

    def __init__(self, slots: int | None = None, repair: bool = False):
        self.slots, self.repair = slots, repair
        self.last_edge = None
        self.history = np.zeros(0)  # the last NEIGHBOURS intervals
        self.missed = self.extra = self.repaired = 0
        self.revolution = np.zeros(0)  # the last `slots` intervals, repaired
        self.count = 0  # repaired intervals seen
        if slots:
            self.slot_sum = np.zeros(slots)
            self.slot_n = np.zeros(slots, dtype=np.int64)
        self.short_before = False
        self.high = self.period = 0
        self.carry_idx, self.carry_up = np.zeros(0, np.int64), np.zeros(0, bool)

    def switches(self, index: np.ndarray, rising: np.ndarray) -> None:
        """Every comparator switch (they alternate), for the duty cycle."""
        idx = np.concatenate([self.carry_idx, index])
        up = np.concatenate([self.carry_up, rising])
        R = np.flatnonzero(up)
        if R.size >= 2:  # rise, fall, rise: one period and its high time
            self.high += int((idx[R[:-1] + 1] - idx[R[:-1]]).sum())
            self.period += int((idx[R[1:]] - idx[R[:-1]]).sum())
        keep = slice(R[-1], None) if R.size else slice(-1, None)
        self.carry_idx, self.carry_up = idx[keep], up[keep]

    def edges(self, e: np.ndarray) -> np.ndarray:
        """Diagnose a chunk of selected edges; returns them, repaired if asked."""
        if e.size == 0:
            return e
        full = e if self.last_edge is None else np.concatenate([[self.last_edge], e])
        self.last_edge = int(full[-1])
        intervals = np.diff(full).astype(np.float64)
        if intervals.size == 0:
            return e
        h, n = self.history.size, intervals.size
        context = np.concatenate([self.history, intervals])  # interval i is at h + i
        self.history = context[-NEIGHBOURS:]
        ratio = np.full(n, np.nan)
        if context.size > NEIGHBOURS:
            med = np.median(sliding_window_view(context, NEIGHBOURS), axis=1)  # row r: [r, r+8)
            i = np.arange(max(0, NEIGHBOURS - h), n)
            ratio[i] = intervals[i] / med[h + i - NEIGHBOURS]
        with np.errstate(invalid="ignore"):
            lost = np.where(ratio >= MISSED_RATIO, np.rint(ratio) - 1, 0).astype(np.int64)
            short = ratio < EXTRA_RATIO
        # an extra pulse splits one interval into one or two short ones: count the runs
        prev = np.concatenate([[self.short_before], short[:-1]])
        self.extra += int(np.count_nonzero(short & ~prev))
        self.short_before = bool(short[-1])
        self.missed += int(lost.sum())
        out = e
        pieces = intervals  # the pitch statistics always see the repaired intervals
        if lost.any():
            pieces = np.repeat(intervals / (lost + 1), lost + 1)
            if self.repair:
                where = np.flatnonzero(lost)
                inserted = [full[w] + np.rint(np.arange(1, q + 1) * intervals[w] / (q + 1))
                            for w, q in zip(where.tolist(), lost[where].tolist())]
                out = np.sort(np.concatenate([e, np.concatenate(inserted).astype(np.int64)]))
                self.repaired += int(lost.sum())
        if self.slots:
            self._pitch(pieces)
        return out

    def _pitch(self, intervals: np.ndarray) -> None:
        S, h, n = self.slots, self.revolution.size, intervals.size
        context = np.concatenate([self.revolution, intervals])  # interval i is at h + i
        self.revolution = context[-S:]
        i = np.arange(max(0, S - h), n)
        if i.size:
            sums = np.concatenate([[0.0], np.cumsum(context)])
            mean = (sums[h + i] - sums[h + i - S]) / S  # the S intervals before interval i
            slot = (self.count + i) % S
            np.add.at(self.slot_sum, slot, intervals[i] / mean)
            np.add.at(self.slot_n, slot, 1)
        self.count += n

    def report(self) -> dict:
        """The ``quality`` block (fractions; the pitch error in fractions of a pitch)."""
        out = {"duty_cycle": self.high / self.period if self.period else None,
               "missed_pulses": self.missed, "extra_pulses": self.extra,
               "repaired_pulses": self.repaired if self.repair else None,
               "pitch_error": None}
        if self.slots and self.slot_n.min() > 0:
            per_slot = self.slot_sum / self.slot_n
            per_slot = per_slot / per_slot.mean() - 1
            out["pitch_error"] = {"slots": self.slots, "revolutions": int(self.slot_n.min()),
                                  "rms": float(np.sqrt(np.mean(per_slot ** 2))),
                                  "max_abs": float(np.abs(per_slot).max()),
                                  "per_slot": [round(float(v), 6) for v in per_slot]}
        return out
