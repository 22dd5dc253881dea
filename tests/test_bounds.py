"""The error bounds (docs/method.md §3): worked figures, properties on constant-speed data, and
the bounds command (table, figure, design)."""

import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

import oneshot
from encspeed_cli import estimators
from encspeed_cli.theory.bounds import design, paper_bound, sampled_bound, segment_edges
from cli_run import encspeed, encspeed_here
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
    from encspeed_cli.sim import simulate
    from encspeed_cli.analysis.pipeline import Settings, scan_capture
    from encspeed_cli.capture.records import Capture, Channel

    arrays, scalars, _ = simulate.simulate(simulate.Model(profile="constant:7.5",
                                                          duration_s=2.0).ideal())
    cap = Capture("sim", [Channel("data", arrays["data"])], fs=scalars["fs"])
    settings = Settings(pul=160, dt=1e-3, methods=["fixed-time", "sync-harmonic"],
                        reference="mt")
    (run,) = scan_capture(cap, settings, [(1e-3, 1)], keep=True).estimations
    omega_lim, est = run.omega_lim, run.bank.estimates()
    assert omega_lim == pytest.approx(6.25)
    assert sorted(set(est["fixed-time"].speed.tolist())) == [6.25, 12.5]
    harmonic = set(np.round(est["sync-harmonic"].speed, 12).tolist())
    assert harmonic == {round(4 / 3 * 6.25, 12)}
    assert abs(4 / 3 * 6.25 / 7.5 - 1) <= 1 / 9 + 1e-12 and math.isclose(1 / 9, 1 / (2 * 4 + 1))


class TestBoundsCommand:
    def test_table_json(self):
        r = encspeed_here("bounds", "--pul", 160, "--dt", "1ms", "-k", 40, "--speeds", "5:30:5",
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
        r = encspeed_here("bounds", "--pul", 160, "--dt", "1ms", "--speeds", "1:30:1", "--plot", png)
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
        r = encspeed_here("bounds", "--pul", 160, "--target", "1%", "--speeds", "2:25", "-k", 40)
        assert r.returncode == 0 and "smallest dt" in r.stdout

    def test_segment_edges(self):
        assert segment_edges(1, 30, 6.25)[:3] == [1.0416666666666667, 1.25, 1.5625]
        assert 25.0 in segment_edges(1, 30, 6.25)


#: ``bounds --pul 160 --dt 1ms --speeds 2,5 --method fixed-time,sync-harmonic`` as main printed
#: it (2331cb9) before bounds took lists: table, CSV and JSON.
SMALL = ["bounds", "--pul", 160, "--dt", "1ms", "--speeds", "2,5", "--method",
         "fixed-time,sync-harmonic"]
MAIN_SMALL = {
    "table": "pul 160, k 1, dt 0.001 s: omega_lim 6.25 rev/s\n"
             "segment edges in range (rev/s): 2.083, 3.125\n\n"
             "       ┃    fixed-time % ┃ sync-harmonic % \n"
             " rev/s ┃ paper / sampled ┃ paper / sampled \n"
             "━━━━━━━╇━━━━━━━━━━━━━━━━━╇━━━━━━━━━━━━━━━━━\n"
             "     2 │       — / 212.5 │   14.29 / 10.71 \n"
             "     5 │         — / 100 │   33.33 / 16.67 \n",
    "csv": "speed_rev_s,fixed-time.paper,fixed-time.sampled,sync-harmonic.paper,"
           "sync-harmonic.sampled\n2.0,,2.125,0.14285714285714285,0.10714285714285698\n"
           "5.0,,1.0,0.3333333333333333,0.16666666666666674\n",
    "json": '{\n "schema": "encspeed.bounds/1",\n "pul": 160,\n "k": 1,\n "dt_s": 0.001,\n '
            '"omega_lim_rev_s": 6.25,\n "segment_edges_rev_s": [\n  2.0833333333333335,\n  '
            '3.125\n ],\n "rows": [\n  {\n   "speed_rev_s": 2.0,\n   "fixed-time.paper": null,'
            '\n   "fixed-time.sampled": 2.125,\n   "sync-harmonic.paper": 0.14285714285714285,'
            '\n   "sync-harmonic.sampled": 0.10714285714285698\n  },\n  {\n   "speed_rev_s": '
            '5.0,\n   "fixed-time.paper": null,\n   "fixed-time.sampled": 1.0,\n   '
            '"sync-harmonic.paper": 0.3333333333333333,\n   "sync-harmonic.sampled": '
            '0.16666666666666674\n  }\n ]\n}\n'}
#: sha256 of main's (2331cb9) whole outputs of larger single-pair runs.
MAIN_SHA256 = {
    ("--dt", "1ms"): "a73198e9df5d3dfbc117472eba027a5ef86d4c7ee94f4301a2f1a5ca91dfdc9c",
    ("--dt", "10ms", "-k", "40", "--format", "json"):
        "7e9cd7702afa8d7b121c201b58f7bc5ab27e558e54140f4e19e40ea1b16593f8",
    ("--dt", "10ms", "-k", "40", "--format", "csv"):
        "10a5fafdb0a43cd5d179326f0e15184df1609cc0b054599b1324182c5d5d8484"}

LIST = ["bounds", "--pul", 160, "--dt", "1ms,10ms", "-k", "1,40", "--speeds", "2:25:4.6",
        "--method", "fixed-time,fixed-space,sync-harmonic"]
PAIRS = [("1ms", 1), ("1ms", 40), ("10ms", 1), ("10ms", 40)]


def single(dt, k, *more):
    """The single-pair run of LIST's pair (dt, k)."""
    args = [*LIST[:3], "--dt", dt, "-k", k, *LIST[7:], *more]
    r = encspeed_here(*args)
    assert r.returncode == 0, r.stderr
    return r.stdout


class TestBoundsLists:
    def test_single_pair_output_is_main_s_byte_for_byte(self):
        import hashlib

        for fmt, text in MAIN_SMALL.items():
            r = encspeed_here(*SMALL, "--format", fmt)
            assert r.returncode == 0 and r.stderr == "" and r.stdout == text, fmt
        for args, digest in MAIN_SHA256.items():
            r = encspeed_here("bounds", "--pul", 160, *args)
            assert hashlib.sha256(r.stdout.encode()).hexdigest() == digest, args

    def test_json_gives_four_pairs_whose_rows_are_the_single_runs(self):
        r = encspeed_here(*LIST, "--format", "json")
        assert r.returncode == 0 and r.stderr == "", r.stderr
        doc = json.loads(r.stdout)
        assert doc["schema"] == "encspeed.bounds-list/1"
        assert (doc["pul"], doc["fs_hz"]) == (160, 1e5)
        assert [(p["dt_s"], p["k"]) for p in doc["pairs"]] == \
            [(0.001, 1), (0.001, 40), (0.01, 1), (0.01, 40)]
        assert len(doc["rows"]) == 4 * 6
        for pair, (dt, k) in zip(doc["pairs"], PAIRS):
            one = json.loads(single(dt, k, "--format", "json"))
            assert (one["dt_s"], one["k"]) == (pair["dt_s"], pair["k"])
            assert pair["omega_lim_rev_s"] == one["omega_lim_rev_s"]
            assert pair["segment_edges_rev_s"] == one["segment_edges_rev_s"]
            rows = [r for r in doc["rows"] if (r["dt_s"], r["k"]) == (pair["dt_s"], pair["k"])]
            assert all(r["omega_lim_rev_s"] == one["omega_lim_rev_s"] for r in rows)
            assert [{f: v for f, v in r.items() if f not in ("dt_s", "k", "omega_lim_rev_s")}
                    for r in rows] == one["rows"]

    def test_csv_rows_are_the_single_runs_with_dt_k_and_omega_lim(self):
        import csv
        import io

        r = encspeed_here(*LIST, "--format", "csv")
        assert r.returncode == 0, r.stderr
        got = list(csv.reader(io.StringIO(r.stdout)))
        assert got[0][:4] == ["dt_s", "k", "omega_lim_rev_s", "speed_rev_s"]
        assert len(got) == 1 + 4 * 6
        for i, (dt, k) in enumerate(PAIRS):
            one = list(csv.reader(io.StringIO(single(dt, k, "--format", "csv"))))
            assert got[0][3:] == one[0]
            mine = got[1 + 6 * i: 7 + 6 * i]
            assert {(row[0], row[1]) for row in mine} == \
                {(str(float(dt[:-2]) / 1e3), str(k))}
            assert [row[3:] for row in mine] == one[1:]

    def test_the_table_reads_in_80_columns_in_a_pipe(self):
        r = encspeed_here(*LIST[:7])  # every method, the default speeds
        assert r.returncode == 0, r.stderr
        lines = r.stdout.splitlines()
        assert max(map(len, lines)) <= 80 and "…" not in r.stdout
        head = [line.split("┃") for line in lines if "┃" in line]
        assert [c.strip() for c in head[0]] == ["dt ms", "k", "rev/s", "method", "paper %",
                                                "sampled %"]
        body = [[c.strip() for c in line.split("│")] for line in lines if "│" in line]
        assert len(body) == 4 * 59 * 8  # pairs x speeds x methods
        assert body[0] == ["1", "1", "1", "fixed-time", "—", "525"]
        # a row of the table is the single run's cell: 10 ms, k 40, sync-harmonic at 25 rev/s
        assert ["10", "40", "25", "sync-harmonic", "33.33", "33.33"] in body

    def test_a_pair_given_twice_is_one_and_one_pair_is_the_single_table(self):
        r = encspeed_here(*SMALL[:3], "--dt", "1ms,0.001", "-k", "1,1", *SMALL[5:])
        assert r.returncode == 0 and r.stdout == MAIN_SMALL["table"]

    def test_plot_draws_a_panel_per_pair(self, tmp_path):
        png = tmp_path / "b.png"
        r = encspeed_here(*LIST, "--plot", png)
        assert r.returncode == 0 and png.stat().st_size > 50_000, r.stderr
        assert r.stderr == f"wrote {png}\n"
        many = tmp_path / "many.png"
        r = encspeed_here(*LIST[:3], "--dt", "1ms,2ms,5ms,10ms,20ms", "-k", "1,2,40", "--plot", many)
        assert r.returncode == 2 and not many.exists()
        assert r.stderr == ("error: --plot draws a panel per (dt, k) pair, at most 12: 15 "
                            "pairs given (fewer dt or k, or no --plot)\n")

    @pytest.mark.parametrize("args, line", [
        (["--dt", "1ms,abc"], "--dt 'abc' is not a duration: write it like 1ms, 10us, 2s or "
                              "0.001"),
        (["--dt", "0"], "--dt must be positive, got '0'"),
        (["--dt", "1ms,-1ms"], "--dt '-1ms' is not a duration: write it like 1ms, 10us, 2s or "
                               "0.001"),
        (["--dt", "1ms,,10ms"], "--dt '1ms,,10ms' has an empty item: give one value or a "
                                "comma-separated list"),
        (["--dt", "1ms,"], "--dt '1ms,' has an empty item: give one value or a "
                           "comma-separated list"),
        (["--dt", ""], "--dt '' has an empty item: give one value or a comma-separated list"),
        (["--dt", "1ms", "-k", "0"], "-k must be at least 1, got 0"),
        (["--dt", "1ms", "-k", "1,-40"], "-k must be at least 1, got -40"),
        (["--dt", "1ms", "-k", "1.5"], "-k '1.5' is not a whole number of edges: write it like "
                                       "1 or 40"),
        (["--dt", "1ms", "-k", "1,,40"], "-k '1,,40' has an empty item: give one value or a "
                                         "comma-separated list"),
        (["--dt", "1ms,1.5us"], "dt = 1.5e-06 s is 0.15 samples at ts = 1e-05 s, not a whole "
                                "number: choose a multiple of the sample period"),
        (["--dt", "1ms,2ms", "--speeds", "1:60000:1"],
         "--dt and -k give 2 (dt, k) pairs, 120,000 rows with --speeds: give 1 to 100,000 rows"),
        (["--accel", "--dt", "1ms,2ms"], "--accel takes one --dt value, got 2: run it once per "
                                         "value"),
        (["--accel", "--dt", "1ms", "-k", "1,40"], "--accel takes one -k value, got 2: run it "
                                                   "once per value"),
        (["--target", "1%", "--dt", "1ms,2ms"],
         "--target chooses dt itself (the smallest that meets it): leave out --dt"),
    ])
    def test_every_bad_value_is_one_error_line(self, args, line):
        r = encspeed_here("bounds", "--pul", 160, *args)
        assert (r.returncode, r.stdout, r.stderr) == (2, "", f"error: {line}\n")

    def test_target_tries_the_k_of_a_list(self):
        r = encspeed_here("bounds", "--pul", 160, "--target", "1%", "--speeds", "2:25", "-k", "1,40",
                          "--format", "json")
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        assert [c["k"] for c in doc["candidates"]] == [1, 40]
        assert doc["candidates"] == design(160, [2.0, 25.0], 0.01, 1e5, ks=[1, 40]).candidates

    def test_the_schema_example_is_real_output(self):
        """docs/schemas.md's encspeed.bounds-list/1 example, against the command it names."""
        import os
        import re
        import shlex

        from cli_run import ROOT
        from test_docs import like

        text = open(os.path.join(ROOT, "docs", "schemas.md")).read()
        section = text[text.index("## encspeed.bounds-list/1"):]
        command = re.search(r"Example \(`encspeed (bounds [^`]*)`\)", section).group(1)
        shown = json.loads(re.search(r"^```json\n(.*?)^```", section, re.S | re.M).group(1))
        r = encspeed_here(*shlex.split(command))
        assert shown["schema"] == "encspeed.bounds-list/1"
        assert like(shown, json.loads(r.stdout)) == []
