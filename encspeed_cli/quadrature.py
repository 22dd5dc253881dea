"""Quadrature (A/B) decoding with an optional index (Z), chunk by chunk.

Forward motion steps the state (A, B) through 00, 10, 11, 01: an A switch is a step forward
when A differs from B after it, a B switch when B equals A. A and B switching at the same
sample is an invalid transition (the state jumped two steps; direction unknown): counted, not
stepped. The x4 position is the sum of the steps; x2 and x1 events are the steps at which the
position crosses a multiple of 2 or 4, so reversals stay consistent at every resolution.

The events feed the estimators like edges. Every estimate then takes the direction of its run
(the events between two reversals), and an estimate whose measurement spans a reversal is not a
speed and is left out (:class:`Direction`).
"""

from __future__ import annotations

import re

import numpy as np

MODES = {"x1": 4, "x2": 2, "x4": 1}  # x4 steps per event


class Decoder:
    """Quadrature decoder fed, chunk by chunk, the switches of A and of B.

    Parameters
    ----------
    a0, b0 : bool
        The levels at sample 0.
    mode : {"x1", "x2", "x4"}
    """

    def __init__(self, a0: bool, b0: bool, mode: str = "x4"):
        self.a, self.b = int(a0), int(b0)
        self.step = MODES[mode]
        self.mode = mode
        self.pos = 0  # x4 position
        self.invalid = 0
        self.steps = 0

    def feed(self, a_idx, a_up, b_idx, b_up):
        """Events of this chunk: ``(samples, directions)`` (int64, +1/-1), and the x4
        position after each step (for the index channel)."""
        idx = np.concatenate([a_idx, b_idx])
        is_b = np.concatenate([np.zeros(a_idx.size, bool), np.ones(b_idx.size, bool)])
        up = np.concatenate([a_up, b_up]).astype(np.int8)
        order = np.lexsort((is_b, idx))
        idx, is_b, up = idx[order], is_b[order], up[order]
        if idx.size == 0:
            return idx, np.zeros(0, np.int8), np.zeros(0, np.int64), np.zeros(0, np.int64)
        # the level of A and of B after each switch (forward-filled from the other's)
        pos_all = np.arange(idx.size)
        last_a = np.maximum.accumulate(np.where(~is_b, pos_all, -1))
        last_b = np.maximum.accumulate(np.where(is_b, pos_all, -1))
        a = np.where(last_a >= 0, up[np.maximum(last_a, 0)], self.a)
        b = np.where(last_b >= 0, up[np.maximum(last_b, 0)], self.b)
        direction = np.where(is_b, np.where(b == a, 1, -1), np.where(a != b, 1, -1)).astype(np.int8)
        both = np.zeros(idx.size, bool)
        same = idx[1:] == idx[:-1]
        both[1:] |= same
        both[:-1] |= same
        self.invalid += int(np.count_nonzero(same))
        direction[both] = 0
        self.a, self.b = int(a[-1]), int(b[-1])
        position = self.pos + np.cumsum(direction, dtype=np.int64)
        before = position - direction
        self.pos = int(position[-1]) if position.size else self.pos
        self.steps += int(np.count_nonzero(direction))
        if self.step == 1:
            keep = direction != 0
        else:
            keep = (np.floor_divide(position, self.step) != np.floor_divide(before, self.step)) \
                & (direction != 0)
        return idx[keep], direction[keep], idx, position


class Direction:
    """Runs of one direction, for signing estimates.

    ``reversals`` holds the samples of the events that turned the motion round.
    """

    def __init__(self):
        self.last = 0
        self.reversal_parts = [np.zeros(0, np.int64)]
        self.run_dirs = [0]  # direction of each run, run 0 before any event
        self.reversals = 0
        self._cache = None

    def add(self, samples: np.ndarray, dirs: np.ndarray) -> None:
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
        self._cache = None

    def sign(self, est):
        """The estimates with their run's sign; those spanning a reversal left out."""
        if est.start is None or len(est) == 0:
            return est
        if self._cache is None:
            self._cache = (np.concatenate(self.reversal_parts), np.array(self.run_dirs))
        turns, dirs = self._cache
        run_start = np.searchsorted(turns, est.start, side="right")
        run_known = np.searchsorted(turns, est.time, side="right")
        keep = run_start == run_known
        sign = dirs[run_known[keep]]
        from encspeed_cli.estimators.base import Estimates

        return Estimates(est.method, est.time[keep], est.speed[keep] * np.where(sign < 0, -1, 1),
                         {k: v[keep] for k, v in est.counts.items()}, est.start[keep])


class Index:
    """The index channel: the x4 position at each Z rising edge, steps per revolution."""

    def __init__(self):
        self.at = []

    def add(self, z_rises: np.ndarray, step_samples: np.ndarray, positions: np.ndarray,
            pos_before: int) -> None:
        if z_rises.size == 0:
            return
        k = np.searchsorted(step_samples, z_rises, side="right") - 1
        pos = np.where(k >= 0, positions[np.maximum(k, 0)], pos_before)
        self.at.extend(pos.tolist())

    def report(self, pul: int) -> dict | None:
        if len(self.at) < 2:
            return {"revolutions": 0, "expected_steps": 4 * pul, "bad_revolutions": 0,
                    "steps_min": None, "steps_max": None, "lost_or_extra": []}
        steps = np.abs(np.diff(self.at))
        err = steps - 4 * pul
        return {"revolutions": int(steps.size), "expected_steps": 4 * pul,
                "bad_revolutions": int(np.count_nonzero(err)), "steps_min": int(steps.min()),
                "steps_max": int(steps.max()),
                "lost_or_extra": [[i, int(e)] for i, e in enumerate(err.tolist()) if e][:100]}


_A = re.compile(r"(^|[^A-Za-z])([Xx]?A|ch_?a|enc_?a)$", re.I)
_B = re.compile(r"(^|[^A-Za-z])([Xx]?B|ch_?b|enc_?b)$", re.I)
_Z = re.compile(r"(^|[^A-Za-z])(Z|I|index|ch_?z)$", re.I)


def find_channels(names: list[str]) -> tuple[str | None, str | None, str | None]:
    """A, B and Z channel names guessed from their names (``A``, ``XA``, ``enc_a``, ...)."""
    pick = lambda rx: next((n for n in names if rx.search(n)), None)  # noqa: E731
    return pick(_A), pick(_B), pick(_Z)
