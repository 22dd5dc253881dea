"""Quadrature decoding: the Gray-code steps, x1/x2/x4, invalid transitions, signed speed,
reversals by one edge, the index channel; on simulated and on a real mouse sensor's A/B."""

import json
import os

import numpy as np
import pytest

from encspeed_cli import estimators
from cli_run import encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.io import read_capture
from encspeed_cli.decode.quadrature import scan_quadrature
from encspeed_cli.decode.quadrature import Decoder, Direction, find_channels

MOUSE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "sigrok",
                     "avago_adns_2051")


def gray(steps, start=0, hold=10):
    """A and B levels (0/5 V) for a sequence of x4 steps (+1/-1), each held ``hold`` samples."""
    seq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    q = start + np.concatenate([[0], np.cumsum(steps)])
    ab = np.array([seq[i % 4] for i in q])
    a = np.repeat(ab[:, 0], hold) * 5.0
    b = np.repeat(ab[:, 1], hold) * 5.0
    return Channel("A", a), Channel("B", b)


class TestDecoder:
    def test_forward_and_backward_steps(self):
        a, b = gray([1] * 12 + [-1] * 8)
        p = scan_quadrature(a, b, keep=True)
        q = p.quadrature
        assert (q["events_forward"], q["events_backward"], q["reversals"]) == (12, 8, 1)
        assert q["position_x4"] == 4 and q["invalid_transitions"] == 0

    @pytest.mark.parametrize("mode,events", [("x4", 16), ("x2", 8), ("x1", 4)])
    def test_resolutions(self, mode, events):
        a, b = gray([1] * 16)
        assert scan_quadrature(a, b, mode=mode).count == events

    def test_x1_survives_a_reversal_inside_a_count(self):
        # forward 6 steps, back 3, forward 5: net 8 -> two x1 counts forward at positions 4, 8
        a, b = gray([1] * 6 + [-1] * 3 + [1] * 5)
        p = scan_quadrature(a, b, mode="x1", keep=True)
        assert p.quadrature["position_x4"] == 8
        assert p.quadrature["events_forward"] - p.quadrature["events_backward"] == 2

    def test_simultaneous_change_is_invalid(self):
        d = Decoder(False, False)
        events, dirs, _, _ = d.feed(np.array([5]), np.array([True]), np.array([5]),
                                    np.array([True]))  # 00 -> 11 in one sample
        assert d.invalid == 1 and events.size == 0 and d.pos == 0

    def test_names(self):
        assert find_channels(["SCLK", "XA", "XB", "YB", "YA"]) == ("XA", "XB", None)
        assert find_channels(["enc/A", "enc/B", "enc/Z"]) == ("enc/A", "enc/B", "enc/Z")
        assert find_channels(["ch0", "ch1"]) == (None, None, None)


def test_reversal_by_one_edge_is_not_a_speed():
    """A shaft resting on an edge and vibrating across it: A toggles, B stays. Every estimate
    of the interval methods would span a reversal: none is reported (each counted as left out),
    where an unsigned estimator would report motion. fixed-time is an up/down counter: each
    window reads its net count, 0 or one step either way, and the counts sum to the net
    motion."""
    a, b = gray([1, -1] * 40, start=0, hold=25)
    cap = Capture("jitter", [a, b], fs=1000.0)
    res = estimate_capture(cap, Settings(pul=10, dt=0.01, quadrature="x4", reference=1.0))
    assert res.pulses.quadrature["reversals"] == 79
    rows = {r["method"]: r for r in res.rows}
    for m in ("period", "fixed-space", "sync-harmonic", "sync-upper", "s-method", "mt"):
        assert len(res.estimates[m]) == 0, m
        assert rows[m]["left_out_reversal"] > 0, m
    step = 1 / (10 * 4 * 0.01)  # one x4 step in a 10 ms window, rev/s
    net = np.rint(res.estimates["fixed-time"].speed / step)
    assert set(net.tolist()) <= {-1.0, 0.0, 1.0} and np.count_nonzero(net) > 20
    assert abs(net.sum()) <= 1 and rows["fixed-time"]["left_out_reversal"] == 0
    unsigned = estimators.estimate_edges(["period"], res.pulses.head, cap.n, 10, 1.0)["period"]
    assert len(unsigned) > 0 and unsigned.speed.min() > 0


def quadrature_capture(profile, duration=4.0, **kw):
    model = sim.Model(profile=profile, duration_s=duration, quadrature=True, **kw)
    arrays, scalars, truth = sim.simulate_quadrature(model)
    chans = [Channel(n, arrays[n], gain=scalars["scale"]) for n in ("A", "B", "Z")]
    return Capture("q", chans, fs=scalars["fs"]), truth


def test_signed_speed_follows_a_reversing_shaft():
    cap, truth = quadrature_capture("sine:0:8:0.5")
    res = estimate_capture(cap, Settings(pul=160, dt=5e-3, quadrature="x4", reference="mt",
                                         methods=["sync-harmonic", "mt", "period"]))
    q = res.pulses.quadrature
    assert q["reversals"] == 3 and q["invalid_transitions"] == 0  # 8 sin(pi t): zero at 1, 2, 3 s
    for m in ("sync-harmonic", "mt"):
        est = res.estimates[m]
        t = est.time / cap.fs
        true = np.interp(t - 0.0025, truth["t"], truth["speed_rev_s"])
        moving = np.abs(true) > 1
        assert np.all(np.sign(est.speed[moving]) == np.sign(true[moving])), m
        assert np.median(np.abs(est.speed[moving] / true[moving] - 1)) < 0.03, m


def test_index_counts_steps_per_revolution():
    cap, _ = quadrature_capture("constant:5", duration=2.0)
    clean = estimate_capture(cap, Settings(pul=160, dt=1e-3, quadrature="x4", methods=["mt"]))
    index = clean.pulses.quadrature["index"]
    assert index["revolutions"] >= 9 and index["bad_revolutions"] == 0
    assert index["steps_min"] == index["steps_max"] == 640
    a = np.asarray(cap.channels[0].raw).copy()
    a[40_000:40_050] = a[40_000]  # A stuck for half a millisecond: counts are lost
    broken = Capture("q", [Channel("A", a, gain=cap.channels[0].gain), *cap.channels[1:]],
                     fs=cap.fs)
    index = estimate_capture(broken, Settings(pul=160, dt=1e-3, quadrature="x4",
                                              methods=["mt"])).pulses.quadrature["index"]
    assert index["bad_revolutions"] >= 1 and index["lost_or_extra"][0][1] != 0


def test_real_mouse_sensor():
    """An optical mouse's XA/XB moved left and right: both directions, a few reversals, no
    invalid transitions, and the mouse ends near where it started."""
    cap = read_capture(os.path.join(MOUSE, "avago_adns_2051_move_mouse_left_right.sr"))
    res = estimate_capture(cap, Settings(pul=100, dt=0.01, quadrature="x4", reference="mt"))
    q = res.pulses.quadrature
    assert q["channels"] == ["XA", "XB"]
    assert q["events_forward"] > 400 and q["events_backward"] > 400
    assert 2 <= q["reversals"] <= 20 and q["invalid_transitions"] == 0
    assert abs(q["position_x4"]) < 0.1 * (q["events_forward"] + q["events_backward"])
    speeds = res.estimates["sync-harmonic"].speed
    assert speeds.min() < 0 < speeds.max()
    # the hand rests between strokes: stops counted, and at rest before the first event
    assert q["stops"]["count"] >= q["reversals"] - 1 and q["stops"]["total_s"] > 0.1
    assert q["stops"]["before_first_s"] > 0.2
    net = q["position_x4"] / 400 / ((res.pulses.last - res.pulses.first) / cap.fs)
    assert res.reference.speed_rev_s == pytest.approx(net, rel=0.05)  # signed mt-whole
    auto = estimate_capture(cap, Settings(pul=100, dt=0.01, quadrature="x4"))
    assert auto.reference.method == "track" and auto.reference.series.w.min() < -1


def test_cli_quadrature_json(tmp_path):
    path = tmp_path / "q.h5"
    assert encspeed_here("simulate", "-o", path, "--profile", "sine:2:6:1", "--quadrature",
                         "--duration", "2s").returncode == 0
    r = encspeed_here("estimate", path, "--pul", "160", "--dt", "5ms", "--quadrature", "x2",
                      "--format", "json", "--reference", "mt")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["quadrature"]["mode"] == "x2" and doc["quadrature"]["channels"] == ["A", "B", "Z"]
    assert doc["omega_lim_rev_s"] == pytest.approx(1 / (160 * 2 * 0.005))
    assert doc["quadrature"]["reversals"] == 4
    r = encspeed_here("estimate", os.path.join(MOUSE, "avago_adns_2051_move_mouse_fast.sr"),
                      "--pul", "100", "--dt", "10ms", "--quadrature", "x4", "--channel-a", "YA",
                      "--channel-b", "YB", "--format", "json", "--reference", "mt")
    assert r.returncode == 0 and json.loads(r.stdout)["quadrature"]["channels"] == ["YA", "YB"]


def test_plateaus_of_a_quadrature_pair_are_signed(tmp_path):
    """Forward at 4 rev/s, then backward at 6: --segments finds both plateaus, the second
    with a negative mt reference, and --reference track is the signed track."""
    from encspeed_cli.sim import simulate as sim

    path = str(tmp_path / "back.h5")
    sim.write(path, sim.Model(profile="step:4:-6:1.5", duration_s=3.0, quadrature=True))
    result = estimate_capture(path, Settings(pul=160, dt=0.01, quadrature="x4",
                                             segments="auto", methods="mt"))
    refs = [seg.reference.speed_rev_s for seg in result.segments]
    assert len(refs) == 2 and refs[0] == pytest.approx(4, rel=0.01) \
        and refs[1] == pytest.approx(-6, rel=0.01)
    for seg in result.segments:
        assert seg.rows[0]["max_abs_rel_error"] < 0.05  # signed estimates against a signed mt
    track = estimate_capture(path, Settings(pul=160, dt=0.01, quadrature="x4",
                                            reference="track", methods="mt"))
    assert track.reference.series.at(2.5) == pytest.approx(-6, rel=0.01)


def test_the_index_passed_both_ways_is_not_a_bad_revolution(tmp_path):
    """An ideal shaft swinging 0 +- 8 rev/s: every index pair passed in opposite directions
    (it reversed in between) reads 0 or 1 steps and is not a bad revolution; the full turns
    read 4 pul exactly."""
    from encspeed_cli.sim import simulate as sim

    path = str(tmp_path / "swing.h5")
    sim.write(path, sim.Model(profile="sine:0:8:0.5", duration_s=4.0, quadrature=True).ideal())
    res = estimate_capture(path, Settings(pul=160, dt=1e-3, quadrature="x4", methods="mt",
                                          reference="mt"))
    index = res.pulses.quadrature["index"]
    assert index["reversed_between"] == 3 and index["bad_revolutions"] == 0
    assert index["steps_max"] == 640 and index["steps_min"] <= 1
