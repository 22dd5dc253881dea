"""bounds --accel: how fast the speed may change (simulated triangle sweeps)."""

import json

from encspeed_cli.analysis import accel
from cli_run import encspeed_here

def test_slow_change_stays_in_bound_fast_change_leaves_it():
    study = accel.study(160, 1e-3, [2.0, 25.0], [1.0, 5000.0])
    rows, answers = study.rows, study.answers
    slow, fast = rows
    assert slow["estimates"] > 1000 and fast["estimates"] > 1000
    assert slow["worst_ratio"] <= 1 + 1e-9 and slow["worst_now_ratio"] <= 1 + 1e-9
    assert fast["worst_now_ratio"] > 2 and fast["out_now"] > 0.1  # its delay costs it
    assert answers == {"measured": 1.0, "now": 1.0}


def test_accel_command_json():
    r = encspeed_here("bounds", "--accel", "--pul", "160", "--dt", "1ms", "--speeds", "2:25",
                      "--accels", "1,100", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert [row["accel"] for row in doc["rows"]] == [1.0, 100.0]
    assert doc["max_accel_rev_s2"]["now"] == 1.0  # 100 rev/s^2 lags beyond the bound
    r = encspeed_here("bounds", "--accel", "--pul", "160")
    assert r.returncode == 2 and "--dt" in r.stderr
