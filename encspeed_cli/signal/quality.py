"""Data-quality diagnostics of an edge stream (docs/method.md §6), computed chunk by chunk
during the scan.

* **duty cycle**: high time over period, from every switch of the comparator;
* **the local pace**: for every interval, the medians of the 8 intervals before it and of the
  8 after it; where the two agree (within 25 %) the speed is locally steady and their
  geometric mean predicts the interval; where they do not, the speed is changing (a ramp, a
  step generator's jitter) and nothing is diagnosed;
* **suspected missed pulses**: where the pace is steady, an interval 1.5 to 4.5 times the
  predicted one and within 0.25 of a whole multiple of it (``round(ratio) - 1`` pulses
  missed);
* **stops**: an interval at least 4.5 times the slower of the two paces (the shaft waited),
  counted with their total time, never as missed pulses;
* **suspected extra pulses**: where the pace is steady, a run of intervals under 0.6 times the
  predicted one (an extra pulse splits one interval into one or two short ones);
* **per-slot pitch error**: with ``pul`` known, each interval divided by the mean of the
  ``pul`` intervals before it (one revolution), averaged per slot over the revolutions, minus
  one: the disc's own irregularity (a once-per-revolution eccentricity shows up here too: it
  repeats with the slots); reported only for a line that is no step line and whose profile
  repeats every revolution (:mod:`~encspeed_cli.signal.pitch`), else null with the reason;
* **repair**: optionally, each missed pulse is put back, evenly spaced in its interval.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from encspeed_cli.signal.pitch import DutyTally, not_repeating, repetition, step_reason

NEIGHBOURS = 8
MISSED_RATIO = 1.5
EXTRA_RATIO = 0.6
#: The paces before and after an interval agree when within this ratio of each other.
AGREE_RATIO = 1.25
#: How near a whole multiple of the pace a missed pulse's interval is.
MULTIPLE_TOLERANCE = 0.25
#: An interval this many times the slower pace is a stop.
STOP_RATIO = 4.5


class Quality:
    """Diagnostics of one channel's edges; optionally repairs missed pulses.

    Parameters
    ----------
    slots : int or None
        Edges per revolution (``pul``, or ``2 pul`` with both edges) for the pitch error.
    repair : bool
        Insert the suspected missed pulses into the edge stream. The edges then come out of
        :meth:`edges` up to ``NEIGHBOURS`` intervals late (each is judged with the intervals
        after it); :meth:`finish` gives the rest.
    fs : float, optional
        Sample rate, Hz, for the stops' total time.
    name : str, optional
        The channel's name, for the step-line rule (:mod:`~encspeed_cli.signal.pitch`).
    """

    def __init__(self, slots: int | None = None, repair: bool = False, fs: float | None = None,
                 name: str | None = None):
        self.slots, self.repair, self.fs, self.name = slots, repair, fs, name
        self.pending = np.zeros(0, np.int64)  # the last judged edge, then the edges not judged
        self.history = np.zeros(0)  # the last NEIGHBOURS judged intervals
        self.missed = self.extra = self.repaired = 0
        self.stops, self.stopped = 0, 0  # count, samples
        self.opening = np.zeros(0)  # the first NEIGHBOURS intervals: the pace at the start
        self.first_edge = 0
        self.revolution = np.zeros(0)  # the last `slots` intervals, repaired
        self.count = 0  # repaired intervals seen
        if slots:
            self.slot_sum = np.zeros(slots)
            self.slot_n = np.zeros(slots, dtype=np.int64)
            self.half_sum = np.zeros((2, slots))  # even and odd revolutions apart
            self.half_n = np.zeros((2, slots), dtype=np.int64)
        self.short_before = False
        self.started = False  # whether the first edge has been passed on
        self.duty_tally = DutyTally()
        self.carry_idx, self.carry_up = np.zeros(0, np.int64), np.zeros(0, bool)

    def switches(self, index: np.ndarray, rising: np.ndarray) -> None:
        """Every comparator switch (they alternate), for the duty cycle."""
        idx = np.concatenate([self.carry_idx, index])
        up = np.concatenate([self.carry_up, rising])
        R = np.flatnonzero(up)
        if R.size >= 2:  # rise, fall, rise: one period and its high time
            self.duty_tally.add(idx[R[:-1] + 1] - idx[R[:-1]], idx[R[1:]] - idx[R[:-1]])
        keep = slice(R[-1], None) if R.size else slice(-1, None)
        self.carry_idx, self.carry_up = idx[keep], up[keep]

    def edges(self, e: np.ndarray) -> np.ndarray:
        """Diagnose a chunk of selected edges. Returns the edges to pass on: as given, or with
        repair the judged ones with the missed pulses put back (the last ``NEIGHBOURS`` wait
        for the intervals after them)."""
        self.pending = np.concatenate([self.pending, e]) if self.pending.size else e.copy()
        judged = self._judge(self.pending.size - 1 - NEIGHBOURS)
        return judged if self.repair else e

    def finish(self) -> np.ndarray:
        """Judge the edges still waiting (with the intervals after them there are) and return
        what :meth:`edges` held back (nothing without repair)."""
        judged = self._judge(self.pending.size - 1, final=True)
        return judged if self.repair else np.zeros(0, np.int64)

    @property
    def held(self) -> int | None:
        """With repair, the first sample at which an edge may still be passed on: just after
        the last edge passed (a pulse may yet be put back after it), or the first edge while
        none is judged; else None."""
        if not self.repair or not self.pending.size:
            return None
        return int(self.pending[0]) + (1 if self.started else 0)

    def _judge(self, count: int, final: bool = False) -> np.ndarray:
        """Judge the first ``count`` intervals of the pending edges; the edges that end them,
        repaired."""
        full = self.pending
        if count <= 0 or full.size < 2:
            if final and not self.started and full.size:  # one edge in all
                self.started = True
                return full.copy()
            return np.zeros(0, np.int64)
        intervals = np.diff(full).astype(np.float64)
        if self.opening.size < NEIGHBOURS:
            if not self.started:
                self.first_edge = int(full[0])
            self.opening = np.concatenate([self.opening, intervals[:NEIGHBOURS]])[:NEIGHBOURS]
        h = self.history.size
        context = np.concatenate([self.history, intervals])  # interval i is at h + i
        pred, slow, alone = _paces(context, h, count, final)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = intervals[:count] / pred
            stop = intervals[:count] >= STOP_RATIO * slow
            near = np.abs(ratio - np.rint(ratio)) <= MULTIPLE_TOLERANCE
            lost = np.where((ratio >= MISSED_RATIO) & near & alone & ~stop, np.rint(ratio) - 1,
                            0).astype(np.int64)
            short = ratio < EXTRA_RATIO
        self.stops += int(np.count_nonzero(stop))
        self.stopped += int(intervals[:count][stop].sum())
        prev = np.concatenate([[self.short_before], short[:-1]])
        self.extra += int(np.count_nonzero(short & ~prev))
        self.short_before = bool(short[-1])
        self.missed += int(lost.sum())
        out = full[1:count + 1]
        pieces = intervals[:count]  # the pitch statistics see the repaired intervals
        if lost.any():
            pieces = np.repeat(pieces / (lost + 1), lost + 1)
            where = np.flatnonzero(lost)
            inserted = [full[w] + np.rint(np.arange(1, q + 1) * intervals[w] / (q + 1))
                        for w, q in zip(where.tolist(), lost[where].tolist())]
            out = np.sort(np.concatenate([out, np.concatenate(inserted).astype(np.int64)]))
            if self.repair:
                self.repaired += int(lost.sum())
        if self.slots:  # a stop is no pitch: the revolution's context starts again after it
            at_stop = np.repeat(stop, lost + 1) if lost.any() else stop
            for part, stopped in _split_at(pieces, at_stop):
                self._pitch(part)
                if stopped:
                    self.revolution, self.count = np.zeros(0), self.count + 1
        if not self.started:  # the very first edge ends no interval: pass it too
            out = np.concatenate([full[:1], out])
        self.history = context[: h + count][-NEIGHBOURS:]
        self.pending = full[count:]
        self.started = True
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
            half = ((self.count + i) // S) % 2
            np.add.at(self.half_sum, (half, slot), intervals[i] / mean)
            np.add.at(self.half_n, (half, slot), 1)
        self.count += n

    def stops_block(self, n: int | None = None) -> dict:
        """``count`` and ``total_s`` of the stops between edges and, with the capture's length
        ``n`` (samples), ``before_first_s`` and ``after_last_s``: the time at rest before the
        first edge and after the last, when that is at least STOP_RATIO times the pace there
        (the median of the first or last NEIGHBOURS intervals), else 0."""
        fs = self.fs
        out = {"count": self.stops, "total_s": self.stopped / fs if fs else None}
        if n is not None and fs and self.opening.size and self.history.size:
            last = int(self.pending[-1])
            first = self.first_edge
            rest_before = first >= STOP_RATIO * float(np.median(self.opening))
            rest_after = n - 1 - last >= STOP_RATIO * float(np.median(self.history))
            out["before_first_s"] = first / fs if rest_before else 0.0
            out["after_last_s"] = (n - 1 - last) / fs if rest_after else 0.0
        return out

    def report(self, n: int | None = None) -> dict:
        """The ``quality`` block (fractions; the pitch error in fractions of a pitch); ``n``,
        the capture's length in samples, for the rest at its ends (:meth:`stops_block`).
        ``pitch_error`` is null, with ``pitch_error_reason``, for a step line or a profile
        that does not repeat every revolution (:mod:`~encspeed_cli.signal.pitch`)."""
        duty = self.duty_tally.duty(STOP_RATIO)
        out = {"duty_cycle": duty, "missed_pulses": self.missed, "extra_pulses": self.extra,
               "repaired_pulses": self.repaired if self.repair else None,
               "pitch_error": None, "pitch_error_reason": None,
               "stops": self.stops_block(n)}
        if self.slots and self.slot_n.min() > 0:
            revolutions = int(self.slot_n.min())
            reason = step_reason(self.name, False, duty) or not_repeating(
                repetition(self.half_sum, self.half_n), revolutions)
            if reason:
                out["pitch_error_reason"] = reason
                return out
            per_slot = self.slot_sum / self.slot_n
            per_slot = per_slot / per_slot.mean() - 1
            out["pitch_error"] = {"slots": self.slots, "revolutions": revolutions,
                                  "rms": float(np.sqrt(np.mean(per_slot ** 2))),
                                  "max_abs": float(np.abs(per_slot).max()),
                                  "per_slot": [round(float(v), 6) for v in per_slot]}
        return out


def _split_at(pieces: np.ndarray, mask: np.ndarray):
    """``(part, stop_follows)``: the runs of ``pieces`` between the True entries of ``mask``
    (each True entry left out, and ``stop_follows`` after the runs it ends)."""
    if not mask.any():
        return [(pieces, False)]
    cuts = np.flatnonzero(mask).tolist()
    out, start = [], 0
    for c in cuts:
        out.append((pieces[start:c], True))
        start = c + 1
    out.append((pieces[start:], False))
    return out


def _paces(context: np.ndarray, h: int, count: int, final: bool):
    """For the intervals ``h .. h + count`` of ``context``: the predicted interval (the
    geometric mean of the medians of the NEIGHBOURS before and after, NaN where they disagree
    or a side is missing), the slower pace (the larger median), and whether the interval
    stands alone: one of its immediate neighbours at least keeps the predicted pace (a missed
    pulse lengthens one interval, two close misses two; a dwell at a slower pace lengthens
    several in a row)."""
    N = NEIGHBOURS
    pred = np.full(count, np.nan)
    slow = np.full(count, np.inf)
    i = np.arange(count) + h
    if context.size <= N:
        return pred, slow, np.zeros(count, bool)
    med = np.median(sliding_window_view(context, N), axis=1)  # r: of intervals [r, r + N)
    before = np.where(i >= N, med[np.clip(i - N, 0, med.size - 1)], np.nan)
    after_ok = i + 1 + N <= context.size
    after = np.where(after_ok, med[np.clip(i + 1, 0, med.size - 1)], np.nan)
    if final:  # the last intervals: the ones after them there are, at least 3
        for k in np.flatnonzero(~after_ok & (context.size - i - 1 >= 3)).tolist():
            after[k] = np.median(context[i[k] + 1:])
    with np.errstate(invalid="ignore"):
        agree = np.maximum(before, after) <= AGREE_RATIO * np.minimum(before, after)
        pred = np.where(agree, np.sqrt(before * after), np.nan)
        slow = np.where(np.isfinite(before) & np.isfinite(after), np.maximum(before, after),
                        np.inf)
        prev = context[np.clip(i - 1, 0, context.size - 1)] / pred
        nxt = context[np.clip(i + 1, 0, context.size - 1)] / pred
        at_pace = lambda r: np.abs(np.log(r)) <= np.log(AGREE_RATIO)  # noqa: E731
        alone = ((i >= 1) & at_pace(prev)) | ((i + 1 < context.size) & at_pace(nxt))
    return pred, slow, alone
