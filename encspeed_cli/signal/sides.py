"""Which side of a band ``[lo, hi]`` each sample lies on, and where that changes
(docs/method.md §1.2): the one pass over the samples that the comparator
(:class:`~encspeed_cli.signal.comparator.Comparator`) and the band record
(:class:`~encspeed_cli.signal.onepass.BandRecord`) make.

A sample's side is +1 above ``hi`` (``x > hi``), -1 below ``lo`` (``x < lo``) and 0 between.
The samples are taken :data:`BLOCK` at a time into buffers made once, so that no temporary
as long as the trace is made (each would fault its pages in afresh, several µs a page on a
virtual machine, and stream through memory instead of the cache). Integer codes of up to
32 bits are compared with integer bounds of their own type, ``x >= floor(hi) + 1`` and
``x <= ceil(lo) - 1``: the same answers as comparing their exact values with ``hi`` and
``lo`` (which numpy does in floating point, where these codes are exact), without
converting every sample. Every other type is compared as ``x > hi`` and ``x < lo``.
"""

from __future__ import annotations

import math

import numpy as np

#: Samples per block: the block and its four one-byte buffers stay in a core's cache.
BLOCK = 1 << 16


class _Bound:
    """``x > t`` (``above``) or ``x < t`` (below) for samples of one dtype, into ``out``."""

    def __init__(self, t, dtype: np.dtype, above: bool):
        self.t, self.above, self.fill, self.code = t, above, None, None
        exact = (int, float, np.integer, np.float16, np.float32)  # floor and ceil exact
        finite = isinstance(t, exact) and math.isfinite(t)
        if dtype.kind in "iu" and dtype.itemsize <= 4 and finite:
            info = np.iinfo(dtype)
            k = math.floor(t) + 1 if above else math.ceil(t) - 1  # x >= k, x <= k
            if (above and k > info.max) or (not above and k < info.min):
                self.fill = False
            elif (above and k <= info.min) or (not above and k >= info.max):
                self.fill = True
            else:
                self.code = dtype.type(k)

    def __call__(self, x: np.ndarray, out: np.ndarray) -> np.ndarray:
        if self.fill is not None:
            out.fill(self.fill)
        elif self.code is not None:
            (np.greater_equal if self.above else np.less_equal)(x, self.code, out=out)
        else:
            (np.greater if self.above else np.less)(x, self.t, out=out)
        return out


def changes(x: np.ndarray, lo, hi, last=None, first: bool = False, inside: bool = False):
    """The samples of ``x`` whose side differs from the sample's before, and their sides.

    Parameters
    ----------
    x : numpy.ndarray
        Samples, raw units, one dimension.
    lo, hi : float
        The band, raw units.
    last : int, optional
        The side of the sample before ``x[0]`` (the previous chunk's last); None: there is
        none, and ``x[0]`` counts as a change if ``first``.
    first : bool
        See ``last``.
    inside : bool
        Also every sample inside the band (side 0).

    Returns
    -------
    index : numpy.ndarray of int64
        Into ``x``, increasing.
    side : numpy.ndarray of int8
        The side of each of those samples.
    last : int or None
        The side of ``x[-1]`` (``last`` as given when ``x`` is empty).
    """
    x = np.asarray(x)
    above, below = _Bound(hi, x.dtype, True), _Bound(lo, x.dtype, False)
    size = min(BLOCK, x.size)
    up, down = np.empty(size, bool), np.empty(size, bool)
    side, change = np.empty(size, np.int8), np.empty(size, bool)
    index, sides = [], []
    for start in range(0, x.size, BLOCK):
        block = x[start:start + BLOCK]
        n = block.size
        s, c = side[:n], change[:n]
        np.subtract(above(block, up[:n]).view(np.int8), below(block, down[:n]).view(np.int8),
                    out=s)
        np.not_equal(s[1:], s[:-1], out=c[1:])
        c[0] = first if last is None else s[0] != last
        if inside:
            c |= s == 0
        at = np.flatnonzero(c)
        index.append(at + start)
        sides.append(s[at])
        last = int(s[-1])
    if not index:
        return np.zeros(0, np.int64), np.zeros(0, np.int8), last
    return np.concatenate(index).astype(np.int64, copy=False), np.concatenate(sides), last
