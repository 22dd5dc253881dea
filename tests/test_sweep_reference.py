"""A sweep's reference (truth, a table, a speed), the reference's own error in the verdict,
and a resume that refuses other settings and redoes changed captures: the command run in
this process (a sweep of many captures on its worker processes, a real subprocess)."""

import csv
import json
import math
import shutil

import pytest

from encspeed_cli.report.rows import read_rows
from encspeed_cli.theory.verdict import judge, worst_near
from cli_run import encspeed, encspeed_here

PAPER_DTS = "1ms,2ms,5ms,10ms,20ms,50ms,100ms"


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """Two short simulated captures (5 V and 12 V) with their truth."""
    d = tmp_path_factory.mktemp("pair")
    r = encspeed_here("simulate", "-o", d, "--voltages", "5,12", "--duration", "1s")
    assert r.returncode == 0, r.stderr
    return d


def _sweep(folder, out, *extra, pul="160", dt="1ms", k="1", method="sync-harmonic,mt"):
    return encspeed_here("sweep", folder, "--pul", pul, "--dt", dt, "-k", k, "--method", method,
                         "-o", out, "--jobs", "1", *extra)


def _one_error_line(r):
    lines = [x for x in r.stderr.splitlines() if x.startswith("error:")]
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    return lines[0]


@pytest.mark.parametrize("ext", [".csv", ".json", ".h5"])
def test_resume_refuses_every_other_setting_by_name(pair, tmp_path, ext):
    out = tmp_path / f"rows{ext}"
    assert _sweep(pair, out).returncode == 0
    side = tmp_path / f"rows{ext}.settings.json"
    before, recorded = out.read_bytes(), side.read_bytes()
    name = out.name
    for change, says in [
            ({"pul": "100"}, f"--pul 100 here, 160 in {name}"),
            ({"dt": "1ms,2ms"}, f"--dt 1ms,2ms here, 1ms in {name}"),
            ({"k": "1,40"}, f"-k 1,40 here, 1 in {name}"),
            ({"method": "mt"}, f"--method mt here, sync-harmonic,mt in {name}")]:
        line = _one_error_line(_sweep(pair, out, "--resume", **change))
        assert says in line, line
    line = _one_error_line(_sweep(pair, out, "--resume", "--hysteresis", "1.5", "--edge",
                                  "both"))
    assert f"--hysteresis 1.5 here, not given in {name}" in line
    assert f"--edge both here, rising in {name}" in line
    line = _one_error_line(_sweep(pair, out, "--resume", "--reference", "mt"))
    assert f"--reference mt here, not given in {name}" in line
    assert out.read_bytes() == before and side.read_bytes() == recorded  # nothing touched
    again = _sweep(pair, out, "--resume")
    assert again.returncode == 0 and "2 captures resumed" in again.stderr, again.stderr
    fresh = tmp_path / f"fresh{ext}"
    assert _sweep(pair, fresh).returncode == 0
    assert read_rows(str(out)) == read_rows(str(fresh))


@pytest.mark.parametrize("ext", [".csv", ".json", ".h5"])
def test_resume_redoes_only_a_capture_whose_file_changed(pair, tmp_path, ext):
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    out = tmp_path / f"rows{ext}"
    assert _sweep(d, out).returncode == 0
    old = {r["capture"]: r for r in read_rows(str(out))}
    r = encspeed_here("simulate", "-o", d / "capture_5V.mat", "--voltage", "7", "--duration", "1s",
                      "--force")  # another capture under the same name
    assert r.returncode == 0, r.stderr
    again = _sweep(d, out, "--resume")
    assert again.returncode == 0, again.stderr
    changed = [x for x in again.stderr.splitlines() if x.startswith("resume:")]
    assert len(changed) == 1 and "1 capture(s) changed" in changed[0] and \
        "capture_5V.mat" in changed[0] and "capture_12V" not in changed[0]
    assert "1 captures resumed" in again.stderr  # the 12 V one, kept as it was
    rows = read_rows(str(out))
    fresh = tmp_path / f"fresh{ext}"
    assert _sweep(d, fresh).returncode == 0
    assert rows == read_rows(str(fresh))  # as a clean run of the folder as it is now
    new5 = [r for r in rows if r["capture"].endswith("capture_5V.mat")]
    assert new5[0]["reference_rev_s"] == pytest.approx(7.88, rel=0.01)  # 7 V's speed
    assert old[str(d / "capture_5V.mat")]["reference_rev_s"] == pytest.approx(5.03, rel=0.01)
    record = json.loads((tmp_path / f"rows{ext}.settings.json").read_text())["captures"]
    assert set(record) == {str(d / "capture_5V.mat"), str(d / "capture_12V.mat")}
    assert all(len(r["sha256"]) == 64 and r["size"] > 0 for r in record.values())


def test_resume_of_a_rows_file_without_its_sidecar_is_refused(pair, tmp_path):
    out = tmp_path / "rows.csv"
    assert _sweep(pair, out).returncode == 0
    (tmp_path / "rows.csv.settings.json").unlink()  # as a rows file made before sidecars
    line = _one_error_line(_sweep(pair, out, "--resume"))
    assert "rows.csv.settings.json" in line and "--force" in line and "older" in line


def test_ideal_captures_against_their_truth_stay_within_the_sampled_bound(tmp_path):
    """The paper's experiment on --ideal captures, 3-24 V every 0.5 V, at the paper's seven
    dt and k 1, 40, against each capture's truth: no synchronized row over its sampled bound
    (relative 1e-9; 1e-12 absolute for an exactly periodic train's rounding), a row over the
    paper's bound only where the sampled bound is too and by no more than it, and the 3 V,
    1 ms, k 40 sync-harmonic row exactly 1/251."""
    d = tmp_path / "ideal"
    r = encspeed_here("simulate", "-o", d, "--voltages", "3:24:0.5", "--ideal", "--duration", "2s")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "rows.csv"
    r = encspeed("sweep", d, "--pul", 160, "--dt", PAPER_DTS, "-k", "1,40", "--method",
                 "sync-upper,sync-lower,sync-harmonic", "--reference", "truth", "-o", out)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(out)))
    assert len(rows) == 43 * 7 * 2 * 3 and {x["reference_method"] for x in rows} == {"truth"}
    over_paper = 0
    for x in rows:
        err, sampled = float(x["max_abs_rel_error"]), float(x["bound_sampled_rel_error"])
        paper = float(x["bound_rel_error"])
        assert err <= sampled * (1 + 1e-9) + 1e-12, x
        if err > paper * (1 + 1e-9) + 1e-12:
            over_paper += 1
            assert sampled > paper and err - paper <= sampled, x
    assert over_paper < len(rows) // 50
    row = next(x for x in rows if x["capture"].endswith("/capture_3V.mat") and
               x["dt_s"] == "0.001" and x["k"] == "40" and x["method"] == "sync-harmonic")
    assert float(row["max_abs_rel_error"]) == pytest.approx(1 / 251, rel=1e-9)
    table = r.stdout.split("sweep summary")[1]
    assert all(line.rstrip().endswith("0") for line in table.splitlines()
               if "│" in line), table  # nothing over its sampled bound


def test_truth_is_refused_without_a_truth_file_or_falls_back_to_mt(pair, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    (d / "capture_12V.truth.json").unlink()
    r = _sweep(d, tmp_path / "a.csv", "--reference", "truth")
    assert r.returncode == 1 and "failed" in r.stderr and "no truth beside it" in r.stderr
    rows = read_rows(str(tmp_path / "a.csv"))
    assert {x["reference_method"] for x in rows} == {"truth"} and len(rows) == 2
    r = _sweep(d, tmp_path / "b.csv", "--reference", "truth,mt")
    assert r.returncode == 0, r.stderr
    methods = {x["capture"].rsplit("/", 1)[1]: x["reference_method"]
               for x in read_rows(str(tmp_path / "b.csv"))}
    assert methods == {"capture_5V.mat": "truth", "capture_12V.mat": "mt-whole"}
    truth = json.loads((d / "capture_5V.truth.json").read_text())["mean_speed_rev_s"]
    est = encspeed_here("estimate", d / "capture_5V.mat", "--pul", 160, "--dt", "1ms",
                        "--reference", "truth", "--format", "json")
    ref = json.loads(est.stdout)["reference"]
    assert (ref["method"], ref["speed_rev_s"], ref["error_rel"]) == ("truth", truth, 0.0)


@pytest.mark.parametrize("ext", [".h5", ".csv"])
def test_a_csv_capture_and_a_moving_one_against_their_truth(tmp_path, ext):
    """A constant truth is a constant reference, a moving one (stored in an HDF5 capture, or
    in the .truth.json of a CSV one, which cannot hold it) a moving reference."""
    csv_capture, moving = tmp_path / "c_6V.csv", tmp_path / f"ramp{ext}"
    assert encspeed_here("simulate", "-o", csv_capture, "--voltage", 6, "--duration", "0.5s"
                         ).returncode == 0
    assert encspeed_here("simulate", "-o", moving, "--profile", "ramp:5:15", "--duration", "2s"
                         ).returncode == 0
    assert ("speed_rev_s" in json.loads((tmp_path / "ramp.truth.json").read_text())) == (
        ext == ".csv")
    r = encspeed("sweep", csv_capture, moving, "--pul", 160, "--dt", "10ms", "--method", "mt",
                 "--reference", "truth", "-o", tmp_path / "rows.json")
    assert r.returncode == 0, r.stderr
    a, b = read_rows(str(tmp_path / "rows.json"))
    assert a["reference_method"] == b["reference_method"] == "truth"
    assert a["bound_sampled_rel_error"] is not None  # a constant truth: the bounds apply
    assert b["bound_sampled_rel_error"] is None  # a moving one: no single bound
    assert b["max_abs_rel_error"] < 0.02  # mt against the true ramp, interval by interval


def test_a_reference_table(pair, tmp_path):
    table = tmp_path / "refs.csv"
    table.write_text("capture,reference_rev_s,reference_rel_error\n"
                     "capture_5V.mat,5.03,0.001\ncapture_12V.mat,14.24,\n")
    r = _sweep(pair, tmp_path / "rows.csv", "--reference", table)
    assert r.returncode == 0, r.stderr
    refs = {x["capture"].rsplit("/", 1)[1]: (x["reference_rev_s"], x["reference_method"])
            for x in read_rows(str(tmp_path / "rows.csv"))}
    assert refs == {"capture_5V.mat": (5.03, "given"), "capture_12V.mat": (14.24, "given")}
    side = json.loads((tmp_path / "rows.csv.settings.json").read_text())
    assert side["settings"]["reference"] == str(table) and len(
        side["settings"]["reference_sha256"]) == 64
    assert side["captures"][str(pair / "capture_5V.mat")]["reference_rel_error"] == {"": 0.001}
    table.write_text("capture,reference_rev_s\ncapture_5V.mat,5.03\n")
    r = _sweep(pair, tmp_path / "rows.csv", "--reference", table, "--resume")
    assert "--reference (its file's content)" in _one_error_line(r)  # the table changed
    r = _sweep(pair, tmp_path / "rows2.csv", "--reference", table)
    assert r.returncode == 1 and "not in the reference table" in r.stderr
    table.write_text("capture,speed\nx,1\n")
    assert "reference_rev_s" in _one_error_line(_sweep(pair, tmp_path / "r3.csv",
                                                       "--reference", table))


def test_the_reference_error_widens_the_bound_it_checks():
    # no error: the plain comparison, with 1e-9 of rounding
    assert not judge("mt", 0.01, 5.0, 0.0, 6.25, 100, 0.01 * (1 + 1e-10), None).over_sampled
    assert judge("mt", 0.0101, 5.0, 0.0, 6.25, 100, 0.01, None).over_sampled
    # eps 0.001: within (bound + eps) / (1 - eps) it is not over
    v = judge("mt", 0.0105, 5.0, 0.001, 6.25, 100, 0.01, None)
    assert not v.over_sampled and v.share == pytest.approx(0.1)
    assert judge("mt", 0.02, 5.0, 0.001, 6.25, 100, 0.01, None).over_sampled
    # the worst bound near a segment edge: sync-harmonic just below omega_lim
    paper, sampled = worst_near("sync-harmonic", 6.25, 0.01, 6.25, 100)
    assert paper == pytest.approx(1 / 3) and sampled >= 1 / 3
    assert worst_near("sync-harmonic", 6.25, 0.0, 6.25, 100)[0] == pytest.approx(1 / 3)
    # no bound, no verdict
    assert judge("period", 0.5, 5.0, 0.1, 6.25, 100, None, None).over_sampled is None
    assert math.isclose(judge("mt", 0.01, 5.0, 0.002, 6.25, 100, 0.004, None).share, 0.5)


def test_regression_cases_from_a_sweep(pair, tmp_path):
    """regress --init --from-sweep: a case per capture x dt x k with the sweep's settings,
    whose numbers are the sweep's rows, and which then pass."""
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    rows = d / "rows.csv"
    r = _sweep(d, rows, "--hysteresis", "0.4", dt="1ms,10ms", k="1,40")
    assert r.returncode == 0, r.stderr
    r = encspeed_here("regress", d, "--init", "--from-sweep", rows)
    assert r.returncode == 0 and "8 cases" in r.stdout, r.stdout + r.stderr
    assert "hysteresis = 0.4" in (d / "regress.toml").read_text()
    expected = json.loads((d / "expected.json").read_text())["cases"]
    for row in read_rows(str(rows)):
        dt = f"{row['dt_s'] * 1e3:g}ms"
        case = expected[f"{row['capture'].rsplit('/', 1)[1]}@{dt}/k{row['k']}"]
        assert case[f"{row['method']}.mean_rev_s"] == row["mean_rev_s"]
        assert case["reference_rev_s"] == row["reference_rev_s"]
    assert encspeed_here("regress", d).returncode == 0
    line = _one_error_line(encspeed_here("regress", d, "--init", "--from-sweep", rows, "--pul", 100,
                                         "--force"))
    assert "--pul and --from-sweep exclude each other" in line
    (d / "rows.csv.settings.json").unlink()
    line = _one_error_line(encspeed_here("regress", d, "--init", "--from-sweep", rows, "--force"))
    assert "settings sidecar" in line


def test_resume_redoes_a_capture_whose_truth_changed_and_keeps_captures_left_out(pair,
                                                                                  tmp_path):
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    out = tmp_path / "rows.csv"
    assert _sweep(d, out, "--reference", "truth").returncode == 0
    truth = d / "capture_12V.truth.json"
    doc = json.loads(truth.read_text())
    doc["mean_speed_rev_s"] = 14.0
    doc["model"]["ripple"] = 0.01  # its mean, not its profile's number, is the reference
    truth.write_text(json.dumps(doc))
    again = _sweep(d, out, "--reference", "truth", "--resume")
    assert again.returncode == 0 and "capture_12V.mat" in again.stderr, again.stderr
    refs = {r["capture"].rsplit("/", 1)[1]: r["reference_rev_s"] for r in read_rows(str(out))}
    assert refs["capture_12V.mat"] == 14.0
    # a resume over fewer inputs keeps the others' rows, and says so
    before = read_rows(str(out))
    fewer = _sweep(d / "capture_5V.mat", out, "--reference", "truth", "--resume")
    assert fewer.returncode == 0 and "kept the rows of 1 capture(s)" in fewer.stderr
    key = lambda r: (r["capture"], r["dt_s"], r["method"])  # noqa: E731 - inputs first now
    assert sorted(read_rows(str(out)), key=key) == sorted(before, key=key)


def test_a_broken_truth_file_is_said_so_even_with_a_fallback(pair, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    (d / "capture_12V.truth.json").write_text("not json {")
    r = _sweep(d, tmp_path / "rows.csv", "--reference", "truth,mt")
    assert r.returncode == 1 and "capture_12V.truth.json: not a readable truth file" in r.stderr
    (d / "capture_12V.truth.json").write_text(json.dumps({
        "schema": "encspeed.truth/1", "capture": "capture_12V.mat", "mean_speed_rev_s": -3.0,
        "model": {"profile": "constant:-3"}}))
    r = _sweep(d, tmp_path / "rows2.csv", "--reference", "truth")
    assert r.returncode == 1 and "true mean speed -3.0" in r.stderr


def test_a_failed_start_leaves_the_old_rows_file_as_it_was(pair, tmp_path):
    out = tmp_path / "rows.csv"
    assert _sweep(pair, out).returncode == 0
    before = out.read_bytes()
    side = tmp_path / "rows.csv.settings.json"
    side.unlink()
    side.mkdir()  # the sidecar cannot be written
    r = _sweep(pair, out, "--force")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert out.read_bytes() == before


def test_cases_from_a_sweep_whose_capture_changed_are_refused(pair, tmp_path):
    d = tmp_path / "d"
    shutil.copytree(pair, d)
    assert _sweep(d, d / "rows.csv").returncode == 0
    r = encspeed_here("simulate", "-o", d / "capture_5V.mat", "--voltage", "7", "--duration", "1s",
                      "--force")
    assert r.returncode == 0
    line = _one_error_line(encspeed_here("regress", d, "--init", "--from-sweep", d / "rows.csv"))
    assert "1 of its captures changed since the sweep" in line
    assert not (d / "regress.toml").exists()


def test_a_reversing_shaft_against_its_truth_whose_mean_is_zero(tmp_path):
    """A moving truth is a series: a shaft that swings back and forth (true mean 0) is
    measured against it; only a constant truth must be a speed other than 0."""
    path = tmp_path / "q.mat"
    assert encspeed_here("simulate", "-o", path, "--quadrature", "--profile", "sine:0:5:0.5",
                         "--duration", "2s").returncode == 0
    r = encspeed_here("estimate", path, "--pul", 160, "--dt", "10ms", "--quadrature", "x4",
                      "--method", "mt", "--reference", "truth", "--format", "json")
    assert r.returncode == 0, r.stderr
    doc = json.loads(r.stdout)
    assert doc["reference"]["method"] == "truth" and abs(doc["reference"]["speed_rev_s"]) < 0.01
    assert doc["estimates"][0]["max_abs_rel_error"] < 0.5
