"""From a voltage trace to edge sample indices (SPEC section 1).

State levels from a histogram (as MATLAB's ``statelevels``), a comparator with hysteresis,
edge detection, glitch rejection (``--min-pulse``) and decimation. Everything runs on the
raw samples with the thresholds mapped into raw units, so int16 captures are never converted
to float.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.capture import Capture, Channel
from encspeed_cli.errors import InputError

EDGE_MODES = ("rising", "falling", "both")
HISTOGRAM_BINS = 100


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
    edges : numpy.ndarray of int64
        Sample indices of the selected edges, before decimation.
    glitches : int
        Runs shorter than ``--min-pulse`` merged into their neighbours.
    """

    channel: str
    low: float
    high: float
    threshold: float
    hysteresis: float
    edge: str
    edges: np.ndarray
    glitches: int = 0

    @property
    def edges_per_pulse(self) -> int:
        """Edges per encoder slot: 2 with ``--edge both``, else 1."""
        return 2 if self.edge == "both" else 1


def state_levels(raw: np.ndarray, bins: int = HISTOGRAM_BINS) -> tuple[float, float]:
    """Low and high state levels of a two-level trace, in the trace's own units.

    Parameters
    ----------
    raw : numpy.ndarray
        The samples.
    bins : int
        Histogram bins over [min, max].

    Returns
    -------
    (float, float)
        The centres of the most populated bin in the lower and in the upper half of the
        histogram (MATLAB ``statelevels`` with the ``mode`` statistic).
    """
    lo, hi = float(np.min(raw)), float(np.max(raw))
    if not hi > lo:
        return lo, hi
    counts, edges = np.histogram(raw, bins=bins, range=(lo, hi))
    half = bins // 2
    centres = 0.5 * (edges[:-1] + edges[1:])
    return float(centres[np.argmax(counts[:half])]), float(centres[half + np.argmax(counts[half:])])


def noise_sigma(raw: np.ndarray, low: float, high: float) -> float:
    """Standard deviation of the samples within a quarter swing of either level (raw units)."""
    swing = high - low
    if not swing > 0:
        return 0.0
    step = max(1, raw.size // 200_000)
    x = raw[::step].astype(np.float64)
    near_low = x[np.abs(x - low) < 0.25 * swing] - low
    near_high = x[np.abs(x - high) < 0.25 * swing] - high
    resid = np.concatenate([near_low, near_high])
    return float(np.std(resid)) if resid.size else 0.0


def transitions(raw: np.ndarray, lo: float, hi: float, start_high: bool):
    """Every switch of a hysteresis comparator.

    The output goes high at the first sample above ``hi`` after being low, and low at the first
    sample below ``lo`` after being high; it starts in ``start_high``.

    Returns
    -------
    index : numpy.ndarray of int64
        Samples at which the output switches (never sample 0).
    rising : numpy.ndarray of bool
        True where the switch is to high. The switches alternate.
    """
    decided = (raw > hi).view(np.int8) - (raw < lo).view(np.int8)
    change = np.flatnonzero(decided[1:] != decided[:-1]) + 1
    change = change[decided[change] != 0]
    values = decided[change]
    prev = np.empty_like(values)
    if values.size:
        prev[0] = 1 if start_high else -1
        prev[1:] = values[:-1]
    switch = values != prev
    return change[switch].astype(np.int64), values[switch] > 0


def merge_glitches(index: np.ndarray, rising: np.ndarray, min_samples: int):
    """Merge runs shorter than ``min_samples`` into their neighbours.

    Scanning from the start, a run (high or low) that ends less than ``min_samples`` after it
    began is removed together with the switch that ends it, so the states stay alternating.
    The first run (it began before the capture) and the last (it may go on) are kept.

    Returns
    -------
    index, rising, glitches
        The surviving switches and the number of runs removed.
    """
    if min_samples <= 1 or index.size < 2:
        return index, rising, 0
    short = np.flatnonzero(np.diff(index) < min_samples)
    drop = np.zeros(index.size, dtype=bool)
    last = -1
    for i in short.tolist():  # only the short runs, rare in a real capture
        if i > last:
            drop[i] = drop[i + 1] = True
            last = i + 1
    keep = ~drop
    return index[keep], rising[keep], int(drop.sum() // 2)


def detect(channel: Channel, threshold: float | None = None, hysteresis: float | None = None,
           edge: str = "rising", min_pulse_samples: int = 0) -> Pulses:
    """Levels, comparator and edges of one channel.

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

    Returns
    -------
    Pulses
    """
    if edge not in EDGE_MODES:
        raise InputError(f"unknown edge mode {edge!r}: use rising, falling or both")
    raw = channel.raw
    if raw.dtype.kind == "f" and not np.isfinite(raw).all():
        bad = int(np.count_nonzero(~np.isfinite(raw)))
        raise InputError(f"channel {channel.name!r} has {bad} NaN or infinite samples: "
                         f"clean or cut the capture first")
    gain, offset = channel.gain, channel.offset
    if gain < 0:  # compare in volts; int16 data with a negative gain are rare
        raw, gain, offset = channel.volts(), 1.0, 0.0
    low_r, high_r = state_levels(raw)
    low, high = low_r * gain + offset, high_r * gain + offset
    swing = high - low
    if not swing > 0:
        raise InputError(f"channel {channel.name!r} is constant at {low:g} V: no edges "
                         f"(wrong channel? give --channel)")
    mid = 0.5 * (low + high) if threshold is None else float(threshold)
    if hysteresis is None:
        sigma = noise_sigma(raw, low_r, high_r) * gain
        hysteresis = min(0.5 * swing, max(0.1 * swing, 6.0 * sigma))
    if hysteresis < 0:
        raise InputError(f"hysteresis must not be negative, got {hysteresis:g} V")
    to_raw = lambda v: (v - offset) / gain  # noqa: E731
    start_high = bool(raw[0] > to_raw(mid))
    index, rising = transitions(raw, to_raw(mid - hysteresis / 2), to_raw(mid + hysteresis / 2),
                                start_high)
    index, rising, glitches = merge_glitches(index, rising, min_pulse_samples)
    if edge == "rising":
        edges = index[rising]
    elif edge == "falling":
        edges = index[~rising]
    else:
        edges = index
    return Pulses(channel.name, low, high, mid, float(hysteresis), edge, edges, glitches)


def pulse_likeness(channel: Channel) -> tuple[float, int]:
    """How much a channel looks like a pulse train: (fraction of samples near a level, edges)."""
    raw = channel.raw
    if raw.dtype.kind == "f" and not np.isfinite(raw).all():
        return 0.0, 0
    low, high = state_levels(raw)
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
    (score, _), best = max(scored)
    return capture.channels[best]


def decimate(edges: np.ndarray, k: int) -> np.ndarray:
    """Keep edges 0, k, 2k, ... (the paper's emulation of an encoder with pul/k slots)."""
    if k < 1:
        raise InputError(f"k must be a positive integer, got {k}")
    return edges[::k]
