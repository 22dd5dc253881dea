"""Diagnostics: duty cycle, missed and extra pulses, per-slot pitch error, repair."""

import json
import os

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here
from encspeed_cli.sim import simulate as sim
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.pulses import scan
from encspeed_cli.signal.quality import Quality


def capture(**kw):
    model = sim.Model(**{"profile": "constant:10", "duration_s": 3.0, **kw})
    arrays, scalars, truth = sim.simulate(model)
    ch = Channel("d", arrays["data"], gain=scalars["scale"])
    return Capture("sim", [ch], fs=scalars["fs"]), truth


def test_clean_capture_reports_nothing_wrong():
    cap, truth = capture(missed=0.0, spikes_per_s=0.0)
    q = Quality(slots=160)
    scan(cap.channels[0], quality=q)
    r = q.report()
    assert r["missed_pulses"] == 0 and r["extra_pulses"] == 0
    assert r["duty_cycle"] == pytest.approx(0.48, abs=0.005)


@pytest.mark.parametrize("seed", [1, 2])
def test_missed_pulses_found_and_put_back(seed):
    cap, truth = capture(missed=0.01, seed=seed)
    true_missed = int(truth["missed_pulses"][0])
    assert true_missed > 10
    q = Quality(slots=160, repair=True)
    p = scan(cap.channels[0], quality=q, keep=True)
    assert q.missed == true_missed and q.repaired == true_missed
    assert p.count == 3 * 10 * 160 - true_missed  # found
    assert p.edges.size == 3 * 10 * 160  # every slot pass is back
    intervals = np.diff(p.edges)
    assert intervals.max() < 1.2 * np.median(intervals)


def test_extra_pulses_counted():
    cap, _ = capture(spikes_per_s=0.0)
    x = np.asarray(cap.channels[0].raw).copy()
    low = np.flatnonzero(x < 100)[5000::4000][:12]  # in low runs, after 8 intervals
    x[low] = 1000
    q = Quality()
    scan(Channel("d", x, gain=cap.channels[0].gain), quality=q)
    assert q.extra == 12


def test_pitch_error_matches_the_disc():
    """Per-slot pitch error against the simulator's own disc (no ripple, so only the disc).
    The speed is not commensurate with the sample rate: at exactly 10 rev/s a revolution is
    10000 samples and each slot's one-sample quantisation would repeat every revolution."""
    cap, truth = capture(ripple=0.0, pitch_error=0.01, duration_s=8.0, profile="constant:10.37")
    q = Quality(slots=160)
    scan(cap.channels[0], quality=q)
    got = np.array(q.report()["pitch_error"]["per_slot"])
    p = truth["rise_pitch_error"]
    want = p - np.roll(p, 1)  # interval into slot i: from edge i-1 to edge i
    want = (1 + want) / np.mean(1 + want) - 1
    best = max(np.corrcoef(np.roll(got, s), want)[0, 1] for s in range(160))
    assert best > 0.98
    assert q.report()["pitch_error"]["rms"] == pytest.approx(np.sqrt(np.mean(want ** 2)), rel=0.1)


@pytest.mark.parametrize("chunk", [97, 1000, 1 << 22])
def test_quality_does_not_depend_on_chunks(monkeypatch, chunk):
    cap, _ = capture(missed=0.01, duration_s=1.0)
    settings = Settings(pul=160, dt=1e-3, repair_missing=True, reference="mt")
    ref = estimate_capture(cap, settings)
    monkeypatch.setattr("encspeed_cli.capture.columns.CHUNK", chunk)
    got = estimate_capture(cap, settings)
    assert got.as_json()["quality"] == ref.as_json()["quality"]
    assert got.rows == ref.rows


def test_repair_through_the_cli(tmp_path):
    path = tmp_path / "m.h5"
    assert encspeed_here("simulate", "-o", path, "--speed", "10", "--missed", "0.01",
                         "--duration", "3s").returncode == 0
    truth = json.load(open(tmp_path / "m.truth.json"))
    args = ["estimate", path, "--pul", "160", "--dt", "5ms", "--method", "period,sync-harmonic",
            "--format", "json"]
    plain = json.loads(encspeed_here(*args).stdout)
    fixed = json.loads(encspeed_here(*args, "--repair-missing").stdout)
    assert plain["quality"]["missed_pulses"] > 0 and plain["quality"]["repaired_pulses"] is None
    assert fixed["quality"]["repaired_pulses"] == plain["quality"]["missed_pulses"]
    per = {r["method"]: r for r in plain["estimates"]}
    fix = {r["method"]: r for r in fixed["estimates"]}
    assert fix["period"]["max_abs_rel_error"] < per["period"]["max_abs_rel_error"] / 5
    assert fixed["edges"] == plain["edges"]  # found; the put-back ones count in edges_used
    assert fixed["edges_used"] == plain["edges"] + fixed["quality"]["repaired_pulses"]
    assert abs(fixed["reference"]["speed_rev_s"] / truth["mean_speed_rev_s"] - 1) < 1e-3


def _judged(edges, chunk=50):
    q = Quality(repair=True, fs=1000.0)
    out = [q.edges(np.asarray(edges[a:a + chunk], np.int64)) for a in range(0, len(edges), chunk)]
    return q, np.concatenate(out + [q.finish()])


def test_a_stop_is_a_stop_not_missed_pulses():
    edges = list(range(0, 1000, 10)) + list(range(5000, 6000, 10))  # 4 s at rest between
    q, out = _judged(edges)
    assert q.missed == 0 and q.extra == 0 and out.tolist() == edges
    assert q.report()["stops"] == {"count": 1, "total_s": 4.01}
    assert q.report(n=9000)["stops"] == {"count": 1, "total_s": 4.01, "before_first_s": 0.0,
                                         "after_last_s": 3.009}


def test_rest_before_the_first_edge_and_after_the_last():
    edges = list(range(2000, 3000, 10))  # 2 s at rest, 1 s of pulses, 1 s at rest
    q, _ = _judged(edges)
    assert q.report(n=4000)["stops"] == {"count": 0, "total_s": 0.0, "before_first_s": 2.0,
                                         "after_last_s": 1.009}
    q, _ = _judged(list(range(5, 4000, 10)))  # pulses to the ends: no rest
    stops = q.report(n=4000)["stops"]
    assert stops["before_first_s"] == 0.0 and stops["after_last_s"] == 0.0


def test_ramps_and_a_dwell_are_not_missed_pulses():
    t = np.cumsum(np.linspace(100, 400, 300)).astype(np.int64)  # decelerating: intervals grow
    dwell = t[-1] + np.cumsum([800] * 6)  # six intervals at twice the pace, then on again
    again = dwell[-1] + np.cumsum(np.linspace(400, 100, 100)).astype(np.int64)
    q, out = _judged(np.concatenate([t, dwell, again]).tolist())
    assert (q.missed, q.extra, q.stops) == (0, 0, 0) and out.size == t.size + 6 + again.size


def test_one_missed_pulse_among_steady_ones_is_found_in_any_chunking():
    edges = np.arange(0, 20_000, 100)
    broken = np.delete(edges, 77)
    for chunk in (1, 7, 1000):
        q, out = _judged(broken.tolist(), chunk)
        assert q.missed == 1 and q.repaired == 1 and out.tolist() == edges.tolist()


@pytest.mark.parametrize("probe", ["3", "5"])
def test_step_generators_are_not_missing_pulses(probe):
    """The Smoothieware STEP lines (tests/data/sigrok): ramps, dwells and the generator's
    timing jitter, recorded directly: nothing missed, nothing extra."""
    import os

    from encspeed_cli.io import read_capture

    path = os.path.join(os.path.dirname(__file__), "data", "sigrok", "smoothieware",
                        "smoothieware.sr")
    q = Quality(slots=80, fs=12e6)
    scan(read_capture(path).channel(probe), quality=q)
    assert q.missed == 0 and q.extra == 0


def test_a_stop_does_not_pollute_the_pitch_error():
    """16 slots with a known pitch error, 40 revolutions, a rest within the next slot, 40
    more: the per-slot error comes back to 1e-3 of a pitch (the stop's interval and the
    revolution after it would read as tens of per cent if they were counted)."""
    S = 16
    pitch = np.random.default_rng(4).normal(0, 0.01, S)
    pitch -= pitch.mean()
    intervals = np.tile(1000 * (1 + pitch), 81)  # 81 revolutions of 16 s at 1 kHz
    intervals[40 * S] = 3_000_000  # the shaft rests 3000 s within slot 0 of revolution 41
    edges = np.concatenate([[0], np.cumsum(intervals)]).astype(np.int64)
    q = Quality(slots=S, fs=1000.0)
    for a in range(0, edges.size, 97):
        q.edges(edges[a:a + 97])
    q.finish()
    report = q.report()
    assert report["stops"]["count"] == 1 and report["missed_pulses"] == 0
    got = np.array(report["pitch_error"]["per_slot"])
    assert np.abs(got - pitch).max() < 1e-3, np.abs(got - pitch).max()


def test_a_quality_that_only_looks_runs_beside_the_scan_with_the_same_report(monkeypatch):
    """Without repair the diagnostics run on a thread of their own, chunk by chunk in order:
    the report is the one of running them in the scan's own thread, and an error in them is
    raised by the scan, with the thread gone."""
    import threading

    from encspeed_cli.signal import pulses

    x = np.where((np.arange(60_000) % 41) < 20, 5.0, 0.0)
    x[np.arange(5_000, 60_000, 7_919)[:, None] + np.arange(41)] = 0.0  # pulses lost
    channel = Channel("enc", x)
    beside = scan(channel, quality=Quality(slots=16), chunk=3000).quality

    class Inline:  # the same calls, in this thread
        def __init__(self):
            self.names = []

        def submit(self, fn, *args):
            self.names.append(threading.current_thread().name)
            fn(*args)

        def close(self):
            pass

    with monkeypatch.context() as m:
        m.setattr(pulses, "_Ordered", Inline)
        assert scan(channel, quality=Quality(slots=16), chunk=3000).quality == beside
    assert beside["missed_pulses"] > 0

    calls = []

    def failing(self, e):  # fails from the third chunk on: the first failure is the error
        calls.append(threading.current_thread().name)
        if len(calls) >= 3:
            raise RuntimeError(f"diagnostics failed at call {len(calls)}")
        return e

    monkeypatch.setattr(Quality, "edges", failing)
    with pytest.raises(RuntimeError, match="diagnostics failed at call 3$"):
        scan(channel, quality=Quality(slots=16), chunk=3000)
    assert len(calls) >= 3 and all(name.startswith("encspeed-quality") for name in calls)
    assert not [t for t in threading.enumerate() if t.name.startswith("encspeed-quality")]


def test_no_pitch_error_on_step_lines_or_a_changing_speed(tmp_path):
    """A STEP line (by name, duty or --step-dir) has no disc; a stop-and-go capture's
    intervals differ by the acceleration, not by a pattern of the slots: both report a null
    pitch error with the reason. The duty leaves the stops out (the disc's 48 %). A steady
    disc's pitch error repeats every revolution and is still reported."""
    from encspeed_cli.signal.pitch import step_name, step_reason

    assert step_name("STEP (Y axis)") and step_name("x_pul") and step_name("Step")
    assert not step_name("stepper") and not step_name("pulse") and not step_name("A")
    assert "duty 0.2 % < 10 %" in step_reason("5", False, 0.002)
    assert step_reason("A", False, 0.48) is None
    grbl = os.path.join(ROOT, "tests", "data", "sigrok", "grbl_cnc", "grbl_cnc_2.sr")
    q = json.loads(encspeed_here("info", grbl, "--pul", 80, "--format", "json").stdout)["quality"]
    assert q["pitch_error"] is None and q["pitch_error_reason"].startswith("step line (its name")
    stopgo = tmp_path / "stopgo.h5"
    assert encspeed_here("simulate", "--profile", "stopgo:10:2:3", "--duration", "20s", "-o",
                         stopgo).returncode == 0
    r = encspeed_here("info", stopgo, "--pul", 160)
    assert "no pitch error: no pattern repeating every revolution" in r.stdout, r.stdout
    q = json.loads(encspeed_here("info", stopgo, "--pul", 160, "--format", "json").stdout)["quality"]
    assert q["pitch_error"] is None and abs(q["duty_cycle"] - 0.48) < 0.01
    steady = json.loads(encspeed_here("info", os.path.join(SAMPLE, "capture_7V.h5"), "--pul", 160,
                                      "--format", "json").stdout)["quality"]
    assert steady["pitch_error"]["revolutions"] > 10 and steady["pitch_error_reason"] is None


@settings(max_examples=300, deadline=None)
@given(t=st.floats(-60, 60, allow_nan=False), nu=st.integers(1, 700))
def test_the_student_tail_is_scipy_s(t, nu):
    """The closed form the pitch test's p-value takes (no scipy.stats import at run time):
    scipy's to 1e-9 relative, and to 1e-14 absolute in the tails, where ``1 - A`` loses
    the digits of A's rounding (1.9e-15 at worst over nu 1-700, t -60..60 on a grid)."""
    from scipy.stats import t as student

    from encspeed_cli.signal.pitch import student_sf

    want = float(student.sf(t, nu))
    assert abs(student_sf(t, nu) - want) <= 1e-14 + 1e-9 * want
