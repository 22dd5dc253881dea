"""Honest zero speed: estimates decay while no pulse arrives; strict keeps the paper's."""

import json
import os

import numpy as np
import pytest

from cli_run import ROOT, encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.estimators.decay import OVERDUE

METHODS = ["fixed-space", "period", "sync-harmonic", "sync-upper", "s-method", "mt"]


def stopping_capture():
    """5 rev/s for 1 s, then stopped for 1 s (the ideal simulator)."""
    arrays, scalars, _ = sim.simulate(sim.Model(profile="step:5:0:1.0", duration_s=2.0).ideal())
    return Capture("stop", [Channel("d", arrays["data"])], fs=scalars["fs"])


@pytest.fixture(scope="module")
def both():
    cap = stopping_capture()
    kw = dict(pul=160, dt=1e-3, methods=["fixed-time", *METHODS], reference=5.0)
    return (cap, estimate_capture(cap, Settings(**kw, zero_speed="strict")),
            estimate_capture(cap, Settings(**kw, zero_speed="honest")),
            estimate_capture(cap, Settings(**kw, zero_speed="honest", min_speed=0.1)))


def test_strict_freezes_honest_decays(both):
    cap, strict, honest, _ = both
    stop = cap.fs * 1.0
    for m in METHODS:
        s, h = strict.estimates[m], honest.estimates[m]
        assert s.time.max() < stop + 2000, m  # no estimate long after the stop
        after = h.time > stop + 0.1 * cap.fs
        assert after.sum() > 500, m  # honest keeps reporting at every tick
        tail = h.speed[after]
        assert np.all(np.diff(tail) <= 0) and tail[-1] < 0.05, m  # decays towards 0
        # never above the bound one pulse angle over the elapsed time allows
        edge = np.max(h.start[after])
        assert np.all(tail <= honest.omega_lim * honest.D / (h.time[after] - edge) + 1e-12)


def test_min_speed_reports_stopped_and_rest_reads_zero_beside_its_bound(both):
    """Long after the stop every method reads 0, with --min-speed and without it (the stop is
    established); the bound stays beside the 0, positive and falling, one pulse over the time
    since the last."""
    cap, _, honest, floored = both
    for m in METHODS:
        f, h = floored.estimates[m], honest.estimates[m]
        assert np.all(f.speed[f.time > cap.fs * 1.9] == 0), m
        late = h.time > cap.fs * 1.9
        assert late.sum() > 50 and np.all(h.speed[late] == 0), m
        bound = h.bound[late]
        assert np.all(bound > 0) and np.all(np.diff(bound) < 0), m
        edge = np.max(h.start[late])
        assert np.allclose(bound, honest.omega_lim * honest.D / (h.time[late] - edge)), m


def test_steady_speed_adds_nothing():
    # 7.3 rev/s is 1.17 omega_lim: sync-upper reads 12.5, far above; still nothing is added
    arrays, scalars, _ = sim.simulate(sim.Model(profile="constant:7.3", duration_s=2.0))
    cap = Capture("c", [Channel("d", arrays["data"], gain=scalars["scale"])], fs=scalars["fs"])
    kw = dict(pul=160, dt=1e-3, methods=METHODS)
    a = estimate_capture(cap, Settings(**kw, zero_speed="strict"))
    b = estimate_capture(cap, Settings(**kw))
    assert a.rows == b.rows and sum(b.decayed.values()) == 0


def test_decay_starts_when_overdue(both):
    cap, strict, honest, _ = both
    h, s = honest.estimates["period"], strict.estimates["period"]
    first_decay = h.time[np.isin(h.time, s.time, invert=True)].min()
    last_pulse, period = s.time.max(), 100_000 / (5 * 160)
    assert first_decay - last_pulse == pytest.approx(OVERDUE * period, abs=honest.D + 1)


def test_json_says_which(tmp_path):
    path = tmp_path / "stop.h5"
    assert encspeed_here("simulate", "-o", path, "--profile", "step:5:0:0.5", "--duration", "1s",
                         "--ideal").returncode == 0
    args = ["estimate", path, "--pul", "160", "--dt", "1ms", "--format", "json", "--reference",
            "5"]
    honest = json.loads(encspeed_here(*args, "--min-speed", "0.2").stdout)
    strict = json.loads(encspeed_here(*args, "--zero-speed", "strict").stdout)
    assert honest["zero_speed"]["mode"] == "honest" and honest["zero_speed"]["min_speed_rev_s"] == 0.2
    assert honest["zero_speed"]["decay_estimates"]["period"] > 400
    assert strict["zero_speed"] == {"mode": "strict", "min_speed_rev_s": None,
                                    "decay_estimates": {}}
    h = {r["method"]: r for r in honest["estimates"]}
    assert h["period"]["min_rev_s"] == 0.0  # reported as stopped


@pytest.mark.parametrize("chunk", [333, 10_007])
def test_decay_does_not_depend_on_chunks(both, monkeypatch, chunk):
    cap, _, honest, _ = both
    monkeypatch.setattr("encspeed_cli.capture.columns.CHUNK", chunk)
    again = estimate_capture(cap, Settings(pul=160, dt=1e-3, methods=["fixed-time", *METHODS],
                                           reference=5.0))
    assert again.rows == honest.rows
    for m in METHODS:
        assert again.estimates[m].time.tolist() == honest.estimates[m].time.tolist()
        assert again.estimates[m].speed.tolist() == honest.estimates[m].speed.tolist()


def test_a_tick_has_one_estimate_at_most():
    """The Smoothieware Y line stops after its moves: mt reports the last pulse at the tick
    (3.85 s) where the next one is already overdue; the measured estimate stands there and the
    decay starts at the next tick, so no method has two estimates at one time."""
    path = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    result = estimate_capture(path, Settings(pul=80, dt=0.01, channel="3",
                                             methods="mt,s-method,sync-harmonic,period"))
    for name, est in result.estimates.items():
        assert np.all(np.diff(est.time) > 0), name
    mt = result.estimates["mt"]
    at = np.flatnonzero(mt.time == int(3.85 * result.capture.fs))
    assert at.size == 1 and mt.speed[at[0]] == pytest.approx(28.2965, rel=1e-4)
    assert result.decayed["mt"] > 0


def test_the_readme_table_of_a_stop(both):
    """The values the README's honest-zero-speed table gives: the bound while the pulse is
    overdue, then 0 with the bound beside it once the stop is established (4.5 intervals of
    1.25 ms after the last pulse)."""
    cap, strict, honest, _ = both
    for m in ("period", "mt", "sync-harmonic"):
        h = honest.estimates[m]
        at = {T: np.searchsorted(h.time, T * cap.fs, side="right") - 1
              for T in (1.003, 1.01, 1.05, 1.9)}
        assert round(float(h.speed[at[1.003]]), 3) == 1.990
        assert [float(h.speed[at[T]]) for T in (1.01, 1.05, 1.9)] == [0.0, 0.0, 0.0]
        assert [round(float(h.bound[at[T]]), 4) for T in (1.01, 1.05, 1.9)] == \
            [0.561, 0.1222, 0.0069]
        s = strict.estimates[m]
        assert round(float(s.speed[-1]), 3) == (4.167 if m == "sync-harmonic" else 5.0)
