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
    """

    method: str
    time: np.ndarray
    speed: np.ndarray
    counts: dict = field(default_factory=dict)
    start: np.ndarray | None = None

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
        return Estimates(method, np.concatenate([p.time for p in parts]),
                         np.concatenate([p.speed for p in parts]),
                         {k: np.concatenate([p.counts[k] for p in parts]) for k in keys}, starts)


class Accumulator:
    """Running count, mean, min and max of a stream of estimates (rev/s).

    The sum is taken over fixed blocks of :data:`SUM_BLOCK` estimates in order, so the mean is
    the same to the last bit whatever the chunking of the input.
    """

    def __init__(self):
        self.count = 0
        self.total = 0.0
        self.min = np.inf
        self.max = -np.inf
        self._block: list[np.ndarray] = []
        self._in_block = 0

    def add(self, speed: np.ndarray) -> None:
        if speed.size == 0:
            return
        self.count += int(speed.size)
        self.min = min(self.min, float(speed.min()))
        self.max = max(self.max, float(speed.max()))
        while speed.size:
            take = SUM_BLOCK - self._in_block
            self._block.append(speed[:take])
            self._in_block += min(take, speed.size)
            speed = speed[take:]
            if self._in_block == SUM_BLOCK:
                self._flush()

    def _flush(self) -> None:
        if self._block:
            self.total += float(np.sum(np.concatenate(self._block)))
        self._block, self._in_block = [], 0

    @property
    def mean(self) -> float | None:
        if not self.count:
            return None
        if self._block:
            self._flush()
        return self.total / self.count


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
