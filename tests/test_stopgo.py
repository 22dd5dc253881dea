"""Machines that stop and go: stops found on the edges, a track that never invents motion,
moves and stops listed, plateaus that do not depend on dt, rests that read 0.

Checked on simulated captures whose program is known (the moves of a Grbl CNC job, a
stop-and-go cycle), on random edge streams (hypothesis), and on a real Grbl recording against
Grbl's own status reports decoded from its serial line (tests/grbl_reports.py).
"""

import csv
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_run import encspeed, encspeed_here
from grbl_reports import GRBL, moves_from_reports, status_reports

from encspeed_cli.estimators.decay import Overdue
from encspeed_cli.sim.profiles import moves_program
from encspeed_cli.signal.stops import STOP_RATIO, find_stops
from encspeed_cli.reference.track import track

#: The grbl_cnc_1 job of issue's recording: rest 6 s, 108.8 mm, rest 17 s, 0.35 mm, rest
#: 17 s, 22.2 mm at 50 mm/s and 500 mm/s^2, 80 steps per mm (one "rev" is one mm).
GRBL_JOB = "moves:50:500:6:108.8:17:0.35:17:22.2"
PUL = 80


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    path = tmp_path_factory.mktemp("job") / "job.h5"
    done = encspeed_here("simulate", "-o", path, "--profile", GRBL_JOB, "--pul", PUL,
                         "--duration", "48s", "--seed", 3)
    assert done.returncode == 0, done.stderr
    return path


def _edges(path):
    from encspeed_cli.io import read_capture
    from encspeed_cli.signal.pulses import choose_channel, scan

    capture = read_capture(str(path))
    pulses = scan(choose_channel(capture, None), None, None, "rising", 0, keep=True)
    return pulses.edges / capture.fs, capture.fs


def _json(*args):
    done = encspeed_here("estimate", *args, "--format", "json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def check_track_obeys_the_edges(t, fs, angle, signs=None):
    """The invariants of a track: per run, its integral is the run's pitches within one; while
    no edge arrives it never covers more than one pitch since the last (speed x time since
    the last edge <= one pitch at every sample of a stop); and it is 0 once a stop is
    established."""
    series = track(t * fs, fs, angle, signs)
    stops = find_stops(t)
    runs = stops.runs(t.size)
    assert len(series.runs) == len(runs)
    for (a, b), run in zip(runs, series.runs):
        pitches = (series.angle(t[b - 1]) - series.angle(t[a])) / angle
        assert abs(pitches - (b - a - 1)) <= 1.0, (a, b, pitches)
    for i, g in enumerate(stops.after.tolist()):
        tau = np.arange(t[g] + 1 / fs, t[g + 1] - 1 / fs, 1 / fs)[::50]  # samples of the gap
        assert np.all(np.abs(series.at(tau)) * (tau - t[g]) <= angle * (1 + 1e-9))
        rest = tau[tau >= series.runs[i].rest_from_s]
        assert np.all(series.at(rest) == 0)
    return series


def test_the_job_is_three_moves_of_exact_distance_and_rests_of_zero(job):
    t, fs = _edges(job)
    series = check_track_obeys_the_edges(t, fs, 1 / PUL)
    doc = _json(job, "--pul", PUL, "--dt", "10ms")
    moves, program = doc["moves"], moves_program(GRBL_JOB)
    assert len(moves) == 3 and len(doc["stops"]) == 2
    for move, (start, end, dist) in zip(moves, program):
        assert abs(move["distance_rev"] - dist) <= 1 / PUL + 1e-9  # one pitch: a disc's phase
        assert start - 0.05 < move["start_s"] < move["end_s"] < end + 1e-3
        assert move["peak_rev_s"] <= 50 * 1.01
    assert abs(series.angle(t[-1]) - series.angle(t[0]) - (t.size - 1) / PUL) < 3 / PUL


@pytest.mark.parametrize("dt", ["1ms", "10ms", "100ms"])
def test_every_cruise_is_found_at_any_dt_with_one_speed(job, dt):
    doc = _json(job, "--pul", PUL, "--dt", dt, "--segments", "auto", "--method", "mt")
    plateaus = [p for m in doc["moves"] for p in m["plateaus"]]
    cruises = [s["reference_rev_s"] for s in doc["segments"]]
    assert len(plateaus) == len(cruises) == 2  # 108.8 and 22.2 mm cruise; 0.35 mm is a triangle
    assert [m["plateaus"] != [] for m in doc["moves"]] == [True, False, True]
    short = doc["moves"][2]["plateaus"][0]
    assert 0.25 < short["end_s"] - short["start_s"] < 0.35  # the 0.3 s cruise of 22.2 mm
    for p, speed in zip(plateaus, cruises):
        assert abs(p["speed_rev_s"] / 50 - 1) < 5e-4 and abs(speed / 50 - 1) < 5e-4
    reference = _json(job, "--pul", PUL, "--dt", "1ms", "--segments", "auto", "--method", "mt")
    assert [p["speed_rev_s"] for m in reference["moves"] for p in m["plateaus"]] == \
        [p["speed_rev_s"] for p in plateaus]  # the same to the bit: found on the edges


def test_rest_reads_zero_from_the_tick_the_stop_is_established(job, tmp_path):
    series = tmp_path / "series.csv"
    doc = _json(job, "--pul", PUL, "--dt", "10ms", "--series", series)
    with open(series) as f:
        rows = list(csv.DictReader(f))
    assert "bound_rev_s" in rows[0]
    for stop in doc["stops"]:
        inside = [r for r in rows if stop["established_s"] <= float(r["time_s"]) < stop["end_s"]
                  and r["method"] != "reference"]
        assert inside and all(float(r["speed_rev_s"]) == 0 for r in inside)
        bounds = [float(r["bound_rev_s"]) for r in inside if r["bound_rev_s"]]
        assert bounds and min(bounds) > 0 and max(bounds) <= 50  # the bound stays beside it
    strict = _json(job, "--pul", PUL, "--dt", "10ms", "--zero-speed", "strict", "--method", "mt")
    assert strict["estimates"][0]["min_rev_s"] > 0  # strict: the paper's estimators as they are


def test_a_stop_and_go_cycle(tmp_path):
    path = tmp_path / "stopgo.h5"
    assert encspeed_here("simulate", "-o", path, "--profile", "stopgo:20:2:3", "--duration", "16s",
                         "--pul", 160).returncode == 0
    t, fs = _edges(path)
    check_track_obeys_the_edges(t, fs, 1 / 160)
    doc = _json(path, "--pul", 160, "--dt", "1ms", "--method", "mt,period")
    assert len(doc["moves"]) == 3 and len(doc["stops"]) == 2  # moves at 3, 8, 13 s
    for move in doc["moves"]:
        assert abs(move["distance_rev"] - 20 * 0.9 * 2) <= 1 / 160 + 1e-9
        assert len(move["plateaus"]) == 1
        assert abs(move["plateaus"][0]["speed_rev_s"] / 20 - 1) < 1e-3
    assert all(r["min_rev_s"] == 0 for r in doc["estimates"])


@st.composite
def stop_and_go_edges(draw):
    """Edges of random moves (each at its own constant or ramping pace, its intervals at
    least 20 samples of 1 MHz) between rests much longer than their pace, in seconds."""
    t, now, rests = [], 0.0, []
    for _ in range(draw(st.integers(1, 4))):
        count = draw(st.integers(5, 300))
        pace = draw(st.floats(1e-4, 1e-2))
        growth = draw(st.floats(0.98, 1.02))
        intervals = np.maximum(pace * growth ** np.arange(count), 2e-5)  # 20 samples at least
        now += draw(st.floats(0, 1))
        t.extend((now + np.cumsum(intervals)).tolist())
        now = t[-1]
        rest = draw(st.floats(20, 200)) * intervals[-1]
        rests.append(len(t) - 1)
        now += rest
    return np.array(t), rests[:-1]


@settings(max_examples=40, deadline=None)
@given(stop_and_go_edges())
def test_the_track_obeys_the_edges_of_any_stop_and_go(case):
    t, rests = case
    stops = find_stops(t)
    assert stops.after.tolist() == rests  # every rest a stop, nothing else
    check_track_obeys_the_edges(t, 1e6, 0.01)


@settings(max_examples=30, deadline=None)
@given(stop_and_go_edges(), st.integers(1, 50))
def test_stops_are_established_the_same_whatever_the_chunks(case, pieces):
    t, _ = case
    edges = np.unique(np.round(t * 1e5).astype(np.int64))
    n, D = int(edges[-1]) + 5000, 100
    whole = Overdue(D).ticks(edges, n)
    cuts = np.linspace(0, n, pieces + 1).astype(np.int64)[1:]
    over, parts = Overdue(D), []
    for lo, hi in zip(np.concatenate([[0], cuts[:-1]]), cuts):
        parts.append(over.ticks(edges[(edges >= lo) & (edges < hi)], int(hi)))
    for i in range(3):
        assert np.array_equal(whole[i], np.concatenate([p[i] for p in parts]))
    late, before, stopped = whole
    gap = (late - before).astype(float)
    assert np.all(gap[stopped] >= STOP_RATIO * np.min(np.diff(edges)))


@pytest.fixture(scope="module")
def grbl():
    return _json(GRBL, "--pul", PUL, "--dt", "10ms", "--segments", "auto", "--method", "mt")


def test_grbl_moves_are_grbl_s_own_moves(grbl):
    """The four Y moves of the job, against the Y work positions Grbl reported on its serial
    line: 108.712, 0.262, 22.2 and 130.65 mm (within 0.05 mm), the plateaus within 0.3 % of
    the reports' cruise speeds (34.02, 14.2 and 49.66 mm/s)."""
    truth = moves_from_reports(status_reports())
    assert [round(d, 3) for d, _ in truth] == [108.712, 0.262, 22.2, 130.65]
    assert grbl["channel"] == "STEP (Y axis)"
    assert len(grbl["moves"]) == 4 and len(grbl["stops"]) == 3
    for move, (distance, cruise) in zip(grbl["moves"], truth):
        assert abs(move["distance_rev"] - distance) < 0.05
        if distance > 1:
            assert len(move["plateaus"]) == 1
            assert abs(move["plateaus"][0]["speed_rev_s"] / cruise - 1) < 3e-3
    creep = grbl["moves"][1]  # 21 steps at 0.23 mm/s, 59.0 to 60.2 s: a move
    assert creep["edges"] == 21 and 59.0 < creep["start_s"] < creep["end_s"] < 60.2
    cruises = [c for d, c in truth if d > 1]
    assert len(grbl["segments"]) == 3
    for segment, cruise in zip(grbl["segments"], cruises):  # the estimate again on each
        assert abs(segment["reference_rev_s"] / cruise - 1) < 3e-3


def test_grbl_rests_read_zero_and_the_rule_is_printed(tmp_path):
    series = tmp_path / "s.csv"
    done = encspeed_here("estimate", GRBL, "--pul", PUL, "--dt", "10ms", "--method", "mt,period",
                         "--series", series)
    assert done.returncode == 0, done.stderr
    assert "a stop is a gap over 4.5 times the median of the 3 intervals before it" in \
        done.stdout.replace("\n", "")
    assert done.stdout.count("  move ") == 4 and done.stdout.count("  stop ") == 3
    with open(series) as f:
        rows = [r for r in csv.DictReader(f) if r["method"] != "reference"]
    doc = _json(GRBL, "--pul", PUL, "--dt", "10ms", "--method", "mt,period")
    for stop in doc["stops"]:
        inside = [float(r["speed_rev_s"]) for r in rows
                  if stop["established_s"] <= float(r["time_s"]) < stop["end_s"]]
        assert len(inside) > 100 and set(inside) == {0.0}


def test_moves_csv_lists_moves_and_stops(tmp_path):
    out = tmp_path / "moves.csv"
    done = encspeed_here("estimate", GRBL, "--pul", PUL, "--dt", "10ms", "--method", "mt",
                         "--moves", out)
    assert done.returncode == 0, done.stderr
    with open(out) as f:
        rows = list(csv.DictReader(f))
    assert [r["kind"] for r in rows] == ["move", "stop"] * 3 + ["move"]
    assert float(rows[0]["distance_rev"]) == pytest.approx(108.7125)
    assert float(rows[1]["established_s"]) < float(rows[2]["start_s"])
    bad = encspeed_here("estimate", GRBL, "--pul", PUL, "--dt", "10ms", "--moves", tmp_path / "m.txt")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "error:" in bad.stderr


def test_a_long_run_smoothed_in_blocks_is_the_whole_run_s_track(monkeypatch):
    """Blocks of 1000 edges with 300 of overlap on a 6000-edge sine: the same slopes as one
    solve inside (the spline's reach is a few bandwidths), close at the run's very ends."""
    from encspeed_cli.reference import track as module

    tt = np.linspace(0, 3, 300_001)
    w = 20 + 10 * np.sin(2 * np.pi * 0.5 * tt)
    angle = np.concatenate([[0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(tt))])
    edges = np.round(np.interp(np.arange(1, int(angle[-1] * 100)) / 100, angle, tt) * 1e5)
    whole = module.track(edges, 1e5, 0.01)
    monkeypatch.setattr(module, "BLOCK_EDGES", 1000)
    monkeypatch.setattr(module, "BLOCK_OVERLAP", 300)
    blocked = module.track(edges, 1e5, 0.01)
    rel = np.abs(blocked.w / whole.w - 1)
    assert edges.size > 5000 and rel[50:-50].max() < 1e-9 and rel.max() < 1e-3


def test_a_lone_edge_between_two_rests_is_a_move_whose_speed_is_not_known():
    """Its own run, 0 in the track, and its edge counts wholly in the stated uncertainty."""
    steady = np.arange(100) * 1e-3
    t = np.concatenate([steady, [5.0], 10.0 + steady])
    series = track(t * 1e6, 1e6, 0.01)
    assert [r.edges for r in series.runs] == [100, 1, 100]
    assert series.at(5.0) == 0 and series.uncertainty_rel >= np.sqrt(1 / t.size)


def test_a_sweep_writes_each_capture_s_moves_list(tmp_path):
    caps, lists = tmp_path / "caps", tmp_path / "moves"
    caps.mkdir()
    for name, motion in (("go.h5", ("--profile", "stopgo:20:1:1.5")), ("run.h5", ("--speed", 10))):
        assert encspeed_here("simulate", "-o", caps / name, *motion, "--duration", "6s").returncode == 0
    done = encspeed_here("sweep", caps, "--pul", 160, "--dt", "1ms", "--method", "mt", "--moves", lists,
                         "--jobs", 1)
    assert done.returncode == 0, done.stderr
    with open(lists / "go.h5.moves.csv") as f:
        go = list(csv.DictReader(f))
    with open(lists / "run.h5.moves.csv") as f:
        run = list(csv.DictReader(f))
    assert [r["kind"] for r in go] == ["move", "stop", "move"]  # at 1.5 and 4 s
    assert all(abs(float(r["distance_rev"]) - 18) <= 1 / 160 for r in go if r["kind"] == "move")
    assert [r["kind"] for r in run] == ["move"] and abs(float(run[0]["plateau_rev_s"]) - 10) < 0.01
    again = encspeed_here("sweep", caps, "--pul", 160, "--dt", "1ms", "--method", "mt", "--moves",
                          lists, "--jobs", 1)
    assert again.returncode == 2 and "use --force" in again.stderr
    assert again.stderr.count("\n") == 1
