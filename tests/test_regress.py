"""encspeed regress: passes on the shipped sample data, catches drift, --update rewrites."""

import json
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def regress(*args):
    return subprocess.run([sys.executable, "-m", "encspeed_cli", "regress", *args],
                          capture_output=True, text=True)


def make_folder(tmp_path):
    folder = tmp_path / "reg"
    folder.mkdir()
    shutil.copy(os.path.join(ROOT, "sample_data", "capture_6V5.csv"), folder)
    (folder / "regress.toml").write_text(
        '[defaults]\npul = 160\n\n[[case]]\nname = "a"\ncapture = "capture_6V5.csv"\n'
        'dt = "1ms"\nmethods = "sync-harmonic,period"\n')
    return folder


def test_update_then_clean_then_drift(tmp_path):
    folder = make_folder(tmp_path)
    r = regress(str(folder))
    assert r.returncode == 1 and "drift" in r.stdout  # no expected.json yet
    r = regress(str(folder), "--update")
    assert r.returncode == 0 and "updated" in r.stdout
    assert regress(str(folder)).returncode == 0
    path = folder / "expected.json"
    doc = json.loads(path.read_text())
    case = doc["cases"]["a"]
    assert case["sync-harmonic.count"] > 0 and len(case["sync-harmonic.sequence_sha256"]) == 64
    case["period.mean_rev_s"] *= 1 + 1e-6  # beyond rel_tol 1e-9
    case["sync-harmonic.count"] += 1
    path.write_text(json.dumps(doc))
    r = regress(str(folder))
    assert r.returncode == 1
    assert "period.mean_rev_s" in r.stdout and "sync-harmonic.count" in r.stdout


def test_within_tolerance_is_not_drift(tmp_path):
    folder = make_folder(tmp_path)
    assert regress(str(folder), "--update").returncode == 0
    path = folder / "expected.json"
    doc = json.loads(path.read_text())
    doc["cases"]["a"]["period.mean_rev_s"] *= 1 + 1e-12
    path.write_text(json.dumps(doc))
    assert regress(str(folder)).returncode == 0


def test_missing_toml_is_input_error(tmp_path):
    r = regress(str(tmp_path))
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "regress.toml" in r.stderr


def test_shipped_sample_data_passes():
    r = regress(os.path.join(ROOT, "sample_data"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no drift" in r.stdout
