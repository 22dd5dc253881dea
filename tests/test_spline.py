"""The track's smoothing spline (banded) against scipy's make_smoothing_spline, which
minimises the same sum and penalty."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.interpolate import make_smoothing_spline

from encspeed_cli.reference.spline import smoothing_slopes


@settings(max_examples=40, deadline=None)
@given(n=st.integers(5, 400), seed=st.integers(0, 2**32 - 1),
       log_lam=st.floats(-14, -2), spread=st.floats(0.0, 0.9))
def test_the_slopes_are_scipys(n, seed, log_lam, spread):
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.uniform(1 - spread, 1 + spread, n)) * 1e-3  # uneven knots, s
    y = np.cumsum(rng.uniform(0.5, 1.5, n)) / 160  # an angle, rev
    lam = 10.0 ** log_lam
    ours = smoothing_slopes(x, y, lam)
    theirs = make_smoothing_spline(x, y, lam=lam).derivative()(x)
    assert ours == pytest.approx(theirs, rel=1e-6, abs=1e-9 * np.abs(theirs).max())


def test_a_straight_line_is_its_own_slope_and_a_large_penalty_its_fit():
    x = np.linspace(0.0, 1.0, 50) ** 1.5
    assert smoothing_slopes(x, 3.0 * x + 1.0, 1e-3) == pytest.approx(np.full(50, 3.0))
    y = x * x
    slope = smoothing_slopes(x, y, 1e9)  # all penalty: the least-squares line
    assert slope == pytest.approx(np.full(50, np.polyfit(x, y, 1)[0]), rel=1e-6)
