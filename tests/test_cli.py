"""The command line: every format, every output, every bad input. In this process
(:func:`cli_run.encspeed_here`) but for its help and the check that a real subprocess prints
what this process does; test_hostile.py refuses bad input in real subprocesses."""

import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import captures
from cli_run import ROOT, SAMPLE, encspeed, encspeed_here, invoke
from encspeed_cli.estimators import METHODS

FIVE = os.path.join(SAMPLE, "capture_5V.mat")
JSON_KEYS = ["schema", "capture", "channel", "fs_hz", "duration_s", "edges", "edges_used",
             "pul", "k", "dt_s", "omega_lim_rev_s", "reference", "estimates"]
ROW_KEYS = ["method", "count", "mean_rev_s", "min_rev_s", "max_rev_s", "max_abs_rel_error",
            "mean_rel_error", "bound_rel_error", "bound_sampled_rel_error", "rms_rel_error",
            "max_abs_rel_error_when_known", "mean_delay_s"]


def estimate_json(*args):
    r = encspeed_here("estimate", *args, "--format", "json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


@pytest.mark.parametrize("name", ["capture_5V.mat", "capture_9V_v73.mat", "capture_7V.h5",
                                  "capture_6V5.csv"])
def test_every_format_gives_the_schema(name):
    doc = estimate_json(os.path.join(SAMPLE, name), "--pul", 160, "--dt", "1ms")
    spec_order = [key for key in doc if key in JSON_KEYS]
    assert spec_order == JSON_KEYS  # every documented field, in order (extras between)
    assert doc["schema"] == "encspeed.estimate/1"
    assert tuple(r["method"] for r in doc["estimates"]) == METHODS  # the table's order
    for row in doc["estimates"]:
        assert list(row) == ROW_KEYS
    truth = json.load(open(os.path.join(SAMPLE, name.rsplit(".", 1)[0] + ".truth.json")))
    true = truth["mean_speed_rev_s"]
    assert doc["reference"]["speed_rev_s"] == pytest.approx(true, rel=2e-3)
    harmonic = next(r for r in doc["estimates"] if r["method"] == "sync-harmonic")
    # The simulated shaft is not at constant speed: 1 % once-per-revolution ripple and 0.5 %
    # pitch error move the instantaneous speed about +-2 %. At 7 V (1.017 omega_lim) that band
    # crosses omega_lim and a few cycles fall in the lower segment, so the bound that applies
    # is the worst sampled bound over the band, measured against the band's edge.
    from encspeed_cli.theory.bounds import sampled_bound

    ref, lim = doc["reference"]["speed_rev_s"], doc["omega_lim_rev_s"]
    band = np.linspace(0.98, 1.02, 401) * ref
    worst = max(abs((1 + sign * sampled_bound("sync-harmonic", w, lim, 100)) * w / ref - 1)
                for w in band for sign in (-1, 1))
    assert harmonic["max_abs_rel_error"] <= worst


def test_json_fields_for_the_spec_example():
    doc = estimate_json(FIVE, "--pul", 160, "--dt", "1ms", "--method", "sync-harmonic")
    assert doc["fs_hz"] == 100000.0 and doc["duration_s"] == 10.0 and doc["channel"] == "data"
    assert doc["pul"] == 160 and doc["k"] == 1 and doc["dt_s"] == 0.001
    assert doc["omega_lim_rev_s"] == pytest.approx(6.25)
    assert doc["reference"]["method"] == "sync-harmonic" and doc["reference"]["dt_s"] == 2.0
    row = doc["estimates"][0]
    # 4.17 rev/s is low speed at dt = 1 ms: every cycle Nep 1, Ndt 1 -> 2/3 omega_lim
    assert row["count"] == doc["edges"] - 1
    assert row["mean_rev_s"] == pytest.approx(2 / 3 * 6.25)
    assert row["bound_rel_error"] == pytest.approx(1 / 3)


def test_table_units_and_decimation():
    r = encspeed_here("estimate", os.path.join(SAMPLE, "capture_24V.mat"), "--pul", 160, "--dt", "1ms",
                      "-k", 40, "--units", "rpm")
    assert r.returncode == 0, r.stderr
    assert "mean rpm" in r.stdout and "sync-harmonic" in r.stdout
    assert "omega_lim 15000 rpm" in r.stdout
    doc = estimate_json(os.path.join(SAMPLE, "capture_24V.mat"), "--pul", 160, "--dt", "1ms",
                        "-k", 40, "--units", "rpm")
    assert doc["edges_used"] == -(-doc["edges"] // 40)
    assert doc["omega_lim_rev_s"] == pytest.approx(250.0)  # JSON stays rev/s


def test_reference_options():
    mt = estimate_json(FIVE, "--pul", 160, "--dt", "1ms", "--reference", "mt", "--method", "mt")
    assert mt["reference"]["method"] == "mt-whole" and mt["reference"]["dt_s"] is None
    given = estimate_json(FIVE, "--pul", 160, "--dt", "1ms", "--reference", 4.0,
                          "--method", "period")
    assert given["reference"]["speed_rev_s"] == 4.0
    short = estimate_json(os.path.join(SAMPLE, "capture_6V5.csv"), "--pul", 160, "--dt", "1ms")
    assert short["reference"]["method"] == "mt-whole"  # 1 s holds no complete 2 s cycle


def test_outputs_csv_json_series_plot(tmp_path):
    out_json, out_csv = tmp_path / "r.json", tmp_path / "r.csv"
    series_csv, series_h5, png, svg = (tmp_path / n for n in ("s.csv", "s.h5", "p.png", "p.svg"))
    r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "1ms", "-o", out_json,
                      "--series", series_csv, "--plot", png)
    assert r.returncode == 0, r.stderr
    doc = json.loads(out_json.read_text())
    rows = list(csv.DictReader(open(series_csv)))
    counts = {row["method"]: row["count"] for row in doc["estimates"]}
    assert {m: sum(1 for x in rows if x["method"] == m) for m in counts} == counts
    times = [float(x["time_s"]) for x in rows if x["method"] == "sync-harmonic"]
    assert times == sorted(times) and max(times) < doc["duration_s"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "1ms", "-o", out_csv, "--method",
                      "mt,period", "--series", series_h5, "--plot", svg)
    assert r.returncode == 0, r.stderr
    table = list(csv.DictReader(open(out_csv)))
    assert [t["method"] for t in table] == ["mt", "period"]
    import h5py

    with h5py.File(series_h5) as f:
        assert sorted(f) == ["mt", "period"]
        assert f["period"]["speed_rev_s"].shape[0] == int(table[1]["count"])
    assert b"<svg" in svg.read_bytes()[:500]


def test_existing_output_needs_force(tmp_path):
    out = tmp_path / "r.json"
    out.write_text("keep me")
    r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "1ms", "-o", out)
    assert r.returncode == 2 and "exists" in r.stderr and "--force" in r.stderr
    assert out.read_text() == "keep me"
    r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "1ms", "-o", out, "--force")
    assert r.returncode == 0 and json.loads(out.read_text())["schema"] == "encspeed.estimate/1"
    assert sorted(os.listdir(tmp_path)) == ["r.json"]  # no temporary left


def test_channel_selection_is_reported(tmp_path):
    path = str(tmp_path / "two.mat")
    captures.write_foreign(path, "mat-matrix", captures.trace())
    doc = estimate_json(path, "--pul", 10, "--dt", "10ms")
    assert doc["channel"] == "M[1]"
    doc = estimate_json(path, "--pul", 10, "--dt", "10ms", "--channel", 1)
    assert doc["channel"] == "M[1]"


def _bad_files(tmp):
    import scipy.io

    paths = {}
    paths["empty"] = tmp / "empty.mat"
    paths["empty"].write_bytes(b"")
    paths["garbage"] = tmp / "garbage.h5"
    paths["garbage"].write_bytes(b"not an hdf5 file at all" * 10)
    good = tmp / "good.h5"
    subprocess.run([sys.executable, "-m", "encspeed_cli", "simulate", "-o", str(good), "--speed",
                    "5", "--duration", "0.2s"], check=True, capture_output=True)
    blob = good.read_bytes()
    paths["truncated"] = tmp / "truncated.h5"
    paths["truncated"].write_bytes(blob[: len(blob) // 3])
    paths["no-trace"] = tmp / "text.mat"
    scipy.io.savemat(paths["no-trace"], {"note": "no data", "fs": 1.0})
    x = captures.trace(2000)
    x[100] = np.nan
    paths["nan"] = tmp / "nan.mat"
    scipy.io.savemat(paths["nan"], {"x": x, "fs": 1e4})
    paths["no-edges"] = tmp / "flat.mat"
    scipy.io.savemat(paths["no-edges"], {"x": np.full(2000, 5.0) + np.r_[0, np.zeros(1999)],
                                          "fs": 1e4})
    paths["no-rate"] = tmp / "norate.csv"
    np.savetxt(paths["no-rate"], captures.trace(2000), fmt="%.3f")
    paths["good"] = good
    return paths


BAD = [
    ("missing", ["estimate", "{tmp}/nope.mat", "--pul", 160, "--dt", "1ms"], "no such file"),
    ("extension", ["estimate", "{tmp}/x.bin", "--pul", 160, "--dt", "1ms"], "unknown capture"),
    ("empty", ["estimate", "{empty}", "--pul", 160, "--dt", "1ms"], "empty"),
    ("garbage", ["estimate", "{garbage}", "--pul", 160, "--dt", "1ms"], "not a readable HDF5"),
    ("truncated", ["estimate", "{truncated}", "--pul", 160, "--dt", "1ms"], "readable"),
    ("no-trace", ["estimate", "{no-trace}", "--pul", 160, "--dt", "1ms"], "no numeric trace"),
    ("nan", ["estimate", "{nan}", "--pul", 160, "--dt", "1ms"], "NaN"),
    ("no-edges", ["estimate", "{no-edges}", "--pul", 160, "--dt", "1ms"], "constant"),
    ("no-rate", ["estimate", "{no-rate}", "--pul", 160, "--dt", "1ms"], "--fs"),
    ("dt-fraction", ["estimate", "{good}", "--pul", 160, "--dt", "15us"], "whole number"),
    ("ref-dt-fraction", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "--reference-dt",
                         "1.000005s"], "whole number"),
    ("channel", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "--channel", "zz"],
     "no channel 'zz'"),
    ("method", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "--method", "fast"],
     "unknown method fast"),
    ("out-ext", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "-o", "{tmp}/r.xlsx"],
     "unknown output extension"),
    ("plot-ext", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "--plot", "{tmp}/p.gif"],
     "figures are"),
]
CLICK_BAD = [
    ("pul-zero", ["estimate", "{good}", "--pul", 0, "--dt", "1ms"], "--pul"),
    ("k-zero", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "-k", 0], "-k"),
    ("dt-zero", ["estimate", "{good}", "--pul", 160, "--dt", "0"], "--dt"),
    ("dt-negative", ["estimate", "{good}", "--pul", 160, "--dt", "-1ms"], "--dt"),
    ("dt-garbage", ["estimate", "{good}", "--pul", 160, "--dt", "soon"], "--dt"),
    ("units", ["estimate", "{good}", "--pul", 160, "--dt", "1ms", "--units", "mph"], "--units"),
]


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    return tmp, _bad_files(tmp)


def _args(args, tmp, paths):
    subs = {"tmp": tmp, **paths}
    return [str(a).format(**subs) if isinstance(a, str) else a for a in args]


@pytest.mark.parametrize("case,args,match", BAD, ids=[b[0] for b in BAD])
def test_bad_input_one_line_exit_2(bad_files, case, args, match):
    tmp, paths = bad_files
    before = sorted(os.listdir(tmp))
    r = encspeed_here(*_args(args, tmp, paths))
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert match in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert sorted(os.listdir(tmp)) == before  # nothing written


@pytest.mark.parametrize("case,args,match", CLICK_BAD, ids=[b[0] for b in CLICK_BAD])
def test_bad_option_values_click_form_exit_2(bad_files, case, args, match):
    tmp, paths = bad_files
    r = encspeed_here(*_args(args, tmp, paths))
    assert r.returncode == 2
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("Error: ") and match in last and "Traceback" not in r.stderr


def test_help_lists_commands():
    r = encspeed("--help")
    assert r.returncode == 0
    for cmd in ("estimate", "simulate", "regress"):
        assert cmd in r.stdout
    r = encspeed("estimate", "--help")
    assert "--pul" in r.stdout and "--reference-dt" in r.stdout


class TestInProcess:
    """The command line in this process (click's CliRunner): exact messages where the
    message is the contract, above all the library's argument names turned into flags."""

    def error(self, *args):
        r = invoke(*args)
        assert r.exit_code == 2 and r.stdout == "", (r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1
        return r.stderr.rstrip("\n")

    def test_missing_rate_names_the_flags(self, tmp_path):
        path = tmp_path / "c.csv"
        np.savetxt(path, captures.trace()[:1000], fmt="%.4f")
        assert self.error("estimate", path, "--pul", 1, "--dt", "1ms") == (
            f"error: {path}: no sample rate in the file (no fs, ts or time vector): give it "
            f"with --fs HZ or --ts DURATION")

    @pytest.mark.parametrize("args,message", [
        (["bounds", "--pul", 160], "error: give --dt (or --target to choose one)"),
        (["bounds", "--accel", "--pul", 160], "error: --accel needs --dt"),
        (["bounds", "--pul", 160, "--target", "abc"],
         "error: --target 'abc' is not an error: write it like 1% or 0.01"),
        (["bounds", "--pul", 160, "--dt", "1ms", "--speeds", "0,5"],
         "error: --speeds must be positive rev/s"),
        (["bounds", "--pul", 160, "--target", "1%", "--speeds", "5,5"],
         "error: --speeds needs 0 < lo < hi, got 5..5 rev/s"),
        (["estimate", FIVE, "--pul", 160, "--dt", "1ms", "--reference-dt", "1.5us"],
         "error: --reference-dt = 1.5e-06 s is 0.15 samples at ts = 1e-05 s, not a whole number: "
         "choose a multiple of the sample period"),
        (["estimate", FIVE, "--pul", 160, "--dt", "1ms", "--quadrature", "x4", "--step-dir",
          "0,1"], "error: --step-dir and --quadrature exclude each other"),
        (["estimate", FIVE, "--pul", 160, "--dt", "1ms", "--channel", "nope"],
         f"error: {FIVE}: no channel 'nope'; the channels are data (give --channel NAME or "
         f"INDEX)"),
        (["simulate", "-o", "x.mat"],
         "error: give exactly one of --speed, --voltage, --voltages or --profile"),
    ])
    def test_library_errors_speak_flags(self, args, message):
        assert self.error(*args) == message

    def test_existing_output_needs_force(self, tmp_path):
        out = tmp_path / "r.json"
        out.write_text("keep me")
        assert self.error("estimate", FIVE, "--pul", 160, "--dt", "1ms", "-o", out) == (
            f"error: {out} exists: add --force to replace it, or choose another name")
        assert out.read_text() == "keep me"

    def test_csv_report_exact_head(self):
        r = invoke("estimate", FIVE, "--pul", 160, "--dt", "1ms", "--method", "sync-harmonic",
                   "--format", "csv")
        assert r.exit_code == 0
        head, row = r.stdout.splitlines()
        assert head == ("capture,channel,fs_hz,duration_s,edges,edges_used,pul,k,dt_s,"
                        "omega_lim_rev_s,reference_method,reference_rev_s,method,count,"
                        "mean_rev_s,min_rev_s,max_rev_s,max_abs_rel_error,mean_rel_error,"
                        "bound_rel_error,bound_sampled_rel_error,rms_rel_error,"
                        "max_abs_rel_error_when_known,mean_delay_s")
        assert row.startswith(f"{FIVE},data,100000.0,10.0,8047,8047,160,1,0.001,6.25,"
                              f"sync-harmonic,")
        assert ",sync-harmonic,8046,4.16666666666666" in row

    def test_the_same_as_a_subprocess(self):
        args = ["bounds", "--pul", 160, "--dt", "1ms", "--speeds", "2,5", "--format", "json"]
        assert invoke(*args).stdout == encspeed(*args).stdout


class TestWarnings:
    """An empty or degraded result says so: in the table, on stderr beside JSON or CSV, and in
    the JSON's ``warnings``; a normal run has none."""

    def test_dt_and_reference_dt_longer_than_the_capture(self):
        r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "20s", "--reference-dt", "20s",
                          "--format", "json")
        assert r.returncode == 0
        warnings = json.loads(r.stdout)["warnings"]
        assert warnings[0].startswith("dt (20 s) is not shorter than the capture (10 s)")
        assert "fell back to mt over the whole capture" in warnings[1]
        assert warnings[2].startswith("fewer than two estimates: fixed-time (0), fixed-space (0)")
        assert "period" not in warnings[2]  # period times pulses, not windows: 8046 of them
        assert r.stderr.splitlines() == [f"warning: {w}" for w in warnings]
        table = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "20s").stdout
        assert "warning  dt (20 s) is not shorter" in table and "fell back" not in table

    def test_a_normal_run_has_none(self):
        r = encspeed_here("estimate", FIVE, "--pul", 160, "--dt", "1ms", "--format", "json")
        assert json.loads(r.stdout)["warnings"] == [] and r.stderr == ""


def test_shell_completion_knows_the_method_names():
    """bash completion as the shell asks for it (click's protocol), after a comma too."""
    import subprocess

    def complete(words: str) -> list[str]:
        env = {**os.environ, "_ENCSPEED_COMPLETE": "bash_complete", "COMP_WORDS": words,
               "COMP_CWORD": str(len(words.split()) - 1)}
        run = subprocess.run([sys.executable, "-m", "encspeed_cli"], env=env,
                             capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        return [line.split(",", 1)[1] for line in run.stdout.splitlines()]

    assert complete("encspeed estimate x.mat --method sync-h") == ["sync-harmonic"]
    assert complete("encspeed sweep d --method mt,sync-") == [
        "mt,sync-upper", "mt,sync-lower", "mt,sync-harmonic"]
    assert complete("encspeed sw") == ["sweep"]
    assert "all" in complete("encspeed bounds --method a")


def test_ctrl_c_in_an_estimate_is_one_line_and_status_130(tmp_path, monkeypatch):
    """An interrupt (what Python makes of SIGINT) in the middle of an estimate's work: one
    ``interrupted:`` line, status 130, no output file. (A sweep's, by a real SIGINT to its
    process group, is in test_sweep.py.)"""
    from encspeed_cli.analysis import pipeline as analysis

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(analysis, "scan_capture", stopped)
    out = tmp_path / "result.json"
    r = invoke("estimate", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", 160, "--dt", "1ms",
               "-o", out)
    assert r.exit_code == 130
    assert r.stderr.strip() == "interrupted: every output file is whole or absent"
    assert not out.exists() and not list(tmp_path.iterdir())
