"""State levels of a two-level trace, in its raw units (docs/method.md §1.1).

The low and high levels come from a histogram, as MATLAB's ``statelevels`` (``mode``); the
noise around them sets the default hysteresis. A :class:`LevelsTally` sees the samples once,
chunk by chunk, in the same read as the comparator (:mod:`~encspeed_cli.signal.onepass`): integer
data of up to 16 bits by a histogram of every code; float data by a fine histogram over a
range set by the first chunk, from which the 100-bin histogram over the whole range is
bounded. When those bounds leave the most populated bin in doubt (rare: a late outlier that
stretches the range, see docs/method.md §1.1), the exact histogram needs one more read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.capture.columns import chunks
from encspeed_cli.errors import InputError
from encspeed_cli.base.fastpaths import library_path

HISTOGRAM_BINS = 100
#: Samples for the noise estimate (spread evenly over the capture).
NOISE_SAMPLES = 200_000
#: Bins of the fine histogram of float data (over twice the first chunk's range), at most;
#: a trace of n samples gets n // 4 of them (at least 1024).
FINE_BINS = 1 << 20
#: Samples outside the fine histogram's range kept exactly (outliers; beyond this many
#: only their count is kept).
OUTLIERS = 1 << 16


@dataclass
class Levels:
    """State levels and noise of a trace, in the trace's raw units."""

    low: float
    high: float
    sigma: float


#: The largest magnitude a float sample may have (raw units): far beyond any ADC code or
#: voltage, and small enough that spans, squares and histograms of them stay finite.
RAW_LIMIT = 1e150


def _wide(x: np.ndarray) -> np.ndarray:
    """Half floats as single ones (exactly): their own arithmetic overflows at 65504, as a
    histogram's or a variance's of a +-65504 trace would."""
    return x.astype(np.float32) if x.dtype == np.float16 else x


#: Samples per block of :func:`code_counts`: its temporaries stay in the cache.
CODE_BLOCK = 1 << 18


def code_counts(x: np.ndarray) -> np.ndarray:
    """How many samples of the 8- or 16-bit integer codes ``x`` hold each code, from the
    lowest code of the dtype up (``np.bincount(x - min)``): counted on the codes' unsigned
    bits, a block at a time, without a widened copy of the trace."""
    bits = 8 * x.dtype.itemsize
    unsigned = x.view(x.dtype.str.replace("i", "u"))  # the same bytes, in their byte order
    counts = np.zeros(1 << bits, np.intp)
    for i in range(0, x.size, CODE_BLOCK):
        counts += np.bincount(unsigned[i:i + CODE_BLOCK], minlength=1 << bits)
    if x.dtype.kind == "i":  # two's complement: the negative codes are the upper half
        counts = np.concatenate([counts[1 << (bits - 1):], counts[:1 << (bits - 1)]])
    return counts


#: Samples per block of :func:`histogram` (numpy's own takes 65536).
HISTOGRAM_BLOCK = 1 << 20


def histogram(x: np.ndarray, bins: int, range_: tuple) -> np.ndarray:
    """``np.histogram(x, bins, range_)[0]``, the same counts, in blocks of
    :data:`HISTOGRAM_BLOCK` samples: numpy adds a ``bins``-long count per 65536 samples,
    which for the 2**20 fine bins of a float trace costs far more than the samples do.
    Each sample is put in its bin as numpy's ``histogram`` puts it: its edges from the
    public ``np.histogram_bin_edges``, the same index arithmetic and the same corrections at
    an edge, on the samples converted to the edges' float type (so no integer difference can
    wrap). ``np.histogram`` itself with ``ENCSPEED_LIBRARY_PATHS``
    (:mod:`~encspeed_cli.base.fastpaths`)."""
    if library_path("histogram"):
        return np.histogram(x, bins=bins, range=range_)[0]
    edges = np.histogram_bin_edges(x[:0], bins=bins, range=range_)  # checks the range too
    first, last = range_  # as numpy takes them (the tally's are Python floats)
    if first == last:  # as numpy widens an empty range
        first, last = first - 0.5, last + 0.5
    n = int(bins)
    counts = np.zeros(n, np.intp)
    for i in range(0, len(x), HISTOGRAM_BLOCK):
        a = x[i:i + HISTOGRAM_BLOCK]
        keep = (a >= first) & (a <= last)
        if not keep.all():
            a = a[keep]
        a = a.astype(edges.dtype, copy=False)
        at = (((a - first) / (last - first)) * n).astype(np.intp)
        at[at == n] -= 1
        at[a < edges[at]] -= 1
        at[(a >= edges[at + 1]) & (at != n - 1)] += 1
        counts += np.bincount(at, minlength=n)
    return counts


def exact_counts(raw, chunk: int | None, bins: int, range_: tuple) -> np.ndarray:
    """``np.histogram(raw, bins, range_)[0]`` (as float64), reading ``raw`` chunk by chunk."""
    counts = np.zeros(bins)
    for _, x in chunks(raw, chunk):
        counts += np.histogram(_wide(x), bins=bins, range=range_)[0]
    return counts


class LevelsTally:
    """The levels of a trace seen chunk by chunk, in order (see the module).

    Parameters
    ----------
    dtype : numpy dtype
        Of the samples.
    n : int
        Samples in the trace (sets the noise subsample's stride).
    bins : int
    name : str
        For the error on NaN or infinite samples.
    fine : bool
        Keep the fine histogram of float data (else :meth:`result` reads the trace again for
        the exact one: cheaper for a trace in memory).
    """

    def __init__(self, dtype, n: int, bins: int = HISTOGRAM_BINS, name: str = "trace",
                 fine: bool = True):
        dtype = np.dtype(dtype)
        self.dtype, self.bins, self.name, self.keep_fine = dtype, bins, name, fine
        self.outliers = []
        self.step = max(1, n // NOISE_SAMPLES)
        self.fine_bins = int(min(FINE_BINS, max(1024, n // 4)))
        self.integer = dtype.kind in "iu" and dtype.itemsize <= 2
        self.sub, self.codes, self.fine = [], None, None
        self.lo, self.hi = np.inf, -np.inf
        self.under = self.over = 0

    def add(self, offset: int, x: np.ndarray) -> None:
        """Samples ``offset .. offset + x.size`` (raw units)."""
        x = _wide(x)
        self.sub.append(x[(-offset) % self.step::self.step].copy())  # not a view of the chunk
        if self.integer:
            c = code_counts(x)
            self.codes = c if self.codes is None else self.codes + c
            return
        if not x.size:
            return
        lo, hi = float(x.min()), float(x.max())
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise InputError(f"channel {self.name!r} has NaN or infinite samples: clean or cut "
                             f"the capture first")
        if not np.isfinite(hi - lo) or max(-lo, hi) > RAW_LIMIT:
            raise InputError(f"channel {self.name!r} has samples from {lo:.3g} to {hi:.3g}: "
                             f"beyond any trace of volts or codes (at most {RAW_LIMIT:g})")
        self.lo, self.hi = min(self.lo, lo), max(self.hi, hi)
        if not self.keep_fine:
            return
        if self.fine is None:
            span = hi - lo
            self.fine_range = (lo - 0.5 * span, hi + 0.5 * span)
            self.fine = np.zeros(self.fine_bins, np.int64)
        flo, fhi = self.fine_range
        if not fhi > flo:
            self.under += x.size  # a constant first chunk: no fine range
            return
        self.fine += histogram(x, self.fine_bins, self.fine_range)
        if lo < flo or hi > fhi:
            out = x[(x < flo) | (x > fhi)]
            if self.outliers is not None and self.under + self.over + out.size <= OUTLIERS:
                self.outliers.append(out.astype(np.float64))
            else:
                self.outliers = None
            below = int(np.count_nonzero(out < flo))
            self.under, self.over = self.under + below, self.over + int(out.size) - below

    def counts(self):
        """The exact ``bins``-bin histogram over [min, max] when the samples decide it (or
        ``"undecided"`` for float data whose fine histogram leaves a mode in doubt), None for
        a constant trace."""
        if not hasattr(self, "_counts"):
            self._counts = self._count()
        return self._counts

    def _count(self):
        if self.integer:
            present = np.flatnonzero(self.codes)
            values = (present + np.iinfo(self.dtype).min).astype(np.float64)
            self.lo, self.hi = float(values[0]), float(values[-1])
            if not self.hi > self.lo:
                return None
            return np.histogram(values, bins=self.bins, range=(self.lo, self.hi),
                                weights=self.codes[present])[0]
        if not self.hi > self.lo:
            return None
        return self._bounded_modes() if self.keep_fine else "undecided"

    def _bounded_modes(self):
        """Bounds on each final bin's count from the fine histogram; a histogram whose two
        half maxima sit where the true counts put them if the bounds decide both, else
        ``"undecided"``."""
        bins, e = self.bins, np.linspace(self.lo, self.hi, self.bins + 1)
        flo, fhi = self.fine_range
        if not fhi > flo:
            return "undecided"
        g = np.linspace(flo, fhi, self.fine_bins + 1)
        first = np.clip(np.searchsorted(e, g[:-1], "right") - 1, 0, bins - 1)
        last = np.clip(np.searchsorted(e, g[1:], "left") - 1, 0, bins - 1)
        last[-1] = min(bins - 1, max(0, int(np.searchsorted(e, g[-1], "right")) - 1))
        sure = first == last
        lower = np.bincount(first[sure], weights=self.fine[sure], minlength=bins)
        spread = np.zeros(bins + 1)
        np.add.at(spread, first[~sure], self.fine[~sure])
        np.add.at(spread, last[~sure] + 1, -self.fine[~sure])
        if self.outliers is not None:  # the outliers exactly
            if self.outliers:
                exact = np.histogram(np.concatenate(self.outliers), bins=bins,
                                     range=(self.lo, self.hi))[0]
                lower = lower + exact
        elif self.under:
            spread[0] += self.under
            spread[max(0, min(bins, int(np.searchsorted(e, flo, "left"))))] -= self.under
        if self.over and self.outliers is None:
            spread[max(0, min(bins - 1, int(np.searchsorted(e, fhi, "right")) - 1))] += self.over
            spread[bins] -= self.over
        upper = lower + np.cumsum(spread)[:bins]
        half = bins // 2
        for part in (slice(0, half), slice(half, bins)):
            lo_b, up_b = lower[part], upper[part]
            best = int(np.argmax(lo_b))
            others = np.arange(lo_b.size) != best
            before = np.arange(lo_b.size) < best
            beaten = np.where(before, up_b < lo_b[best], up_b <= lo_b[best])
            if not beaten[others].all():
                return "undecided"
        return lower  # its two half maxima are the true ones

    def result(self, raw=None, chunk: int | None = None) -> Levels:
        """The levels; for an undecided float histogram, ``raw`` is read once more (exact
        counts over [min, max])."""
        counts = self.counts()
        if isinstance(counts, str):
            edges = np.linspace(self.lo, self.hi, self.bins + 1)
            if not (edges[1:] > edges[:-1]).all():  # fewer values in [lo, hi] than bins
                return Levels(self.lo, self.hi, 0.0)  # (a span of denormals): as a constant
            counts = exact_counts(raw, chunk, self.bins, (self.lo, self.hi))
        lo, hi = self.lo, self.hi
        if counts is None:
            return Levels(lo, hi, 0.0)
        edges = np.linspace(lo, hi, self.bins + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
        half = self.bins // 2
        low = float(centres[np.argmax(counts[:half])])
        high = float(centres[half + np.argmax(counts[half:])])
        x = np.concatenate(self.sub).astype(np.float64)
        swing = high - low
        resid = np.concatenate([x[np.abs(x - low) < 0.25 * swing] - low,
                                x[np.abs(x - high) < 0.25 * swing] - high])
        return Levels(low, high, float(np.std(resid)) if resid.size else 0.0)

    @property
    def decided(self) -> bool:
        """Whether :meth:`result` needs no further read."""
        return not isinstance(self.counts(), str)


def measure_levels(raw, bins: int = HISTOGRAM_BINS, chunk: int | None = None,
                   name: str = "trace") -> Levels:
    """Low and high state levels and the noise around them (one read of ``raw``, two for
    float data whose fine histogram leaves a mode in doubt).

    Float samples are checked finite in the same read (``name`` is for the error).

    Returns
    -------
    Levels
        ``low``/``high``: the centres of the most populated bin in the lower and upper half
        of a ``bins``-bin histogram over [min, max] (MATLAB ``statelevels``, ``mode``);
        ``sigma``: the standard deviation of the samples within a quarter swing of either
        level, over ``NOISE_SAMPLES`` samples spread evenly. A trace whose levels are known
        by definition (``raw.known_levels``: a logic probe's 0 and 1) is not read: those
        levels, noise 0.
    """
    known = getattr(raw, "known_levels", None)
    if known is not None:
        return Levels(float(known[0]), float(known[1]), 0.0)
    tally = LevelsTally(raw.dtype, len(raw), bins, name, fine=not isinstance(raw, np.ndarray))
    for offset, x in chunks(raw, chunk):
        tally.add(offset, x)
    return tally.result(raw, chunk)
