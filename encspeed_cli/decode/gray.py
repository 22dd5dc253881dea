"""Absolute encoders: N parallel code lines, a reflected Gray code (or plain binary), decoded
into signed steps of 1/2^N turn, chunk by chunk (docs/method.md §1.11).

Each line has its own levels and hysteresis comparator, as a quadrature line has, and the
lines' switches come out in time order across them
(:class:`~encspeed_cli.signal.comparator.Aligned`). After every sample at which a line switched,
the code word (line k is bit k, least significant first) is turned into its position 0 .. 2^N - 1;
the change from the position before, taken modulo 2^N (so 2^N - 1 to 0 is a step forward), is a
step of +1 or -1. Any other change (two lines switching at the same sample in a Gray code, a carry
read half-way in a binary one) is an invalid transition: counted, never stepped; the decoder takes
the new word as its position and goes on. The steps feed the estimators as a quadrature pair's
events do.

A code line must be a logic line: its samples take at most two values over the whole capture
(one: a bit that never changed), as a logic analyser records it. A trace with a third value
(an analog recording, with noise and sloped edges) is refused: a word read from analog lines
mid-edge is no position.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.capture.columns import chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import Aligned, channel_comparator
from encspeed_cli.decode.direction import Direction
from encspeed_cli.errors import InputError, Param
from encspeed_cli.signal.pulses import EdgeTally, Pulses
from encspeed_cli.signal.quality import Quality

#: The most code lines decoded (a 24-bit absolute encoder: 16 777 216 positions per turn).
MAX_BITS = 24
#: Invalid transitions whose times the report lists (the first ones).
LISTED = 100


def check_gray_keys(keys) -> tuple:
    """The code lines as given (names or indices, least significant bit first), checked.

    Raises
    ------
    InputError
        Fewer than two lines, more than :data:`MAX_BITS`, or a line given twice.
    """
    keys = tuple(keys)
    if len(keys) < 2:
        raise InputError(Param("gray"),
                         " needs at least two code lines (least significant bit first), "
                         f"got {len(keys)}: {','.join(map(str, keys))}")
    if len(keys) > MAX_BITS:
        raise InputError(Param("gray"), f" takes at most {MAX_BITS} code lines, got {len(keys)}")
    twice = [k for i, k in enumerate(keys) if k in keys[:i]]
    if twice:
        raise InputError(Param("gray"), f" names line {twice[0]!r} twice: give each code line once")
    return keys


def gray_channels(capture: Capture, keys) -> list[Channel]:
    """The code lines of ``keys`` (names or indices), least significant bit first.

    Raises
    ------
    InputError
        As :func:`check_gray_keys`, a line that does not exist, or two keys naming the same
        line (a name and an index).
    """
    lines = [capture.channel(key) for key in check_gray_keys(keys)]
    names = [c.name for c in lines]
    twice = [n for i, n in enumerate(names) if n in names[:i]]
    if twice:
        raise InputError(f"{capture.path}: ", Param("gray"),
                         f" names channel {twice[0]!r} twice (by name "
                         f"and by index): give each code line once")
    return lines


def gray_to_binary(code: np.ndarray) -> np.ndarray:
    """The positions of reflected Gray code words (int64, up to 32 bits): each bit is the
    exclusive or of the code's bits from it up."""
    value = np.array(code, dtype=np.int64, copy=True)
    shift = 1
    while shift < 32:
        value ^= value >> shift
        shift *= 2
    return value


class GrayDecoder:
    """Code words to signed steps, fed the switches of the N lines chunk by chunk.

    Parameters
    ----------
    levels : list of bool
        Each line's level at sample 0, least significant bit first.
    binary : bool
        A plain binary code, not a reflected Gray one.
    """

    def __init__(self, levels: list, binary: bool = False):
        self.bits, self.binary = len(levels), binary
        self.word = sum(int(bool(high)) << k for k, high in enumerate(levels))
        self.first = self.value = int(self._decode(np.array([self.word]))[0])
        self.net = self.invalid = 0
        self.invalid_at: list[int] = []

    def _decode(self, words: np.ndarray) -> np.ndarray:
        return np.asarray(words, np.int64) if self.binary else gray_to_binary(words)

    def feed(self, switches: list) -> tuple[np.ndarray, np.ndarray]:
        """``(samples, directions)`` (int64, +1/-1) of the valid steps of one batch of
        ``(index, rising)`` switches, one pair per line, each in time order."""
        idx = np.concatenate([s[0] for s in switches]).astype(np.int64)
        if idx.size == 0:
            return idx, np.zeros(0, np.int8)
        bit = np.concatenate([np.full(s[0].size, k, np.int64) for k, s in enumerate(switches)])
        order = np.argsort(idx, kind="stable")
        idx = idx[order]
        # a switch toggles its line (a comparator's switches alternate): the word after each
        words = self.word ^ np.bitwise_xor.accumulate(np.left_shift(1, bit[order]))
        last = np.concatenate([idx[1:] != idx[:-1], [True]])  # the word after each sample
        at, words = idx[last], words[last]
        values = self._decode(words)
        size = 1 << self.bits
        step = np.diff(np.concatenate([[self.value], values]))
        step = (step + size // 2) % size - size // 2  # -2^(N-1) .. 2^(N-1) - 1
        valid = np.abs(step) == 1
        bad = np.flatnonzero(~valid)
        self.invalid += int(bad.size)
        if len(self.invalid_at) < LISTED:
            self.invalid_at.extend(at[bad[:LISTED - len(self.invalid_at)]].tolist())
        self.word, self.value = int(words[-1]), int(values[-1])
        dirs = step[valid].astype(np.int8)
        self.net += int(dirs.sum(dtype=np.int64))
        return at[valid], dirs


class _TwoValues:
    """The distinct sample values of a code line so far: a logic line has at most two."""

    def __init__(self, channel: Channel):
        self.name, self.values = channel.name, set()

    def add(self, x: np.ndarray) -> None:
        if x.size == 0:
            return
        lo, hi = x.min(), x.max()
        third = lo != lo or (lo != hi and np.count_nonzero((x != lo) & (x != hi)))
        self.values |= {lo.item(), hi.item()}
        if third or len(self.values) > 2:
            raise InputError(f"channel {self.name!r} is not a logic line: its samples take "
                             "more than two values (an analog trace?); ", Param("gray"),
                             " reads code "
                             f"lines recorded as two levels, by a logic analyser")


def scan_gray(lines: list, binary: bool = False, threshold: float | None = None,
              hysteresis: float | None = None, feed=None, direction: Direction | None = None,
              keep: bool = False, chunk: int | None = None, fs: float | None = None,
              min_pulse_samples: int = 0) -> Pulses:
    """Decode the code lines of an absolute encoder and give the steps to ``feed``.

    Parameters
    ----------
    lines : list of Channel
        The code lines, least significant bit first (:func:`gray_channels`).
    binary : bool
        A plain binary code (default: a reflected Gray code).
    threshold, hysteresis : float, optional
        Of every line's comparator, V (default: from each line's own levels).
    feed : callable, optional
        What reads the steps as they become final: ``feed(steps, upto, None)``.
    direction : Direction, optional
        Records the runs before ``feed`` sees the steps.
    keep : bool
        Keep every step in the result's ``edges``.
    chunk : int, optional
    fs : float, optional
        Sample rate, Hz, for the stops' times.
    min_pulse_samples : int
        Input qualification on every line: a level held fewer samples is a glitch.

    Returns
    -------
    Pulses
        Of the first line's conditioning, ``edge`` ``gray``, and ``gray`` the report
        (:func:`_report`).

    Raises
    ------
    InputError
        Lines of different lengths, or a line that is not a logic line.
    """
    n = len(lines[0].raw)
    if any(len(c.raw) != n for c in lines):
        raise InputError("the code lines of ", Param("gray"), " have different lengths")
    conds = [channel_comparator(c, threshold, hysteresis, min_pulse_samples, chunk,
                                allow_constant=True) for c in lines]
    decoder = GrayDecoder([c.comparator.state > 0 for c in conds], binary)
    run = _GrayRun(decoder, direction, keep, fs, feed)
    logic = [_TwoValues(c) for c in lines]
    aligned = Aligned([c.comparator for c in conds])
    for pieces in zip(*[chunks(c.raw, chunk) for c in conds]):
        for check, (_, x) in zip(logic, pieces):
            check.add(x)
        run.emit(*aligned.feed([x for _, x in pieces], pieces[0][0]))
    run.emit(aligned.finish(n), n)
    run.pace.finish()
    report = _report(lines, decoder, run.direction, fs)
    report["glitches_rejected"] = {c.name: cond.comparator.glitches
                                   for c, cond in zip(lines, conds)}
    report["stops"] = run.pace.stops_block(n)
    return run.tally.pulses("+".join(c.name for c in lines), conds[0], "gray", gray=report,
                            glitches=sum(cond.comparator.glitches for cond in conds))


class _GrayRun:
    """The state of one code-line scan: the decoder, tallies and what it feeds."""

    def __init__(self, decoder: GrayDecoder, direction, keep: bool, fs, feed):
        self.decoder = decoder
        self.direction = direction if direction is not None else Direction()
        self.tally, self.pace, self.feed = EdgeTally(keep), Quality(fs=fs), feed

    def emit(self, switches: list, upto: int) -> None:
        """Decode the switches that can go and pass the valid steps on."""
        steps, dirs = self.decoder.feed(switches)
        self.direction.add(steps, dirs)
        self.tally.found(steps)
        self.tally.passed(steps)
        self.pace.edges(steps)
        if self.feed is not None:
            self.feed(steps, upto, None)


def _report(lines, decoder: GrayDecoder, direction: Direction, fs) -> dict:
    """The ``gray`` block: the code, the steps each way, reversals, invalid transitions (and
    when the first were, s), the net position in steps and the positions read at the first
    and the last sample."""
    return {"code": "binary" if decoder.binary else "gray", "bits": decoder.bits,
            "channels": [c.name for c in lines], "positions_per_turn": 1 << decoder.bits,
            "steps_forward": direction.forward, "steps_backward": direction.backward,
            "reversals": direction.reversals, "invalid_transitions": decoder.invalid,
            "invalid_at_s": [i / fs for i in decoder.invalid_at] if fs else None,
            "position_steps": decoder.net, "start_position": decoder.first,
            "end_position": decoder.value}
