"""levels.py: the state levels of a two-level trace."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from captures import square
from encspeed_cli.signal import levels as levels_module
from oneshot import state_levels


class TestStateLevels:
    def test_two_levels(self):
        low, high = state_levels(square(low=0.2, high=4.8) + 0.0)
        assert low == pytest.approx(0.2, abs=0.05) and high == pytest.approx(4.8, abs=0.05)

    def test_constant(self):
        assert state_levels(np.full(10, 3.0)) == (3.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 5000), seed=st.integers(0, 10**6), bins=st.integers(1, 1 << 20),
       dtype=st.sampled_from([np.float64, np.float32]), block=st.integers(1, 3000),
       wide=st.booleans())
def test_block_histogram_counts_as_numpy_does(n, seed, bins, dtype, block, wide):
    """levels.histogram: numpy's counts exactly, whatever the blocks, with samples outside
    the range, on bin edges and at both ends."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0, 3, n).astype(dtype)
    lo, hi = (-2.0, 2.5) if not wide else (float(x.min(initial=0)) - 1, float(x.max(initial=0)))
    on_edges = min(n, 20)
    x[:on_edges] = rng.choice(np.linspace(lo, hi, bins + 1), on_edges).astype(dtype)
    want = np.histogram(x, bins=bins, range=(lo, hi))[0]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(levels_module, "HISTOGRAM_BLOCK", block)
        assert np.array_equal(levels_module.histogram(x, bins, (lo, hi)), want)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 3000), seed=st.integers(0, 10**6),
       dtype=st.sampled_from([np.int8, np.uint8, np.int16, np.uint16, ">i2", "<u2"]),
       block=st.integers(1, 1000))
def test_code_counts_are_bincount_from_the_lowest_code(n, seed, dtype, block):
    dtype = np.dtype(dtype)
    info = np.iinfo(dtype)
    x = np.random.default_rng(seed).integers(info.min, info.max, n, endpoint=True).astype(dtype)
    x[: min(n, 2)] = [info.min, info.max][: min(n, 2)]
    want = np.bincount(x.astype(np.int64) - info.min, minlength=1 << (8 * dtype.itemsize))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(levels_module, "CODE_BLOCK", block)
        assert np.array_equal(levels_module.code_counts(x), want)
