"""The hysteresis comparator, glitch merge and sub-sample threshold crossings
(docs/method.md §1.2, §1.4, §1.6).

A :class:`Comparator` is fed chunks of raw samples in order and returns the switches that
became final, merging glitches; :func:`channel_comparator` sets one up from a channel's state
levels; :func:`crossings` interpolates where the trace crossed the threshold.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from encspeed_cli.capture.columns import Window
from encspeed_cli.capture.records import Channel
from encspeed_cli.errors import InputError, Param
from encspeed_cli.signal.levels import Levels, measure_levels
from encspeed_cli.signal.sides import changes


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

    def feed(self, x: np.ndarray, offset: int, at: np.ndarray | None = None,
             upto: int | None = None):
        """Switches that became final, and ``upto``: every final switch before it is out.

        ``x`` holds samples ``offset ..``; or, with ``at``, the samples at those indices out
        of samples ``offset .. upto`` (a band record, :mod:`~encspeed_cli.signal.onepass`: every
        sample left out repeats the decision of the one kept before it).

        Returns
        -------
        index : numpy.ndarray of int64
        rising : numpy.ndarray of bool
        upto : int
        """
        change, values, self.last_decided = changes(x, self.lo, self.hi, self.last_decided)
        decided = values != 0
        change, values = change[decided], values[decided]
        prev = np.empty_like(values)
        if values.size:
            prev[0] = self.state
            prev[1:] = values[:-1]
            self.state = int(values[-1])
        switch = values != prev
        if at is None:
            index, upto = change[switch].astype(np.int64) + offset, offset + x.size
        else:
            index = np.asarray(at[change[switch]], np.int64)
        return self._merge(index, values[switch] > 0, upto, final=False)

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


class Aligned:
    """Several channels' comparators fed the same chunks, passing on only the switches before
    the earliest one a comparator still holds (a glitch merge waits for the run after a
    switch), so that the channels' switches come out in time order across them: a decoder
    (quadrature, step/direction) never sees a later switch of one channel before an earlier
    one of another. Without glitch merging nothing is held and every switch goes at once.
    """

    def __init__(self, comparators: list):
        self.comparators = comparators
        self.waiting = [(np.zeros(0, np.int64), np.zeros(0, bool)) for _ in comparators]

    def feed(self, pieces: list, offset: int) -> tuple[list, int]:
        """``pieces``: each channel's chunk of raw samples (the same samples). Returns the
        ``(index, rising)`` of each channel's switches that can go, and ``upto``: every
        switch before it has gone."""
        fed = [c.feed(x, offset)[:2] for c, x in zip(self.comparators, pieces)]
        held = [int(c.held[0][0]) for c in self.comparators if c.held[0].size]
        horizon = min(held) if held else None
        return self._release(fed, horizon), offset + len(pieces[0]) if horizon is None \
            else horizon

    def finish(self, n: int) -> list:
        """Every switch still waiting or held, at the end of the capture (``n`` samples)."""
        return self._release([c.finish(n)[:2] for c in self.comparators], None)

    def _release(self, fed: list, horizon) -> list:
        out = []
        for i, (idx, up) in enumerate(fed):
            idx = np.concatenate([self.waiting[i][0], idx])
            up = np.concatenate([self.waiting[i][1], up])
            go = slice(None) if horizon is None else idx < horizon
            out.append((idx[go], up[go]))
            self.waiting[i] = (idx[~go], up[~go]) if horizon is not None else \
                (np.zeros(0, np.int64), np.zeros(0, bool))
        return out


def transitions(raw: np.ndarray, lo: float, hi: float, start_high: bool):
    """Every switch of a hysteresis comparator over a whole trace: (index, rising)."""
    index, rising, _ = Comparator(lo, hi, start_high).feed(np.asarray(raw), 0)
    return index, rising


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


#: Levels closer than this many noise sigmas are noise, not pulses; so are levels of ADC codes
#: (16 bits or more) this few codes apart (logic data, 8-bit 0/1 levels, are pulses).
NOISE_SWINGS = 8
ADC_NOISE_CODES = 3


@dataclass(frozen=True)
class Conditioner:
    """A channel made ready for its comparator: the samples, the comparator, the levels.

    Attributes
    ----------
    raw : numpy.ndarray or Column
        The samples compared (raw units; volts when the gain is negative).
    comparator : Comparator
    low, high : float
        State levels, V.
    mid : float
        Comparator mid point, V.
    hysteresis : float
        Full hysteresis width, V.
    to_raw : callable
        Volts to the units of ``raw``.
    """

    raw: object
    comparator: Comparator
    low: float
    high: float
    mid: float
    hysteresis: float
    to_raw: Callable


#: The largest state level, V, a trace may have (a megavolt: far beyond any encoder output).
VOLT_LIMIT = 1e6


def _volts(name: str, levels, gain: float, offset: float) -> tuple[float, float]:
    """The low and high state levels in volts, refused beyond :data:`VOLT_LIMIT`."""
    low, high = levels.low * gain + offset, levels.high * gain + offset
    if max(abs(low), abs(high)) > VOLT_LIMIT:
        raise InputError(f"channel {name!r} has levels {low:.3g} V and {high:.3g} V, beyond "
                         f"{VOLT_LIMIT:g} V: not a voltage trace (is its scale right?)")
    return low, high


def _refuse_still(name: str, raw, gain: float, offset: float, allowed: bool) -> None:
    """Unless ``allowed``, refuse a trace (or the whole trace a window is of) that lists its
    switches (a logic probe, its levels known by definition) and has none at all."""
    if allowed:
        return
    whole = raw.raw if isinstance(raw, Window) else raw
    listed = getattr(whole, "switches", None)
    got = listed() if listed is not None else None
    if got is not None and not got[0].size:
        raise InputError(f"channel {name!r} is constant at {got[2] * gain + offset:g} V over "
                         "the whole capture: no edges (wrong channel? give ",
                         Param("channel", "NAME"), ")")


def _refuse_flat(name: str, raw, low: float, swing: float, noise: float, gain: float,
                 threshold: float | None) -> None:
    """Refuse a channel whose levels (``low`` V, ``swing`` V apart, ``noise`` V rms) show no
    pulses: constant, or (unless a ``threshold`` is given) two levels within the noise or
    within a few ADC codes of ``raw``."""
    if not swing > 0:
        raise InputError(f"channel {name!r} is constant at {low:g} V: no edges "
                         "(wrong channel? give ", Param("channel", "NAME"), ")")
    codes = np.dtype(raw.dtype).kind in "iu" and np.dtype(raw.dtype).itemsize >= 2
    if threshold is None and (swing < NOISE_SWINGS * noise or
                              (codes and swing <= ADC_NOISE_CODES * abs(gain))):
        raise InputError(f"channel {name!r} has no pulses: its two levels are "
                         f"{swing:.3g} V apart, within its noise ({noise:.3g} V rms); a shaft "
                         "at rest, or the wrong channel (give ", Param("channel", "NAME"), " or ",
                         Param("threshold", "V"), ")")


def channel_comparator(channel: Channel, threshold: float | None = None,
                       hysteresis: float | None = None, min_pulse_samples: int = 0,
                       chunk: int | None = None, allow_constant: bool = False,
                       levels: Levels | None = None) -> Conditioner:
    """Measure a channel's levels and set a :class:`Comparator` from them.

    Parameters
    ----------
    channel : Channel
    threshold : float, optional
        Comparator mid point, V; default the mean of the state levels.
    hysteresis : float, optional
        Full width, V; default 10 % of the swing, or 6 noise sigmas if more (at most half).
    min_pulse_samples : int
        Runs shorter than this are glitches (0: off).
    chunk : int, optional
        Samples per chunk of the levels pass.
    allow_constant : bool
        Accept a constant channel (a quadrature line at rest).
    levels : Levels, optional
        The channel's levels in raw units when already measured (else they are, here).
    """
    raw, gain, offset = channel.raw, channel.gain, channel.offset
    if gain < 0:  # compare in volts; int16 data with a negative gain are rare
        raw, gain, offset = channel.volts(), 1.0, 0.0
    levels = levels or measure_levels(raw, chunk=chunk, name=channel.name)
    low, high = _volts(channel.name, levels, gain, offset)
    _refuse_still(channel.name, raw, gain, offset, allow_constant)
    swing = high - low
    if not allow_constant:
        _refuse_flat(channel.name, raw, low, swing, levels.sigma * abs(gain), gain, threshold)
    constant = not swing > 0
    if constant and isinstance(raw, Window):  # a window of a line that moves elsewhere
        whole = measure_levels(raw.raw, chunk=chunk, name=channel.name)
        if whole.high > whole.low:
            low, high = whole.low * gain + offset, whole.high * gain + offset
            swing, constant = high - low, False
    if constant:  # never switches: thresholds on either side of the constant
        swing = 1.0
    mid = 0.5 * (low + high) if threshold is None else float(threshold)
    if constant and threshold is None:  # a line held high or low all along: above 0 is high
        mid = low - 0.5 if low > 0 else low + 0.5
    if hysteresis is None:
        hysteresis = min(0.5 * swing, max(0.1 * swing, 6.0 * levels.sigma * gain))
    if hysteresis < 0:
        raise InputError(f"hysteresis must not be negative, got {hysteresis:g} V")
    to_raw = lambda v: (v - offset) / gain  # noqa: E731
    start = np.asarray(raw[0:1])[0]
    comparator = Comparator(to_raw(mid - hysteresis / 2), to_raw(mid + hysteresis / 2),
                            bool(start > to_raw(mid)), min_pulse_samples)
    return Conditioner(raw, comparator, low, high, mid, float(hysteresis), to_raw)
