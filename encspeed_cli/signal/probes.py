"""What each channel of a capture looks like, from blocks spread over the whole capture
(docs/method.md §7): how pulse-like it is, its rough pulse rate and duty, and which channels
pair up as quadrature A/B or as a stepper drive's STEP/DIR.

A logic analyser's file holds many probes, most of them idle at the start, some of them
moving only for seconds of minutes. A logic probe whose file lists its switches
(``raw.switches()``: a sigrok file's probes, from one read of the words they share) is seen
whole, every switch of the capture. Any other channel is read in ``BLOCKS`` blocks spread
evenly over the capture (a strided read: the formats read a block without decoding the rest),
never only its beginning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import transitions
from encspeed_cli.signal.levels import measure_levels

#: Blocks read per channel, and samples per block (at most; all of a short capture).
BLOCKS, BLOCK_SAMPLES = 16, 1 << 16
#: A channel is pulse-like when its sampled blocks hold at least this many switches.
MIN_SWITCHES = 8
#: Intervals between rising edges agree with the next when within this ratio (a pulse train).
REGULAR_RATIO = 1.25
#: A channel seen whole is pulse-like when it holds a train: this many rising-edge intervals
#: in a row, each within REGULAR_RATIO of the one before (an enable line's few switches at
#: random times hold none).
TRAIN = 4


@dataclass(frozen=True)
class Look:
    """One channel as its sampled blocks show it.

    Attributes
    ----------
    name : str
    switches : int
        Comparator switches in the sampled blocks.
    rising_per_s : float
        Rising edges per second of the sampled blocks.
    duty : float or None
        High time over the sampled time (None: constant).
    near : float
        Fraction of the sampled points near one of the two levels (1 for logic data).
    regular : float
        Fraction of consecutive rising-edge intervals that agree within REGULAR_RATIO.
    levels_seen : int
        How many distinct levels the blocks start at (2: the line changed somewhere).
    rises : tuple of numpy.ndarray
        The rising edges in each block (samples within it), for the pair search.
    whole : bool
        Seen whole (every switch of the capture; ``rises`` is then one array), not in blocks.
    train : bool
        Seen whole: whether it holds a train (see :data:`TRAIN`).
    switch_at : numpy.ndarray
        Seen whole: the samples of every switch (int64), for the pair search.
    start_level : int
        Seen whole: the level (0 or 1) before the first switch.
    """

    name: str
    switches: int
    rising_per_s: float
    duty: float | None
    near: float
    regular: float
    levels_seen: int
    rises: tuple = field(default=(), repr=False, compare=False)
    whole: bool = False
    train: bool = False
    switch_at: np.ndarray = field(default=None, repr=False, compare=False)
    start_level: int = 0

    @property
    def pulse_like(self) -> bool:
        enough = self.train if self.whole else True
        return self.switches >= MIN_SWITCHES and self.near > 0 and enough

    def score(self) -> tuple:
        """Ranks channels for the automatic choice: pulse-like first, then near-level,
        regular and busy."""
        return (self.pulse_like, round(self.near, 2), round(self.regular, 1), self.switches)


def _blocks(n: int) -> list[tuple[int, int]]:
    if n <= BLOCKS * BLOCK_SAMPLES:
        return [(0, n)]
    starts = np.linspace(0, n - BLOCK_SAMPLES, BLOCKS).astype(np.int64)
    return [(int(a), int(a) + BLOCK_SAMPLES) for a in starts]


def look(channel: Channel, fs: float) -> Look:
    """How a channel looks: whole when its file lists its switches, else over blocks spread
    over it (see the module)."""
    listed = getattr(channel.raw, "switches", None)
    got = listed() if listed is not None else None
    if got is not None:
        return whole_look(channel.name, len(channel.raw), fs, *got)
    spans = _blocks(len(channel.raw))
    pieces = [np.asarray(channel.raw[a:b]) for a, b in spans]
    joined = np.concatenate(pieces)
    if joined.dtype.kind == "f" and not np.isfinite(joined).all():
        return Look(channel.name, 0, 0.0, None, 0.0, 0.0, 1)
    levels = measure_levels(joined)
    low, high = float(levels.low), float(levels.high)
    swing = high - low
    mid = 0.5 * (low + high)
    starts = {bool(p[0] > mid) for p in pieces if p.size} if swing > 0 else {False}
    if not swing > 0:
        return Look(channel.name, 0, 0.0, None, 0.0, 0.0, 1)
    switches, rising, high_time, regular, rises = 0, 0, 0, [], []
    for p in pieces:
        index, up = transitions(p, mid - 0.05 * swing, mid + 0.05 * swing, bool(p[0] > mid))
        switches += int(index.size)
        rising += int(np.count_nonzero(up))
        high_time += int(np.count_nonzero(p > mid))
        rises.append(index[up])
        iv = np.diff(index[up]).astype(np.float64)
        if iv.size >= 3:
            regular.append(float(np.mean(np.abs(np.log(iv[1:] / iv[:-1]))
                                         < np.log(REGULAR_RATIO))))
    x = joined[:: max(1, joined.size // 200_000)]
    near = (np.abs(x - low) < 0.2 * swing) | (np.abs(x - high) < 0.2 * swing)
    seconds = joined.size / fs
    return Look(channel.name, switches, rising / seconds, high_time / joined.size,
                float(near.mean()) if switches >= 2 else 0.0,
                float(np.median(regular)) if regular else 0.0, len(starts), tuple(rises))


def whole_look(name: str, n: int, fs: float, index: np.ndarray, rising: np.ndarray,
               first: int) -> Look:
    """A logic channel of ``n`` samples seen whole, from every switch (``index``, int64
    samples; ``rising``, to 1 there; ``first``, the level before them): ``rising_per_s``
    from the first rising edge to the last (as ``info``'s pulses line), ``duty`` the high
    samples over all (None: constant), ``regular`` over every pair of consecutive rising
    intervals."""
    r = index[rising]
    bounds = np.concatenate([[0], index, [n]])
    levels = (first + np.arange(bounds.size - 1)) % 2  # the levels alternate
    high = int(np.sum(np.diff(bounds)[levels == 1]))
    iv = np.diff(r).astype(np.float64)
    agree = np.abs(np.log(iv[1:] / iv[:-1])) < np.log(REGULAR_RATIO) if iv.size >= 2 else \
        np.zeros(0, bool)
    return Look(name, int(index.size), (r.size - 1) * fs / float(r[-1] - r[0])
                if r.size >= 2 else 0.0, high / n if index.size else None,
                1.0 if index.size >= 2 else 0.0, float(agree.mean()) if agree.size else 0.0,
                2 if index.size else 1, (r,), whole=True, train=_longest_run(agree) >= TRAIN,
                switch_at=index, start_level=int(first))


def _longest_run(agree: np.ndarray) -> int:
    """The longest run of True in ``agree``, plus one: the intervals of the longest train."""
    if not agree.any():
        return 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], agree.astype(np.int8), [0]])))
    return int(np.max(edges[1::2] - edges[::2])) + 1


def survey(capture: Capture) -> list[Look]:
    """Every channel's :class:`Look`, in the capture's order."""
    return [look(c, capture.fs) for c in capture.channels]


def best(looks: list[Look]) -> int | None:
    """The index of the most pulse-like channel, or None when none is pulse-like."""
    ranked = sorted(range(len(looks)), key=lambda i: looks[i].score(), reverse=True)
    return ranked[0] if ranked and looks[ranked[0]].pulse_like else None


def pairs(looks: list[Look]) -> list[dict]:
    """Suggested pairs: for a pulse-like channel beside one that switches rarely,
    ``{"kind": "step-dir", "channels": [STEP, DIR], "why"}`` or, for channels seen whole,
    ``{"kind": "enable", ...}`` for a line that frames the moves
    (:func:`~encspeed_cli.signal.roles.role`); ``{"kind": "quadrature", ...}`` for two pulse-like
    channels at the same rate whose rising edges interleave one for one, and ``{"kind": "gray",
    "channels": [bit 0, bit 1, ...]}`` for the code lines of an absolute encoder
    (:func:`gray_bank`), whose top two lines are then no quadrature pair."""
    bank = gray_bank(looks)
    inside = set(bank["channels"]) if bank else set()
    out = [bank] if bank else []
    for i, s in enumerate(looks):
        if not s.pulse_like:
            continue
        for j in (i + 1, i - 1):
            found = _beside(s, looks[j]) if 0 <= j < len(looks) else None
            if found is not None:
                out.append(found)
                break
    for i, a in enumerate(looks):
        for j in range(i + 1, len(looks)):
            b = looks[j]
            if a.name in inside and b.name in inside:
                continue
            if a.pulse_like and b.pulse_like and a.rising_per_s > 0 and \
                    abs(b.rising_per_s / a.rising_per_s - 1) < 0.2 and _interleaved(a, b):
                out.append({"kind": "quadrature", "channels": [a.name, b.name],
                            "why": "pulses at the same rate, one rising edge of each between "
                                   "two of the other"})
    return out


def _beside(s: Look, lk: Look) -> dict | None:
    """What a channel that switches rarely is beside the pulse-like ``s``, or None."""
    if lk.pulse_like or lk.levels_seen != 2 or lk.switches > max(2, s.switches // 100):
        return None
    if s.whole and lk.whole:
        from encspeed_cli.signal.roles import role

        return role(s, lk)
    return {"kind": "step-dir", "channels": [s.name, lk.name],
            "why": f"{lk.name} switches rarely and is seen at both levels beside {s.name}'s "
                   f"pulses (in the sampled blocks: a guess)"}


def _interleaved(a: Look, b: Look) -> bool:
    """Whether, in the blocks where both switch (for channels seen whole: over the whole
    capture), the rising edges of A and B alternate (A/B in quadrature phase) for at least
    80 % of them."""
    agree, total = 0, 0
    for ra, rb in zip(a.rises, b.rises):
        if ra.size < 3 or rb.size < 3:
            continue
        between = np.diff(np.searchsorted(rb, ra))  # B's rising edges between A's
        agree += int(np.count_nonzero(between == 1))
        total += int(between.size)
    return total >= MIN_SWITCHES and agree >= 0.8 * total


#: A bank of code lines: each line switches between HALF_LOW and HALF_HIGH times as often as
#: the one before it, judged where the one before switched at least JUDGE times in the
#: sampled blocks; a reflected Gray code's top line as often as the one below, within
#: 1/TOP .. TOP; at least BANK_MIN lines.
HALF_LOW, HALF_HIGH, TOP, JUDGE, BANK_MIN = 1 / 3, 2 / 3, 1.5, 32, 3


def _links(looks: list[Look]) -> tuple[int, list]:
    """How far a bank runs from ``looks[0]`` (lines, in order) and the ratios judged; the
    last line ends the run when it is a Gray top line (ratio near 1)."""
    ratios = []
    for j in range(1, len(looks)):
        below, n = looks[j - 1].switches, looks[j].switches
        if below >= JUDGE:
            r = n / below
            ratios.append(round(r, 2))
            if HALF_LOW <= r <= HALF_HIGH:
                continue
            return (j + 1, ratios) if 1 / TOP <= r <= TOP and j >= 2 else (j, ratios[:-1])
        if not (1 <= n <= below or (n == 0 and looks[j].levels_seen == 2)):
            return j, ratios
    return len(looks), ratios


def gray_bank(looks: list[Look]) -> dict | None:
    """The longest run of neighbouring channels (in the capture's order or the reverse),
    starting at a pulse-like one, in which each line switches about half as often as the
    line before it (the rule in :data:`HALF_LOW` ..), as the bits of an absolute encoder's
    code do: ``{"kind": "gray", "channels": [least significant first], "why"}``, or None."""
    best_run = None
    for order in (looks, looks[::-1]):
        for i, first in enumerate(order):
            if not first.pulse_like:
                continue
            length, ratios = _links(order[i:])
            judged = sum(HALF_LOW <= r <= HALF_HIGH for r in ratios)
            if length >= BANK_MIN and judged >= 2 and (best_run is None
                                                       or length > len(best_run[0])):
                best_run = (order[i:i + length], ratios)
    if best_run is None:
        return None
    lines, ratios = best_run
    last_judged = len(ratios) == len(lines) - 1
    ending = ("; the top line switches as often as the one below it: a reflected Gray code"
              if ratios and ratios[-1] > HALF_HIGH else
              "; the top line halves too: a plain binary code (add --gray-binary)?"
              if last_judged else "")
    return {"kind": "gray", "channels": [lk.name for lk in lines],
            "why": f"switches {'over the capture' if lines[0].whole else 'in the sampled blocks'} "
                   f"{' '.join(str(lk.switches) for lk in lines)}: each line switches "
                   f"{HALF_LOW:.2f} .. {HALF_HIGH:.2f} times as often as the one before it "
                   f"where that one switched {JUDGE} times or more, else no more often "
                   f"(the top line of a reflected Gray code: as often){ending}"}
