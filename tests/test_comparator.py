"""comparator.py through the scan: the hysteresis comparator, its defaults, edges of every
kind, int16 in raw units, refusals, and the glitch merge."""

import numpy as np
import pytest

from captures import square
from encspeed_cli.capture.records import Channel
from encspeed_cli.signal.comparator import transitions
from encspeed_cli.errors import InputError
from encspeed_cli.signal.pulses import detect
from oneshot import merge_glitches


class TestComparator:
    def test_rising_edges_of_a_square_wave(self):
        p = detect(Channel("x", square()))
        # high for i with (i + 10) % 100 < 50: rises at i = 90, 190, ...
        assert p.edges.tolist() == list(range(90, 2000, 100))

    def test_sample_zero_is_never_an_edge(self):
        x = square(shift=0)  # high from sample 0
        assert 0 not in detect(Channel("x", x)).edges.tolist()
        low_start = 5.0 - x
        assert detect(Channel("x", low_start)).edges[0] == 50

    def test_hysteresis_rejects_chatter(self):
        rng = np.random.default_rng(0)
        x = square(n=20000, period=1000) + rng.normal(0, 0.3, 20000)
        x[np.abs(np.diff(np.r_[x[0], square(n=20000, period=1000)])) > 0] = 2.5
        p = detect(Channel("x", x), hysteresis=2.5)
        assert p.edges.size == 20
        naive = transitions(x, 2.5, 2.5, x[0] > 2.5)[0]
        assert naive.size > 40  # without hysteresis the noise doubles edges

    def test_default_hysteresis_widens_with_noise(self):
        rng = np.random.default_rng(1)
        clean = detect(Channel("x", square()))
        noisy = detect(Channel("x", square() + rng.normal(0, 0.15, 2000)))
        assert clean.hysteresis == pytest.approx(0.495)  # 10 % of 4.975 - 0.025 (bin centres)
        assert noisy.hysteresis > 0.8 and noisy.edges.size == clean.edges.size

    def test_falling_and_both(self):
        x = square()
        falling = detect(Channel("x", x), edge="falling").edges
        both = detect(Channel("x", x), edge="both")
        assert falling.tolist() == list(range(40, 2000, 100))
        assert both.edges.tolist() == sorted(falling.tolist() + list(range(90, 2000, 100)))
        assert both.edges_per_pulse == 2

    def test_int16_with_scale_equals_volts(self):
        v = square() + np.random.default_rng(2).normal(0, 0.05, 2000)
        scale = 20 / 4096
        codes = np.round(v / scale).astype(np.int16)
        a = detect(Channel("x", codes, gain=scale))
        b = detect(Channel("x", codes * scale))
        assert a.edges.tolist() == b.edges.tolist()
        assert a.threshold == pytest.approx(b.threshold)

    def test_explicit_threshold(self):
        x = np.r_[np.zeros(10), np.linspace(0, 5, 11), np.full(10, 5.0)]
        assert detect(Channel("x", x), threshold=1.0, hysteresis=0.0).edges.tolist() == [13]
        assert detect(Channel("x", x), threshold=4.0, hysteresis=0.0).edges.tolist() == [19]

    def test_nan_refused(self):
        x = square()
        x[7] = np.nan
        with pytest.raises(InputError, match="NaN"):
            detect(Channel("x", x))

    def test_constant_refused(self):
        with pytest.raises(InputError, match="constant"):
            detect(Channel("x", np.zeros(100)))


class TestGlitches:
    def test_merge_short_runs(self):
        index = np.array([100, 103, 200, 300, 301, 302, 305, 400])
        rising = np.array([True, False, True, False, True, False, True, False])
        # runs: [100,103) short high glitch, [300,301) and [301,302) and [302,305) short
        # greedy from the start: (100, 103), (300, 301), (302, 305) go; the chatter between
        # two high runs leaves one high run from 200 to 400
        got, up, glitches = merge_glitches(index, rising, 10)
        assert got.tolist() == [200, 400]
        assert up.tolist() == [True, False]
        assert glitches == 3

    def test_off_and_long_runs_untouched(self):
        index = np.array([10, 50, 90])
        rising = np.array([True, False, True])
        assert merge_glitches(index, rising, 0)[0].tolist() == [10, 50, 90]
        assert merge_glitches(index, rising, 40)[0].tolist() == [10, 50, 90]
        assert merge_glitches(index, rising, 41)[0].tolist() == [90]

    def test_spike_in_low_run_removed_by_min_pulse(self):
        x = square(n=3000)
        x[60] = 5.0  # one-sample spike in a low run (low where (i + 10) % 100 >= 50)
        assert detect(Channel("x", x)).edges.size == 31
        p = detect(Channel("x", x), min_pulse_samples=5)
        assert p.edges.size == 30 and p.glitches == 1
