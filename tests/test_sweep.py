"""encspeed sweep: its worker processes, Ctrl-C, SIGKILL and exit codes through real
subprocesses, the rest through the command in this process and the library."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from encspeed_cli.batch import sweep as sw
from encspeed_cli.report.rows import SWEEP_FIELDS, read_rows
from cli_run import ROOT, SAMPLE, default_sigint, encspeed, encspeed_here



@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Four short simulated captures, one broken file and one that is not a capture."""
    d = tmp_path_factory.mktemp("sweep")
    r = encspeed_here("simulate", "-o", d, "--voltages", "4,9,15,22", "--duration", "2.5s")
    assert r.returncode == 0, r.stderr
    (d / "capture_30V.mat").write_bytes(b"MATLAB 5.0 MAT-file broken" + bytes(300))
    (d / "notes.txt").write_text("not a capture")
    return d


@pytest.mark.parametrize("name,volts", [("capture_5.5V.mat", 5.5), ("5V5.h5", 5.5),
                                        ("7V.csv", 7.0), ("run_12v_b.mat", 12.0),
                                        ("capture.mat", None), ("v2_data.csv", None)])
def test_voltage_from_name(name, volts):
    assert sw.voltage_from_name(name) == volts


def test_sweep_rows_failure_and_skips(folder, tmp_path):
    out = tmp_path / "rows.csv"
    r = encspeed("sweep", folder, "--pul", 160, "--dt", "1ms,5ms", "-k", "1,40", "--method",
                 "sync-harmonic,mt", "-o", out, "--jobs", 2)
    assert r.returncode == 1  # one capture failed
    assert "failed" in r.stderr and "capture_30V.mat" in r.stderr
    assert "skipped" in r.stderr and "notes.txt" in r.stderr
    rows = list(csv.DictReader(open(out)))
    assert len(rows) == 4 * 2 * 2 * 2
    for field in SWEEP_FIELDS[:15]:
        assert field in rows[0]
    assert sorted({float(r["voltage_v"]) for r in rows}) == [4, 9, 15, 22]
    truth = json.load(open(folder / "capture_9V.truth.json"))["mean_speed_rev_s"]
    ref = {float(r["reference_rev_s"]) for r in rows if "9V" in r["capture"]}
    assert len(ref) == 1 and ref.pop() == pytest.approx(truth, rel=1e-3)
    assert "sweep summary" in r.stdout


@pytest.mark.parametrize("ext", [".json", ".h5"])
def test_sweep_outputs_and_plot(folder, tmp_path, ext):
    out, png = tmp_path / f"rows{ext}", tmp_path / "fig.png"
    files = [folder / "capture_4V.mat", folder / "capture_22V.mat"]
    r = encspeed_here("sweep", *files, "--pul", 160, "--dt", "1ms,2ms", "--method", "all",
                      "-o", out, "--plot", png, "--jobs", 1)
    assert r.returncode == 0, r.stderr
    rows = read_rows(str(out))
    assert len(rows) == 2 * 2 * 8
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 30_000


def test_jobs_1_and_2_give_the_same_rows(folder, tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = ["--pul", 160, "--dt", "1ms,10ms", "-k", "1,40", "--method", "all"]
    encspeed("sweep", folder, *args, "-o", a, "--jobs", 1)
    encspeed("sweep", folder, *args, "-o", b, "--jobs", 2)
    assert json.loads(a.read_text())["rows"] == json.loads(b.read_text())["rows"]


@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_resume_after_sigkill_matches_uninterrupted(tmp_path, ext):
    """Kill a sweep halfway with SIGKILL: what it recorded holds whole captures only (a CSV
    output itself; for JSON, which cannot be appended, FILE.journal, the document being
    written at the end), and --resume finishes it with the same result as one clean run, the
    journal gone."""
    from encspeed_cli.report.rows import journal_path, read_journal

    d = tmp_path / "caps"
    assert encspeed_here("simulate", "-o", d, "--voltages", "3:24:3", "--duration",
                         "3s").returncode == 0
    args = [d, "--pul", 160, "--dt", "1ms,2ms,5ms", "-k", "1,40", "--method", "all",
            "--jobs", 1]
    clean = tmp_path / f"clean{ext}"
    assert encspeed_here("sweep", *args, "-o", clean).returncode == 0
    assert not os.path.exists(journal_path(str(clean)))
    out = tmp_path / f"killed{ext}"

    def recorded():
        if ext == ".json":
            return read_journal(str(out))
        return read_rows(str(out)) if out.exists() else []

    proc = subprocess.Popen([sys.executable, "-m", "encspeed_cli", "sweep", *map(str, args),
                             "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while time.time() < deadline and len(recorded()) < 2 * 48:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = recorded()
    assert 0 < len(partial) < 8 * 48 and len(partial) % 48 == 0  # whole captures only
    r = encspeed_here("sweep", *args, "-o", out, "--resume")
    assert r.returncode == 0 and "resumed" in r.stderr, r.stderr
    if ext == ".json":
        assert json.loads(out.read_text()) == json.loads(clean.read_text())
    else:
        assert out.read_text() == clean.read_text()
    assert not os.path.exists(journal_path(str(out)))


@pytest.mark.parametrize("ext", [".csv", ".h5"])
def test_ctrl_c_says_what_was_kept_and_resume_finishes_it(tmp_path, ext):
    """Ctrl-C (SIGINT to the sweep's process group, its workers too) halfway: status 130,
    one ``interrupted:`` line naming how many captures are recorded where and how to
    finish, no traceback; the record holds those whole captures, and --resume ends with the
    file one clean run writes."""
    import re

    from encspeed_cli.report.rows import journal_path, read_journal

    d = tmp_path / "caps"
    assert encspeed_here("simulate", "-o", d, "--voltages", "3:24:1.5", "--duration",
                         "3s").returncode == 0  # 15 captures: the interrupt lands far from the end
    args = [d, "--pul", 160, "--dt", "1ms,2ms,5ms", "-k", "1,40", "--method", "all",
            "--jobs", 2]
    clean, out = tmp_path / f"clean{ext}", tmp_path / f"stopped{ext}"
    assert encspeed("sweep", *args, "-o", clean).returncode == 0
    record = str(out) if ext == ".csv" else journal_path(str(out))

    def recorded():
        if ext == ".csv":
            return read_rows(str(out)) if out.exists() else []
        return read_journal(str(out))

    proc = subprocess.Popen([sys.executable, "-m", "encspeed_cli", "sweep", *map(str, args),
                             "-o", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=default_sigint)
    deadline = time.time() + 60
    while time.time() < deadline and len(recorded()) < 2 * 48:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    err = err.decode()
    assert proc.returncode == 130 and "Traceback" not in err, err
    line = err.strip().splitlines()
    assert len(line) == 1 and line[0].startswith("interrupted: "), err
    kept = re.match(r"interrupted: (\d+) of 15 captures are recorded in (\S+); the same sweep "
                    r"with --resume does the other (\d+)", line[0])
    assert kept and kept.group(2) == record, line
    n = int(kept.group(1))  # recorded whole (rows and settings): the interrupt may catch
    assert 1 <= n < 15 and int(kept.group(3)) == 15 - n  # one capture between the two,
    assert len(recorded()) in (48 * n, 48 * (n + 1))  # and the resume does it again
    r = encspeed("sweep", *args, "-o", out, "--resume")
    assert r.returncode == 0 and "resumed" in r.stderr, r.stderr
    assert read_rows(str(out)) == read_rows(str(clean)) if ext == ".h5" else \
        out.read_text() == clean.read_text()


def test_existing_output_without_resume_or_force(folder, tmp_path):
    out = tmp_path / "x.csv"
    out.write_text("old")
    r = encspeed_here("sweep", folder / "capture_4V.mat", "--pul", 160, "--dt", "1ms", "-o", out)
    assert r.returncode == 2 and "exists" in r.stderr and out.read_text() == "old"


def test_bad_sweep_options(folder):
    r = encspeed_here("sweep", folder, "--pul", 160, "--dt", "1ms,zz")
    assert r.returncode == 2 and "Error" in r.stderr
    r = encspeed_here("sweep", folder, "--pul", 160, "--dt", "1ms", "-k", "0")
    assert r.returncode == 2
    r = encspeed_here("sweep", folder / "notes.txt", "--pul", 160, "--dt", "1ms")
    assert r.returncode == 2 and "no captures" in r.stderr


def test_progress_bar_on_a_terminal_quiet_otherwise(folder):
    """Under a pseudo-terminal the sweep draws a rich progress bar; in a pipe it does not."""
    import pty

    args = [sys.executable, "-m", "encspeed_cli", "sweep", str(folder / "capture_4V.mat"),
            str(folder / "capture_9V.mat"), "--pul", "160", "--dt", "1ms", "--method",
            "sync-harmonic", "--jobs", "1"]
    master, slave = pty.openpty()
    proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        out += chunk
    proc.wait()
    os.close(master)
    text = out.decode(errors="replace")
    assert proc.returncode == 0 and "2/2" in text and "━" in text
    assert "sync-harmonic" in text  # the summary's method column is not truncated
    piped = encspeed_here(*args[3:])
    assert "━━━━━━━━━━━━━━━━━━━━" not in piped.stderr and "2/2" not in piped.stderr


def test_summary_worst_median_and_over():
    from encspeed_cli.batch.summary import summary

    common = {"capture": "c.mat", "fs_hz": 1e5, "omega_lim_rev_s": 6.25,
              "reference_rev_s": 5.0, "bound_rel_error": None}
    rows = [{**common, "dt_s": 1e-3, "k": 1, "method": "mt", "max_abs_rel_error": e,
             "bound_sampled_rel_error": 0.25} for e in (0.1, 0.4, 0.2, 0.3)]
    rows.append({**common, "dt_s": 1e-3, "k": 1, "method": "period",
                 "max_abs_rel_error": None, "bound_sampled_rel_error": None})
    mt, period = summary(rows)
    assert (mt["captures"], mt["worst"], mt["over_sampled_bound"]) == (4, 0.4, 2)
    assert mt["median"] == pytest.approx(0.25)  # the mean of the middle two, not the upper one
    assert period == {"dt_s": 1e-3, "k": 1, "method": "period", "captures": 1, "worst": None,
                      "median": None, "over_sampled_bound": None, "over_paper_bound": None,
                      "reference_share": None}
    # the reference's own error widens the bound: 0.3 is within (0.25 + 0.05) / 0.95
    mt, _ = summary(rows, {"c.mat": {"reference_rel_error": {"": 0.05}}})
    assert (mt["over_sampled_bound"], mt["reference_share"]) == (1, pytest.approx(0.2))


def test_sweep_segments_rows_per_plateau_and_resume(tmp_path):
    """--segments auto: one row per capture, plateau, dt and method, each plateau's rows the
    estimate on that window (the Smoothieware Y line: its two cruise phases); a steady
    capture is one plateau; a capture without one is a failure the batch goes past; --resume
    keeps the plateau rows."""
    from encspeed_cli.analysis.pipeline import estimate_capture
    from encspeed_cli.analysis.settings import Settings

    smoothie = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    out = tmp_path / "rows.csv"
    args = ["sweep", smoothie, "--pul", 80, "--dt", "10ms", "--method", "mt,sync-harmonic",
            "--channel", "3", "--segments", "auto", "-o", out, "--jobs", "1"]
    r = encspeed_here(*args)
    assert r.returncode == 0, r.stderr
    rows = read_rows(str(out))
    assert [(row["segment"], row["method"]) for row in rows] == [
        (1, "mt"), (1, "sync-harmonic"), (2, "mt"), (2, "sync-harmonic")]
    first, second = rows[0], rows[2]
    assert first["reference_rev_s"] == pytest.approx(106.07, rel=0.005)
    assert second["reference_rev_s"] == pytest.approx(399.5, rel=0.005)
    assert first["reference_method"] == "mt-whole"
    assert first["segment_start_s"] < first["segment_end_s"] < second["segment_start_s"]
    window = estimate_capture(smoothie, Settings(pul=80, dt=0.01, channel="3", methods="mt",
                                                 reference="mt"),
                              start=first["segment_start_s"], stop=first["segment_end_s"])
    assert window.rows[0]["count"] == first["count"]
    assert window.rows[0]["max_abs_rel_error"] == pytest.approx(first["max_abs_rel_error"])
    again = encspeed_here(*args, "--resume")
    assert again.returncode == 0 and "1 captures resumed" in again.stderr
    assert read_rows(str(out)) == rows

    short = tmp_path / "short.csv"  # 0.05 s: shorter than any plateau
    short.write_text("t,v\n" + "".join(f"{i * 1e-4:.4f},{5 * ((i // 10) % 2)}\n"
                                       for i in range(500)))
    steady = os.path.join(SAMPLE, "capture_5V.mat")
    r = encspeed_here("sweep", steady, short, "--pul", 160, "--dt", "1ms", "--method", "mt",
                      "--segments", "auto", "-o", tmp_path / "two.json", "--jobs", "1")
    assert r.returncode == 1 and "short.csv: no plateau" in r.stderr
    (row,) = read_rows(str(tmp_path / "two.json"))
    assert row["segment"] == 1 and row["segment_start_s"] < 0.1 and row["segment_end_s"] > 9.9


def test_sweep_takes_quadrature_and_step_dir(tmp_path):
    """sweep --quadrature on the two mouse recordings and --step-dir on the Smoothieware
    file: one row per capture, dt, k and method, signed like estimate's."""
    mouse = os.path.join(ROOT, "tests", "data", "sigrok", "avago_adns_2051")
    out = tmp_path / "q.json"
    r = encspeed_here("sweep", mouse, "--pul", 100, "--dt", "10ms,20ms", "--quadrature", "x4",
                      "--method", "fixed-time,mt", "-o", out, "--jobs", "1")
    assert r.returncode == 0, r.stderr
    rows = read_rows(str(out))
    assert len(rows) == 2 * 2 * 2 and {r["channel"] for r in rows} == {"XA+XB"}
    assert all(r["reference_method"] == "track" for r in rows)  # reversing: the signed track
    smoothie = os.path.join(ROOT, "tests", "data", "sigrok", "smoothieware", "smoothieware.sr")
    out = tmp_path / "s.csv"
    r = encspeed_here("sweep", smoothie, "--pul", 80, "--dt", "10ms", "--step-dir", "3,4",
                      "--dir-invert", "--segments", "auto", "--method", "mt", "-o", out,
                      "--jobs", "1")
    assert r.returncode == 0, r.stderr
    refs = [row["reference_rev_s"] for row in read_rows(str(out))]
    assert refs[0] == pytest.approx(106.07, rel=0.005) and refs[1] == pytest.approx(-399.5,
                                                                                  rel=0.005)


def test_a_journal_left_by_a_killed_sweep_is_not_overwritten(folder, tmp_path):
    out = tmp_path / "rows.json"
    journal = tmp_path / "rows.json.journal"
    journal.write_text('{"rows": []}\n')
    r = encspeed_here("sweep", folder / "capture_4V.mat", "--pul", 160, "--dt", "1ms", "-o", out)
    assert r.returncode == 2 and "--resume" in r.stderr and "--force" in r.stderr
    assert journal.read_text() == '{"rows": []}\n' and not out.exists()
    r = encspeed_here("sweep", folder / "capture_4V.mat", "--pul", 160, "--dt", "1ms", "-o", out,
                      "--resume")  # no settings sidecar beside it: its rows' settings are unknown
    assert r.returncode == 2 and "rows.json.settings.json" in r.stderr
    assert journal.read_text() == '{"rows": []}\n' and not out.exists()
    assert encspeed_here("sweep", folder / "capture_4V.mat", "--pul", 160, "--dt", "1ms", "-o", out,
                         "--force").returncode == 0
    assert out.exists() and not journal.exists()


def test_dask_local_cluster_gives_the_same_rows_as_jobs(folder, tmp_path):
    """--scheduler local:2 (a real dask.distributed cluster of two worker processes): the
    same rows file as --jobs 2, byte for byte, the bad capture isolated and reported, and
    --resume over a partial output ending identical."""
    pytest.importorskip("distributed")
    args = [folder, "--pul", 160, "--dt", "1ms,10ms", "-k", "1,40", "--method",
            "mt,sync-harmonic"]
    jobs, dask = tmp_path / "jobs.csv", tmp_path / "dask.csv"
    a = encspeed("sweep", *args, "--jobs", 2, "-o", jobs)
    b = encspeed("sweep", *args, "--scheduler", "local:2", "-o", dask)
    assert a.returncode == b.returncode
    assert dask.read_bytes() == jobs.read_bytes()
    assert [line for line in b.stderr.splitlines() if line.startswith("failed")] == \
        [line for line in a.stderr.splitlines() if line.startswith("failed")]
    lines = dask.read_text().splitlines()
    first = lines[1].split(",")[0]
    dask.write_text("\n".join([lines[0]] + [x for x in lines[1:] if x.startswith(first + ",")])
                    + "\n")  # only the first capture kept, as a killed sweep leaves it
    c = encspeed("sweep", *args, "--scheduler", "local:2", "-o", dask, "--resume")
    assert "1 captures resumed" in c.stderr and dask.read_bytes() == jobs.read_bytes()


def test_a_scheduler_without_dask_says_how_to_install_it(folder, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    plan = sw.plan(160, [1e-3], methods="mt")
    with pytest.raises(sw.InputError, match=r"pip install 'encspeed\[dask\]'"):
        sw.sweep(sw.collect([str(folder / "capture_4V.mat")]), plan, scheduler="local:1")
    with pytest.raises(sw.InputError, match="local:N"):
        pytest.importorskip("dask")
        monkeypatch.delitem(sys.modules, "distributed")
        sw.sweep(sw.collect([str(folder / "capture_4V.mat")]), plan, scheduler="local:x")


@pytest.mark.parametrize("ext", ["csv", "json"])
def test_rows_log_encodes_each_capture_once_to_the_text_of_the_stdlib(tmp_path, ext):
    """The rows file put together from the text of each capture's rows, encoded as they
    finished (out of order, after resumed rows, beside a failure), is the file csv.DictWriter
    or json.dumps(indent=1) writes of the ordered rows; the JSON journal's lines read back as
    the rows; a capture given other rows than it recorded is encoded again."""
    from encspeed_cli.report.rows import RowsLog, journal_path, read_journal

    def rows_of(capture, n):
        return [{**{f: None for f in SWEEP_FIELDS}, "capture": capture, "dt_s": 1e-3 * (i + 1),
                 "k": 1, "method": "mt", "mean_rev_s": 0.1 * i + 1 / 3, "count": i,
                 "max_abs_rel_error": float("nan") if i == 1 else float("inf"),
                 "channel": 'a "b", c}\n{'} for i in range(n)]

    names = ["c/0.mat", 'c/1 "x",y.mat', "c/2}.mat", "c/3\u00e9.mat"]
    kept = rows_of(names[2], 2)
    path = str(tmp_path / f"rows.{ext}")
    log = RowsLog(path, kept)
    done = {names[3]: rows_of(names[3], 3), names[0]: rows_of(names[0], 4)}
    for name, rows in done.items():
        log.add(rows)
    log.add([], failed=(names[1], "broken"))
    if ext == "json":
        assert json.dumps(read_journal(path)) == json.dumps(
            [*kept, *done[names[3]], *done[names[0]]])  # NaN != NaN: compared as text
    done[names[0]][1] = {**done[names[0]][1], "count": 99}  # other rows: encoded again
    ordered = [*done[names[0]], *kept, *done[names[3]]]
    log.close(ordered, failed=[(names[1], "broken")], skipped=["notes.txt"])
    text = open(path, encoding="utf-8").read()
    if ext == "csv":
        import io

        want = io.StringIO()
        w = csv.DictWriter(want, SWEEP_FIELDS, lineterminator="\n")
        w.writeheader()
        w.writerows({k: "" if v is None else v for k, v in r.items()} for r in ordered)
        assert text == want.getvalue()
    else:
        assert text == json.dumps({"schema": "encspeed.sweep/1", "rows": ordered,
                                   "failed": [{"capture": names[1], "error": "broken"}],
                                   "skipped": ["notes.txt"]}, indent=1) + "\n"
        assert not os.path.exists(journal_path(path))
