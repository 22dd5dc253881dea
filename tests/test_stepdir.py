"""Signed events as machines wire them: step/direction drives, up/down fixed-time, the
position log and per-channel input qualification (docs/method.md §1.7-§1.9)."""

import csv
import os

from dataclasses import replace

import numpy as np
import pytest

from cli_run import ROOT, encspeed, encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import estimate_capture
from encspeed_cli.signal.comparator import transitions
from encspeed_cli.io import read_capture
from encspeed_cli.analysis.settings import Settings

SMOOTHIE = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
MOUSE = os.path.join(ROOT, "tests", "data", "sigrok", "avago_adns_2051")
#: test.gcode's G1 moves, per axis: F/60 times the axis's share of the move, mm/s, signed.
MOVES = {"Y": (("3", "4"), [150 / 2 ** 0.5, -400 * 200 / 200.25]),
         "X": (("5", "6"), [150 / 2 ** 0.5, -400 * 10 / 200.25])}


@pytest.mark.parametrize("axis", sorted(MOVES))
def test_smoothieware_step_dir_plateaus_have_the_moves_sign_and_size(axis, tmp_path):
    """STEP/DIR of each axis, 80 steps/mm (rev/s reads as mm/s), DIR low forward: each G1
    move's plateau within 0.5 % of its signed feed, and the position log follows the
    program: X 0 -> 200 -> 190 -> 0 mm, Y 0 -> 200 -> 0 mm."""
    pair, moves = MOVES[axis]
    result = estimate_capture(SMOOTHIE, Settings(pul=80, dt=0.01, step_dir=pair,
                                                 dir_invert=True, methods="mt,fixed-time",
                                                 segments="auto"), position=True)
    refs = [seg.reference.speed_rev_s for seg in result.segments]
    for want in moves:
        assert sum(abs(r / want - 1) < 0.005 for r in refs) == 1, (want, refs)
    for seg in result.segments:  # every estimate on a plateau has the plateau's sign
        for row in seg.rows:
            assert np.sign(row["mean_rev_s"]) == np.sign(seg.reference.speed_rev_s)
    report = result.pulses.step_dir
    assert report["steps_forward"] == report["steps_backward"] == 16000  # 200 mm each way
    assert report["position_steps"] == 0 and report["reversals"] == 1
    ticks, counts = result.pulses.position
    mm = counts / 80
    assert mm.max() == pytest.approx(200, abs=0.05) and mm[0] == 0 and mm[-1] == 0
    if axis == "X":  # the second move ends at 190 mm exactly, where the return begins
        t = ticks / result.capture.fs
        between = counts[(t > 3.7) & (t < 3.9)]
        assert 190 * 80 in between.tolist() and between.min() < 190 * 80 < between.max()
    out = tmp_path / "position.csv"
    r = encspeed_here("estimate", SMOOTHIE, "--pul", 80, "--dt", "10ms", "--step-dir",
                      ",".join(pair), "--dir-invert", "--method", "mt", "--position", out)
    assert r.returncode == 0, r.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["time_s", "position_counts", "position_rev", "signed"]
    assert {x["signed"] for x in rows} == {"true"}
    assert [int(x["position_counts"]) for x in rows] == counts.tolist()
    assert float(rows[0]["time_s"]) == pytest.approx(0.01)


def _shortest_pulse(path, names):
    cap = read_capture(path)
    shortest = []
    for name in names:
        x = np.asarray(cap.channel(name).raw[:], np.float64)
        index, _ = transitions(x, 0.4 * x.max(), 0.6 * x.max(), bool(x[0] > 0.5 * x.max()))
        shortest.append(np.diff(index).min())
    return min(shortest) / cap.fs


@pytest.mark.parametrize("name,pair", [("left_right", ("XA", "XB")), ("left_right", ("YA", "YB")),
                                       ("fast", ("XA", "XB")), ("fast", ("YA", "YB"))])
def test_up_down_fixed_time_sums_to_the_decoded_position(name, pair):
    """The mouse recordings, x4: the signed fixed-time speed summed over time equals the
    decoded position within 2 counts at every 10 ms tick, without --min-pulse and with one
    shorter than the shortest true pulse (measured: 0 counts off)."""
    path = os.path.join(MOUSE, f"avago_adns_2051_move_mouse_{name}.sr")
    shortest = _shortest_pulse(path, pair)
    for min_pulse in (0.0, 0.5 * shortest):
        res = estimate_capture(path, Settings(pul=100, dt=0.01, quadrature="x4",
                                              methods="fixed-time", channel_a=pair[0],
                                              channel_b=pair[1], reference="mt",
                                              min_pulse=min_pulse), position=True)
        est = res.estimates["fixed-time"]
        ticks, counts = res.pulses.position
        at = dict(zip(ticks.tolist(), counts.tolist()))
        summed = np.cumsum(est.speed * 0.01 * 400) + at[res.D]  # the first window: warm-up
        decoded = np.array([at[t] for t in est.time.tolist()])
        assert np.abs(summed - decoded).max() <= 2, (name, pair, min_pulse)
        assert res.pulses.quadrature["reversals"] > 0


def _knob(tmp_path, bounce, profile="sine:0:0.5:0.5", seed=3):
    """A 24-detent mechanical knob at 50 kS/s turned back and forth (4 s): with bounce, the
    DAQ's noise and spikes too; without, the ideal lines (the shaft's own motion)."""
    path = str(tmp_path / f"knob_{bounce}_{seed}.h5")
    model = sim.Model(pul=24, fs_hz=50_000, duration_s=4.0, profile=profile, quadrature=True,
                      seed=seed, pitch_error=0.0)
    sim.write(path, replace(model, bounce=True) if bounce else model.ideal())
    return path


@pytest.mark.parametrize("profile", ["sine:0:0.5:0.5", "sine:0.002:0.02:3"])
def test_qualification_removes_bounce_and_keeps_the_position(tmp_path, profile):
    """Contact bounce (bursts of 20-200 us pulses after every switch): with --min-pulse
    0.5 ms each channel is qualified before decoding and the reversals and the position are
    those of the shaft without bounce; without it, bounce reads as hundreds of reversals but
    the net position is still right. The second profile oscillates across one edge."""
    def decode(path, min_pulse):
        res = estimate_capture(path, Settings(pul=24, dt=0.01, quadrature="x4",
                                              methods="fixed-time,mt", reference="mt",
                                              min_pulse=min_pulse), position=True)
        return res.pulses.quadrature, res.pulses.position[1]

    clean, clean_pos = decode(_knob(tmp_path, False, profile), 0.0)
    bouncy = _knob(tmp_path, True, profile)
    raw, raw_pos = decode(bouncy, 0.0)
    qualified, qualified_pos = decode(bouncy, 5e-4)
    assert raw["reversals"] > 3 * max(clean["reversals"], 1)  # bounce reads as reversals
    assert raw["position_x4"] == clean["position_x4"]
    assert qualified["reversals"] == clean["reversals"] and qualified["events_forward"] == \
        clean["events_forward"]
    assert qualified["position_x4"] == clean["position_x4"]
    assert sum(qualified["glitches_rejected"].values()) > 0
    assert np.abs(qualified_pos - clean_pos).max() <= 1  # a burst delays its switch, no more
