"""The error bounds (docs/method.md §3): worked figures, properties on constant-speed data, and
the bounds command (table, figure, design)."""

import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

import oneshot
from encspeed_cli import estimators
from encspeed_cli.bounds import design, paper_bound, sampled_bound, segment_edges
from cli_run import encspeed
from encspeed_cli.estimators import sync


class TestWorkedFigures:
    def test_reference_run_pul160_dt2s(self):
        omega_lim = 1 / (160 * 2.0)
        assert round(paper_bound("sync-harmonic", 2.0, omega_lim) * 100, 3) == 0.078
        assert round(paper_bound("sync-harmonic", 24.0, omega_lim) * 100, 4) == 0.0065

    def test_k40_dt1ms_under_10_percent_below_30(self):
        omega_lim = 40 / (160 * 1e-3)
        assert omega_lim == pytest.approx(250.0)
        speeds = np.arange(0.5, 30.0, 0.01)
        worst = max(paper_bound("sync-harmonic", w, omega_lim) for w in speeds)
        assert worst < 0.10
        assert worst == pytest.approx(1 / 17)  # N = 8 just below 250/8 = 31.25

    @pytest.mark.parametrize("n", [1, 2, 3, 7, 40])
    def test_table_high_speed(self, n):
        w = n + 0.5
        assert paper_bound("fixed-time", w, 1.0) == pytest.approx(1 / n)
        assert paper_bound("sync-upper", w, 1.0) == pytest.approx(1 / n)
        assert paper_bound("sync-lower", w, 1.0) == pytest.approx(1 / (n + 1))
        assert paper_bound("sync-harmonic", w, 1.0) == pytest.approx(1 / (2 * n + 1))
        ratio = paper_bound("sync-harmonic", w, 1.0) / paper_bound("sync-upper", w, 1.0)
        assert ratio == pytest.approx(n / (2 * n + 1)) and ratio < 0.5
        assert paper_bound("fixed-space", w, 1.0) is None

    @pytest.mark.parametrize("N", [1, 2, 5])
    def test_table_low_speed(self, N):
        w = 1 / (N + 0.5)
        assert paper_bound("fixed-space", w, 1.0) == pytest.approx(1 / N)
        assert paper_bound("sync-harmonic", w, 1.0) == pytest.approx(1 / (2 * N + 1))
        assert paper_bound("fixed-time", w, 1.0) is None
        for m in ("period", "s-method", "mt"):
            assert paper_bound(m, w, 1.0) is None


class TestSampledBound:
    def test_spec_example_5_03_rev_s(self):
        # the bundled 5 V capture: 5.03 rev/s at dt = 1 ms, 10 us: 0.1716
        assert sampled_bound("sync-harmonic", 5.03, 6.25, 100) == pytest.approx(0.17164, abs=1e-5)

    @staticmethod
    def worst_excess(lo, hi, D=100):
        """Largest sampled / paper bound of sync-harmonic over speeds in [lo, hi) omega_lim."""
        return max(sampled_bound("sync-harmonic", r, 1.0, D) /
                   paper_bound("sync-harmonic", r, 1.0) for r in np.linspace(lo, hi, 4001)[:-1])

    def test_exceeds_paper_just_below_omega_lim_by_about_4_percent(self):
        assert 1.03 < self.worst_excess(0.9, 1.0) < 1.05

    def test_exceeds_by_about_10_percent_below_10_omega_lim(self):
        # (2n + 1)(n + 2) = 209 > D + 1 at n = 9
        assert 1.08 < self.worst_excess(9.9, 10.0) < 1.12

    def test_equals_paper_far_from_boundaries_at_integer_period(self):
        # exactly 25 samples per pulse at D = 100: 1/(2n+1) = 1/9 is made and is the worst
        assert sampled_bound("sync-harmonic", 4.0, 1.0, 100) == pytest.approx(1 / 9)

    def test_period_is_one_sample(self):
        # 124.25 samples per pulse: intervals of 124 or 125 samples
        assert sampled_bound("period", 100 / 124.25, 1.0, 100) == pytest.approx(
            max(0.25 / 124, 0.75 / 125))


def constant_train(P, phase, n):
    """Edges at ceil(phase + m P) for a train that began before the capture, computed
    exactly: P and phase are taken as fractions (to 1e-7), so a true edge that falls on a
    sample is seen there and not one sample late through float rounding."""
    from fractions import Fraction

    Pf = Fraction(P).limit_denominator(10**7)
    ph = Fraction(phase).limit_denominator(10**7)
    den = Pf.denominator * ph.denominator
    a, b = ph.numerator * Pf.denominator, Pf.numerator * ph.denominator  # (a + m b) / den
    m = np.arange(-int(phase / P) - 2, int((n - phase) / P) + 2, dtype=np.int64)
    e = -((-(a + m * b)) // den)  # exact ceil
    return e[(e > 0) & (e < n)]


@settings(max_examples=300, deadline=None)
@given(D=st.integers(1000, 100_000), P=st.integers(20, 400_000), phase=st.integers(0, 400_000))
def test_exact_edges_lower_true_upper_and_minimax(D, P, phase):
    """With exact edge times (integer times on a fine grid, so ties are exact):
    sync-lower <= w <= sync-upper and sync-harmonic's error <= 1/(2n+1)."""
    r = D / P  # speed in limit speeds
    n = 40 * P + 5 * D
    est = oneshot.sync_estimates(constant_train(P, phase % P, n), n, D, 1.0)
    assume(len(est["sync-upper"]) > 0)
    assert np.all(est["sync-lower"].speed <= r * (1 + 1e-12))
    assert np.all(est["sync-upper"].speed >= r * (1 - 1e-12))
    err = np.abs(est["sync-harmonic"].speed / r - 1)
    assert err.max() <= paper_bound("sync-harmonic", r, 1.0) * (1 + 1e-9)


@settings(max_examples=300, deadline=None)
@given(r=st.floats(0.05, 12.0), phase=st.floats(0.0, 300.0).map(lambda x: round(x, 6)),
       D=st.integers(20, 400))
def test_sampled_edges_within_sampled_bound(r, phase, D):
    """On sampled edges (each seen at the first sample at or after it) every method stays
    within its sampled bound."""
    P = D / r
    assume(P >= 2)
    for x in (P, r):  # periods within 1e-9 of whole are whole for the bound (its docstring)
        assume(x == round(x) or abs(x - round(x)) > 1e-9 * x)
    n = int(P * 30 + 6 * D)
    edges = constant_train(P, phase, n)
    got = estimators.estimate_edges(estimators.METHODS, edges, n, D, 1.0)
    for name, est in got.items():
        bound = sampled_bound(name, r, 1.0, D)
        if len(est) == 0:
            continue
        err = np.abs(est.speed / r - 1).max()
        assert bound is not None, name
        assert err <= bound * (1 + 1e-9) + 1e-12, (name, err, bound)


@pytest.mark.parametrize("r", [0.3, 0.7, 1.3, 2.6, 5.5])
def test_sampled_bound_is_reached_for_some_phase(r):
    """Exact, not an estimate: over many phases the worst error meets the bound."""
    D = 100
    P = D / r
    worst = {m: 0.0 for m in ("sync-harmonic", "sync-upper", "sync-lower", "period")}
    for phase in np.linspace(0, 1, 257)[:-1]:
        n = int(P * 3 + 3 * D)
        edges = np.ceil(phase + 5 + np.arange(40) * P).astype(np.int64)
        edges = edges[edges < n]
        got = estimators.estimate_edges(worst, edges, n, D, 1.0)
        for name in worst:
            if len(got[name]):
                worst[name] = max(worst[name], float(np.abs(got[name].speed / r - 1).max()))
    for name, err in worst.items():
        assert err == pytest.approx(sampled_bound(name, r, 1.0, D), rel=1e-6), name


def test_sync_settles_where_fixed_time_alternates():
    """The paper's headline claim on a simulated capture at 1.2 omega_lim."""
    from encspeed_cli import simulate
    from encspeed_cli.analysis import Settings, scan_capture
    from encspeed_cli.capture import Capture, Channel

    arrays, scalars, _ = simulate.simulate(simulate.Model(profile="constant:7.5",
                                                          duration_s=2.0).ideal())
    cap = Capture("sim", [Channel("data", arrays["data"])], fs=scalars["fs"])
    settings = Settings(pul=160, dt=1e-3, methods=["fixed-time", "sync-harmonic"],
                        reference="mt")
    _, _, (run,), _ = scan_capture(cap, settings, [(1e-3, 1)], keep=True)
    omega_lim, est = run.omega_lim, run.bank.estimates()
    assert omega_lim == pytest.approx(6.25)
    assert sorted(set(est["fixed-time"].speed.tolist())) == [6.25, 12.5]
    harmonic = set(np.round(est["sync-harmonic"].speed, 12).tolist())
    assert harmonic == {round(4 / 3 * 6.25, 12)}
    assert abs(4 / 3 * 6.25 / 7.5 - 1) <= 1 / 9 + 1e-12 and math.isclose(1 / 9, 1 / (2 * 4 + 1))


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
        rows = design(160, [2.0, 25.0], 0.01, 1e5, ks=[1, 40]).candidates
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
