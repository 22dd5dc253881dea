"""Estimators against their sample-by-sample versions, the paper's Fig. 5 and 6, and ties."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import stepwise
import oneshot
from encspeed_cli import estimators
from encspeed_cli.estimators import counting, sync


def sampled_train(period, phase, n):
    """Edges of a constant-speed train: true times phase + m * period, seen at ceil."""
    m = np.arange(int((n - phase) / period) + 2)
    e = np.ceil(phase + m * period).astype(np.int64)
    return e[(e > 0) & (e < n)]


def random_edges(rng, n, D, ties):
    m = int(rng.integers(0, 80))
    if ties:  # edges on tick samples of the free clock and of the restarted clock
        e = rng.integers(1, max(2, n // D), m) * D + rng.choice([0, 0, 1, -1], m)
    else:
        e = rng.integers(1, n, m)
    e = np.unique(e)
    return e[(e > 0) & (e < n)]


def assert_same(fast, slow_rows):
    assert fast.time.tolist() == [r[0] for r in slow_rows]
    np.testing.assert_allclose(fast.speed, [r[1] for r in slow_rows], rtol=1e-12)


class TestAgainstStepwise:
    @pytest.mark.parametrize("seed", range(6))
    def test_random_captures(self, seed):
        rng = np.random.default_rng(seed)
        for trial in range(60):
            n = int(rng.integers(20, 2500))
            D = int(rng.integers(1, 50))
            edges = random_edges(rng, n, D, ties=trial % 2 == 0)
            got = estimators.estimate_edges(estimators.METHODS, edges, n, D, 2.5)
            slow = stepwise.sync_speeds(edges.tolist(), n, D, 2.5)
            for col, name in enumerate(("sync-upper", "sync-lower", "sync-harmonic"), start=1):
                assert_same(got[name], [(r[0], r[col]) for r in slow])
            assert_same(got["fixed-time"], stepwise.fixed_time(edges.tolist(), n, D, 2.5))
            assert_same(got["fixed-space"], stepwise.fixed_space(edges.tolist(), n, D, 2.5))
            s_rows, mt_rows = stepwise.s_and_mt(edges.tolist(), n, D, 2.5)
            assert_same(got["s-method"], s_rows)
            assert_same(got["mt"], mt_rows)

    @settings(max_examples=200, deadline=None)
    @given(period=st.floats(1.5, 400), phase=st.floats(0, 50), D=st.integers(1, 120),
           n=st.integers(10, 3000))
    def test_constant_speed_trains(self, period, phase, D, n):
        edges = sampled_train(period, phase, n)
        got = oneshot.sync_estimates(edges, n, D, 1.0)
        slow = stepwise.sync_machine(edges.tolist(), n, D)
        assert got["sync-upper"].time.tolist() == [r[0] for r in slow]
        assert got["sync-upper"].counts["nep"].tolist() == [r[1] for r in slow]
        assert got["sync-upper"].counts["ndt"].tolist() == [r[2] for r in slow]


class TestSyncPaperFigures:
    def test_fig5_one_and_a_half_omega_lim(self):
        # omega = 1.5 omega_lim: pulse period 2D/3. D = 300 -> 200 samples, first pulse at 50.
        D, n = 300, 1500
        edges = np.arange(50, n, 200)
        log = []
        cycles = stepwise.sync_machine(edges.tolist(), n, D, log)
        events = [(i, ev, cep, cdt, nep) for i, ev, cep, cdt, nep, _ in log]
        assert events[:4] == [
            (50, "sync", 1, 0, 0),   # (b) first pulse: clock restarts, Cep 0 -> 1
            (250, "pulse", 2, 0, 0),  # (c) second pulse: Cep 1 -> 2
            (350, "tick", 0, 1, 2),   # (d) tick: Nep := 2, Cep := 0, Cdt 0 -> 1
            (450, "sync", 1, 0, 2),   # (e) third pulse: Ndt := Cdt = 1, Cdt := 0, Cep := 1
        ]
        assert [(nep, ndt) for _, nep, ndt in cycles] == [(2, 1)] * len(cycles)
        fast = oneshot.sync_cycles(edges, D)
        assert fast[1].tolist() == [2] * len(cycles) and fast[2].tolist() == [1] * len(cycles)
        # the cycle repeats every 400 samples: sync pulses at 50, 450, 850, ...
        assert fast[0].tolist() == [450, 850, 1250]

    def test_fig6_quarter_omega_lim(self):
        # omega = 0.25 omega_lim: period 4D. The first pulse comes after one free tick.
        D, n = 100, 2000
        edges = np.arange(150, n, 400)
        log = []
        cycles = stepwise.sync_machine(edges.tolist(), n, D, log)
        events = [(i, ev, cep, cdt, nep, ndt) for i, ev, cep, cdt, nep, ndt in log]
        assert events[:6] == [
            (100, "tick", 0, 1, 0, 0),  # (b) tick: Cdt 0 -> 1
            (150, "sync", 1, 0, 0, 1),  # (c) first pulse: Ndt := 1 (warm-up), Cep := 1
            (250, "tick", 0, 1, 1, 1),  # (d) tick: Nep := 1, Cdt := 1
            (350, "tick", 0, 2, 1, 1),  # (e) tick: Cdt 1 -> 2
            (450, "tick", 0, 3, 1, 1),
            (550, "tick", 0, 4, 1, 1),  # the pulse falls on this tick sample
        ]
        assert events[6] == (550, "sync", 1, 0, 1, 4)  # (f) Ndt := 4 once settled
        assert [(nep, ndt) for _, nep, ndt in cycles] == [(1, 4)] * len(cycles)
        est = oneshot.sync_estimates(edges, n, D, 1.0)
        assert np.allclose(est["sync-upper"].speed, 0.25)
        assert np.allclose(est["sync-lower"].speed, 0.2)


class TestSyncTies:
    def test_pulse_on_tick_counts_in_both_windows(self):
        # period exactly D: every pulse is on the tick sample of the previous window
        D = 100
        edges = np.arange(7, 1000, D)
        known, nep, ndt = oneshot.sync_cycles(edges, D)
        assert nep.tolist() == [2] * len(nep)  # [s, s + D] closed: holds s and s + D
        assert ndt.tolist() == [1] * len(ndt)
        assert known.tolist() == edges[1:].tolist()  # s + D is also the next sync pulse

    def test_integer_period_25_at_D_100(self):
        # w = 4 omega_lim exactly: Nep = 5, Ndt = 1; harmonic error is exactly 1/(2n+1) = 1/9
        D, n, omega_lim = 100, 5000, 1.0
        edges = np.arange(13, n, 25)
        est = oneshot.sync_estimates(edges, n, D, omega_lim)
        assert set(est["sync-upper"].counts["nep"].tolist()) == {5}
        err = est["sync-harmonic"].speed / 4.0 - 1
        np.testing.assert_allclose(err, 1 / 9, rtol=1e-12)
        np.testing.assert_allclose(est["sync-upper"].speed, 5.0)
        np.testing.assert_allclose(est["sync-lower"].speed, 4.0)

    def test_first_pulse_starts_first_complete_cycle(self):
        D = 10
        edges = np.array([3, 8, 14, 19, 25])
        known, nep, ndt = oneshot.sync_cycles(edges, D)
        # cycles start at 3 (window [3, 13]: 3, 8), then 14 (window [14, 24]: 14, 19), then 25
        assert known.tolist() == [14, 25] and nep.tolist() == [2, 2] and ndt.tolist() == [1, 1]

    def test_last_estimate_needs_its_sync_pulse(self):
        # no pulse at or after the last window's tick: that cycle gives no estimate
        D = 10
        known, _, _ = oneshot.sync_cycles(np.array([3, 8, 14]), D)
        assert known.tolist() == [14]


class TestFixedTime:
    def test_empty(self):
        est = oneshot.fixed_time(np.zeros(0, np.int64), 100, 10, 1.0)
        assert est.speed.tolist() == [0.0] * 8  # windows 1..8, known at 20..90

    def test_warm_up_and_last_window(self):
        # n = 100, D = 10: window [0, 10) is warm-up; window [90, 100) would be known at 100
        est = oneshot.fixed_time(np.array([5, 12, 15, 95]), 100, 10, 1.0)
        assert est.time.tolist() == list(range(20, 100, 10))
        assert est.speed.tolist() == [2, 0, 0, 0, 0, 0, 0, 0]

    def test_pulse_on_window_start(self):
        est = oneshot.fixed_time(np.array([20]), 100, 10, 1.0)
        assert est.speed.tolist()[:2] == [0, 1]  # sample 20 is in [20, 30)

    def test_alternates_at_constant_speed(self):
        # w = 1.2 omega_lim: counts 1 and 2 (the paper's Fig. 2)
        edges = sampled_train(100 / 1.2, 0.3, 20000)
        est = oneshot.fixed_time(edges, 20000, 100, 1.0)
        assert set(est.speed.tolist()) == {1.0, 2.0}


class TestFixedSpace:
    def test_blind_above_omega_lim(self):
        est = oneshot.fixed_space(np.array([5, 7, 9, 12]), 100, 10, 1.0)
        assert est.time.tolist() == [12] and est.speed.tolist() == [1.0]

    def test_edge_on_tick(self):
        # ticks in (10, 20] = {20}; (20, 45] = {30, 40}
        est = oneshot.fixed_space(np.array([10, 20, 45]), 100, 10, 1.0)
        assert est.counts["ndt"].tolist() == [1, 2]


class TestPeriodAndMT:
    def test_period(self):
        est = oneshot.period(np.array([10, 35, 60]), 100, 10, 0.4)
        # angle = omega_lim * dt; in samples: 0.4 * 10 / 25
        np.testing.assert_allclose(est.speed, [0.16, 0.16])

    def test_mt_first_tick_only_sets(self):
        # ticks at 10, 20, 30, 40: last edges before them: 5 (idx 0), 18 (idx 2), 25 (idx 3),
        # 25 again (no estimate). Speed = edges * omega_lim * D / samples.
        est = oneshot.mt(np.array([5, 15, 18, 25]), 50, 10, 1.0)
        assert est.time.tolist() == [20, 30]
        np.testing.assert_allclose(est.speed, [2 * 10 / 13, 1 * 10 / 7])

    def test_s_method_updates_only_on_change(self):
        # P at ticks 10..90: edges at 5, 35 -> P: 1,1,1,2,2,...; change ticks 1 and 4
        est = oneshot.s_method(np.array([5, 35]), 100, 10, 1.0)
        assert est.time.tolist() == [40] and est.speed.tolist() == [1 / 3]


def test_unknown_method_is_input_error():
    from encspeed_cli.errors import InputError

    with pytest.raises(InputError, match="unknown method bogus"):
        estimators.parse_methods("sync-harmonic,bogus")
    assert estimators.parse_methods("all") == list(estimators.METHODS)


def test_orbit_matches_walk():
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = int(rng.integers(1, 300))
        succ = np.minimum(np.arange(m) + rng.integers(1, 9, m), m)
        walk, i = [], 0
        while i < m:
            walk.append(i)
            i = succ[i]
        assert sync.orbit(succ).tolist() == walk
