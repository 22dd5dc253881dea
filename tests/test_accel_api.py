"""bounds --accel (simulated ramps) and the Python API documented in the README."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from encspeed_cli import accel

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_slow_change_stays_in_bound_fast_change_leaves_it():
    rows, answers = accel.study(160, 1e-3, 1, 2.0, 25.0, [1.0, 5000.0])
    slow, fast = rows
    assert slow["estimates"] > 1000 and fast["estimates"] > 1000
    assert slow["worst_ratio"] <= 1 + 1e-9 and slow["worst_now_ratio"] <= 1 + 1e-9
    assert fast["worst_now_ratio"] > 2 and fast["out_now"] > 0.1  # its delay costs it
    assert answers == {"measured": 1.0, "now": 1.0}


def test_accel_command_json():
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "bounds", "--accel", "--pul", "160",
                        "--dt", "1ms", "--speeds", "2:25", "--accels", "1,100", "--format",
                        "json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [row["accel"] for row in doc["rows"]] == [1.0, 100.0]
    assert doc["max_accel_rev_s2"]["now"] == 1.0  # 100 rev/s^2 lags beyond the bound
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "bounds", "--accel", "--pul", "160"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--dt" in r.stderr


def test_readme_python_example_runs():
    """The README's worked example runs as written, from the repository root."""
    text = open(os.path.join(ROOT, "README.md")).read()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "the README has a python example"
    env = dict(os.environ, MPLBACKEND="Agg")
    for code in blocks:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                           env=env)
        assert r.returncode == 0, r.stderr


def test_api_facade():
    import encspeed_cli as enc

    result = enc.estimate(os.path.join(ROOT, "sample_data", "capture_5V.mat"), pul=160, dt=1e-3,
                          methods=["sync-harmonic", "period"])
    table = result.table()
    assert table["method"].tolist() == ["sync-harmonic", "period"]
    assert table["count"].dtype == np.float64 and table["count"][0] == result.rows[0]["count"]
    t = result.times_s("period")
    assert t.size == result.rows[1]["count"] and np.all(np.diff(t) > 0)
    with pytest.raises(AttributeError):
        enc.no_such_name
