"""Whether the spread of a channel's intervals is a disc's pitch error (docs/method.md §6).

A disc's pitch error is a pattern of the slots that comes back every revolution. Two other
things spread the intervals without any disc: a step generator's timing (a STEP line has no
disc at all) and a speed that changes (successive intervals differ by the acceleration). So
the per-slot pitch error is reported only

* for a line that is not a **step line**: ``--step-dir`` not given, no ``STEP`` or ``PUL``
  word in the channel's name (case-insensitive, words split at anything not a letter or
  digit), a duty of at least :data:`STEP_DUTY` (a step pulse is a few µs of a period; a
  disc's slot is about half of one);
* when the per-slot profile **repeats**: the profile of the even revolutions and that of the
  odd ones, each measured on its own, correlate beyond chance: the one-sided test of their
  correlation (Student's t with ``slots - 2`` degrees of freedom) has ``p`` under
  :data:`REPEAT_P`. A speed that changes from one revolution to the next puts its pattern
  into one half and not the same one into the other; a disc's pattern is in both.

The duty itself (:class:`DutyTally`) leaves out the periods that are stops, at least
``STOP_RATIO`` times the median period: a line resting high for seconds is no duty.
"""

from __future__ import annotations

import math

import re

import numpy as np

from encspeed_cli.base.fastpaths import library_path

#: A line whose duty is under this is a step line (a step pulse is short).
STEP_DUTY = 0.10
#: The chance that two unrelated half profiles pass the repetition test.
REPEAT_P = 1e-3
#: Duty bins per octave of period.
DUTY_BINS_PER_OCTAVE = 8
_WORDS = {"step", "pul"}


def step_name(name: str) -> bool:
    """Whether a channel's name holds the word STEP or PUL (see the module)."""
    return bool(_WORDS & set(re.split(r"[^a-z0-9]+", str(name).lower())))


def step_reason(name: str | None, step_dir: bool, duty: float | None) -> str | None:
    """Why a line is a step line (printed where the quality line decides), or None."""
    why = ("--step-dir given" if step_dir else
           f"its name {name!r} says STEP or PUL" if name is not None and step_name(name) else
           f"duty {duty * 100:.1f} % < {STEP_DUTY * 100:g} %"
           if duty is not None and duty < STEP_DUTY else None)
    return None if why is None else (
        f"step line ({why}): the interval spread is the step generator's timing and the "
        f"acceleration, not a disc's pitch error")


def repetition(sums: np.ndarray, counts: np.ndarray) -> tuple[float, float] | None:
    """``(r, p)``: the correlation of the per-slot profiles of the even and the odd
    revolutions (``sums``, ``counts``: shape (2, slots), the ratios summed per slot and
    half) and the one-sided p of it under no repetition; None with under 3 slots or a half
    that has not seen every slot."""
    slots = sums.shape[1]
    if slots < 3 or counts.min() == 0:
        return None
    halves = sums / counts
    halves = halves / halves.mean(axis=1, keepdims=True) - 1
    a, b = halves[0] - halves[0].mean(), halves[1] - halves[1].mean()
    norm = float(np.sqrt(np.sum(a * a) * np.sum(b * b)))
    r = float(np.sum(a * b) / norm) if norm > 0 else 0.0
    r = min(r, 1 - 1e-12)
    stat = r * np.sqrt((slots - 2) / (1 - r * r))
    return r, student_sf(float(stat), slots - 2)


def student_sf(t: float, nu: int) -> float:
    """P(T > t) for Student's t with ``nu`` (a whole number, at least 1) degrees of freedom.

    The closed forms of Abramowitz and Stegun 26.7.3 and 26.7.4 for whole ``nu``: with
    ``theta = atan(t / sqrt(nu))``, ``A = P(|T| < |t|)`` is a finite sum of powers of
    ``cos theta``. scipy.stats gives the same to rounding (tested), but importing it costs
    1.1 s and 50 MB of the 2.3 s and 174 MB of a steady 300 s estimate, which asks for this one
    number per capture (docs/performance.md); scipy's with ``ENCSPEED_LIBRARY_PATHS``
    (:mod:`~encspeed_cli.base.fastpaths`).
    """
    if library_path("student-t"):
        from scipy.stats import t as student

        return float(student.sf(t, nu))
    theta = math.atan(abs(t) / math.sqrt(nu))
    c2, s = math.cos(theta) ** 2, math.sin(theta)
    if nu % 2:  # odd: (2 / pi) (theta + sin cos (1 + 2/3 cos^2 + 2 4 / (3 5) cos^4 ...))
        term, total = 1.0, 1.0 if nu > 1 else 0.0
        for k in range(1, (nu - 3) // 2 + 1):
            term *= c2 * (2 * k) / (2 * k + 1)
            total += term
        inside = 2 / math.pi * (theta + (s * math.cos(theta) * total if nu > 1 else 0.0))
    else:  # even: sin (1 + 1/2 cos^2 + 1 3 / (2 4) cos^4 ...)
        term, total = 1.0, 1.0
        for k in range(1, (nu - 2) // 2 + 1):
            term *= c2 * (2 * k - 1) / (2 * k)
            total += term
        inside = s * total
    tail = 0.5 * max(1.0 - inside, 0.0)
    return tail if t >= 0 else 1.0 - tail


def not_repeating(found, revolutions: int) -> str | None:
    """The reason a profile that does not repeat is no pitch error (None: it repeats, or
    cannot be tested)."""
    if found is None or found[1] < REPEAT_P:
        return None
    r, p = found
    return (f"no pattern repeating every revolution over {revolutions} rev (even against odd "
            f"revolutions: r = {r:.2f}, p = {p:.2g} >= {REPEAT_P:g}): the interval spread is "
            f"the speed's changes and the timing, not a disc's pitch error")


class DutyTally:
    """High time over period of every rise-fall-rise, binned by period (an eighth of an
    octave per bin) so that the periods that are stops can be left out at the end."""

    def __init__(self):
        self.high = np.zeros(0, np.int64)
        self.period = np.zeros(0, np.int64)
        self.count = np.zeros(0, np.int64)

    def add(self, high: np.ndarray, period: np.ndarray) -> None:
        """Periods (samples, int) and their high times."""
        if not period.size:
            return
        b = np.floor(DUTY_BINS_PER_OCTAVE * np.log2(np.maximum(period, 1))).astype(np.int64)
        size = int(b.max()) + 1
        if size > self.count.size:
            grow = size - self.count.size
            self.high, self.period, self.count = (np.concatenate([a, np.zeros(grow, np.int64)])
                                                  for a in (self.high, self.period, self.count))
        np.add.at(self.high, b, high.astype(np.int64))
        np.add.at(self.period, b, period.astype(np.int64))
        np.add.at(self.count, b, 1)

    def duty(self, stop_ratio: float) -> float | None:
        """High over period of the periods under ``stop_ratio`` times the median one."""
        if not self.count.sum():
            return None
        median_bin = int(np.searchsorted(np.cumsum(self.count), self.count.sum() / 2))
        keep = slice(0, median_bin + int(np.ceil(DUTY_BINS_PER_OCTAVE * np.log2(stop_ratio))))
        period = int(self.period[keep].sum())
        return int(self.high[keep].sum()) / period if period else None
