"""levels.py: the state levels of a two-level trace."""

import numpy as np
import pytest

from captures import square
from oneshot import state_levels


class TestStateLevels:
    def test_two_levels(self):
        low, high = state_levels(square(low=0.2, high=4.8) + 0.0)
        assert low == pytest.approx(0.2, abs=0.05) and high == pytest.approx(4.8, abs=0.05)

    def test_constant(self):
        assert state_levels(np.full(10, 3.0)) == (3.0, 3.0)
