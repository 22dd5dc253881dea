"""encspeed regress: passes on the shipped sample data, catches drift, --update rewrites, the
drift keeps every field beside its value (a pipe, a terminal of 80 columns), --format json,
--init writes cases that pass, and every setting of a case is read or refused in one line."""

import json
import os
import re
import shutil
import subprocess
import sys

import pytest

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here

PERIOD, COUNT, SHA = "period.mean_rev_s", "sync-harmonic.count", "sync-harmonic.sequence_sha256"


def regress(*args, env=None, cwd=None, process=False):
    """``encspeed regress ARGS`` in this process, or with ``process`` a real subprocess."""
    return (encspeed if process else encspeed_here)(
        "regress", *args, cwd=cwd, env=None if env is None else {**os.environ, **env})


def make_folder(tmp_path, case="a", extra=None, tail=""):
    """A folder of one CSV capture and one case; ``extra``: keys of the case (TOML text)."""
    folder = tmp_path / "reg"
    folder.mkdir()
    shutil.copy(os.path.join(SAMPLE, "capture_6V5.csv"), folder)
    keys = {"name": f'"{case}"', "capture": '"capture_6V5.csv"', "dt": '"1ms"',
            "methods": '"sync-harmonic,period"', **(extra or {})}
    (folder / "regress.toml").write_text(
        "[defaults]\npul = 160\n\n[[case]]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items())
        + tail)
    return folder


def drifted(folder, case="a", sha=False):
    """Update, then move three of ``case``'s values in expected.json: the new ones."""
    assert regress(folder, "--update").returncode == 0
    path = folder / "expected.json"
    doc = json.loads(path.read_text())
    values = doc["cases"][case]
    values[PERIOD] *= 1 + 1e-6  # beyond rel_tol 1e-9
    values[COUNT] += 1
    if sha:
        values[SHA] = "0" * 64
    path.write_text(json.dumps(doc))
    return values


def test_update_then_clean_then_drift(tmp_path):
    folder = make_folder(tmp_path)
    r = regress(folder, process=True)  # drift is exit status 1 of a real process
    assert r.returncode == 1 and "a\t(case)\tabsent\tnew\texact" in r.stdout  # no expected.json
    assert "not in expected.json: --update records them" in r.stderr
    r = regress(folder, "--update")
    assert r.returncode == 0 and "updated" in r.stdout
    assert regress(folder).returncode == 0
    doc = json.loads((folder / "expected.json").read_text())
    case = doc["cases"]["a"]
    assert case["sync-harmonic.count"] > 0 and len(case[SHA]) == 64
    drifted(folder)
    r = regress(folder)
    assert r.returncode == 1
    assert PERIOD in r.stdout and COUNT in r.stdout
    assert r.stderr == "regress: 2 fields drifted in 1 case\n"


def test_within_tolerance_is_not_drift(tmp_path):
    folder = make_folder(tmp_path)
    assert regress(folder, "--update").returncode == 0
    path = folder / "expected.json"
    doc = json.loads(path.read_text())
    doc["cases"]["a"]["period.mean_rev_s"] *= 1 + 1e-12
    path.write_text(json.dumps(doc))
    assert regress(folder).returncode == 0


def test_missing_toml_is_input_error(tmp_path):
    r = regress(tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "regress.toml" in r.stderr


def test_shipped_sample_data_passes():
    before = open(os.path.join(SAMPLE, "expected.json")).read()
    r = regress(SAMPLE)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stdout == "regress: 8 cases, no drift\n"
    assert open(os.path.join(SAMPLE, "expected.json")).read() == before


def expect_lines(stdout, values):
    """The pipe's lines: a header, then case, field, expected, got, tolerance by tabs."""
    lines = stdout.splitlines()
    assert lines[0] == "case\tfield\texpected\tgot\ttolerance"
    rows = {(r[0], r[1]): r for r in (line.split("\t") for line in lines[1:])}
    assert all(len(r) == 5 for r in rows.values())
    return rows


def test_a_pipe_gets_one_line_per_field_whatever_the_width(tmp_path):
    """The drift table was 132 columns wide in a pipe and split by rich, its second part
    without the field column; now each field is a line with its case and values."""
    folder = make_folder(tmp_path, case="a long case name, as a sweep's script makes them")
    old = drifted(folder, "a long case name, as a sweep's script makes them", sha=True)
    for columns in ("80", "300"):
        r = regress(folder, env={"COLUMNS": columns})
        assert r.returncode == 1
        rows = expect_lines(r.stdout, old)
        name = "a long case name, as a sweep's script makes them"
        assert set(rows) == {(name, PERIOD), (name, COUNT), (name, SHA)}
        assert rows[name, COUNT][2:] == [str(old[COUNT]), str(old[COUNT] - 1), "exact"]
        assert rows[name, PERIOD][2] == repr(old[PERIOD]) and rows[name, PERIOD][4] == "1e-09"
        assert float(rows[name, PERIOD][3]) == pytest.approx(old[PERIOD] / (1 + 1e-6))
        assert rows[name, SHA][2] == "0" * 64 and len(rows[name, SHA][3]) == 64


def on_a_terminal(args, columns=None, size=80):
    """``encspeed regress ARGS`` with stdout on a real pty of ``size`` columns (COLUMNS set
    to ``columns`` when given): its output without escape codes, and the exit status."""
    import fcntl
    import pty  # noqa: F401 - os.openpty is pty's
    import struct
    import termios

    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    env.update({"TERM": "xterm-256color"}, **({"COLUMNS": str(columns)} if columns else {}))
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, size, 0, 0))
    p = subprocess.Popen([sys.executable, "-m", "encspeed_cli", "regress", *map(str, args)],
                         stdout=slave, stderr=subprocess.PIPE, env=env)
    os.close(slave)
    out = b""
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:  # EIO: the child closed its end
            break
        if not data:
            break
        out += data
    os.close(master)
    p.wait()
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.decode()).replace("\r\n", "\n")
    return text, p.stderr.read().decode(), p.returncode


@pytest.mark.parametrize("columns,size", [(80, 200), (None, 80)])
def test_a_terminal_of_80_columns_draws_a_table_with_the_fields(tmp_path, columns, size):
    """On a terminal rich draws the table, fitted to COLUMNS (else the terminal's width):
    every row holds its field and both values."""
    folder = make_folder(tmp_path)
    old = drifted(folder)
    text, err, code = on_a_terminal([folder], columns, size)
    assert code == 1 and "drift" in text and "┃" in text and "Traceback" not in err
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert [line for line in lines if COUNT in line and f" {old[COUNT]} " in line
            and f" {old[COUNT] - 1} " in line and "exact" in line]
    assert [line for line in lines if PERIOD in line and repr(old[PERIOD]) in line]


def test_a_terminal_too_narrow_for_the_table_gets_one_block_per_field(tmp_path):
    folder = make_folder(tmp_path)
    old = drifted(folder, sha=True)
    text, err, code = on_a_terminal([folder], 80, 200)
    assert code == 1 and max(len(line) for line in text.splitlines()) <= 80
    blocks = [b.splitlines() for b in text.split("\n\n")[1:]]
    by_field = {b[1].split()[1]: b for b in blocks}
    assert set(by_field) == {PERIOD, COUNT, SHA}
    assert by_field[SHA][:3] == ["case       a", f"field      {SHA}", f"expected   {'0' * 64}"]
    assert by_field[COUNT][3] == f"got        {old[COUNT] - 1}"


def test_format_json(tmp_path):
    folder = make_folder(tmp_path)
    old = drifted(folder)
    r = regress(folder, "--format", "json")
    assert r.returncode == 1
    doc = json.loads(r.stdout)
    assert doc["schema"] == "encspeed.regress-report/1" and doc["cases"] == 1
    assert doc["verdict"] == "drift" and doc["mode"] == "check" and doc["rel_tol"] == 1e-9
    by = {d["field"]: d for d in doc["drift"]}
    assert set(by) == {PERIOD, COUNT}
    assert by[COUNT] == {"case": "a", "field": COUNT, "expected": old[COUNT],
                         "got": old[COUNT] - 1, "tolerance": "exact"}
    assert by[PERIOD]["tolerance"] == 1e-9 and by[PERIOD]["expected"] == old[PERIOD]
    r = regress(folder, "--update", "--format", "json")
    assert r.returncode == 0 and json.loads(r.stdout)["verdict"] == "updated"
    doc = json.loads(regress(folder, "--format", "json").stdout)
    assert doc["verdict"] == "pass" and doc["drift"] == []


def test_a_first_update_counts_what_it_records(tmp_path):
    """A first --update printed every field as ``None -> value`` (12 642 rows for 258 cases);
    it now says how many values it recorded, and a later update lists what it changed."""
    folder = make_folder(tmp_path)
    r = regress(folder, "--update")
    assert r.returncode == 0
    n = len(json.loads((folder / "expected.json").read_text())["cases"]["a"])
    assert r.stdout == (f"updated {folder}/expected.json: 1 case, 0 fields changed, {n} new "
                        f"values recorded (1 new case)\n")
    old = drifted(folder)
    r = regress(folder, "--update")
    rows = expect_lines(r.stdout.rsplit("\n", 2)[0], old)
    assert set(rows) == {("a", PERIOD), ("a", COUNT)}
    assert r.stdout.endswith(f"updated {folder}/expected.json: 1 case, 2 fields changed\n")


def copy_of_sample_data(tmp_path, names=None):
    folder = tmp_path / "lab"
    folder.mkdir()
    for name in names or os.listdir(SAMPLE):
        if name not in ("regress.toml", "expected.json"):
            shutil.copy(os.path.join(SAMPLE, name), folder)
    return folder


def test_init_writes_cases_that_pass_and_refuses_to_overwrite(tmp_path):
    folder = copy_of_sample_data(tmp_path)
    r = regress("--init", folder, "--pul", "160", "--dt", "2ms", "-k", "1,40",
                "--method", "sync-harmonic,period,mt")
    assert r.returncode == 0, r.stderr
    spec = (folder / "regress.toml").read_text()
    captures = sorted(n for n in os.listdir(SAMPLE) if n.startswith("capture_")
                      and not n.endswith(".json"))
    assert spec.count("[[case]]") == 2 * len(captures) == 20
    assert r.stdout.startswith(f"initialized {folder}: 20 cases in regress.toml, ")
    r = regress(folder)
    assert (r.returncode, r.stdout) == (0, "regress: 20 cases, no drift\n"), r.stdout + r.stderr
    before = (folder / "expected.json").read_text()
    r = regress("--init", folder, "--pul", "160", "--dt", "1ms")
    assert r.returncode == 2 and r.stderr == (f"error: {folder}/regress.toml exists: add --force "
                                              f"to replace it, or choose another name\n")
    assert (folder / "expected.json").read_text() == before
    (folder / "regress.toml").unlink()
    r = regress("--init", folder, "--pul", "160", "--dt", "1ms")
    assert r.returncode == 2 and "expected.json exists: add --force" in r.stderr
    r = regress("--init", folder, "--pul", "160", "--dt", "1ms", "--method", "mt", "--force")
    assert r.returncode == 0 and (folder / "regress.toml").read_text().count("[[case]]") == 10


def test_init_records_the_conditioning_and_the_run_passes(tmp_path):
    folder = copy_of_sample_data(tmp_path, ["capture_5V.mat", "capture_6V5.csv"])
    r = regress("--init", folder, "--pul", "160", "--dt", "1ms,2.5ms", "--method", "all",
                "--threshold", "2.4", "--hysteresis", "0.6", "--min-pulse", "20us",
                "--subsample", "--repair-missing", "--zero-speed", "strict", "--min-speed",
                "0.5", "--reference-dt", "1s", "--start", "0.1", "--stop", "0.9", "--edge",
                "both", "--fs", "100k")
    assert r.returncode == 0, r.stderr
    spec = (folder / "regress.toml").read_text()
    for line in ("threshold = 2.4", "hysteresis = 0.6", 'min_pulse = "20us"', "subsample = true",
                 "repair_missing = true", 'zero_speed = "strict"', "min_speed = 0.5",
                 'reference_dt = "1s"', "start = 0.1", "stop = 0.9", 'edge = "both"',
                 "fs = 100000.0", 'dt = "2.5ms"', 'name = "capture_6V5.csv@1ms/k1"'):
        assert line in spec.splitlines(), line
    assert regress(folder).stdout == "regress: 4 cases, no drift\n"
    doc = json.loads((folder / "expected.json").read_text())["cases"]
    plain = regress("--init", tmp_path / "plain", "--pul", "160", "--dt", "1ms")
    assert plain.returncode == 2 and "no such folder" in plain.stderr
    assert doc["capture_5V.mat@1ms/k1"]["edges"] < 2 * 0.8 * 160 * 5.1  # both edges, 0.8 s


def test_every_setting_a_sweep_records_is_a_case_key(tmp_path):
    from encspeed_cli.batch.regress import CASE_KEYS, READ_KEYS
    from encspeed_cli.analysis.settings import Settings

    read = {"fs", "ts", "start", "stop", "allow_truncated"}
    changes_no_number = {"segments", "moves",  # plateaus are rows of their own; moves a list
                         "per"}  # what a rev is: the numbers are the same
    assert set(READ_KEYS) == read
    assert set(Settings.__dataclass_fields__) - changes_no_number | read | {"name", "capture"} \
        == set(CASE_KEYS)


def test_a_quadrature_case(tmp_path):
    folder = tmp_path / "q"
    folder.mkdir()
    r = encspeed_here("simulate", "-o", folder / "quad.mat", "--quadrature", "--duration",
                      "0.5s", "--profile", "sine:0:3:1")
    assert r.returncode == 0, r.stderr
    r = regress("--init", folder, "--pul", "100", "--dt", "5ms", "--quadrature", "x4",
                "--channel-a", "A", "--channel-b", "B", "--channel-z", "Z")
    assert r.returncode == 0, r.stderr
    spec = (folder / "regress.toml").read_text()
    assert 'quadrature = "x4"' in spec and 'channel_z = "Z"' in spec
    assert regress(folder).returncode == 0


@pytest.mark.parametrize("key,value,words", [
    ("min-pulse", '"1us"', "unknown key 'min-pulse' (did you mean min_pulse?)"),
    ("colour", '"red"', "unknown key 'colour'; keys: name, capture, pul"),
    ("threshold", '"abc"', "threshold = 'abc' is not a finite number"),
    ("subsample", '"yes"', "subsample = 'yes' is not true or false"),
    ("step_dir", "3", "step_dir = 3 is not two channels [STEP, DIR]"),
    ("dt", '"fast"', "dt 'fast' is not a duration"),
    ("fs", "-5", "fs must be at least 0.001 and at most"),
    ("edge", '"sideways"', "unknown edge mode 'sideways'"),
    ("channel", "true", "channel = True is not a channel name or index"),
    ("k", "0", "k must be a positive integer, got 0"),
    ("start", "2.5", "window"),
])
def test_a_bad_case_is_one_error_line(tmp_path, key, value, words):
    folder = make_folder(tmp_path, extra={key: value})
    r = regress(folder)
    assert r.returncode == 2 and r.stdout == "" and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("error: ") and words in r.stderr, r.stderr


def test_two_cases_of_one_name_are_one_error_line(tmp_path):
    folder = make_folder(tmp_path, tail='\n[[case]]\nname = "a"\ncapture = "capture_6V5.csv"\n'
                                         'dt = 0.002\n')
    r = regress(folder)
    assert r.returncode == 2 and r.stderr == (f"error: {folder}/regress.toml: two cases are "
                                              f"named 'a'; give each its own name\n")


@pytest.mark.parametrize("args,words", [
    (["--init"], "regress init needs --pul and --dt"),
    (["--pul", "160"], "--pul is for --init"),
    (["--subsample"], "--subsample is for --init"),
    (["--init", "--update", "--pul", "160", "--dt", "1ms"], "--init and --update exclude"),
])
def test_bad_options_are_one_error_line(tmp_path, args, words):
    folder = make_folder(tmp_path)
    r = regress(*args, folder)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and words in r.stderr, r.stderr
    assert not (folder / "expected.json").exists()


def test_a_case_that_fails_to_run_leaves_nothing_written(tmp_path):
    folder = copy_of_sample_data(tmp_path, ["capture_5V.mat"])
    r = regress("--init", folder, "--pul", "160", "--dt", "1ms", "--channel", "nosuch")
    assert r.returncode == 2 and r.stderr.startswith("error: regress case 'capture_5V.mat@1ms")
    assert sorted(os.listdir(folder)) == ["capture_5V.mat"]


def test_init_is_a_library_call(tmp_path):
    """The core of --init, for other sources of settings (a sweep's sidecar)."""
    from encspeed_cli.batch import regress as reg

    folder = copy_of_sample_data(tmp_path, ["capture_6V5.csv"])
    run = reg.init(str(folder), [str(folder / "capture_6V5.csv")],
                   {"pul": 160, "dt": [0.001, "2ms"], "k": 1, "methods": ["mt", "period"],
                    "channel": None, "subsample": False})
    assert run.verdict == "initialized" and run.cases == 2 and run.drift == ()
    assert reg.regress(str(folder)).verdict == "pass"
    with pytest.raises(reg.InputError, match="unknown setting 'colour'"):
        reg.init(str(folder), [], {"pul": 160, "dt": 0.001, "colour": 1}, force=True)


def test_a_large_drift_on_a_terminal_is_shown_in_part_quickly(monkeypatch):
    """Rich took 11 s for 12 642 rows: a terminal is shown the first RICH_ROWS, within its
    width, and told how many more there are and how to see them all."""
    import io
    import time

    from encspeed_cli.report import outputs

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    drift = [(f"c{i % 258}", f"m{i}.mean_rev_s", 1.0 + i, 2.0, 1e-9) for i in range(12_642)]
    last = outputs.RICH_ROWS - 1
    for columns, table in (("200", True), ("30", False)):
        out = Terminal()
        monkeypatch.setattr(sys, "stdout", out)
        monkeypatch.setenv("COLUMNS", columns)
        start = time.process_time()  # CPU, not wall time: a busy machine slows it, not this
        outputs._drift_report(drift, False, out.write)
        took = time.process_time() - start
        text = out.getvalue()
        assert took < 3 and max(map(len, text.splitlines()[:-1])) <= int(columns)
        assert f"m{last + 1}.mean_rev_s" not in text and text.endswith(
            f"... and {12_642 - outputs.RICH_ROWS} more drifted fields (12642 in all): redirect "
            f"the output to a file for every one, a line each\n")
        if table:
            assert [line for line in text.splitlines() if f"m{last}.mean_rev_s" in line
                    and f"{last + 1}.0" in line and "1e-09" in line]
        else:
            assert f"field      m{last}.mean_rev_s\nexpected   {last + 1}.0\ngot        2.0\n" \
                in text