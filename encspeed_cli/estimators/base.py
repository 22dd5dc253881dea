"""What every estimator returns and accumulates, and the protocol of its streaming form.

Every estimator is a state machine over edge sample indices. Its streaming form is fed the
edges in order, in chunks: ``feed(edges, upto)`` takes the edges of samples ``< upto`` not fed
before, and returns the estimates that became final; ``upto`` is the number of samples seen,
so feeding everything at once with ``upto = n`` is the whole capture. The results do not
depend on how the edges were cut into chunks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

EMPTY = np.zeros(0, dtype=np.int64)
#: Estimates are summed in blocks of this many, in order, so that a mean does not depend on
#: how the capture was cut into chunks.
SUM_BLOCK = 1 << 16


@dataclass
class Estimates:
    """The estimates of one method over one capture (or one chunk of it).

    Attributes
    ----------
    method : str
        The method's name (docs/method.md §2).
    time : numpy.ndarray of int64
        Sample at which each estimate became known (always < n).
    speed : numpy.ndarray of float64
        The estimates, rev/s.
    counts : dict of str -> numpy.ndarray
        The integer counts behind each estimate where the method has them (``nep``, ``ndt``).
    start : numpy.ndarray or None
        The last sample before each estimate's measurement: the edge its interval or cycle
        starts from, or the sample before its window. An event after it and at or before
        ``time`` is inside the measurement.
    bound : numpy.ndarray or None
        Honest zero speed's upper bound at each estimate that is one (one pulse over the time
        since the last, rev/s; the estimate itself reads 0 once a stop is established), NaN
        at a measured estimate; None when no estimate is a bound.
    """

    method: str
    time: np.ndarray
    speed: np.ndarray
    counts: dict = field(default_factory=dict)
    start: np.ndarray | None = None
    bound: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.speed.size)

    @staticmethod
    def join(method: str, parts: list) -> "Estimates":
        """Concatenate chunks of one method's estimates."""
        if not parts:
            return Estimates(method, EMPTY.copy(), np.zeros(0))
        keys = parts[0].counts.keys()
        starts = None if any(p.start is None for p in parts) else \
            np.concatenate([p.start for p in parts])
        bound = None if all(p.bound is None for p in parts) else np.concatenate(
            [np.full(len(p), np.nan) if p.bound is None else p.bound for p in parts])
        return Estimates(method, np.concatenate([p.time for p in parts]),
                         np.concatenate([p.speed for p in parts]),
                         {k: np.concatenate([p.counts[k] for p in parts]) for k in keys}, starts,
                         bound)


class BlockSum:
    """The sum of a stream of values taken over fixed blocks of :data:`SUM_BLOCK` values in
    order, so that it is the same to the last bit whatever the chunking of the stream."""

    def __init__(self):
        self.total = 0.0
        self._block: list[np.ndarray] = []
        self._in_block = 0

    def add(self, x: np.ndarray) -> None:
        while x.size:
            piece = x[:SUM_BLOCK - self._in_block]
            x = x[piece.size:]
            self._in_block += piece.size
            if self._in_block == SUM_BLOCK:
                self._block.append(piece)
                self._flush()
            else:  # kept past this call: a copy, not a view that keeps all of the caller's x
                self._block.append(piece.copy())

    def _flush(self) -> None:
        if self._block:
            self.total += float(np.sum(np.concatenate(self._block)))
        self._block, self._in_block = [], 0

    @property
    def value(self) -> float:
        self._flush()
        return self.total


class Accumulator:
    """Running count, mean, min and max of a stream of estimates (rev/s), and what the error
    statistics against a constant reference need: the sum of squares about the first
    estimate (for the rms error, without cancellation) and the total measurement time.

    Every sum is a :class:`BlockSum`, so the statistics are the same to the last bit whatever
    the chunking of the input.
    """

    def __init__(self):
        self.count = 0
        self.min = np.inf
        self.max = -np.inf
        self.pilot = None
        self._sum, self._shifted, self._squares, self._span = (BlockSum() for _ in range(4))

    def add(self, speed: np.ndarray, time=None, start=None) -> None:
        """Estimates (rev/s) and, where known, when each became known and the sample before
        its measurement (samples)."""
        if speed.size == 0:
            return
        self.count += int(speed.size)
        self.min = min(self.min, float(speed.min()))
        self.max = max(self.max, float(speed.max()))
        if self.pilot is None:
            self.pilot = float(speed[0])
        self._sum.add(speed)
        d = speed - self.pilot
        self._shifted.add(d)
        self._squares.add(d * d)
        if time is not None and start is not None:
            self._span.add((time - start).astype(np.float64))

    @property
    def mean(self) -> float | None:
        return self._sum.value / self.count if self.count else None

    def rms_about(self, reference: float) -> float | None:
        """The rms of (estimate - reference), rev/s."""
        if not self.count:
            return None
        c = reference - self.pilot
        ms = (self._squares.value - 2 * c * self._shifted.value) / self.count + c * c
        return float(np.sqrt(max(ms, 0.0)))

    def mean_span(self) -> float | None:
        """The mean length of a measurement, from the sample before it to the sample at which
        the estimate became known, samples."""
        return self._span.value / self.count if self.count else None


#: Values within this (relative) of an integer are taken as that integer by the bounds.
EPS = 1e-9


def floor_(x: float) -> int:
    """floor, with values within :data:`EPS` (relative) of an integer taken as that integer."""
    r = round(x)
    return int(r) if abs(x - r) <= EPS * max(1.0, abs(x)) else math.floor(x)


def ceil_(x: float) -> int:
    """ceil, with values within :data:`EPS` (relative) of an integer taken as that integer."""
    r = round(x)
    return int(r) if abs(x - r) <= EPS * max(1.0, abs(x)) else math.ceil(x)


def sampled_lengths(x: float) -> set[int]:
    """Sampled lengths of a true interval of ``x`` samples: floor and ceil (one if integer)."""
    return {floor_(x), ceil_(x)}


def window_counts(r: float) -> set[int]:
    """Pulses a fixed window of ``r`` pulse periods can hold: floor(r) and ceil(r)."""
    return {floor_(r), ceil_(r)}
