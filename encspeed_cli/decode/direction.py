"""Signed events: the direction of every edge, for quadrature and step/direction runs.

:class:`Direction` records the runs of one direction (the events between two reversals) as
the scan goes, so estimates can be signed as they come and the up/down counters can count
net; :class:`Position` logs the signed count at every dt tick (``--position``).
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import Estimates


class Direction:
    """Runs of one direction, for signing estimates.

    ``reversals`` holds the samples of the events that turned the motion round.
    """

    def __init__(self):
        self.last = 0
        self.reversal_parts = [np.zeros(0, np.int64)]
        self.run_dirs = [0]  # direction of each run, run 0 before any event
        self.reversals = 0
        self.net = self.forward = self.backward = 0  # events: summed, each way
        self.chunk = (np.zeros(0, np.int64), np.zeros(0, np.int8))  # the latest events
        self._cache = None

    def add(self, samples: np.ndarray, dirs: np.ndarray) -> None:
        """The next chunk of events (samples, increasing) and their directions (+1 / -1)."""
        self.chunk = (samples, dirs)
        if dirs.size == 0:
            return
        prev = np.concatenate([[self.last], dirs[:-1]])
        turn = dirs != prev
        if self.last == 0:
            turn[0] = True  # the first event starts run 1
        self.reversal_parts.append(samples[turn])
        self.run_dirs.extend(dirs[turn].tolist())
        self.reversals += int(np.count_nonzero(turn)) - (1 if self.last == 0 else 0)
        self.last = int(dirs[-1])
        self.net += int(dirs.sum())
        self.forward += int(np.count_nonzero(dirs > 0))
        self.backward += int(np.count_nonzero(dirs < 0))
        self._cache = None

    def _runs(self):
        if self._cache is None:
            self._cache = (np.concatenate(self.reversal_parts), np.array(self.run_dirs))
        return self._cache

    def net_intervals(self) -> int:
        """The intervals from the first event to the last, counted with their direction (an
        interval takes the direction of the event that ends it)."""
        return self.net - (self.run_dirs[1] if len(self.run_dirs) > 1 else 0)

    def replay(self, events: np.ndarray) -> None:
        """Make ``events`` (every event of the run so far, as kept) the latest chunk, for
        readers fed the whole run again at once."""
        self.chunk = (events, self.signs_at(events))

    def signs_of(self, events: np.ndarray) -> np.ndarray:
        """The directions of events of the latest chunk (all of them, or a subset: every k-th
        kept by a decimator)."""
        samples, dirs = self.chunk
        if events.size == samples.size:
            return dirs
        return dirs[np.searchsorted(samples, events)]

    def signs_at(self, events: np.ndarray) -> np.ndarray:
        """The direction (+1 / -1) of each of the events (samples) this Direction was fed."""
        turns, dirs = self._runs()
        return dirs[np.searchsorted(turns, events, side="right")]

    def sign(self, est):
        """The estimates with their run's sign; those spanning a reversal left out."""
        if est.start is None or len(est) == 0:
            return est
        turns, dirs = self._runs()
        run_start = np.searchsorted(turns, est.start, side="right")
        run_known = np.searchsorted(turns, est.time, side="right")
        keep = run_start == run_known
        sign = dirs[run_known[keep]]
        return Estimates(est.method, est.time[keep], est.speed[keep] * np.where(sign < 0, -1, 1),
                         {k: v[keep] for k, v in est.counts.items()}, est.start[keep])


class Position:
    """The signed event count at every tick ``i D`` (a reader of the scan): the position after the
    tick's last event, that is counting the events before sample ``i D``.

    Parameters
    ----------
    D : int
        Samples between ticks.
    direction : Direction or None
        The scan's, already fed each chunk before the readers see it; None for one channel
        without direction: every event counts +1 (the unsigned count).
    """

    def __init__(self, D: int, direction: Direction):
        self.D, self.direction = D, direction
        self.pos = 0
        self.next_tick = 1
        self.parts: list[np.ndarray] = []

    def __call__(self, events: np.ndarray, upto: int, fine=None) -> None:
        signs = np.ones(events.size, np.int64) if self.direction is None else \
            self.direction.signs_of(events).astype(np.int64)
        last = upto // self.D  # ticks up to sample upto: every event before them is seen
        if last >= self.next_tick:
            ticks = np.arange(self.next_tick, last + 1, dtype=np.int64) * self.D
            before = np.searchsorted(events, ticks, side="left")
            cum = np.concatenate([[0], np.cumsum(signs)])
            self.parts.append(self.pos + cum[before])
            self.next_tick = last + 1
        self.pos += int(signs.sum())

    def ticks(self) -> tuple[np.ndarray, np.ndarray]:
        """``(tick samples, signed counts)`` of every tick so far."""
        counts = np.concatenate(self.parts) if self.parts else np.zeros(0, np.int64)
        return np.arange(1, counts.size + 1, dtype=np.int64) * self.D, counts
