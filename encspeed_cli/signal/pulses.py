"""From a channel to edge sample indices (docs/method.md §1.3-1.5), in chunks.

:func:`scan` runs one channel through its state levels (:mod:`~encspeed_cli.signal.levels`), a
hysteresis comparator (:mod:`~encspeed_cli.signal.comparator`) and edge selection, feeding the edges
to the one reader given as they become final; :class:`Decimator` keeps every k-th edge;
:func:`choose_channel` picks the most pulse-like channel. Everything runs on the raw samples with
the thresholds mapped into raw units, so int16 captures are never converted to float, and chunk by
chunk with the state carried across chunk boundaries: the results do not depend on the chunk size.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from encspeed_cli.capture.columns import Column, Spill, chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import SUBSAMPLE_LOOKBACK, channel_comparator, crossings
from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.modes import EDGE_MODES, EDGES_PER_PULSE
from encspeed_cli.signal.onepass import FirstRead, read_once

#: Samples from the start that decide which channel is the most pulse-like.
#: Edges kept in :attr:`Pulses.head` for figures.
HEAD = 64


@dataclass(frozen=True)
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
        ``rising``, ``falling`` or ``both``; ``x1``, ``x2`` or ``x4`` for a quadrature pair.
    count : int
        Edges found (before decimation and before any repair).
    passed : int
        Edges passed on to the estimators (with repair, the put-back pulses too).
    first, last : int or None
        Samples of the first and last edge.
    glitches : int
        Runs shorter than ``--min-pulse`` merged into their neighbours.
    edges : numpy.ndarray of int64 or None
        Every edge passed on (put-back pulses included), when the scan kept them.
    fine : numpy.ndarray of float64 or None
        Their sub-sample times (samples), when kept with ``subsample``.
    head : numpy.ndarray of int64
        The first edges (for figures).
    quality : dict
        Diagnostics (:mod:`encspeed_cli.signal.quality`), when the scan had them computed.
    quadrature : dict or None
        The quadrature report, for a decoded A/B pair.
    step_dir : dict or None
        The step/direction report, for a STEP/DIR pair.
    gray : dict or None
        The absolute-code report, for Gray (or binary) code lines.
    position : tuple of numpy.ndarray or None
        Of a signed run asked for it: ``(tick samples, signed counts)``, the position after
        every dt tick (:class:`~encspeed_cli.decode.direction.Position`).
    """

    channel: str
    low: float
    high: float
    threshold: float
    hysteresis: float
    edge: str
    count: int = 0
    passed: int = 0
    first: int | None = None
    last: int | None = None
    glitches: int = 0
    edges: np.ndarray | None = None
    fine: np.ndarray | None = None
    head: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    quality: dict = field(default_factory=dict)
    quadrature: dict | None = None
    step_dir: dict | None = None
    gray: dict | None = None
    position: tuple | None = None

    @property
    def edges_per_pulse(self) -> int:
        """Edges (or quadrature events) per encoder slot."""
        return EDGES_PER_PULSE[self.edge]

    @property
    def signed_block(self) -> dict | None:
        """The report of a signed decode (quadrature, step/direction or code lines)."""
        return self.quadrature or self.step_dir or self.gray


class EdgeTally:
    """The bookkeeping every scan shares: edges found (count, first, last) and edges passed on
    (the first :data:`HEAD`, and all of them when kept), turned into :class:`Pulses` at the end.
    """

    def __init__(self, keep: bool = False):
        self.count, self.first, self.last, self.passed_count = 0, None, None, 0
        self.head = np.zeros(0, np.int64)
        self.kept = Spill(np.int64, SPILL_EDGES) if keep else None
        self.kept_fine = Spill(np.float64, SPILL_EDGES) if keep else None

    def found(self, e: np.ndarray) -> None:
        """Edges found, in order (before any repair)."""
        if e.size:
            if self.first is None:
                self.first = int(e[0])
            self.last = int(e[-1])
            self.count += int(e.size)

    def passed(self, e: np.ndarray, fine=None) -> None:
        """Edges passed on to the estimators, in order (and their sub-sample times)."""
        self.passed_count += int(e.size)
        if e.size and self.head.size < HEAD:
            self.head = np.concatenate([self.head, e[: HEAD - self.head.size]])
        if e.size and self.kept is not None:
            self.kept.append(e)
            if fine is not None:
                self.kept_fine.append(fine)

    def pulses(self, channel: str, cond, edge: str, **extra) -> Pulses:
        """The finished record, with the levels of ``cond`` (a Conditioner)."""
        edges = None if self.kept is None else self.kept.array()
        fine = self.kept_fine.array() if self.kept_fine is not None and self.kept_fine.size \
            else None
        return Pulses(channel, cond.low, cond.high, cond.mid, cond.hysteresis, edge,
                      self.count, self.passed_count, self.first, self.last, edges=edges,
                      fine=fine, head=self.head, **extra)


#: Kept edges beyond this many go to a temporary file, read back mapped: a long capture whose
#: edges are kept in case its speed turns out not steady costs no memory when it is steady.
SPILL_EDGES = 1 << 20


class _Scan:
    """The state of one single-channel scan between chunks (see :func:`scan`)."""

    def __init__(self, cond, edge, feed, keep, subsample, quality):
        self.cond, self.edge, self.feed = cond, edge, feed
        self.subsample, self.quality = subsample, quality
        self.tally = EdgeTally(keep)
        self.tail = np.zeros(0, np.asarray(cond.raw[0:1]).dtype)  # for the look-back
        self.tail_start = 0
        self.final = False
        self.fine_held = (np.zeros(0, np.int64), np.zeros(0))

    @contextmanager
    def observed(self):
        """While the scan runs: a Quality that does not repair sees the switches and edges
        on a thread of its own, in order, while this one feeds the edges on (numpy lets go of
        the GIL in most of both); its last chunk is seen, or its error raised, on leaving."""
        if self.quality is None or self.quality.repair:
            yield
            return
        self.observer = _Ordered()
        try:
            yield
        except BaseException:  # the first error stands: the diagnostics' later ones do not
            self.observer.close(quiet=True)
            raise
        self.observer.close()

    def remember(self, offset: int, x: np.ndarray) -> None:
        """Keep the samples the held switch and the sub-sample look-back may need."""
        held = self.cond.comparator.held[0]
        keep_from = min(offset, int(held[0]) if held.size else offset) - SUBSAMPLE_LOOKBACK - 1
        keep_from = max(keep_from, self.tail_start)
        self.tail = np.concatenate([self.tail[keep_from - self.tail_start:], x])
        self.tail_start = keep_from

    def emit(self, index, rising, upto) -> None:
        """Select, diagnose (and repair), tally and pass on the switches that became final."""
        edge = self.edge
        select = slice(None) if edge == "both" else rising if edge == "rising" else ~rising
        e = index[select]
        fine = None
        if self.subsample:
            fine = crossings(self.tail, e - self.tail_start, rising[select],
                             self.cond.to_raw(self.cond.mid), origin=self.tail_start)
        self.tally.found(e)
        q = self.quality
        if q is not None and not q.repair:  # it only looks: on a thread of its own
            self.observer.submit(_observe, q, index, rising, e, self.final)
        elif q is not None:
            q.switches(index, rising)
            out = q.edges(e)
            if self.final:
                out = np.concatenate([out, q.finish()])
            if q.repair:
                e, fine = out, self._fine_of(out, e, fine)
                if q.held is not None and not self.final:
                    upto = min(upto, q.held)  # the edges held back are passed later
        self.tally.passed(e, fine)
        if self.feed is not None:
            self.feed(e, upto, fine)


    def _fine_of(self, out, e, fine):
        """Sub-sample times of the edges a repairing Quality passes on (late, and with
        put-back pulses, which have no crossing: their sample)."""
        if fine is None:
            return None
        held_e = np.concatenate([self.fine_held[0], e])
        held_f = np.concatenate([self.fine_held[1], fine])
        i = np.clip(np.searchsorted(held_e, out), 0, max(held_e.size - 1, 0))
        times = out.astype(np.float64)
        original = held_e.size > 0
        if original:
            hit = held_e[i] == out
            times[hit] = held_f[i[hit]]
        rest = held_e > (out[-1] if out.size else -1)
        self.fine_held = (held_e[rest], held_f[rest])
        return times


def scan(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
         edge: str = "rising", min_pulse_samples: int = 0, feed=None, keep: bool = False,
         chunk: int | None = None, subsample: bool = False, quality=None) -> Pulses:
    """Levels, comparator and edges of one channel, feeding the edges to ``feed``.

    Parameters
    ----------
    channel : Channel
    threshold : float, optional
        Comparator mid point in V; default the mean of the state levels.
    hysteresis : float, optional
        Full hysteresis width in V (see :func:`~encspeed_cli.signal.comparator.channel_comparator`).
    edge : {"rising", "falling", "both"}
    min_pulse_samples : int
        Runs shorter than this many samples are glitches (0: off).
    feed : callable, optional
        What reads the edges as they become final: called as ``feed(edges, upto, fine)`` with
        the edges (int64) of the samples before ``upto`` not passed before, in order, and with
        ``subsample`` their interpolated threshold crossings (float64 samples; else None).
    keep : bool
        Keep every edge in the result's ``edges``.
    chunk : int, optional
        Samples per chunk (default :data:`~encspeed_cli.capture.columns.CHUNK`).
    subsample : bool
        Interpolate each edge's crossing of the threshold between samples.
    quality : Quality, optional
        Sees every switch and the selected edges (:mod:`encspeed_cli.signal.quality`); with its
        ``repair`` the edges passed on include the missed pulses it put back. Its report
        (with ``glitches_rejected``) is the result's ``quality``.

    Returns
    -------
    Pulses
    """
    if edge not in EDGE_MODES:
        raise InputError(f"unknown edge mode {edge!r}: use rising, falling or both")
    cond, samples = _conditioned(channel, threshold, hysteresis, min_pulse_samples, chunk,
                                 subsample)
    state = _Scan(cond, edge, feed, keep, subsample, quality)
    n = 0
    with state.observed():
        for offset, x, at, upto in samples:
            if subsample:
                state.remember(offset, x)
            state.emit(*cond.comparator.feed(x, offset, at, upto))
            n = offset + x.size if at is None else upto
        state.final = True
        state.emit(*cond.comparator.finish(n))
    glitches = cond.comparator.glitches
    report = {"glitches_rejected": glitches, **quality.report(n)} if quality is not None else {}
    return state.tally.pulses(channel.name, cond, edge, glitches=glitches, quality=report)


def _observe(quality, index, rising, edges, final) -> None:
    """What a Quality that does not repair is shown of a chunk (see :meth:`_Scan.emit`)."""
    quality.switches(index, rising)
    quality.edges(edges)
    if final:
        quality.finish()


class _Ordered:
    """One thread running what it is given in order, at most two pieces behind; ``close``
    waits for the last and raises the first error."""

    def __init__(self):
        from concurrent.futures import ThreadPoolExecutor

        self.pool, self.pending = ThreadPoolExecutor(1, "encspeed-quality"), []

    def submit(self, fn, *args) -> None:
        if len(self.pending) >= 2:
            self.pending.pop(0).result()
        self.pending.append(self.pool.submit(fn, *args))

    def close(self, quiet: bool = False) -> None:
        """Wait for what was given (``quiet``: without raising its errors)."""
        try:
            for done in self.pending:
                if quiet:
                    done.exception()
                else:
                    done.result()
        finally:
            self.pool.shutdown(cancel_futures=True)


def _conditioned(channel, threshold, hysteresis, min_pulse_samples, chunk, subsample):
    """The channel's conditioner and what to feed its comparator: ``(offset, samples,
    indices or None, upto)`` per chunk. A lazy trace is read once
    (:mod:`~encspeed_cli.signal.onepass`) unless sub-sample crossings need the samples around every
    edge."""
    got = FirstRead()
    if isinstance(channel.raw, Column) and not subsample:
        got = read_once(channel, threshold, hysteresis, min_pulse_samples, chunk)
    if got.samples is not None:
        return got.conditioner, got.samples
    cond = got.conditioner or channel_comparator(
        channel, threshold, hysteresis, min_pulse_samples, chunk)
    return cond, ((offset, x, None, None) for offset, x in chunks(cond.raw, chunk))


def detect(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
           edge: str = "rising", min_pulse_samples: int = 0, chunk: int | None = None) -> Pulses:
    """:func:`scan` keeping every edge (``result.edges``, int64 samples)."""
    return scan(channel, threshold, hysteresis, edge, min_pulse_samples, keep=True, chunk=chunk)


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


def pulse_likeness(channel: Channel, fs: float = 1.0) -> tuple:
    """How much a channel looks like a pulse train, over blocks spread over the whole of it
    (:func:`~encspeed_cli.signal.probes.look`): a key to rank channels by."""
    from encspeed_cli.signal.probes import look

    return look(channel, fs).score()


def choose_channel(capture: Capture, key: str | int | None = None) -> Channel:
    """The channel named by ``key``, else the only one, else the most pulse-like one over
    blocks spread over the capture (never a constant or nearly constant one).

    Raises
    ------
    InputError
        Several channels and none of them pulse-like.
    """
    from encspeed_cli.signal.probes import best, survey

    if key is not None:
        return capture.channel(key)
    if len(capture.channels) == 1:
        return capture.channels[0]
    looks = survey(capture)
    chosen = best(looks)
    if chosen is None:
        names = ", ".join(c.name for c in looks[:8]) + (
            f" and {len(looks) - 8} more" if len(looks) > 8 else "")
        raise InputError(f"{capture.path}: none of its {len(looks)} channels ({names}) has "
                         "pulses in blocks spread over the capture: give ",
                         Param("channel", "NAME"))
    return capture.channels[chosen]
