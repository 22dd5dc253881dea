"""State levels of a two-level trace, in its raw units (docs/method.md §1.1).

The low and high levels come from a histogram, as MATLAB's ``statelevels`` (``mode``); the
noise around them sets the default hysteresis. One pass over the samples for integer data of
up to 16 bits (a histogram of every code), two for float data (range, then histogram).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.capture import chunks
from encspeed_cli.errors import InputError

HISTOGRAM_BINS = 100
#: Samples for the noise estimate (spread evenly over the capture).
NOISE_SAMPLES = 200_000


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
