"""encspeed sweep, bounds and info, through real subprocesses and the library."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from encspeed_cli import sweep as sw
from encspeed_cli.bounds import design, paper_bound, sampled_bound, segment_edges

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "sample_data")


def encspeed(*args, **kw):
    return subprocess.run([sys.executable, "-m", "encspeed_cli", *map(str, args)],
                          capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Four short simulated captures, one broken file and one that is not a capture."""
    d = tmp_path_factory.mktemp("sweep")
    r = encspeed("simulate", "-o", d, "--voltages", "4,9,15,22", "--duration", "2.5s")
    assert r.returncode == 0, r.stderr
    (d / "capture_30V.mat").write_bytes(b"MATLAB 5.0 MAT-file broken" + bytes(300))
    (d / "notes.txt").write_text("not a capture")
    return d


@pytest.mark.parametrize("name,volts", [("capture_5.5V.mat", 5.5), ("5V5.h5", 5.5),
                                        ("7V.csv", 7.0), ("run_12v_b.mat", 12.0),
                                        ("capture.mat", None), ("v2_data.csv", None)])
def test_voltage_from_name(name, volts):
    assert sw.voltage_from_name(name) == volts


def test_sweep_rows_failure_and_skips(folder, tmp_path):
    out = tmp_path / "rows.csv"
    r = encspeed("sweep", folder, "--pul", 160, "--dt", "1ms,5ms", "-k", "1,40", "--method",
                 "sync-harmonic,mt", "-o", out, "--jobs", 2)
    assert r.returncode == 1  # one capture failed
    assert "failed" in r.stderr and "capture_30V.mat" in r.stderr
    assert "skipped" in r.stderr and "notes.txt" in r.stderr
    rows = list(csv.DictReader(open(out)))
    assert len(rows) == 4 * 2 * 2 * 2
    for field in sw.ROW_FIELDS[:15]:
        assert field in rows[0]
    assert sorted({float(r["voltage_v"]) for r in rows}) == [4, 9, 15, 22]
    truth = json.load(open(folder / "capture_9V.truth.json"))["mean_speed_rev_s"]
    ref = {float(r["reference_rev_s"]) for r in rows if "9V" in r["capture"]}
    assert len(ref) == 1 and ref.pop() == pytest.approx(truth, rel=1e-3)
    assert "sweep summary" in r.stdout


@pytest.mark.parametrize("ext", [".json", ".h5"])
def test_sweep_outputs_and_plot(folder, tmp_path, ext):
    out, png = tmp_path / f"rows{ext}", tmp_path / "fig.png"
    files = [folder / "capture_4V.mat", folder / "capture_22V.mat"]
    r = encspeed("sweep", *files, "--pul", 160, "--dt", "1ms,2ms", "--method", "all",
                 "-o", out, "--plot", png, "--jobs", 1)
    assert r.returncode == 0, r.stderr
    rows = sw.read_rows(str(out))
    assert len(rows) == 2 * 2 * 8
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 30_000


def test_jobs_1_and_2_give_the_same_rows(folder, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = ["--pul", 160, "--dt", "1ms,10ms", "-k", "1,40", "--method", "all"]
    encspeed("sweep", folder, *args, "-o", a, "--jobs", 1)
    encspeed("sweep", folder, *args, "-o", b, "--jobs", 2)
    assert json.loads(a.read_text())["rows"] == json.loads(b.read_text())["rows"]


def test_resume_after_sigkill_matches_uninterrupted(tmp_path):
    """Kill a sweep halfway with SIGKILL: its output is readable and complete up to the last
    finished capture, and --resume finishes it with the same result as one clean run."""
    d = tmp_path / "caps"
    assert encspeed("simulate", "-o", d, "--voltages", "3:24:3", "--duration",
                    "3s").returncode == 0
    args = [d, "--pul", 160, "--dt", "1ms,2ms,5ms", "-k", "1,40", "--method", "all",
            "--jobs", 1]
    clean = tmp_path / "clean.csv"
    assert encspeed("sweep", *args, "-o", clean).returncode == 0
    out = tmp_path / "killed.csv"
    proc = subprocess.Popen([sys.executable, "-m", "encspeed_cli", "sweep", *map(str, args),
                             "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline:
        if out.exists() and len(sw.read_rows(str(out))) >= 2 * 48:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = sw.read_rows(str(out))
    assert 0 < len(partial) < 8 * 48 and len(partial) % 48 == 0  # whole captures only
    r = encspeed("sweep", *args, "-o", out, "--resume")
    assert r.returncode == 0, r.stderr
    assert "resumed" in r.stderr
    assert out.read_text() == clean.read_text()


def test_existing_output_without_resume_or_force(folder, tmp_path):
    out = tmp_path / "x.csv"
    out.write_text("old")
    r = encspeed("sweep", folder / "capture_4V.mat", "--pul", 160, "--dt", "1ms", "-o", out)
    assert r.returncode == 2 and "exists" in r.stderr and out.read_text() == "old"


def test_bad_sweep_options(folder):
    r = encspeed("sweep", folder, "--pul", 160, "--dt", "1ms,zz")
    assert r.returncode == 2 and "Error" in r.stderr
    r = encspeed("sweep", folder, "--pul", 160, "--dt", "1ms", "-k", "0")
    assert r.returncode == 2
    r = encspeed("sweep", folder / "notes.txt", "--pul", 160, "--dt", "1ms")
    assert r.returncode == 2 and "no captures" in r.stderr


class TestBoundsCommand:
    def test_table_json(self):
        r = encspeed("bounds", "--pul", 160, "--dt", "1ms", "-k", 40, "--speeds", "5:30:5",
                     "--format", "json", "--method", "sync-harmonic,fixed-time")
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        assert doc["omega_lim_rev_s"] == pytest.approx(250)
        assert [row["speed_rev_s"] for row in doc["rows"]] == [5, 10, 15, 20, 25, 30]
        assert doc["rows"][1]["sync-harmonic.paper"] == pytest.approx(1 / 51)
        assert doc["rows"][0]["fixed-time.paper"] is None
        assert 250 / 10 in doc["segment_edges_rev_s"]

    def test_plot(self, tmp_path):
        png = tmp_path / "b.png"
        r = encspeed("bounds", "--pul", 160, "--dt", "1ms", "--speeds", "1:30:1", "--plot", png)
        assert r.returncode == 0 and png.stat().st_size > 20_000

    def test_target_design(self):
        rows = design(160, 2.0, 25.0, 0.01, 1e5, ks=[1, 40])
        by_k = {r["k"]: r for r in rows}
        # k = 1 needs 50 pulses per dt at 2 rev/s: dt >= 50 / (160 * 2) = 156.25 ms
        assert by_k[1]["dt_s"] == pytest.approx(0.15625) and by_k[1]["regime"] == "high"
        for r in rows:
            assert max(r["paper"], r["sampled"]) <= 0.01
            D = r["D"]
            omega_lim = r["k"] / (160 * r["dt_s"])
            for w in np.linspace(2, 25, 300):
                assert sampled_bound("sync-harmonic", w, omega_lim, D) <= 0.01 + 1e-12
        # one sample less would break it for k = 1
        worse = 15624
        omega_lim = 1 / (160 * worse * 1e-5)
        assert max(paper_bound("sync-harmonic", w, omega_lim) for w in [2.0]) > 0.01
        r = encspeed("bounds", "--pul", 160, "--target", "1%", "--speeds", "2:25", "-k", 40)
        assert r.returncode == 0 and "smallest dt" in r.stdout

    def test_segment_edges(self):
        assert segment_edges(1, 30, 6.25)[:3] == [1.0416666666666667, 1.25, 1.5625]
        assert 25.0 in segment_edges(1, 30, 6.25)


def test_info_table_json_plot(tmp_path):
    png = tmp_path / "t.png"
    r = encspeed("info", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160, "--plot", png)
    assert r.returncode == 0, r.stderr
    assert "int16" in r.stdout and "fs = 100000 Hz in the file" in r.stdout
    assert png.stat().st_size > 20_000
    doc = json.loads(encspeed("info", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160,
                              "--format", "json").stdout)
    assert doc["edges"] == 8047 and doc["speed_rev_s"] == pytest.approx(5.03, rel=2e-3)
    assert doc["conditioning"]["low_v"] == pytest.approx(0, abs=0.05)


def test_progress_bar_on_a_terminal_quiet_otherwise(folder):
    """Under a pseudo-terminal the sweep draws a rich progress bar; in a pipe it does not."""
    import pty

    args = [sys.executable, "-m", "encspeed_cli", "sweep", str(folder / "capture_4V.mat"),
            str(folder / "capture_9V.mat"), "--pul", "160", "--dt", "1ms", "--method",
            "sync-harmonic", "--jobs", "1"]
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    proc.wait()
    os.close(master)
    text = out.decode(errors="replace")
    assert proc.returncode == 0 and "2/2" in text and "━" in text
    assert "sync-harmonic" in text  # the summary's method column is not truncated
    piped = encspeed(*args[3:])
    assert "━━━━━━━━━━━━━━━━━━━━" not in piped.stderr and "2/2" not in piped.stderr
