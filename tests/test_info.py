"""encspeed info: the channel table, JSON and the trace figure."""

import json
import os

import pytest

from cli_run import SAMPLE, encspeed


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
