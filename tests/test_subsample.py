"""Sub-sample edge times: exact on ramps, chunk-independent, used by period and mt only."""

import os

import numpy as np
import pytest

from encspeed_cli.signal import pulses
from encspeed_cli.sim import simulate
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import crossings
from oneshot import detect_fine

SIGROK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "sigrok")


def test_crossing_of_a_linear_ramp_is_exact():
    # ramps from 0 to 5 V over 4 samples, crossing 2.5 V at 10.3, 60.3 ...
    t = np.arange(200.0)
    x = np.clip((np.mod(t - 8.3, 50.0)) * 1.25, 0, 5) * (np.mod(t - 8.3, 50.0) < 25)
    p, fine = detect_fine(Channel("x", x), threshold=2.5, hysteresis=1.0)
    np.testing.assert_allclose(fine, np.arange(p.edges.size) * 50 + 10.3, atol=1e-12)


def test_falling_and_step():
    x = np.r_[np.zeros(10), np.full(10, 5.0), np.zeros(10)]
    edges = np.array([10, 20])
    got = crossings(x, edges, np.array([True, False]), 2.5)
    np.testing.assert_allclose(got, [9.5, 19.5])  # a step: half a sample before the edge


@pytest.mark.parametrize("chunk", [1, 5, 33, 100, 1 << 22])
def test_subsample_times_do_not_depend_on_chunks(chunk):
    arrays, scalars, _ = simulate.simulate(simulate.Model(profile="constant:12", duration_s=0.05,
                                                          rise_time_s=30e-6))
    ch = Channel("d", arrays["data"], gain=scalars["scale"])
    ref = detect_fine(ch, min_pulse_samples=3)[1]
    got = detect_fine(ch, min_pulse_samples=3, chunk=chunk)[1]
    assert got.tolist() == ref.tolist()


def slow_edge_capture(rise):
    model = simulate.Model(profile="constant:12", duration_s=2.0, rise_time_s=rise,
                           pitch_error=0.0, ripple=0.0, duty=0.5, spikes_per_s=0.0, noise_v=0.01)
    arrays, scalars, _ = simulate.simulate(model)
    return Capture("sim", [Channel("data", arrays["data"], gain=scalars["scale"])],
                   fs=scalars["fs"])


def test_subsample_lowers_period_and_mt_error_and_nothing_else():
    """A perfect disc at 12 rev/s with a 30 us (3-sample) rise: period's error falls from its
    one-sample quantisation (1.73 %) by more than 10x; the count-based methods are unchanged."""
    cap = slow_edge_capture(30e-6)
    plain = estimate_capture(cap, Settings(pul=160, dt=1e-3, reference=12.0))
    fine = estimate_capture(cap, Settings(pul=160, dt=1e-3, reference=12.0, subsample=True))
    rows = {r["method"]: r for r in plain.rows}
    frows = {r["method"]: r for r in fine.rows}
    assert rows["period"]["max_abs_rel_error"] == pytest.approx(
        rows["period"]["bound_sampled_rel_error"])
    assert frows["period"]["max_abs_rel_error"] < rows["period"]["max_abs_rel_error"] / 10
    assert frows["mt"]["max_abs_rel_error"] < rows["mt"]["max_abs_rel_error"] / 5
    for m in ("fixed-time", "fixed-space", "sync-upper", "sync-lower", "sync-harmonic",
              "s-method"):
        assert plain.estimates[m].speed.tolist() == fine.estimates[m].speed.tolist(), m
    assert fine.as_json()["conditioning"]["subsample"] is True


def test_binary_logic_data_is_unchanged():
    """A logic analyzer's 0/1 samples hold no sub-sample information: every crossing is half
    a sample before its edge and the intervals do not change."""
    from encspeed_cli.io import read_capture

    cap = read_capture(os.path.join(SIGROK, "smoothieware", "smoothieware_snippet.sr"))
    s = dict(pul=80, dt=1e-3, methods=["period"], channel="5", reference="mt")
    a = estimate_capture(cap, Settings(**s)).estimates["period"].speed
    b = estimate_capture(cap, Settings(**s, subsample=True)).estimates["period"].speed
    np.testing.assert_allclose(a, b, rtol=1e-12)
