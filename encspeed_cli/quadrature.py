"""Quadrature (A/B) decoding with an optional index (Z), chunk by chunk.

Forward motion steps the state (A, B) through 00, 10, 11, 01: an A switch is a step forward
when A differs from B after it, a B switch when B equals A. A and B switching at the same
sample is an invalid transition (the state jumped two steps; direction unknown): counted, not
stepped. The x4 position is the sum of the steps; x2 and x1 events are the steps at which the
position crosses a multiple of 2 or 4, so reversals stay consistent at every resolution.

The events feed the estimators like edges. Every estimate then takes the direction of its run
(the events between two reversals), and an estimate whose measurement spans a reversal is not a
speed and is left out (:class:`Direction`). :func:`scan_quadrature` runs the channels through their comparators and
the decoder in one pass (docs/method.md §1.7, the index §1.8).
"""

from __future__ import annotations

import re

import numpy as np

from encspeed_cli.capture import Capture, Channel, chunks
from encspeed_cli.comparator import channel_comparator
from encspeed_cli.errors import InputError
from encspeed_cli.estimators.base import Estimates
from encspeed_cli.modes import STEPS_PER_EVENT as MODES  # x4 steps per event
from encspeed_cli.pulses import EdgeTally, Pulses, pulse_likeness
from encspeed_cli.quality import Quality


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
        self.pos = 0  # x4 position
        self.invalid = 0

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
        self.net = self.forward = self.backward = 0  # events: summed, each way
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


def quadrature_channels(capture: Capture, a=None, b=None, z=None):
    """Channels A, B and (optional) Z: as given (name or index), else found by name, else
    (A and B only) the most pulse-like of the channels not already taken.

    Raises
    ------
    InputError
        Fewer than two channels, or A and B the same channel.
    """
    names = [c.name for c in capture.channels]
    guess_a, guess_b, guess_z = find_channels(names)
    a = capture.channel(a).name if a is not None else guess_a
    b = capture.channel(b).name if b is not None else guess_b
    if a is None or b is None:
        if len(names) < 2:
            raise InputError(f"{capture.path}: quadrature needs two channels, A and B; the "
                             f"capture has {len(names)}")
        ranked = sorted((n for n in names if n not in (a, b)),
                        key=lambda n: pulse_likeness(capture.channel(n)), reverse=True)
        a = a if a is not None else ranked.pop(0)
        b = b if b is not None else ranked.pop(0)
    if a == b:
        raise InputError(f"{capture.path}: channels A and B are both {a!r}: give two "
                         f"different channels (channel_a=, channel_b=)")
    z = z if z is not None else guess_z
    return capture.channel(a), capture.channel(b), (capture.channel(z) if z is not None else None)


def scan_quadrature(a: Channel, b: Channel, z: Channel | None = None, mode: str = "x4",
                    threshold: float | None = None, hysteresis: float | None = None,
                    sinks=(), direction: Direction | None = None, keep: bool = False,
                    chunk: int | None = None, pul: int | None = None,
                    fs: float | None = None) -> Pulses:
    """Decode quadrature channels A and B (and index Z) and feed the events to ``sinks``.

    Each channel has its own levels and comparator; the :class:`Decoder` turns their
    switches into x1, x2 or x4 events with a direction. ``direction`` records the runs
    before the sinks see the events, so estimates can be signed as they come.

    Parameters
    ----------
    a, b, z : Channel
        A, B and the optional index.
    mode : {"x1", "x2", "x4"}
    threshold, hysteresis : float, optional
        As for :func:`~encspeed_cli.pulses.scan`, V (A and B; Z uses its own levels).
    sinks : iterable of callables
        ``sink(events, upto, None)``.
    direction : Direction, optional
    keep : bool
        Keep every event in the result's ``edges``.
    chunk : int, optional
    pul : int, optional
        Pulses per revolution: with Z, the steps per revolution are checked against 4 pul.
    fs : float, optional
        Sample rate, Hz, for the stops' times.

    Returns
    -------
    Pulses
        Of channel A's conditioning, ``edge`` the mode, ``count`` the events, and
        ``quadrature`` the report: events forward and backward, reversals, invalid
        transitions, the stops (as in :meth:`~encspeed_cli.quality.Quality.stops_block`) and,
        with Z and ``pul``, the steps counted per revolution.
    """
    if mode not in MODES:
        raise InputError(f"unknown quadrature mode {mode!r}: use x1, x2 or x4")
    direction = direction if direction is not None else Direction()
    conds = _conditioners(a, b, z, threshold, hysteresis, chunk)
    decoder = Decoder(conds[0].comparator.state > 0, conds[1].comparator.state > 0, mode)
    index, tally = Index(), EdgeTally(keep)
    pace = Quality(fs=fs)  # only its stops: x4 events are not evenly spaced
    for pieces in zip(*[chunks(c.raw, chunk) for c in conds]):
        events = _decode(pieces, conds, decoder, index)
        direction.add(*events)
        tally.found(events[0])
        tally.passed(events[0])
        pace.edges(events[0])
        for sink in sinks:
            sink(events[0], pieces[0][0] + pieces[0][1].size, None)
    pace.finish()
    report = _report(mode, [a, b, z], direction, decoder,
                     index.report(pul) if z is not None and pul is not None else None)
    report["stops"] = pace.stops_block(len(a.raw))
    return tally.pulses(f"{a.name}+{b.name}", conds[0], mode, quadrature=report)


def _decode(pieces, conds, decoder: Decoder, index: Index):
    """One chunk of A, B (and Z) through their comparators and the decoder: the events
    (samples) and their directions."""
    (offset, xa), (_, xb) = pieces[0], pieces[1]
    before = decoder.pos
    events, dirs, step_at, positions = decoder.feed(*conds[0].comparator.feed(xa, offset)[:2],
                                                    *conds[1].comparator.feed(xb, offset)[:2])
    if len(conds) > 2:
        iz, uz, _ = conds[2].comparator.feed(pieces[2][1], offset)
        index.add(iz[uz], step_at, positions, before)
    return events, dirs


def _conditioners(a, b, z, threshold, hysteresis, chunk) -> list:
    """Levels and a comparator for A and B (as asked) and Z (its own levels); a constant
    channel is a shaft at rest, not an error."""
    if len(a.raw) != len(b.raw):
        raise InputError("channels A and B have different lengths")
    conds = [channel_comparator(ch, threshold, hysteresis, 0, chunk, allow_constant=True)
             for ch in (a, b)]
    if z is not None:
        conds.append(channel_comparator(z, None, None, 0, chunk, allow_constant=True))
    return conds


def _report(mode, channels, direction, decoder, index) -> dict:
    """The ``quadrature`` block: events each way, reversals, invalid transitions, position and
    (with an index) the steps per revolution."""
    report = {"mode": mode, "channels": [c.name for c in channels if c is not None],
              "events_forward": direction.forward, "events_backward": direction.backward,
              "reversals": direction.reversals, "invalid_transitions": decoder.invalid,
              "position_x4": decoder.pos}
    if index is not None:
        report["index"] = index
    return report
