"""From a voltage trace to edge sample indices (SPEC section 1), in chunks.

State levels from a histogram (as MATLAB's ``statelevels``), a comparator with hysteresis,
edge detection, glitch rejection (``--min-pulse``) and decimation. Everything runs on the
raw samples with the thresholds mapped into raw units, so int16 captures are never converted
to float, and everything runs chunk by chunk with its state carried across chunk
boundaries: two passes over the samples (levels, then edges), whatever the capture's length,
with results that do not depend on the chunk size.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from encspeed_cli.capture import Capture, Channel
from encspeed_cli.errors import InputError

EDGE_MODES = ("rising", "falling", "both")
#: Edges (or quadrature events, for x1, x2, x4) per encoder slot.
EDGES_PER_PULSE = {"rising": 1, "falling": 1, "both": 2, "x1": 1, "x2": 2, "x4": 4}
HISTOGRAM_BINS = 100
#: Samples per chunk (4 Mi: 8 MB of int16, 32 MB of float64).
CHUNK = 1 << 22
#: Samples for the noise estimate (spread evenly over the capture).
NOISE_SAMPLES = 200_000
#: Samples from the start that decide which channel is the most pulse-like.
LIKENESS_SAMPLES = 1 << 20


def chunks(raw, size: int | None = None):
    """(offset, samples) of ``raw`` (an array or a lazy column) in order, ``size`` (default
    :data:`CHUNK`) samples at a time."""
    size = size or CHUNK
    if hasattr(raw, "chunks"):
        yield from raw.chunks(size)
        return
    for a in range(0, len(raw), size):
        yield a, np.asarray(raw[a:a + size])


@dataclass
class Levels:
    """State levels and noise of a trace, in the trace's raw units."""

    low: float
    high: float
    sigma: float


def measure_levels(raw, bins: int = HISTOGRAM_BINS, chunk: int | None = None,
                   name: str = "trace") -> Levels:
    """Low and high state levels and the noise around them, in one pass for integer data.

    Float samples are checked finite in the same pass (``name`` is for the error).

    Returns
    -------
    Levels
        ``low``/``high``: the centres of the most populated bin in the lower and upper half
        of a ``bins``-bin histogram over [min, max] (MATLAB ``statelevels``, ``mode``);
        ``sigma``: the standard deviation of the samples within a quarter swing of either
        level, over ``NOISE_SAMPLES`` samples spread evenly.
    """
    n = len(raw)
    step = max(1, n // NOISE_SAMPLES)
    sub, codes = [], None
    integer = np.dtype(raw.dtype).kind in "iu" and np.dtype(raw.dtype).itemsize <= 2
    lo, hi = np.inf, -np.inf
    for offset, x in chunks(raw, chunk):
        sub.append(x[(-offset) % step::step].copy())  # a view would keep the chunk alive
        if integer:
            c = np.bincount(x.astype(np.int64) - np.iinfo(raw.dtype).min,
                            minlength=1 << (8 * np.dtype(raw.dtype).itemsize))
            codes = c if codes is None else codes + c
        else:
            if not np.isfinite(x).all():
                raise InputError(f"channel {name!r} has NaN or infinite samples: clean or cut "
                                 f"the capture first")
            lo, hi = min(lo, float(x.min())), max(hi, float(x.max()))
    if integer:
        present = np.flatnonzero(codes)
        values = (present + np.iinfo(raw.dtype).min).astype(np.float64)
        lo, hi = float(values[0]), float(values[-1])
        counts = np.histogram(values, bins=bins, range=(lo, hi), weights=codes[present])[0] \
            if hi > lo else None
    elif hi > lo:
        counts = np.zeros(bins)
        for _, x in chunks(raw, chunk):
            counts += np.histogram(x, bins=bins, range=(lo, hi))[0]
    if not hi > lo:
        return Levels(lo, hi, 0.0)
    edges = np.linspace(lo, hi, bins + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    half = bins // 2
    low = float(centres[np.argmax(counts[:half])])
    high = float(centres[half + np.argmax(counts[half:])])
    x = np.concatenate(sub).astype(np.float64)
    swing = high - low
    resid = np.concatenate([x[np.abs(x - low) < 0.25 * swing] - low,
                            x[np.abs(x - high) < 0.25 * swing] - high])
    return Levels(low, high, float(np.std(resid)) if resid.size else 0.0)


def state_levels(raw, bins: int = HISTOGRAM_BINS) -> tuple[float, float]:
    """Low and high state levels of a two-level trace, in its own units (see
    :func:`measure_levels`)."""
    levels = measure_levels(raw, bins)
    return levels.low, levels.high


class Comparator:
    """A hysteresis comparator with glitch merging, fed chunks of raw samples in order.

    The output goes high at the first sample above ``hi`` after being low, and low at the
    first sample below ``lo`` after being high; it starts in ``start_high``, so sample 0 is
    never a switch. With ``min_samples > 1`` a run (high or low) shorter than that is merged
    into its neighbours together with the switch that ends it, scanning from the start; the
    first run (it began before the capture) and the last (it may go on) are kept. The last
    switch of a chunk waits for the next one, which decides whether it was a glitch.
    """

    def __init__(self, lo: float, hi: float, start_high: bool, min_samples: int = 0):
        self.lo, self.hi = lo, hi
        self.state = 1 if start_high else -1
        self.last_decided = None
        self.min_samples = min_samples
        self.held = (np.zeros(0, np.int64), np.zeros(0, bool))
        self.glitches = 0

    def feed(self, x: np.ndarray, offset: int):
        """Switches that became final, and ``upto``: every final switch before it is out.

        Returns
        -------
        index : numpy.ndarray of int64
        rising : numpy.ndarray of bool
        upto : int
        """
        decided = (x > self.hi).view(np.int8) - (x < self.lo).view(np.int8)
        if self.last_decided is None:
            change = np.flatnonzero(decided[1:] != decided[:-1]) + 1
        else:
            change = np.flatnonzero(np.diff(decided, prepend=self.last_decided))
        if decided.size:
            self.last_decided = decided[-1]
        change = change[decided[change] != 0]
        values = decided[change]
        prev = np.empty_like(values)
        if values.size:
            prev[0] = self.state
            prev[1:] = values[:-1]
            self.state = int(values[-1])
        switch = values != prev
        index = change[switch].astype(np.int64) + offset
        return self._merge(index, values[switch] > 0, offset + x.size, final=False)

    def finish(self, n: int):
        """The switch still held at the end of the capture."""
        return self._merge(np.zeros(0, np.int64), np.zeros(0, bool), n, final=True)

    def _merge(self, index, rising, upto, final):
        if self.min_samples <= 1:
            return index, rising, upto
        index = np.concatenate([self.held[0], index])
        rising = np.concatenate([self.held[1], rising])
        if index.size == 0:
            return index, rising, upto
        drop = np.zeros(index.size, dtype=bool)
        last = -1
        for i in np.flatnonzero(np.diff(index) < self.min_samples).tolist():
            if i > last:  # only the short runs, rare in a real capture
                drop[i] = drop[i + 1] = True
                last = i + 1
        self.glitches += int(drop.sum() // 2)
        keep = ~drop
        if not final and not drop[-1]:  # the last switch's run is not over yet
            self.held = (index[-1:], rising[-1:])
            keep[-1] = False
            upto = int(index[-1])
        else:
            self.held = (np.zeros(0, np.int64), np.zeros(0, bool))
        return index[keep], rising[keep], upto


@dataclass
class Pulses:
    """What conditioning found on one channel.

    Attributes
    ----------
    channel : str
    low, high : float
        State levels, V.
    threshold : float
        Comparator mid point, V.
    hysteresis : float
        Full hysteresis width, V (the comparator switches at threshold +- hysteresis / 2).
    edge : str
        ``rising``, ``falling`` or ``both``.
    count : int
        Edges found (before decimation and before any repair).
    first, last : int or None
        Samples of the first and last edge.
    glitches : int
        Runs shorter than ``--min-pulse`` merged into their neighbours.
    edges : numpy.ndarray of int64 or None
        Every edge passed on (put-back pulses included), when the scan kept them.
    head : numpy.ndarray of int64
        The first edges (for figures).
    quality : dict
        Diagnostics (:mod:`encspeed_cli.quality`), when the scan had them computed.
    quadrature : dict or None
        The quadrature report, for a decoded A/B pair.
    index : Index or None
        The index channel's steps per revolution (:class:`~encspeed_cli.quadrature.Index`).
    """

    channel: str
    low: float
    high: float
    threshold: float
    hysteresis: float
    edge: str
    count: int = 0
    first: int | None = None
    last: int | None = None
    glitches: int = 0
    edges: np.ndarray | None = None
    head: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    quality: dict = field(default_factory=dict)
    quadrature: dict | None = None
    index: object = None

    @property
    def edges_per_pulse(self) -> int:
        """Edges (or quadrature events) per encoder slot."""
        return EDGES_PER_PULSE[self.edge]


#: How far back (samples) a sub-sample crossing is looked for before an edge.
SUBSAMPLE_LOOKBACK = 32


def crossings(x: np.ndarray, at: np.ndarray, rising: np.ndarray, level: float,
              origin: int = 0) -> np.ndarray:
    """Sub-sample times at which ``x`` crosses ``level`` just before the samples ``at``.

    Parameters
    ----------
    x : numpy.ndarray
        Samples (raw units); ``at`` indexes into it.
    at : numpy.ndarray of int64
        The samples at which the comparator switched.
    rising : numpy.ndarray of bool
        Direction of each switch.
    level : float
        The threshold (raw units).
    origin : int
        The capture sample of ``x[0]``; the times are capture samples (the integer part is
        added before the fraction, so the result does not depend on ``origin``).

    Returns
    -------
    numpy.ndarray of float64
        For each switch, ``k + (level - x[k]) / (x[k+1] - x[k])`` with ``k`` the last sample
        within ``SUBSAMPLE_LOOKBACK`` before it still on the old side of ``level`` (linear
        interpolation of the crossing); the switch sample itself where none is found.
    """
    W = SUBSAMPLE_LOOKBACK
    if at.size == 0:
        return np.zeros(0)
    back = at[:, None] - np.arange(W, -1, -1)[None, :]  # at-W .. at
    window = x[np.clip(back, 0, x.size - 1)].astype(np.float64)
    old = np.where(rising[:, None], window <= level, window >= level) & (back >= 0)
    has = old[:, :-1].any(axis=1)
    k_rel = W - 1 - np.argmax(old[:, :-1][:, ::-1], axis=1)  # last old-side sample before at
    rows = np.arange(at.size)
    x0, x1 = window[rows, k_rel], window[rows, k_rel + 1]
    step = np.where(x1 != x0, x1 - x0, 1.0)
    frac = np.clip((level - x0) / step, 0.0, 1.0)
    return np.where(has, (back[rows, k_rel] + origin).astype(np.float64) + frac,
                    (at + origin).astype(np.float64))


def _comparator(channel: Channel, threshold, hysteresis, min_pulse_samples: int, chunk,
                allow_constant: bool = False):
    """The raw samples, a Comparator set from the channel's levels, and those levels (V).
    A constant channel is refused unless ``allow_constant`` (a quadrature channel of a shaft
    at rest): its comparator then never switches.

    Returns
    -------
    raw, comparator, low, high, mid, hysteresis, to_raw
    """
    raw, gain, offset = channel.raw, channel.gain, channel.offset
    if gain < 0:  # compare in volts; int16 data with a negative gain are rare
        raw, gain, offset = channel.volts(), 1.0, 0.0
    levels = measure_levels(raw, chunk=chunk, name=channel.name)
    low, high = levels.low * gain + offset, levels.high * gain + offset
    swing = high - low
    if not swing > 0 and not allow_constant:
        raise InputError(f"channel {channel.name!r} is constant at {low:g} V: no edges "
                         f"(wrong channel? give --channel)")
    if not swing > 0:  # never switches: thresholds on either side of the constant
        swing = 1.0
    mid = 0.5 * (low + high) if threshold is None else float(threshold)
    if hysteresis is None:
        hysteresis = min(0.5 * swing, max(0.1 * swing, 6.0 * levels.sigma * gain))
    if hysteresis < 0:
        raise InputError(f"hysteresis must not be negative, got {hysteresis:g} V")
    to_raw = lambda v: (v - offset) / gain  # noqa: E731
    start = np.asarray(raw[0:1])[0]
    comparator = Comparator(to_raw(mid - hysteresis / 2), to_raw(mid + hysteresis / 2),
                            bool(start > to_raw(mid)), min_pulse_samples)
    return raw, comparator, low, high, mid, float(hysteresis), to_raw


def scan(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
         edge: str = "rising", min_pulse_samples: int = 0, sinks=(), keep: bool = False,
         chunk: int | None = None, subsample: bool = False, quality=None) -> Pulses:
    """Levels, comparator and edges of one channel, feeding the edges to ``sinks``.

    Parameters
    ----------
    channel : Channel
    threshold : float, optional
        Comparator mid point in V; default the mean of the state levels.
    hysteresis : float, optional
        Full hysteresis width in V; default 10 % of the swing, widened to 6 noise sigmas when
        the trace is noisier than that (at most half the swing).
    edge : {"rising", "falling", "both"}
    min_pulse_samples : int
        Runs shorter than this many samples are glitches (0: off).
    sinks : iterable of callables
        Each is called as ``sink(edges, upto, fine)`` with the edges (int64) of the samples
        before ``upto`` not passed before, in order, and with ``subsample`` their interpolated
        threshold crossings (float64 samples; else None).
    keep : bool
        Keep every edge in the result's ``edges``.
    chunk : int, optional
        Samples per chunk (default :data:`CHUNK`).
    subsample : bool
        Interpolate each edge's crossing of the threshold between samples (:func:`crossings`).
    quality : Quality, optional
        Sees every switch and the selected edges (:mod:`encspeed_cli.quality`); with its
        ``repair`` the edges passed on include the missed pulses it put back.

    Returns
    -------
    Pulses
    """
    if edge not in EDGE_MODES:
        raise InputError(f"unknown edge mode {edge!r}: use rising, falling or both")
    raw, comparator, low, high, mid, hysteresis, to_raw = _comparator(
        channel, threshold, hysteresis, min_pulse_samples, chunk)
    result = Pulses(channel.name, low, high, mid, float(hysteresis), edge)
    kept = []
    tail = {"x": np.zeros(0, raw.dtype), "start": 0}  # the samples an edge may look back on

    def emit(index, rising, upto):
        select = slice(None) if edge == "both" else rising if edge == "rising" else ~rising
        e = index[select]
        fine = None
        if subsample:
            x, start = tail["x"], tail["start"]
            fine = crossings(x, e - start, rising[select], to_raw(mid), origin=start)
        if e.size:  # the edges found
            if result.first is None:
                result.first = int(e[0])
            result.last = int(e[-1])
            result.count += int(e.size)
        if quality is not None:
            quality.switches(index, rising)
            repaired = quality.edges(e)
            if repaired.size != e.size:
                if fine is not None:  # put-back pulses have no crossing: their sample
                    times = repaired.astype(np.float64)
                    times[np.searchsorted(repaired, e)] = fine
                    fine = times
                e = repaired
            if quality.repair and quality.last_edge is not None and not final[0]:
                upto = min(upto, quality.last_edge + 1)  # a pulse may yet be put back after it
        if e.size:  # the edges passed on
            if result.head.size < 64:
                result.head = np.concatenate([result.head, e[: 64 - result.head.size]])
            if keep:
                kept.append(e)
        for sink in sinks:
            sink(e, upto, fine)

    final = [False]
    n = 0
    for offset_, x in chunks(raw, chunk):
        if subsample:  # keep the samples the held switch and the look-back may need
            keep_from = min(offset_, int(comparator.held[0][0]) if comparator.held[0].size
                            else offset_) - SUBSAMPLE_LOOKBACK - 1
            keep_from = max(keep_from, tail["start"])
            tail["x"] = np.concatenate([tail["x"][keep_from - tail["start"]:], x])
            tail["start"] = keep_from
        emit(*comparator.feed(x, offset_))
        n = offset_ + x.size
    final[0] = True
    emit(*comparator.finish(n))
    result.glitches = comparator.glitches
    if keep:
        result.edges = np.concatenate(kept) if kept else np.zeros(0, np.int64)
    return result


def scan_quadrature(a: Channel, b: Channel, z: Channel | None = None, mode: str = "x4",
                    threshold: float | None = None, hysteresis: float | None = None,
                    sinks=(), direction=None, keep: bool = False,
                    chunk: int | None = None) -> Pulses:
    """Decode quadrature channels A and B (and index Z) and feed the events to ``sinks``.

    Each channel has its own levels and comparator; the decoder (:mod:`encspeed_cli.quadrature`)
    turns their switches into x1, x2 or x4 events with a direction. ``direction`` (a
    :class:`~encspeed_cli.quadrature.Direction`) records the runs, before the sinks see the
    events, so estimates can be signed as they come.

    Returns
    -------
    Pulses
        Of channel A's conditioning, ``edge`` the mode, ``count`` the events, and
        ``quadrature`` the report: events forward and backward, reversals, invalid
        transitions and, with Z, the steps counted per revolution.
    """
    from encspeed_cli.quadrature import Decoder, Direction, Index

    if mode not in ("x1", "x2", "x4"):
        raise InputError(f"unknown quadrature mode {mode!r}: use x1, x2 or x4")
    if len(a.raw) != len(b.raw):
        raise InputError("channels A and B have different lengths")
    direction = direction if direction is not None else Direction()
    parts = [_comparator(ch, threshold, hysteresis, 0, chunk, allow_constant=True)
             for ch in (a, b)]
    (ra, ca, low, high, mid, hyst, _), (rb, cb, *_ignored) = parts
    cz = _comparator(z, None, None, 0, chunk, allow_constant=True) if z is not None else None
    decoder = Decoder(ca.state > 0, cb.state > 0, mode)
    index = Index()
    result = Pulses(f"{a.name}+{b.name}", low, high, mid, hyst, mode)
    kept, counts = [], {"forward": 0, "backward": 0}
    streams = [chunks(ra, chunk), chunks(rb, chunk)] + ([chunks(cz[0], chunk)] if cz else [])
    for pieces in zip(*streams):
        (offset, xa), (_, xb) = pieces[0], pieces[1]
        ia, ua, _ = ca.feed(xa, offset)
        ib, ub, _ = cb.feed(xb, offset)
        before = decoder.pos
        events, dirs, step_at, positions = decoder.feed(ia, ua, ib, ub)
        if cz:
            iz, uz, _ = cz[1].feed(pieces[2][1], offset)
            index.add(iz[uz], step_at, positions, before)
        direction.add(events, dirs)
        counts["forward"] += int(np.count_nonzero(dirs > 0))
        counts["backward"] += int(np.count_nonzero(dirs < 0))
        if events.size:
            if result.first is None:
                result.first = int(events[0])
            result.last = int(events[-1])
            result.count += int(events.size)
            if result.head.size < 64:
                result.head = np.concatenate([result.head, events[: 64 - result.head.size]])
            if keep:
                kept.append(events)
        for sink in sinks:
            sink(events, offset + xa.size, None)
    if keep:
        result.edges = np.concatenate(kept) if kept else np.zeros(0, np.int64)
    result.quadrature = {"mode": mode, "channels": [a.name, b.name] + ([z.name] if z else []),
                         "events_forward": counts["forward"], "events_backward": counts["backward"],
                         "reversals": direction.reversals, "invalid_transitions": decoder.invalid,
                         "position_x4": decoder.pos}
    result.index = index
    return result


def detect(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
           edge: str = "rising", min_pulse_samples: int = 0, chunk: int | None = None) -> Pulses:
    """:func:`scan` keeping every edge (``result.edges``)."""
    return scan(channel, threshold, hysteresis, edge, min_pulse_samples, keep=True, chunk=chunk)


def detect_fine(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
                edge: str = "rising", min_pulse_samples: int = 0, chunk: int | None = None):
    """Every edge and its interpolated crossing time: ``(Pulses, fine)`` (float64 samples)."""
    fine = []
    pulses = scan(channel, threshold, hysteresis, edge, min_pulse_samples,
                  sinks=[lambda e, upto, f: fine.append(f)], keep=True, chunk=chunk,
                  subsample=True)
    return pulses, np.concatenate(fine) if fine else np.zeros(0)


def transitions(raw: np.ndarray, lo: float, hi: float, start_high: bool):
    """Every switch of a hysteresis comparator over a whole trace: (index, rising)."""
    index, rising, _ = Comparator(lo, hi, start_high).feed(np.asarray(raw), 0)
    return index, rising


def merge_glitches(index: np.ndarray, rising: np.ndarray, min_samples: int):
    """Merge runs shorter than ``min_samples`` (see :class:`Comparator`).

    Returns
    -------
    index, rising, glitches
    """
    c = Comparator(0.0, 0.0, True, min_samples)
    index, rising, _ = c._merge(index, rising, 0, final=True)
    return index, rising, c.glitches


class Decimator:
    """Keep edges 0, k, 2k, ... of a stream of edge chunks (the paper's emulation of an
    encoder with pul/k slots)."""

    def __init__(self, k: int):
        if k < 1:
            raise InputError(f"k must be a positive integer, got {k}")
        self.k, self.seen = k, 0

    def __call__(self, edges: np.ndarray, fine=None):
        """``(kept edges, kept fine times or None)``."""
        skip = (-self.seen) % self.k
        self.seen += edges.size
        return edges[skip::self.k], None if fine is None else fine[skip::self.k]


def decimate(edges: np.ndarray, k: int) -> np.ndarray:
    """Keep edges 0, k, 2k, ... of a whole capture."""
    return Decimator(k)(edges)[0]


def pulse_likeness(channel: Channel) -> tuple[float, int]:
    """How much the start of a channel looks like a pulse train: (fraction of samples near a
    level, switches), over its first ``LIKENESS_SAMPLES`` samples."""
    raw = np.asarray(channel.raw[:LIKENESS_SAMPLES])
    if raw.dtype.kind == "f" and not np.isfinite(raw).all():
        return 0.0, 0
    levels = measure_levels(raw)
    low, high = levels.low, levels.high
    swing = high - low
    if not swing > 0:
        return 0.0, 0
    x = raw[:: max(1, raw.size // 200_000)]
    near = (np.abs(x - low) < 0.2 * swing) | (np.abs(x - high) < 0.2 * swing)
    mid = 0.5 * (low + high)
    index, _ = transitions(raw, mid - 0.05 * swing, mid + 0.05 * swing, bool(raw[0] > mid))
    return (float(near.mean()) if index.size >= 2 else 0.0), int(index.size)


def choose_channel(capture: Capture, key: str | int | None = None) -> Channel:
    """The channel named by ``key``, else the only one, else the most pulse-like one."""
    if key is not None:
        return capture.channel(key)
    if len(capture.channels) == 1:
        return capture.channels[0]
    scored = [(pulse_likeness(c), i) for i, c in enumerate(capture.channels)]
    _, best = max(scored)
    return capture.channels[best]
