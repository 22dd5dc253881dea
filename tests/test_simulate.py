"""The simulator: reproducible sample data, truth, every format, profiles, imperfections."""

import json
import os
import shlex
import subprocess
import sys

import numpy as np
import pytest

from encspeed_cli import simulate as sim
from encspeed_cli.analysis import Settings, estimate_capture, scan_capture
from encspeed_cli.io import read_capture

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
        r = subprocess.run([sys.executable, "-m", "encspeed_cli", *argv], capture_output=True,
                           text=True)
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
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "simulate", "-o", str(tmp_path / "sw"),
                        "--voltages", "3:4:0.5", "--duration", "0.5s"], capture_output=True,
                       text=True)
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
    from encspeed_cli.capture import Capture, Channel

    arrays, scalars, truth = sim.simulate(sim.Model(profile=profile, duration_s=2.0).ideal())
    assert truth["speed_rev_s"].min() == pytest.approx(lo, abs=0.05)
    assert truth["speed_rev_s"].max() == pytest.approx(hi, abs=0.05)
    cap = Capture("p", [Channel("data", arrays["data"])], fs=scalars["fs"])
    _, _, (run,), _ = scan_capture(cap, Settings(pul=160, dt=0.01, methods=["mt"]), [(0.01, 1)],
                                keep=True)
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
    from encspeed_cli.capture import Channel
    from encspeed_cli.pulses import detect

    n_clean = detect(Channel("c", clean)).edges.size
    n_miss = detect(Channel("m", sim.simulate(missing)[0]["data"], gain=20 / 4096)).edges.size
    assert n_clean == pytest.approx(1600, abs=2)
    assert 0.85 * n_clean < n_miss < 0.95 * n_clean


def test_bad_options():
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "simulate", "-o", "x.mat"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "exactly one of" in r.stderr
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "simulate", "-o", "x.mat",
                        "--profile", "sine:1:5:1"], capture_output=True, text=True)
    assert r.returncode == 2 and "below 0" in r.stderr
