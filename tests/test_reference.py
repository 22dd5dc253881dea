"""reference.py and moving.py: the track, file references, errors against a moving
reference, steadiness and the automatic choice (docs/method.md §4)."""

import json
import os

import numpy as np
import pytest

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import estimate_capture
from encspeed_cli.errors import InputError
from encspeed_cli.io import read_capture
from encspeed_cli.reference.moving import SpeedSeries, read_series
from encspeed_cli.analysis.settings import Settings

TACHO = os.path.join(ROOT, "tests", "data", "tachorpm")
PROFILES = {"ramp": "ramp:4:9", "sine": "sine:6:1.8:1.5"}  # 6 rev/s +- 30 % at 1.5 Hz


@pytest.fixture(scope="module", params=sorted(PROFILES))
def moving(request, tmp_path_factory):
    """A 2 s simulated capture (pul 160, 10 us, every imperfection on) whose speed moves,
    its estimate with the automatic reference, and its truth."""
    path = str(tmp_path_factory.mktemp("moving") / f"{request.param}.mat")
    sim.write(path, sim.Model(profile=PROFILES[request.param], duration_s=2.0))
    result = estimate_capture(path, Settings(pul=160, dt=1e-3))
    return result, read_series(sim.truth_path(path)), path


def test_the_track_is_chosen_and_follows_the_truth(moving):
    result, truth, _ = moving
    ref = result.reference
    assert ref.method == "track" and "not steady" in ref.chosen_because
    assert result.steady["steady"] is False and result.steady["spread_rel"] > 0.1
    ticks = np.arange(0.1, 1.9, 1e-3)  # every dt tick more than 0.1 s from the ends
    err = np.abs(ref.series.at(ticks) / truth.at(ticks) - 1)
    assert err.max() < 1e-3  # within 0.1 % of the simulator's true speed
    assert ref.series.uncertainty_rel < 1e-3  # and it says so


def test_errors_against_the_track_are_errors_against_the_truth(moving):
    """Every estimate the track scores, scored against the truth instead: the same max, mean,
    rms and when-known errors to 0.05 percentage points."""
    result, truth, path = moving
    kept = estimate_capture(path, Settings(pul=160, dt=1e-3), keep=True)
    lo, hi = result.reference.series.span
    fs = result.capture.fs
    for row in result.rows:
        est = kept.estimates[row["method"]]
        t0, t1 = (est.start + 1) / fs, est.time / fs
        inside = (t0 >= lo) & (t1 <= hi)
        e = est.speed[inside] / truth.mean_over(t0[inside], t1[inside]) - 1
        known = est.speed[inside] / truth.at(t1[inside]) - 1
        want = {"max_abs_rel_error": np.abs(e).max(), "mean_rel_error": e.mean(),
                "rms_rel_error": np.sqrt(np.mean(e ** 2)),
                "max_abs_rel_error_when_known": np.abs(known).max()}
        for key, value in want.items():
            assert row[key] == pytest.approx(value, abs=5e-4), (row["method"], key)
        assert row["bound_rel_error"] is None and row["bound_sampled_rel_error"] is None


def test_steady_captures_keep_the_papers_reference():
    for name in ("capture_5V.mat", "capture_24V.mat", "capture_7V.h5"):
        result = estimate_capture(os.path.join(SAMPLE, name), Settings(pul=160, dt=1e-3))
        assert result.reference.method == "sync-harmonic" and result.reference.dt_s == 2.0
        assert result.steady["steady"] and result.steady["spread_rel"] < 0.005
        assert result.reference.chosen_because == "the speed is steady"


def test_explicit_choices_are_obeyed(moving):
    result, _, path = moving
    window = estimate_capture(path, Settings(pul=160, dt=1e-3, reference_dt=0.5))
    assert window.reference.method == "sync-harmonic" and not window.reference.moving
    assert window.reference.chosen_because == "reference_dt given"
    assert estimate_capture(path, Settings(pul=160, dt=1e-3, reference="mt")).reference.method \
        == "mt-whole"
    given = estimate_capture(path, Settings(pul=160, dt=1e-3, reference=6.5))
    assert given.reference.speed_rev_s == 6.5 and given.rows[0]["bound_rel_error"] is not None


def test_tachorpm_against_matlab_and_against_the_track():
    """MATLAB tachorpm's own output as the reference: period's rms error about 1-2 % and its
    max under 8 % (by hand, 0.94 % median, 3.9 % max); the track gives the same rms within
    half a percentage point."""
    capture = os.path.join(TACHO, "test_input.csv")
    rows = {}
    for ref in (os.path.join(TACHO, "matlab_ref_output.csv"), "track"):
        doc = json.loads(encspeed_here("estimate", capture, "--pul", 1, "--dt", "10ms", "--method",
                                       "period", "--reference", ref, "--format", "json").stdout)
        rows[ref] = doc["estimates"][0]
        assert doc["steady"]["steady"] is False
    matlab, track = rows.values()
    assert 0.01 < matlab["rms_rel_error"] < 0.02 and matlab["max_abs_rel_error"] < 0.08
    assert abs(track["rms_rel_error"] - matlab["rms_rel_error"]) < 0.005


def test_csv_units_from_the_header_or_the_option(tmp_path):
    t = np.linspace(0, 1, 11)
    for header, scale in (("Time,RPM", 60), ("t,speed (rad/s)", 2 * np.pi), ("t,rev/s", 1)):
        path = tmp_path / "r.csv"
        np.savetxt(path, np.column_stack([t, 5 * scale + 0 * t]), delimiter=",",
                   header=header, comments="")
        assert read_series(str(path)).mean() == pytest.approx(5.0)
    np.savetxt(path, np.column_stack([t, 300 + 0 * t]), delimiter=",", header="t,w",
               comments="")
    with pytest.raises(InputError, match="reference_units="):
        read_series(str(path))
    assert read_series(str(path), "rpm").mean() == pytest.approx(5.0)


def test_truth_json_of_a_format_without_stored_truth(tmp_path):
    path = str(tmp_path / "c.csv")
    sim.write(path, sim.Model(profile="constant:5", duration_s=0.3))
    with pytest.raises(InputError, match="holds no true speed series"):
        read_series(sim.truth_path(path))
    r = encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--reference",
                      sim.truth_path(path))
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "--" not in r.stderr[:8]


def test_mean_over_an_interval_is_the_integral():
    s = SpeedSeries(np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.0, 2.0]), "test")
    assert s.mean_over(0.0, 1.0) == pytest.approx(1.0)
    assert s.mean_over(0.5, 1.5) == pytest.approx(0.75 + 1.0)  # (1.5 * 0.5 + 2 * 0.5) / 1
    assert s.mean_over(1.0, 1.0) == pytest.approx(2.0) and s.mean() == pytest.approx(1.5)
    with pytest.raises(InputError):
        SpeedSeries(np.array([0.0, 0.0]), np.array([1.0, 1.0]), "bad")


def test_a_window_is_the_same_as_cutting_the_samples(tmp_path):
    """--start/--stop read only those samples (lazily), every number equals that of the cut
    trace, and the times reported are still times of the file."""
    from encspeed_cli.capture.records import Capture, Channel

    path = os.path.join(SAMPLE, "capture_5V.mat")
    cap = read_capture(path)
    settings = Settings(pul=160, dt=1e-3, reference=5.0)
    windowed = estimate_capture(path, settings, start=2.0, stop=6.0)
    raw = cap.channels[0]
    cut = Capture(path, [Channel(raw.name, np.asarray(raw.raw)[200_000:600_000], raw.gain,
                                 raw.offset)], fs=cap.fs)
    assert windowed.rows == estimate_capture(cut, settings).rows
    assert windowed.as_json()["window"] == {"start_s": 2.0, "stop_s": 6.0}
    assert windowed.as_json()["duration_s"] == 4.0
    assert windowed.times_s("period")[0] > 2.0 and windowed.times_s("period")[-1] < 6.0
    assert estimate_capture(path, settings).as_json()["window"] is None
    series = tmp_path / "s.csv"
    r = encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--method", "period",
                      "--start", "2", "--stop", "6", "--series", series)
    assert r.returncode == 0 and "(window 2 .. 6 s)" in r.stdout
    times = np.genfromtxt(series, delimiter=",", skip_header=1, usecols=1)
    assert 2.0 < times.min() and times.max() < 6.0
    for start, stop in ((9, 20), (5, 4), (3, 3.00001)):
        bad = encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--start", start,
                            "--stop", stop)
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "window" in bad.stderr


@pytest.mark.parametrize("probe,moves", [("3", [106.07, 399.5]), ("5", [106.07, 19.975])])
def test_plateaus_are_the_cruise_phases_of_the_moves(probe, moves):
    """The Smoothieware recording of test.gcode (80 steps/mm, so rev/s is mm/s): for each G1
    move the axis's plateau sits within 0.5 % of its share of the commanded feed (F/60 times
    the axis's distance over the move's length: 150/sqrt(2) for both axes on the first move;
    400 * 200/200.25 for Y and 400 * 10/200.25 for X on the second)."""
    path = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    result = estimate_capture(path, Settings(pul=80, dt=0.01, channel=probe, methods="mt",
                                             segments="auto"))
    segments = result.as_json()["segments"]
    for want in moves:
        near = [s for s in segments if abs(s["reference_rev_s"] / want - 1) < 0.005]
        assert len(near) == 1, (want, [s["reference_rev_s"] for s in segments])
        seg = near[0]
        assert seg["reference_method"] == "mt-whole" and seg["end_s"] - seg["start_s"] > 0.3
        assert seg["estimates"][0]["max_abs_rel_error"] < 0.05  # the generator's own jitter
    assert result.pulses.quality["missed_pulses"] == 0 and result.pulses.quality["extra_pulses"] == 0


def test_a_steady_capture_is_one_plateau():
    result = estimate_capture(os.path.join(SAMPLE, "capture_5V.mat"),
                              Settings(pul=160, dt=1e-3, segments="auto"))
    (seg,) = result.as_json()["segments"]
    assert seg["start_s"] < 0.1 and seg["end_s"] > 9.9
    assert seg["reference_rev_s"] == pytest.approx(result.reference.speed_rev_s, rel=1e-3)
    assert result.rows == estimate_capture(os.path.join(SAMPLE, "capture_5V.mat"),
                                           Settings(pul=160, dt=1e-3)).rows  # unchanged


@pytest.fixture(scope="module")
def stop_in_the_middle(tmp_path_factory):
    """1 s at 5 rev/s, 1 s at rest, 1 s at 5 rev/s (ideal, pul 160, 100 kS/s)."""
    from encspeed_cli.capture.records import Capture, Channel

    parts = [sim.simulate(sim.Model(profile="constant:5", duration_s=1.0, seed=s).ideal())[0]
             ["data"] for s in (1, 2)]
    rest = np.full(100_000, parts[0][-1])
    x = np.concatenate([parts[0], rest, parts[1]])
    return Capture("stop", [Channel("d", x)], fs=1e5)


def test_a_stop_in_the_middle_is_not_steady_and_the_track_rests(stop_in_the_middle):
    result = estimate_capture(stop_in_the_middle, Settings(pul=160, dt=1e-2, methods="mt"))
    assert result.steady["steady"] is False  # the halves hold the same count; 0.15 s do not
    assert result.reference.method == "track"
    assert result.reference.speed_rev_s == pytest.approx(10 / 3, rel=0.01)  # 2 s of 5 in 3
    assert result.reference.series.at(1.5) == 0.0  # at rest in the stop
    assert result.pulses.quality["stops"]["count"] == 1
    assert result.pulses.quality["stops"]["total_s"] == pytest.approx(1.0, abs=0.01)


def test_references_that_cannot_score_are_refused_or_say_so(tmp_path):
    path = os.path.join(SAMPLE, "capture_5V.mat")
    zero = tmp_path / "zero.csv"
    zero.write_text("Time,RPM\n0,0\n10,0\n")
    doc = json.loads(encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--reference",
                                   zero, "--format", "json").stdout)  # valid JSON: no NaN
    assert all(r["max_abs_rel_error"] is None for r in doc["estimates"])
    part = tmp_path / "part.csv"
    part.write_text("Time (ms),RPM\n2000,301.8\n4000,301.8\n")  # ms in the header: 2 .. 4 s
    doc = json.loads(encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--reference",
                                   part, "--format", "json").stdout)
    assert any("covers 2 .. 4 s" in w for w in doc["warnings"])
    assert doc["reference"]["speed_rev_s"] == pytest.approx(5.03)
    for bad in ("inf", "1e400"):
        r = encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--reference", bad)
        assert r.returncode == 2 and r.stderr.startswith("error: ")


def test_a_shaft_at_rest_is_not_read_as_pulses(tmp_path):
    path = str(tmp_path / "step.mat")
    sim.write(path, sim.Model(profile="step:5:0:1", duration_s=2.5))
    r = encspeed_here("estimate", path, "--pul", 160, "--dt", "10ms", "--start", "1.2")
    assert r.returncode == 2 and "no pulses" in r.stderr and "within its noise" in r.stderr


def test_a_quadrature_pair_that_reverses_gets_a_signed_track(tmp_path):
    """A shaft swinging 0 +- 8 rev/s at 0.5 Hz (it reverses twice a second): the automatic
    reference is the signed track, with the sign of the truth wherever that is above 1 rev/s,
    within 1 % of it there (0.45 % measured) and 0.25 % above 4 rev/s (0.12 %); mt-whole is
    the net angle over the time."""
    path = str(tmp_path / "swing.h5")
    sim.write(path, sim.Model(profile="sine:0:8:0.5", duration_s=4.0, quadrature=True,
                              pul=100))
    truth = read_series(sim.truth_path(path))
    result = estimate_capture(path, Settings(pul=100, dt=1e-3, quadrature="x4"))
    ref = result.reference
    assert result.pulses.quadrature["reversals"] >= 3
    assert ref.method == "track" and "reverses" in ref.chosen_because
    ticks = np.arange(0.1, 3.9, 1e-3)
    w, want = ref.series.at(ticks), truth.at(ticks)
    fast = np.abs(want) > 1.0
    assert np.all(np.sign(w[fast]) == np.sign(want[fast]))
    assert np.abs(w[fast] / want[fast] - 1).max() < 1e-2
    faster = np.abs(want) > 4.0
    assert np.abs(w[faster] / want[faster] - 1).max() < 2.5e-3
    stops = result.pulses.quadrature["stops"]  # a reversal of a sine stands still an instant
    assert stops["count"] <= result.pulses.quadrature["reversals"]
    assert stops["before_first_s"] == 0.0 and stops["after_last_s"] == 0.0
    net = estimate_capture(path, Settings(pul=100, dt=1e-3, quadrature="x4", reference="mt"))
    first, last = net.pulses.first / net.capture.fs, net.pulses.last / net.capture.fs
    mean = truth.mean_over(first, last)
    assert net.reference.speed_rev_s == pytest.approx(float(mean), abs=0.01)


def test_series_holds_the_reference_at_every_dt_tick(moving, tmp_path):
    """--series of a moving capture: rows of method reference at every dt tick the track
    covers, on the file's clock, equal to the track there (and to the truth to 0.1 %); a
    steady capture has none."""
    _, truth, path = moving
    out = tmp_path / "series.csv"
    r = encspeed_here("estimate", path, "--pul", 160, "--dt", "1ms", "--method", "mt",
                      "--start", "0.5", "--series", out)
    assert r.returncode == 0, r.stderr
    with open(out) as f:
        rows = [line.split(",") for line in f.read().splitlines()[1:]]
    ref = np.array([[float(t), float(w)] for m, t, w in rows if m == "reference"])
    assert ref.shape[0] > 1400 and np.allclose(np.diff(ref[:, 0]), 1e-3)
    assert ref[0, 0] > 0.5 and ref[-1, 0] <= 2.0  # times of the file, inside the window
    inner = (ref[:, 0] > 0.6) & (ref[:, 0] < 1.9)
    assert np.abs(ref[inner, 1] / truth.at(ref[inner, 0]) - 1).max() < 1e-3
    steady = tmp_path / "steady.csv"
    encspeed_here("estimate", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160, "--dt", "1ms",
                  "--method", "mt", "--series", steady)
    assert "reference," not in steady.read_text()


def test_estimate_csv_with_plateaus():
    """--format csv with --segments: the whole capture's rows, then each plateau's, with its
    own reference, edges and duration; without --segments the columns are as before."""
    import csv
    import io

    path = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    args = ["estimate", path, "--pul", 80, "--dt", "10ms", "--channel", "3", "--method",
            "mt,sync-harmonic", "--format", "csv"]
    rows = list(csv.DictReader(io.StringIO(encspeed_here(*args, "--segments", "auto").stdout)))
    assert [(r["segment"], r["method"]) for r in rows] == [
        ("", "mt"), ("", "sync-harmonic"), ("1", "mt"), ("1", "sync-harmonic"), ("2", "mt"),
        ("2", "sync-harmonic")]
    one = rows[2]
    assert one["reference_method"] == "mt-whole"
    assert float(one["reference_rev_s"]) == pytest.approx(106.07, rel=0.005)
    assert float(one["duration_s"]) == pytest.approx(
        float(one["segment_end_s"]) - float(one["segment_start_s"]))
    assert int(one["edges"]) < int(rows[0]["edges"])
    plain = list(csv.DictReader(io.StringIO(encspeed_here(*args).stdout)))
    assert "segment" not in plain[0] and len(plain) == 2


def test_a_truth_of_another_capture_is_said():
    doc = json.loads(encspeed_here("estimate", os.path.join(SAMPLE, "capture_7V.h5"), "--pul", 160,
                                   "--dt", "1ms", "--method", "mt", "--reference",
                                   os.path.join(SAMPLE, "capture_5V.truth.json"), "--format",
                                   "json").stdout)
    assert any("truth of capture_5V.mat, not of capture_7V.h5" in w for w in doc["warnings"])
    own = json.loads(encspeed_here("estimate", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160,
                                   "--dt", "1ms", "--method", "mt", "--reference",
                                   os.path.join(SAMPLE, "capture_5V.truth.json"), "--format",
                                   "json").stdout)
    assert not any("truth of" in w for w in own["warnings"])


def test_kept_edges_spilled_to_disk_give_the_same_track(moving, monkeypatch):
    """Edges kept for a track go to a temporary file past SPILL_EDGES (a long capture that is
    steady then costs no memory for them): spilled after 1000 edges, the track and every row
    are those of the edges kept in memory."""
    import encspeed_cli.signal.pulses as pulses_module

    result, _, path = moving
    monkeypatch.setattr(pulses_module, "SPILL_EDGES", 1000)
    spilled = estimate_capture(path, Settings(pul=160, dt=1e-3))
    assert isinstance(spilled.pulses.edges, np.memmap) and spilled.pulses.edges.size > 1000
    assert spilled.rows == result.rows
    assert np.array_equal(spilled.reference.series.w, result.reference.series.w)


@pytest.mark.parametrize("name,extra", [("c.h5", {}), ("c.mat", {"mat_version": "7.3"})])
def test_a_long_stored_truth_is_read_on_demand_and_whole(tmp_path, name, extra):
    """An hour's true speed is 58 MB: a capture's stored truth over 4096 points is read only
    when --reference asks for it, and then whole, equal to what the simulator stored."""
    import h5py

    path = str(tmp_path / name)
    sim.write(path, sim.Model(profile="ramp:3:9", duration_s=6.0, seed=4), **extra)
    stored = read_capture(path).metadata["truth"]
    assert not isinstance(stored["speed_rev_s"], np.ndarray)  # not read yet
    series = read_series(sim.truth_path(path))
    with h5py.File(path, "r") as f:
        want_t = np.ravel(f["truth/t"][()])
        want_w = np.ravel(f["truth/speed_rev_s"][()])
    assert want_t.size == 6000
    assert np.array_equal(series.t, want_t) and np.array_equal(series.w, want_w)


def test_the_series_encspeed_writes_reads_back_as_a_reference(tmp_path):
    """A --series file, filtered to one method and headed as encspeed heads its columns
    (time_s, speed_rev_s), is a reference in rev/s: the tool reads what it writes."""
    series = tmp_path / "s.csv"
    r = encspeed_here("estimate", f"{SAMPLE}/capture_5V.mat", "--pul", 160, "--dt", "10ms",
                      "--method", "mt", "--series", series)
    assert r.returncode == 0, r.stderr
    lines = series.read_text().splitlines()
    ref = tmp_path / "ref.csv"
    ref.write_text("time_s,speed_rev_s\n" + "\n".join(x.split(",", 1)[1] for x in lines[1:]
                                                     if x.startswith("mt,")) + "\n")
    r = encspeed_here("estimate", f"{SAMPLE}/capture_5V.mat", "--pul", 160, "--dt", "10ms",
                      "--method", "mt", "--reference", ref, "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert (doc["reference"]["method"], doc["reference"]["file"]) == ("file", str(ref))
    assert abs(doc["reference"]["speed_rev_s"] - 5.03) < 0.01  # rev/s, not rpm nor rad/s
    ref.write_text(ref.read_text().replace("speed_rev_s", "speed"))
    r = encspeed_here("estimate", f"{SAMPLE}/capture_5V.mat", "--pul", 160, "--dt", "10ms",
                      "--reference", ref)
    assert r.returncode == 2 and "unit is not in its header" in r.stderr
