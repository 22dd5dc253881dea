"""Logic lines that move rarely: the channel choice, the levels of a probe, the roles of the
lines beside a STEP line, the unsigned position of a step line (tests on real .sr files and
on sigrok sessions written by hand)."""

import json
import os

import numpy as np
import pytest

from captures import sparse_step_words, write_sr
from cli_run import ROOT, encspeed, encspeed_here

GRBL = os.path.join(ROOT, "tests", "data", "sigrok", "grbl_cnc", "grbl_cnc_2.sr")
NAMES = ["EN", "STEP", "IDLE", "SLOW"]


@pytest.fixture(scope="module")
def sparse(tmp_path_factory):
    """48 s at 1 MHz: STEP pulses only from 28.9 to 31.9 s (between the 16 blocks a survey
    of blocks would read), EN framing the move, one line constant, one switching twice."""
    path = tmp_path_factory.mktemp("sparse") / "sparse.sr"
    words, rises = sparse_step_words(flips=(5.0, 40.0))
    write_sr(path, words, 1e6, NAMES)
    return path, words, rises


def test_a_line_pulsing_3_s_in_48_s_is_chosen(sparse):
    from encspeed_cli.io import read_capture
    from encspeed_cli.signal.probes import BLOCK_SAMPLES, BLOCKS, _blocks, survey
    from encspeed_cli.signal.pulses import choose_channel

    path, words, rises = sparse
    step = (words >> 1) & 1
    blocks = _blocks(words.size)
    assert len(blocks) == BLOCKS and all(  # the case a survey of blocks cannot see
        not np.any(np.diff(step[a:b])) for a, b in blocks), BLOCK_SAMPLES
    cap = read_capture(str(path))
    assert choose_channel(cap).name == "STEP"
    looks = {lk.name: lk for lk in survey(cap)}
    assert looks["STEP"].whole and looks["STEP"].switches == np.count_nonzero(np.diff(step))
    assert [n for n, lk in looks.items() if lk.pulse_like] == ["STEP"]
    assert looks["IDLE"].duty is None and looks["SLOW"].switches == 2
    doc = json.loads(encspeed_here("info", path, "--format", "json").stdout)
    assert doc["channel"] == "STEP" and doc["edges"] == rises.size
    row = [c for c in doc["channels"] if c["name"] == "STEP"][0]
    assert row["rising_per_s"] == doc["edge_rate_hz"]  # one number for one quantity


def test_a_probe_levels_are_0_and_1_whatever_is_read(sparse):
    """A window at rest is not 'constant': its probe moves elsewhere; it has no edges. A
    probe that never switches is constant."""
    path, _, rises = sparse
    r = encspeed_here("estimate", path, "--pul", 80, "--dt", "10ms", "--channel", "STEP",
                      "--stop", 20)
    assert r.returncode == 2 and "constant" not in r.stderr and "0 rising" in r.stderr, r.stderr
    r = encspeed_here("estimate", path, "--pul", 80, "--dt", "10ms", "--channel", "STEP",
                      "--start", 20, "--method", "mt", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["conditioning"]["low_v"] == 0 and doc["conditioning"]["high_v"] == 1
    assert doc["edges"] == rises.size
    r = encspeed_here("estimate", path, "--pul", 80, "--dt", "10ms", "--channel", "IDLE")
    assert r.returncode == 2 and "constant at 1 V over the whole capture" in r.stderr


def test_grbl_step_line_is_chosen_and_its_levels_do_not_depend_on_the_window():
    doc = json.loads(encspeed_here("info", GRBL, "--pul", 80, "--format", "json").stdout)
    assert doc["channel"] == "STEP (Y axis)" and doc["sampled"]["whole"]
    for window in (("--stop", 2), ("--start", 10, "--stop", 50)):  # at rest, then moving
        r = encspeed_here("estimate", GRBL, "--pul", 80, "--dt", "10ms", "--channel",
                          "STEP (Y axis)", "--method", "mt", *window, "--segments", "auto")
        assert "constant" not in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_an_enable_line_is_not_proposed_as_dir(sparse):
    """grbl's EN (every step with it at 1, changing only at rest) and the simulated one are
    called enables; Smoothieware's DIR lines (steps at both levels, one reversal inside the
    pulse train) are still proposed as DIR."""
    for path, step, en in ((GRBL, "STEP (Y axis)", "EN"), (sparse[0], "STEP", "EN")):
        doc = json.loads(encspeed_here("info", path, "--format", "json").stdout)
        kinds = {p["kind"]: p for p in doc["pairs"]}
        assert "step-dir" not in kinds and kinds["enable"]["channels"] == [step, en]
        assert "guess" in kinds["enable"]["why"]
        text = encspeed_here("info", path).stdout
        assert f"enable    {en} beside {step}, an enable?" in text and "--step-dir" not in text
    smoothie = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    doc = json.loads(encspeed_here("info", smoothie, "--format", "json").stdout)
    assert [p["channels"] for p in doc["pairs"] if p["kind"] == "step-dir"] == [["3", "4"],
                                                                                ["5", "6"]]


def test_position_of_a_step_line_alone_is_the_unsigned_count(tmp_path):
    out = tmp_path / "p.csv"
    r = encspeed_here("estimate", GRBL, "--pul", 80, "--dt", "100ms", "--method", "mt",
                      "--position", out, "--format", "json")
    assert r.returncode == 0, r.stderr
    edges = json.loads(r.stdout)["edges"]
    rows = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding="ascii")
    assert list(rows.dtype.names) == ["time_s", "position_counts", "position_rev", "signed"]
    assert not rows["signed"].any() and np.all(np.diff(rows["position_counts"]) >= 0)
    assert rows["position_counts"][-1] == edges
    assert rows["position_rev"][-1] == pytest.approx(edges / 80)
    assert f"position unsigned: {edges} edges counted" in r.stderr


def test_the_trace_figure_shows_where_the_line_switches(sparse, tmp_path):
    """The figure of a line at rest for 28.9 s starts one interval before its first edge."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    from encspeed_cli.analysis.info import describe
    from encspeed_cli.report import figures

    d = describe(str(sparse[0]))
    seen = {}
    real_save = figures.save

    def keep(fig, path):
        seen["x"] = fig.axes[0].lines[0].get_xdata()
        seen["title"] = fig.axes[0].get_title()
        real_save(fig, path)
    figures.save = keep
    try:
        figures.trace_figure(d.capture, d.channel, d.pulses, str(tmp_path / "t.png"))
    finally:
        figures.save = real_save
        plt.close("all")
    first = sparse[2][0] / 1e6
    assert f"from {first - 1 / 800:.6g} s" in seen["title"]
    assert seen["x"][-1] == pytest.approx(7.5 / 800 * 1e3, rel=0.01)  # 7 pulses, ms
