"""The simulator: reproducible sample data, truth, every format, profiles, imperfections."""

import json
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import Settings, estimate_capture, scan_capture
from encspeed_cli.errors import InputError
from encspeed_cli.io import read_capture
from cli_run import encspeed_here

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "sample_data")


def readme_commands():
    text = open(os.path.join(SAMPLE, "README.md")).read()
    return [shlex.split(line) for line in text.splitlines() if line.startswith("encspeed simulate")]


def test_sample_data_listed_and_small():
    listed = open(os.path.join(SAMPLE, "README.md")).read()
    files = sorted(f for f in os.listdir(SAMPLE) if not f.endswith(".md"))
    for f in files:
        assert f"`{f}`" in listed or f.endswith(".truth.json"), f
    assert sum(os.path.getsize(os.path.join(SAMPLE, f)) for f in files) < 25e6


def test_readme_commands_reproduce_sample_data(tmp_path):
    """Every capture in sample_data/ is what its README command makes (same samples)."""
    made = []
    for argv in readme_commands():
        argv = [a.replace("sample_data", str(tmp_path)) for a in argv[1:]]
        r = encspeed_here(*argv)
        assert r.returncode == 0, r.stderr
        made += [line.split()[1] for line in r.stderr.splitlines() if line.startswith("wrote")]
    shipped = sorted(f for f in os.listdir(SAMPLE) if f.endswith((".mat", ".h5", ".csv")))
    assert sorted(os.path.basename(p) for p in made) == shipped
    for name in shipped:
        ours, theirs = read_capture(os.path.join(tmp_path, name)), read_capture(
            os.path.join(SAMPLE, name))
        a, b = ours.channels[0].raw, theirs.channels[0].raw
        assert a.dtype == b.dtype and a.shape == b.shape
        # identical on this platform; allow one LSB on 1e-4 of samples for libm differences
        diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
        lsb = ours.channels[0].gain if a.dtype.kind == "i" else 1e-4
        assert np.count_nonzero(diff > 0) <= 1e-4 * a.size and diff.max() <= 1.01 * lsb, name
        truth_a = json.load(open(sim.truth_path(os.path.join(tmp_path, name))))
        truth_b = json.load(open(sim.truth_path(os.path.join(SAMPLE, name))))
        assert truth_a["model"] == truth_b["model"]


def test_sample_data_is_made_by_the_index_scheme():
    """Each README line names the scheme the bundled files were made with (the default,
    params, makes other captures)."""
    commands = readme_commands()
    assert commands and all(c[c.index("--seed-scheme") + 1] == "index" for c in commands)


def simulate_cli(tmp_path, name, *args):
    """Run ``encspeed simulate -o tmp_path/name ARGS``: the paths it wrote."""
    r = encspeed_here("simulate", "-o", tmp_path / name, *args)
    assert r.returncode == 0, r.stderr
    return [line.split()[1] for line in r.stderr.splitlines() if line.startswith("wrote")]


def raw(path):
    return read_capture(str(path)).channels[0].raw


def test_index_scheme_reproduces_a_bundled_capture_alone(tmp_path):
    """The bundled 5 V capture (10 s, seed 1 + its place 1 in its folder) made alone under
    the index scheme, sample for sample; the default scheme makes another capture."""
    bundled = raw(os.path.join(SAMPLE, "capture_5V.mat"))
    simulate_cli(tmp_path, "index.mat", "--voltage", "5", "--seed", "2", "--seed-scheme", "index")
    simulate_cli(tmp_path, "params.mat", "--voltage", "5", "--seed", "2")
    np.testing.assert_array_equal(raw(tmp_path / "index.mat"), bundled)
    assert raw(tmp_path / "params.mat").shape == bundled.shape
    assert not np.array_equal(raw(tmp_path / "params.mat"), bundled)


def test_params_scheme_capture_is_the_same_in_any_folder(tmp_path):
    """The 5 V capture of a 43-capture folder is the one made alone (samples and truth), the
    folder's captures share one disc; under the index scheme the folder changes it."""
    short = ("--duration", "0.2s", "--seed", "1")
    assert len(simulate_cli(tmp_path, "sw", "--voltages", "3:24:0.5", *short)) == 43
    simulate_cli(tmp_path, "alone.mat", "--voltage", "5", *short)
    simulate_cli(tmp_path, "old", "--voltages", "3,5", "--seed-scheme", "index", *short)
    simulate_cli(tmp_path, "old_alone.mat", "--voltage", "5", "--seed-scheme", "index", *short)
    in_folder, alone = raw(tmp_path / "sw" / "capture_5V.mat"), raw(tmp_path / "alone.mat")
    np.testing.assert_array_equal(in_folder, alone)
    truths = [json.load(open(tmp_path / p)) for p in ("sw/capture_5V.truth.json",
                                                      "alone.truth.json")]
    assert [t.pop("capture") for t in truths] == ["capture_5V.mat", "alone.mat"]
    assert truths[0] == truths[1] and truths[0]["model"]["seed_scheme"] == "params"
    assert truths[0]["model"]["seed"] == 1
    assert not np.array_equal(raw(tmp_path / "old" / "capture_5V.mat"),
                              raw(tmp_path / "old_alone.mat"))
    discs = [read_capture(str(tmp_path / "sw" / f)).metadata["truth"]["rise_pitch_error"]
             for f in ("capture_5V.mat", "capture_12V.mat")]
    assert discs[0].size == 160 and np.std(discs[0]) > 0.003
    np.testing.assert_array_equal(discs[0], discs[1])
    assert not np.array_equal(in_folder, raw(tmp_path / "sw" / "capture_5.5V.mat")[:in_folder.size])


def params(**kw):
    return sim.Model(duration_s=0.05, seed_scheme="params", **kw)


def test_params_scheme_disc_from_the_seed_alone():
    """One seed, one disc (any voltage, the quadrature encoder's its rising edges); another
    seed, another disc; the other streams follow the capture's own parameters."""
    disc = {seed: sim.simulate(params(seed=seed, voltage_v=5.0, profile="constant:5.03"))[2]
            ["rise_pitch_error"] for seed in (1, 2)}
    assert not np.allclose(disc[1], disc[2])
    np.testing.assert_array_equal(disc[1], sim.simulate(params(seed=1, profile="ramp:2:20"))[2]
                                  ["rise_pitch_error"])
    quad = params(seed=1, profile="constant:5", quadrature=True)
    from encspeed_cli.sim import seeds
    np.testing.assert_array_equal(seeds.disc_pitch(quad, None, quad.pul), disc[1])
    a, b = (sim.simulate(params(seed=1, profile=p))[0]["data"] for p in ("ramp:2:20",
                                                                         "ramp:2.0:20.0"))
    np.testing.assert_array_equal(a, b)  # the profile's numbers, not their spelling
    c = sim.simulate(params(seed=1, profile="ramp:2:21"))[0]["data"]
    assert not np.array_equal(a, c)


def test_params_key_is_stable():
    """SHA-256 of the parameters, not hash(): the same in every process and Python."""
    from encspeed_cli.sim import seeds

    assert seeds.params_key(sim.Model(profile="constant:5.0")) == (
        633850737, 544387731, 848708389, 2635315957, 1208180537, 863104991, 4276237429,
        3266889711)
    code = ("from encspeed_cli.sim import simulate as sim; import hashlib; m = sim.Model("
            "duration_s=0.02, seed_scheme='params', voltage_v=7.0, profile='constant:9.5'); "
            "print(hashlib.sha256(sim.simulate(m)[0]['data'].tobytes()).hexdigest())")
    out = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONHASHSEED=h)).stdout for h in ("1", "2")}
    assert len(out) == 1 and len(out.pop().strip()) == 64


@pytest.mark.parametrize("ext", [".mat", ".h5", ".csv", ".hdf5"])
def test_every_format_and_truth(tmp_path, ext):
    path = str(tmp_path / f"c{ext}")
    model = sim.Model(profile="constant:12.0", duration_s=3.0 if ext != ".csv" else 1.0, seed=5)
    truth = sim.write(path, model)
    assert truth["mean_speed_rev_s"] == pytest.approx(12.0, rel=1e-3)
    cap = read_capture(path)
    assert cap.fs == 100_000.0
    if ext != ".csv":
        assert cap.channels[0].raw.dtype == np.int16
        stored = cap.metadata["truth"]
        assert stored["speed_rev_s"].size == stored["t"].size == 1000 * model.duration_s
    res = estimate_capture(cap, Settings(pul=160, dt=1e-3, reference="mt"))
    assert res.reference.speed_rev_s == pytest.approx(12.0, rel=2e-3)


def test_voltage_sweep_folder(tmp_path):
    r = encspeed_here("simulate", "-o", tmp_path / "sw", "--voltages", "3:4:0.5", "--duration",
                      "0.5s")
    assert r.returncode == 0, r.stderr
    names = sorted(os.listdir(tmp_path / "sw"))
    assert names == ["capture_3.5V.mat", "capture_3.5V.truth.json", "capture_3V.mat",
                     "capture_3V.truth.json", "capture_4V.mat", "capture_4V.truth.json"]
    cap = read_capture(str(tmp_path / "sw" / "capture_3.5V.mat"))
    assert cap.metadata["voltage"] == 3.5


def test_motor_curve():
    assert sim.motor_speed(3) == pytest.approx(2.0)
    assert sim.motor_speed(5) == pytest.approx(5.03)
    assert sim.motor_speed(24) == pytest.approx(25.0)
    assert sim.motor_speed(1.0) == 0.0
    speeds = [sim.motor_speed(v) for v in np.arange(3, 24.5, 0.5)]
    assert np.all(np.diff(speeds) > 0)


def test_seed_reproducible_and_different():
    m = sim.Model(duration_s=0.2)
    a, b = sim.simulate(m)[0]["data"], sim.simulate(m)[0]["data"]
    c = sim.simulate(sim.Model(duration_s=0.2, seed=1))[0]["data"]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_ideal_is_clean_square_wave():
    arrays, scalars, truth = sim.simulate(sim.Model(profile="constant:5", duration_s=0.5).ideal())
    x = arrays["data"]
    assert x.dtype == np.float64 and set(np.unique(x)) == {0.0, 5.0}
    assert "scale" not in scalars
    high = np.mean(x > 2.5)
    assert high == pytest.approx(0.5, abs=0.01)


@pytest.mark.parametrize("profile,lo,hi", [("ramp:2:20", 2, 20), ("step:5:10", 5, 10),
                                           ("sine:10:3:2", 7, 13)])
def test_profiles_follow_truth(profile, lo, hi):
    from encspeed_cli.capture.records import Capture, Channel

    arrays, scalars, truth = sim.simulate(sim.Model(profile=profile, duration_s=2.0).ideal())
    assert truth["speed_rev_s"].min() == pytest.approx(lo, abs=0.05)
    assert truth["speed_rev_s"].max() == pytest.approx(hi, abs=0.05)
    cap = Capture("p", [Channel("data", arrays["data"])], fs=scalars["fs"])
    (run,) = scan_capture(cap, Settings(pul=160, dt=0.01, methods=["mt"]), [(0.01, 1)],
                          keep=True).estimations
    est = run.bank.estimates()
    # an mt estimate is the mean speed over its 10 ms window: compare it with the truth at
    # the window's middle, half a window before it is known
    t = est["mt"].time / cap.fs - 0.005
    true = np.interp(t, truth["t"], truth["speed_rev_s"])
    assert np.median(np.abs(est["mt"].speed / true - 1)) < 0.01


def test_imperfections_show():
    base = sim.Model(profile="constant:10", duration_s=1.0, spikes_per_s=0)
    clean = sim.simulate(base.ideal())[0]["data"]
    real = sim.simulate(base)[0]["data"] * (20 / 4096)
    high = real[(real > 4) & (real < 6)] - 5  # samples just after an edge are still rising:
    sigma = 1.4826 * np.median(np.abs(high - np.median(high)))  # a robust sigma skips them
    assert sigma == pytest.approx(0.02, abs=0.003)
    missing = sim.Model(profile="constant:10", duration_s=1.0, missed=0.1, seed=3)
    from encspeed_cli.capture.records import Channel
    from encspeed_cli.signal.pulses import detect

    n_clean = detect(Channel("c", clean)).edges.size
    n_miss = detect(Channel("m", sim.simulate(missing)[0]["data"], gain=20 / 4096)).edges.size
    assert n_clean == pytest.approx(1600, abs=2)
    assert 0.85 * n_clean < n_miss < 0.95 * n_clean


def test_bad_options():
    r = encspeed_here("simulate", "-o", "x.mat")
    assert r.returncode == 2 and "exactly one of" in r.stderr
    r = encspeed_here("simulate", "-o", "x.mat", "--profile", "sine:1:5:1")
    assert r.returncode == 2 and "below 0" in r.stderr
    for bad in (["--seed", "-1"], ["--seed-scheme", "folder"]):
        r = encspeed_here("simulate", "-o", "x.mat", "--speed", "5", *bad)
        assert r.returncode == 2 and bad[0] in r.stderr, r.stderr
    with pytest.raises(InputError, match="seed_scheme"):
        sim.simulate(sim.Model(duration_s=0.01, seed_scheme="folder"))


def test_a_stop_and_go_profile(tmp_path):
    """stopgo:W:MOVE:REST: at rest, then trapezoid moves of MOVE s (a tenth ramping up, a
    tenth down) at W, REST s apart: each move turns W * 0.9 * MOVE, and the edges say so."""
    from encspeed_cli.sim.profiles import speed_profile

    t = np.array([0.0, 1.0, 2.9, 3.1, 3.2, 4.0, 4.9, 5.0, 6.0, 8.2])
    w = speed_profile("stopgo:10:2:3", t, 12.0)
    assert w == pytest.approx([0, 0, 0, 5, 10, 10, 5, 0, 0, 10])
    path = tmp_path / "sg.npz"
    r = encspeed_here("simulate", "-o", path, "--profile", "stopgo:10:2:3", "--duration", "12s",
                      "--ideal", "--pul", 160)
    assert r.returncode == 0, r.stderr
    from encspeed_cli.io import read_capture

    x = np.asarray(read_capture(str(path)).channels[0].raw[:], np.float64)
    rising = np.flatnonzero((x[1:] > 2.5) & (x[:-1] <= 2.5)) + 1
    moves = [np.count_nonzero((rising > a * 1e5) & (rising < (a + 2) * 1e5)) for a in (3, 8)]
    assert all(abs(m - 10 * 0.9 * 2 * 160) <= 1 for m in moves), moves
    assert np.count_nonzero((rising > 5e5) & (rising < 8e5)) == 0  # at rest, no edge
    for bad in ("stopgo:10:0:3", "stopgo:10:2", "stopgo:-1:2:3"):
        r = encspeed_here("simulate", "-o", tmp_path / "x.npz", "--profile", bad, "--force")
        assert r.returncode == 2 and r.stderr.count("error:") == 1, (bad, r.stderr)
