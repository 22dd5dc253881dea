"""Recordings and reference outputs made elsewhere (see tests/data/*/README.md)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from encspeed_cli.theory.bounds import sampled_bound

HERE = os.path.dirname(os.path.abspath(__file__))
TACHO = os.path.join(HERE, "data", "tachorpm")


def test_period_against_matlab_tachorpm(tmp_path):
    """encspeed's period estimates (1 pulse/rev, rpm) against MATLAB's tachorpm output.

    Tolerances from the method's bound: at fs = 1 kHz a period is measured to one sample, so
    each estimate may be off by its sampled bound (up to 158 rpm at 3000 rpm, 57 rpm rms over
    the sweep). The RMSE must stay within that rms bound, and the two curves must agree in
    shape (correlation > 0.999) over the whole 600 -> 3000 rpm sweep.
    """
    series = tmp_path / "s.csv"
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", "estimate",
                        os.path.join(TACHO, "test_input.csv"), "--pul", "1", "--dt", "1ms",
                        "--method", "period", "--series", str(series)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "time vector 'Time'" in r.stdout and "1000 Hz" in r.stdout
    ours = np.genfromtxt(series, delimiter=",", names=True, dtype=None, encoding="utf-8")
    t, rpm = ours["time_s"], ours["speed_rev_s"] * 60
    t_mid = t - 0.5 * 60 / rpm  # an interval's estimate belongs to its middle
    ref = np.loadtxt(os.path.join(TACHO, "matlab_ref_output.csv"), delimiter=",", skiprows=1)
    inside = (ref[:, 0] >= t_mid[0]) & (ref[:, 0] <= t_mid[-1])
    ours_on_ref = np.interp(ref[inside, 0], t_mid, rpm)
    matlab = ref[inside, 1]
    rmse = float(np.sqrt(np.mean((ours_on_ref - matlab) ** 2)))
    bound = np.array([sampled_bound("period", w / 60, 1000.0, 1) for w in matlab]) * matlab
    rms_bound = float(np.sqrt(np.mean(bound ** 2)))
    assert np.corrcoef(ours_on_ref, matlab)[0, 1] > 0.999
    assert rmse <= rms_bound
    assert rmse / np.ptp(ref[:, 1]) < 0.025  # under 2.5 % of the 2400 rpm range
    assert rpm[0] == pytest.approx(600, rel=0.05) and rpm[-1] == pytest.approx(3000, rel=0.05)

# The sigrok recordings (1 MHz clock, Smoothieware steppers) are tested in
# tests/test_io.py, with the .sr reader.
