"""The Python API: the lazy top-level names and the README's Python example."""

import os
import re
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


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
