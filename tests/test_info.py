"""encspeed info: the channel table, JSON and the trace figure."""

import json
import os

import numpy as np
import pytest

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here


def test_info_table_json_plot(tmp_path):
    png = tmp_path / "t.png"
    r = encspeed_here("info", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160, "--plot", png)
    assert r.returncode == 0, r.stderr
    assert "int16" in r.stdout and "fs = 100000 Hz in the file" in r.stdout
    assert png.stat().st_size > 20_000
    doc = json.loads(encspeed_here("info", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160,
                                   "--format", "json").stdout)
    assert doc["edges"] == 8047 and doc["speed_rev_s"] == pytest.approx(5.03, rel=2e-3)
    assert doc["conditioning"]["low_v"] == pytest.approx(0, abs=0.05)


SMOOTHIE = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")


def test_many_probes_are_surveyed_over_the_whole_capture():
    """The 8-probe Smoothieware file: every probe is idle in its first 2^20 samples (87 ms),
    yet the survey of every switch finds the two STEP lines, calls the idle probes
    constant, suggests both STEP/DIR pairs, and the automatic choice takes a STEP line."""
    from encspeed_cli.io import read_capture
    from encspeed_cli.signal.probes import survey
    from encspeed_cli.signal.pulses import choose_channel

    cap = read_capture(SMOOTHIE)
    for ch in cap.channels:  # the beginning says nothing
        x = np.asarray(ch.raw[: 1 << 20])
        assert np.count_nonzero(np.diff(x.astype(np.int8))) <= 2, ch.name
    looks = {lk.name: lk for lk in survey(cap)}
    assert {n for n, lk in looks.items() if lk.pulse_like} == {"0", "3", "5"}
    assert all(looks[n].duty is None for n in ("1", "2", "7"))
    assert choose_channel(cap).name in ("3", "5")
    doc = json.loads(encspeed_here("info", SMOOTHIE, "--format", "json").stdout)
    assert [p["channels"] for p in doc["pairs"] if p["kind"] == "step-dir"] == [["3", "4"],
                                                                                ["5", "6"]]
    assert doc["channel"] in ("3", "5") and "most pulse-like" in doc["chosen_because"]
    assert len(doc["channels"]) == 8 and doc["sampled"]["whole"]


def test_info_never_fails_on_a_readable_file():
    r = encspeed_here("info", SMOOTHIE, "--channel", "7")
    assert r.returncode == 0, r.stderr
    assert "analysed  none: channel '7' is constant" in r.stdout and "constant" in r.stdout
    doc = json.loads(encspeed_here("info", SMOOTHIE, "--channel", "7", "--format", "json").stdout)
    assert doc["channel"] is None and "constant" in doc["error"] and len(doc["channels"]) == 8


def test_info_reads_step_dir_and_quadrature():
    r = encspeed_here("info", SMOOTHIE, "--step-dir", "5,6", "--dir-invert", "--pul", "80")
    assert r.returncode == 0, r.stderr
    assert "16000 forward, 16000 backward, 1 reversals, position +0 steps" in r.stdout
    mouse = os.path.join(ROOT, "tests", "data", "sigrok", "avago_adns_2051",
                         "avago_adns_2051_move_mouse_left_right.sr")
    doc = json.loads(encspeed_here("info", mouse, "--format", "json").stdout)
    assert {"kind": "quadrature", "channels": ["XA", "XB"]}.items() <= \
        [p for p in doc["pairs"] if p["kind"] == "quadrature"][0].items()
    q = json.loads(encspeed_here("info", mouse, "--quadrature", "x4", "--format", "json").stdout)
    assert q["quadrature"]["position_x4"] == 29 and q["quadrature"]["reversals"] == 5
