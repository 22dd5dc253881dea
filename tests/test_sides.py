"""sides.changes: the blocked side scan gives, for every dtype, band and block boundary, the
samples and sides of the plain whole-array comparisons ``x > hi`` and ``x < lo`` it
replaced (the integer-code bounds included)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from encspeed_cli.signal import sides

DTYPES = ["int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "float16",
          "float32", "float64", "bool"]


def plain(x, lo, hi, last, first, inside):
    """The whole-array expressions the comparator and the band record used before."""
    side = (x > hi).view(np.int8) - (x < lo).view(np.int8)
    change = np.empty(x.size, bool)
    if x.size:
        change[0] = first if last is None else side[0] != last
        np.not_equal(side[1:], side[:-1], out=change[1:])
    if inside:
        change |= side == 0
    at = np.flatnonzero(change)
    return at, side[at], (int(side[-1]) if x.size else last)


def bound(draw, dtype, values):
    """A bound near the samples, on a code, half way, just beside one, outside the type's
    range, or not finite."""
    kind = draw(st.sampled_from(["near", "code", "half", "beside", "far", "odd"]))
    v = float(draw(st.sampled_from(list(values)))) if values.size else 0.0
    if kind == "code":
        return v
    if kind == "half":
        return v + 0.5
    if kind == "beside":
        return float(np.nextafter(v, draw(st.sampled_from([-np.inf, np.inf]))))
    if kind == "far":
        return draw(st.sampled_from([-1e12, 1e12, -2.0**31 - 1, 2.0**32]))
    if kind == "odd":
        return draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    return v + draw(st.floats(-3, 3))


@st.composite
def case(draw):
    dtype = np.dtype(draw(st.sampled_from(DTYPES)))
    n = draw(st.integers(0, 300))
    if dtype.kind == "b":
        x = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)), bool)
    elif dtype.kind in "iu":
        info = np.iinfo(dtype)
        lo = draw(st.sampled_from([info.min, max(info.min, -5)]))
        hi = draw(st.sampled_from([info.max, min(info.max, 5)]))
        x = np.array(draw(st.lists(st.integers(lo, hi), min_size=n, max_size=n)), dtype)
    else:
        x = np.array(draw(st.lists(st.floats(-6, 6, width=16), min_size=n, max_size=n)),
                     dtype)
    lo, hi = bound(draw, dtype, x), bound(draw, dtype, x)
    scalar = draw(st.sampled_from([float, np.float64, np.float32]))
    last = draw(st.sampled_from([None, -1, 0, 1]))
    return x, scalar(lo), scalar(hi), last, draw(st.booleans()), draw(st.booleans())


@pytest.mark.filterwarnings("ignore:overflow encountered in cast")  # half floats, 1e12 bounds
@settings(max_examples=400, deadline=None)
@given(c=case(), block=st.sampled_from([1, 2, 7, 64, sides.BLOCK]))
def test_blocked_scan_equals_the_whole_array_comparisons(c, block):
    x, lo, hi, last, first, inside = c
    saved = sides.BLOCK
    sides.BLOCK = block
    try:
        got = sides.changes(x, lo, hi, last, first, inside)
    finally:
        sides.BLOCK = saved
    want = plain(x, lo, hi, last, first, inside)
    assert got[0].dtype == np.int64 and got[1].dtype == np.int8
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    assert got[2] == want[2]


@pytest.mark.parametrize("dtype", ["int16", "uint16", "int32"])
def test_codes_are_compared_as_codes(dtype):
    """The integer path is taken (no float conversion of the samples) and agrees at every
    code around fractional and whole bounds."""
    x = np.arange(-40 if dtype != "uint16" else 0, 40, dtype=dtype)
    for lo, hi in [(3.5, 9.25), (3.0, 9.0), (-0.5, 0.5), (2.9999999, 3.0000001)]:
        b = sides._Bound(hi, x.dtype, True)
        assert b.code is not None and b.fill is None
        np.testing.assert_array_equal(sides.changes(x, lo, hi, None)[0],
                                      plain(x, lo, hi, None, False, False)[0])


def test_a_long_double_bound_is_compared_as_it_is():
    """floor and ceil of a long double go through float64: such a bound (a Channel built by
    hand with a long double gain) is compared as numpy compares it."""
    x = np.array([999, 1000, 1001], np.int16)
    hi = np.longdouble(1000) - np.longdouble(2) ** -50
    assert sides._Bound(hi, x.dtype, True).code is None
    for lo in (np.longdouble(999.5), hi):
        np.testing.assert_array_equal(sides.changes(x, lo, hi, None, True, True)[1],
                                      plain(x, lo, hi, None, True, True)[1])
