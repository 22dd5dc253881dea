"""Quadrature (A/B) decoding with an optional index (Z), chunk by chunk.

Forward motion steps the state (A, B) through 00, 10, 11, 01: an A switch is a step forward
when A differs from B after it, a B switch when B equals A. A and B switching at the same
sample is an invalid transition (the state jumped two steps; direction unknown): counted, not
stepped. The x4 position is the sum of the steps; x2 and x1 events are the steps at which the
position crosses a multiple of 2 or 4, so reversals stay consistent at every resolution.

The events feed the estimators like edges. Every estimate then takes the direction of its run
(the events between two reversals), and an estimate whose measurement spans a reversal is not a
speed and is left out (:class:`Direction`). :func:`scan_quadrature` runs the channels through their
comparators and the decoder in one pass (docs/method.md §1.7, the index §1.8).
"""

from __future__ import annotations

import re

import numpy as np

from encspeed_cli.capture.columns import chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import Aligned, channel_comparator
from encspeed_cli.decode.direction import Direction
from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.modes import STEPS_PER_EVENT as MODES  # x4 steps per event
from encspeed_cli.signal.pulses import EdgeTally, Pulses, pulse_likeness
from encspeed_cli.signal.quality import Quality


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


class Index:
    """The index channel: the x4 position at each Z rising edge, and the direction the shaft
    passed it in; steps per revolution.

    Between two index pulses passed the same way the shaft turned one revolution, ``4 pul``
    steps. Passed in opposite directions (it reversed in between) it came back: 0 steps, or
    one, since Z rises at the opposite side of its window when passed backward.
    """

    def __init__(self):
        self.at, self.dirs = [], []
        self.last_dir = 0

    def add(self, z_rises: np.ndarray, step_samples: np.ndarray, positions: np.ndarray,
            pos_before: int) -> None:
        steps = np.diff(np.concatenate([[pos_before], positions]))
        moved = np.flatnonzero(steps)
        if z_rises.size:
            k = np.searchsorted(step_samples, z_rises, side="right") - 1
            self.at.extend(np.where(k >= 0, positions[np.maximum(k, 0)], pos_before).tolist())
            last = np.searchsorted(moved, np.maximum(k, -1), side="right") - 1  # last move <= k
            dirs = np.where((k >= 0) & (last >= 0), np.sign(steps[moved[np.maximum(last, 0)]])
                            if moved.size else 0, self.last_dir)
            self.dirs.extend(np.where(dirs == 0, self.last_dir, dirs).astype(int).tolist())
        if moved.size:
            self.last_dir = int(np.sign(steps[moved[-1]]))

    def report(self, pul: int) -> dict | None:
        if len(self.at) < 2:
            return {"revolutions": 0, "expected_steps": 4 * pul, "bad_revolutions": 0,
                    "steps_min": None, "steps_max": None, "lost_or_extra": [],
                    "reversed_between": 0}
        steps = np.abs(np.diff(self.at))
        back = np.array(self.dirs[1:]) != np.array(self.dirs[:-1])  # reversed in between
        err = np.where(back, np.where(steps <= 1, 0, steps), steps - 4 * pul)
        return {"revolutions": int(steps.size), "expected_steps": 4 * pul,
                "bad_revolutions": int(np.count_nonzero(err)), "steps_min": int(steps.min()),
                "steps_max": int(steps.max()),
                "lost_or_extra": [[i, int(e)] for i, e in enumerate(err.tolist()) if e][:100],
                "reversed_between": int(np.count_nonzero(back))}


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
                         "different channels (", Param("channel_a"), ", ", Param("channel_b"), ")")
    z = z if z is not None else guess_z
    return capture.channel(a), capture.channel(b), (capture.channel(z) if z is not None else None)


def scan_quadrature(a: Channel, b: Channel, z: Channel | None = None, mode: str = "x4",
                    threshold: float | None = None, hysteresis: float | None = None,
                    feed=None, direction: Direction | None = None, keep: bool = False,
                    chunk: int | None = None, pul: int | None = None,
                    fs: float | None = None, min_pulse_samples: int = 0) -> Pulses:
    """Decode quadrature channels A and B (and index Z) and give the events to ``feed``.

    Each channel has its own levels and comparator; the :class:`Decoder` turns their
    switches into x1, x2 or x4 events with a direction. ``direction`` records the runs
    before ``feed`` sees the events, so estimates can be signed as they come.

    Parameters
    ----------
    a, b, z : Channel
        A, B and the optional index.
    mode : {"x1", "x2", "x4"}
    threshold, hysteresis : float, optional
        As for :func:`~encspeed_cli.signal.pulses.scan`, V (A and B; Z uses its own levels).
    feed : callable, optional
        What reads the events as they become final: ``feed(events, upto, None)``.
    direction : Direction, optional
    keep : bool
        Keep every event in the result's ``edges``.
    chunk : int, optional
    pul : int, optional
        Pulses per revolution: with Z, the steps per revolution are checked against 4 pul.
    fs : float, optional
        Sample rate, Hz, for the stops' times.
    min_pulse_samples : int
        Input qualification: on each channel, A, B and Z alike, a level that holds fewer
        samples than this is a glitch (contact bounce) and merged away before decoding
        (:class:`~encspeed_cli.signal.comparator.Aligned` keeps the channels in time order).

    Returns
    -------
    Pulses
        Of channel A's conditioning, ``edge`` the mode, ``count`` the events, and
        ``quadrature`` the report: events forward and backward, reversals, invalid
        transitions, the glitches merged per channel, the stops (as in
        :meth:`~encspeed_cli.signal.quality.Quality.stops_block`) and, with Z and ``pul``, the steps
        counted per revolution.
    """
    if mode not in MODES:
        raise InputError(f"unknown quadrature mode {mode!r}: use x1, x2 or x4")
    conds = _conditioners(a, b, z, threshold, hysteresis, chunk, min_pulse_samples)
    run = _Run(conds, mode, direction, keep, fs, feed)
    aligned = Aligned([c.comparator for c in conds])
    for pieces in zip(*[chunks(c.raw, chunk) for c in conds]):
        run.emit(*aligned.feed([x for _, x in pieces], pieces[0][0]))
    run.emit(aligned.finish(len(a.raw)), len(a.raw))
    run.pace.finish()
    report = _report(mode, [a, b, z], run.direction, run.decoder,
                     run.index.report(pul) if z is not None and pul is not None else None)
    report["stops"] = run.pace.stops_block(len(a.raw))
    report["glitches_rejected"] = {c.name: cond.comparator.glitches
                                   for c, cond in zip([a, b, z], conds) if c is not None}
    return run.tally.pulses(f"{a.name}+{b.name}", conds[0], mode, quadrature=report,
                            glitches=sum(cond.comparator.glitches for cond in conds))


class _Run:
    """The decoding state of one quadrature scan: decoder, index, tallies and what it feeds."""

    def __init__(self, conds, mode, direction, keep, fs, feed):
        self.decoder = Decoder(conds[0].comparator.state > 0, conds[1].comparator.state > 0,
                               mode)
        self.direction = direction if direction is not None else Direction()
        self.index, self.tally = Index(), EdgeTally(keep)
        self.pace = Quality(fs=fs)  # only its stops: x4 events are not evenly spaced
        self.feed = feed

    def emit(self, switches: list, upto: int) -> None:
        """Decode the switches of A, B (and Z) that can go and pass the events on."""
        before = self.decoder.pos
        events, dirs, step_at, positions = self.decoder.feed(*switches[0], *switches[1])
        if len(switches) > 2:
            iz, uz = switches[2]
            self.index.add(iz[uz], step_at, positions, before)
        self.direction.add(events, dirs)
        self.tally.found(events)
        self.tally.passed(events)
        self.pace.edges(events)
        if self.feed is not None:
            self.feed(events, upto, None)


def _conditioners(a, b, z, threshold, hysteresis, chunk, min_samples: int = 0) -> list:
    """Levels and a comparator for A and B (as asked) and Z (its own levels), each merging
    runs shorter than ``min_samples``; a constant channel is a shaft at rest, not an error."""
    if len(a.raw) != len(b.raw):
        raise InputError("channels A and B have different lengths")
    conds = [channel_comparator(ch, threshold, hysteresis, min_samples, chunk,
                                allow_constant=True) for ch in (a, b)]
    if z is not None:
        conds.append(channel_comparator(z, None, None, min_samples, chunk,
                                        allow_constant=True))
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
