"""Hostile input through the real command line: every bad number, rows file and output path
is refused with exit 2 and one line (click's usage message, ending in one ``Error:`` line,
for a value click itself refuses), no traceback, under 200 MB of memory and nothing left on
disk; a sweep goes past any broken capture; a killed sweep leaves no live worker.

The classes follow the hostile-input issue: option values (2), allocations from options (4),
sweep isolation (7), rows files of the wrong shape (8), orphaned workers (10), a report
lost to another output or replacing its input (12), ``voltage`` as a trace (13), a sweep's
own output taken as a capture (14).
"""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from cli_run import ROOT, SAMPLE, encspeed, encspeed_here
from encspeed_cli.estimators import METHODS

sys.path.insert(0, os.path.join(ROOT, "bench"))
from peak import run_peak  # noqa: E402 - the one VmHWM poll, shared with make bench

CAPTURE = os.path.join(SAMPLE, "capture_5V.mat")
#: Peak resident memory any refusal may take, MB.
REFUSAL_MB = 200


def run_measured(args, cwd):
    """``encspeed ARGS`` in ``cwd``: (exit code, stderr, peak resident MB from VmHWM)."""
    code, _, peak, err = run_peak([sys.executable, "-m", "encspeed_cli", *map(str, args)], cwd)
    return code, err, peak


def assert_refused(args, tmp_path):
    """Refused as promised: exit 2, one error line, no traceback, bounded memory, and the
    folder it ran in left as it was."""
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    before = sorted(os.listdir(work))
    code, err, peak = run_measured(args, work)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert "Traceback" not in err, err
    assert lines and lines[-1].startswith(("error: ", "Error: ")), err
    if lines[-1].startswith("error: "):
        assert len(lines) == 1, err
    assert peak < REFUSAL_MB, f"{peak:.0f} MB for {args}"
    assert sorted(os.listdir(work)) == before
    return lines[-1]


ESTIMATE = ["estimate", CAPTURE, "--pul", "160", "--dt", "1ms"]
BAD_OPTIONS = [
    [*ESTIMATE, "--dt", "1e400"],
    [*ESTIMATE, "--reference-dt", "1e400"],
    [*ESTIMATE, "--min-pulse", "1e400"],
    [*ESTIMATE, "--reference", "inf"],
    [*ESTIMATE, "--reference", "1e300"],
    [*ESTIMATE, "--pul", "100000000000"],
    [*ESTIMATE, "-k", "100000000000"],
    [*ESTIMATE, "--fs", "1e300"],
    [*ESTIMATE, "--ts", "1e-300"],
    [*ESTIMATE, "--threshold", "1e308"],
    [*ESTIMATE, "--hysteresis", "1e300"],
    ["bounds", "--pul", "160", "--dt", "1ms", "--fs", "inf"],
    ["bounds", "--pul", "160", "--dt", "1ms", "--fs", "nan"],
    ["bounds", "--pul", "160", "--target", "abc"],
    ["bounds", "--pul", "160", "--target", "200%"],
    ["bounds", "--pul", "160", "--dt", "1ms", "--speeds", "nan"],
    ["bounds", "--pul", "160", "--dt", "1ms", "--speeds", "1:1e9:0.001"],
    ["bounds", "--pul", "160", "--dt", "1ms", "-k", "100000000000000000000"],
    ["simulate", "-o", "x.mat", "--speed", "5", "--fs", "1e-3"],
    ["simulate", "-o", "x.mat", "--speed", "nan"],
    ["simulate", "-o", "x.mat", "--speed", "1e12"],
    ["simulate", "-o", "x.mat", "--voltage", "nan"],
    ["simulate", "-o", "folder", "--voltages", "1:1e12:1"],
    ["simulate", "-o", "x.mat", "--speed", "5", "--duration", "1e9s"],
    ["simulate", "-o", "x.mat", "--speed", "5", "--noise", "1e300"],
]


@pytest.mark.parametrize("args", BAD_OPTIONS, ids=lambda a: " ".join(a[-2:]))
def test_a_bad_number_is_refused_with_its_range(args, tmp_path):
    line = assert_refused(args, tmp_path)
    assert "must" in line or "not" in line or "would be" in line or "too fast" in line


def test_a_range_says_why(tmp_path):
    line = assert_refused([*ESTIMATE, "--pul", "100000000000"], tmp_path)
    assert line == ("error: --pul must be at least 1 and at most 10,000,000 pulses per "
                    "revolution (the finest encoders, interpolated, have a few million), "
                    "got 100000000000")


def test_a_huge_speed_range_of_bounds_stays_small(tmp_path):
    """--speeds 1e-7,5 once built every segment edge below 5 rev/s (2.3 GB): now at most
    2000 of each kind are made, and the table comes in well under the refusal budget."""
    code, err, peak = run_measured(["bounds", "--pul", "160", "--dt", "1ms", "--speeds",
                                    "1e-7,5"], tmp_path)
    assert code == 0, err
    assert peak < REFUSAL_MB


def test_a_regress_file_with_a_word_for_a_number(tmp_path):
    folder = tmp_path / "work"
    folder.mkdir()
    shutil.copy(CAPTURE, folder)
    (folder / "regress.toml").write_text('[[case]]\ncapture = "capture_5V.mat"\n'
                                         'pul = "abc"\ndt = "1ms"\n')
    line = assert_refused(["regress", "."], tmp_path)
    assert "pul = 'abc' is not a whole number" in line


@pytest.mark.parametrize("name,text", [("r.json", "[]"), ("r.json", '{"rows": [1, 2]}'),
                                       ("r.json", '{"rows": [{"capture": "x"}]}'),
                                       ("r.csv", "a,b\n1,2\n")])
def test_resume_on_a_rows_file_of_the_wrong_shape(name, text, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    (work / name).write_text(text)
    line = assert_refused(["sweep", CAPTURE, "--pul", "160", "--dt", "1ms", "--method", "mt",
                           "-o", name, "--resume"], tmp_path)
    assert "sweep output" in line
    assert (work / name).read_text() == text  # kept as it was


def test_two_outputs_on_one_file_and_an_output_on_its_input(tmp_path):
    line = assert_refused([*ESTIMATE, "-o", "x.csv", "--series", "x.csv"], tmp_path)
    assert "given for two outputs" in line
    work = tmp_path / "work"
    shutil.copy(CAPTURE, work / "c.mat")
    before = (work / "c.mat").read_bytes()
    line = assert_refused(["estimate", "c.mat", "--pul", "160", "--dt", "1ms", "--format",
                           "json", "-o", "c.mat", "--force"], tmp_path)
    assert "is the capture being read" in line
    assert (work / "c.mat").read_bytes() == before
    line = assert_refused(["sweep", ".", "--pul", "160", "--dt", "1ms", "-o", "c.mat",
                           "--force"], tmp_path)
    assert "is the capture being read" in line


def test_a_sweep_goes_past_every_broken_capture(tmp_path):
    """An object .npz, a file that is no zip and a truncated MAT-file beside good captures:
    each is a failure line, the good ones give rows, exit 1, no traceback."""
    folder = tmp_path / "data"
    folder.mkdir()
    shutil.copy(CAPTURE, folder / "capture_5V.mat")
    shutil.copy(os.path.join(SAMPLE, "capture_7V.h5"), folder)
    np.savez(folder / "obj_3V.npz", data=np.array([{"a": 1}], dtype=object), fs=1e5)
    (folder / "bad_4V.sr").write_bytes(b"garbage")
    (folder / "cut_6V.mat").write_bytes(open(CAPTURE, "rb").read()[:5000])
    result = encspeed("sweep", folder, "--pul", "160", "--dt", "1ms", "--method", "mt")
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    failed = [line for line in result.stderr.splitlines() if line.startswith("failed ")]
    assert len(failed) == 3, result.stderr
    assert "3 of 5 captures failed" in result.stderr
    assert " mt " in result.stdout


def test_a_sweep_never_reads_its_own_rows(tmp_path):
    folder = tmp_path / "data"
    folder.mkdir()
    shutil.copy(CAPTURE, folder / "capture_5V.mat")
    rows = folder / "rows.csv"
    first = encspeed("sweep", folder, "--pul", "160", "--dt", "1ms", "--method", "mt",
                     "-o", rows)
    again = encspeed("sweep", folder, "--pul", "160", "--dt", "1ms", "--method", "mt",
                     "-o", rows, "--resume")
    assert first.returncode == 0 and again.returncode == 0, again.stderr
    assert "failed" not in again.stderr and "1 captures resumed" in again.stderr


def test_voltage_is_a_trace_when_it_is_an_array(tmp_path):
    import scipy.io

    x = np.where((np.arange(100_000) // 50) % 2, 5.0, 0.0)
    csv = tmp_path / "tv.csv"
    np.savetxt(csv, np.column_stack([np.arange(x.size) / 1e5, x]), delimiter=",",
               header="time,voltage", comments="", fmt="%.6g")
    mat = tmp_path / "v.mat"
    scipy.io.savemat(mat, {"voltage": x, "fs": 1e5})
    scalar = tmp_path / "s.mat"
    scipy.io.savemat(scalar, {"data": x, "voltage": 12.0, "fs": 1e5})
    for path, channel in ((csv, "voltage"), (mat, "voltage"), (scalar, "data")):
        result = encspeed_here("estimate", path, "--pul", "10", "--dt", "10ms", "--method", "mt",
                               "--format", "json")
        assert result.returncode == 0, result.stderr
        assert f'"channel": "{channel}"' in result.stdout


def test_library_warnings_never_precede_the_error_line(tmp_path):
    """A header-only CSV (loadtxt's UserWarning) and a trace at +-1e300 (numpy's overflow
    RuntimeWarning): one error line each, no warning, no source listing."""
    work = tmp_path / "work"
    work.mkdir()
    (work / "hdr.csv").write_text("a,b\n")
    x = np.where((np.arange(100_000) // 50) % 2, 1e300, -1e300)
    np.save(work / "big.npy", x)
    for name in ("hdr.csv", "big.npy"):
        assert_refused(["estimate", name, "--pul", "10", "--dt", "10ms", "--fs", "1e5"],
                       tmp_path)


def test_a_killed_run_s_temporaries_are_removed_by_the_next(tmp_path):
    """A run killed with SIGKILL cannot remove its temporary files; the next run writing
    beside them removes those of dead runs, and never one of a live process."""
    from encspeed_cli.base.files import TEMP_PREFIX

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f"{TEMP_PREFIX}{dead}-abc.csv"
    live = tmp_path / f"{TEMP_PREFIX}{os.getpid()}-abc.csv"
    stale.write_text("half")
    live.write_text("in use")
    result = encspeed(*ESTIMATE, "--format", "json", "-o", tmp_path / "o.json")
    assert result.returncode == 0, result.stderr
    assert not stale.exists() and live.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, "o.json"])


def test_the_report_is_written_last(tmp_path):
    """So that a run killed between two renames never leaves a report without its series,
    position log or figure."""
    result = encspeed_here(*ESTIMATE, "--format", "json", "-o", tmp_path / "o.json", "--series",
                           tmp_path / "s.csv", "--plot", tmp_path / "f.png")
    assert result.returncode == 0, result.stderr
    wrote = [line.split()[1] for line in result.stderr.splitlines()
             if line.startswith("wrote ")]
    assert wrote[-1].endswith("o.json") and len(wrote) == 3, result.stderr


@pytest.mark.parametrize("given,hint", [("sample_data", "encspeed sweep sample_data"),
                                        ("sample_data/*.mat", "encspeed sweep")])
def test_a_folder_or_a_pattern_given_to_estimate_points_to_sweep(given, hint, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    shutil.copytree(SAMPLE, work / "sample_data")
    line = assert_refused(["estimate", given, "--pul", "160", "--dt", "1ms"], tmp_path)
    assert hint in line


def test_rates_take_si_prefixes():
    from encspeed_cli.errors import InputError
    from encspeed_cli.base.units import parse_rate

    assert [parse_rate(t) for t in ("100000", "100k", "100 kHz", "1.5MHz", "10MS/s",
                                    "1e5")] == [1e5, 1e5, 1e5, 1.5e6, 1e7, 1e5]
    for bad in ("10q", "inf", "0", "-5k", "1e400"):
        with pytest.raises(InputError):
            parse_rate(bad)
    result = encspeed_here(*ESTIMATE, "--fs", "100k", "--method", "mt", "--format", "json")
    assert result.returncode == 0 and '"fs_hz": 100000.0' in result.stdout


def test_the_lazy_names_are_in_dir():
    import encspeed_cli

    assert {"estimate", "Settings", "read_capture"} <= set(dir(encspeed_cli))


@pytest.mark.parametrize("ext", [".wav", ".tdms", ".mat"])
def test_a_truncated_capture_is_an_error_and_a_sweep_failure(ext, tmp_path):
    """A WAV or TDMS cut to half its length was read with a library warning: now it is
    refused, alone or in a sweep (where the whole captures still give rows); with
    --allow-truncated it is read as far as it goes, with one warning line, in a sweep
    whichever process reads it."""
    from encspeed_cli.sim import simulate as sim

    work = tmp_path / "work"
    work.mkdir()
    whole = tmp_path / f"whole_5V{ext}"
    sim.write(str(whole), sim.Model(profile="constant:5", duration_s=1.0, seed=1))
    blob = whole.read_bytes()
    (work / f"cut_6V{ext}").write_bytes(blob[:len(blob) // 2])
    line = assert_refused(["estimate", f"cut_6V{ext}", "--pul", "160", "--dt", "1ms"],
                          tmp_path)
    assert "truncated" in line
    shutil.copy(whole, work)
    result = encspeed("sweep", work, "--pul", "160", "--dt", "1ms", "--method", "mt")
    assert result.returncode == 1 and "truncated" in result.stderr, result.stderr
    assert "1 of 2 captures failed" in result.stderr
    allowed = encspeed_here("estimate", work / f"cut_6V{ext}", "--pul", "160", "--dt", "1ms",
                            "--allow-truncated", "--fs", "100k", "--format", "json")
    assert allowed.returncode == 0, allowed.stderr
    warned = [line for line in allowed.stderr.splitlines() if "--allow-truncated" in line]
    assert len(warned) == 1 and warned[0].startswith("warning: "), allowed.stderr
    import json

    duration = json.loads(allowed.stdout)["duration_s"]
    assert 0.3 < duration < 0.7  # about half of the 1 s capture
    for jobs in ("1", "2"):
        swept = encspeed("sweep", work, "--pul", "160", "--dt", "1ms", "--method", "mt",
                         "--allow-truncated", "--fs", "100k", "--jobs", jobs, "-o", "-")
        assert swept.returncode == 0, swept.stderr
        assert len(swept.stdout.splitlines()) == 3  # a header and a row per capture
        assert sum("--allow-truncated" in line for line in swept.stderr.splitlines()) == 1


def test_tables_hold_every_digit_at_80_columns():
    """Every table of estimate, sweep and bounds rendered at 80 columns: no cell is cut
    (rich's ellipsis); a table too wide for 80 turns into one block per row."""
    import io

    from rich.console import Console

    from encspeed_cli.analysis import pipeline as analysis
    from encspeed_cli.theory import bounds
    from encspeed_cli.batch import sweep as sw
    from encspeed_cli.report import console as con, tables

    result = analysis.estimate_capture(CAPTURE, analysis.Settings(pul=160, dt=1e-3))
    swept = sw.sweep(sw.collect([os.path.join(SAMPLE, "capture_5V.mat"),
                                 os.path.join(SAMPLE, "capture_7V.h5")]),
                     sw.plan(160, (1e-3, 1e-2), (1, 40)))
    from encspeed_cli.report import documents

    renderables = {"5.02976": tables.estimate_table(result),  # a mean the table shows
                   "sweep summary": tables.sweep_summary(swept.summary()),
                   "7.692 / 3.846": documents.bounds_text(  # sync-harmonic at 1 rev/s
                       bounds.bounds_over(160, 1e-3, "1:30:0.5", 1, list(METHODS), 1e5),
                       "terminal"),
                   "0.9901": documents.design_text(
                       bounds.design(160, "2:25", "1%", 1e5, None), "terminal")}
    for shown, renderable in renderables.items():
        buffer = io.StringIO()
        console = Console(file=buffer, width=80, color_system=None, force_terminal=False)
        console.print(con.narrow(renderable, console))
        text = buffer.getvalue()
        assert "…" not in text
        assert max(len(line) for line in text.splitlines()) <= 80
        assert shown in text
        if shown in ("5.02976", "7.692 / 3.846"):  # too wide for 80: split into tables
            assert sum(line.startswith("━") for line in text.splitlines()) == 2, text


def test_a_terminal_of_80_columns_gets_tables_that_fit(tmp_path):
    """Through the command line on a real terminal (a pty): the bounds table of every
    method is split into tables that fit, each with its speed column; nothing is cut."""
    import fcntl
    import pty
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, 80, 0, 0))
    run = subprocess.Popen([sys.executable, "-m", "encspeed_cli", "bounds", "--pul", "160",
                            "--dt", "1ms", "--speeds", "1:3:1"], stdout=slave, stderr=slave,
                           env={**os.environ, "COLUMNS": "80", "NO_COLOR": "1"})
    os.close(slave)
    out = b""
    while True:
        try:
            chunk = os.read(master, 1 << 16)
        except OSError:  # the terminal closed with the process
            break
        if not chunk:
            break
        out += chunk
    os.close(master)
    assert run.wait() == 0
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", out.decode().replace("\r\n", "\n"))  # styles
    assert "…" not in text and max(map(len, text.splitlines())) <= 80
    assert text.count(" rev/s ┃") == 2 and "7.692 / 3.846" in text and "— / 0.319" in text


def test_decimal_commas_are_read(tmp_path):
    """A CSV from a European locale: ';' between fields, ',' in the numbers. Read as the
    same capture written with points, time column and all."""
    from encspeed_cli.io import read_capture

    x = np.where((np.arange(20_000) // 50) % 2, 4.98, 0.012)
    lines = [f"{i / 1e5:.5f};{v:.3f}" for i, v in enumerate(x)]
    points = tmp_path / "points.csv"
    points.write_text("time;volts\n" + "\n".join(lines) + "\n")
    commas = tmp_path / "commas.csv"
    commas.write_text("time;volts\n" + "\n".join(l.replace(".", ",") for l in lines) + "\n")
    a, b = read_capture(str(points)), read_capture(str(commas))
    assert b.fs == a.fs == pytest.approx(1e5)
    assert np.array_equal(np.asarray(b.channels[0].raw), np.asarray(a.channels[0].raw))
    no_header = tmp_path / "bare.csv"
    no_header.write_text("\n".join(l.replace(".", ",") for l in lines) + "\n")
    assert read_capture(str(no_header), fs=1e5).channels[1].name == "ch1"


def _limited(size: int):
    """For ``preexec_fn``: files of this process may not grow past ``size`` bytes (``ulimit
    -f``): every write beyond fails as on a full disk."""
    import resource

    return lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (size, size))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork, rlimit")
@pytest.mark.parametrize("args,name", [
    (["simulate", "-o", "x.h5", "--speed", "5"], "x.h5"),
    (["simulate", "-o", "x.mat", "--mat-version", "7.3", "--speed", "5"], "x.mat"),
    (["simulate", "-o", "x.mat", "--speed", "5"], "x.mat"),
    ([*ESTIMATE, "--method", "all", "--series", "s.h5"], "s.h5"),
    (["sweep", SAMPLE, "--pul", "160", "--dt", "1ms,2ms", "-o", "rows.h5", "--jobs", "1"],
     "rows.h5"),
    (["simulate", "-o", "x.tdms", "--speed", "5"], "x.tdms"),
    (["simulate", "-o", "x.csv", "--speed", "5"], "x.csv"),
    (["simulate", "-o", "x.npz", "--speed", "5"], "x.npz"),
    ([*ESTIMATE, "--method", "all", "--series", "s.csv"], "s.csv"),
], ids=["simulate h5", "simulate v7.3", "simulate v5", "series h5", "sweep rows h5",
        "simulate tdms", "simulate csv", "simulate npz", "series csv"])
def test_an_output_on_a_full_disk_is_one_line(args, name, tmp_path):
    """HDF5 crashed the process on a failed write (exit 139 and pages of diagnostics): each
    output that does not fit is one error line naming it, and no temporary is left."""
    limit = 40_000 if args[0] != "sweep" else 3_000
    run = subprocess.run([sys.executable, "-m", "encspeed_cli", *map(str, args)],
                         cwd=tmp_path, capture_output=True, text=True,
                         preexec_fn=_limited(limit))
    lines = [line for line in run.stderr.splitlines() if line.strip()
             and not line.startswith("skipped ")]
    assert run.returncode == 2, run.stderr
    assert lines == [f"error: {name}: File too large"] or (
        args[0] == "sweep" and lines == [f"error: {name}.journal: File too large"]), run.stderr
    assert not [f for f in os.listdir(tmp_path) if f.startswith(".tmp-") or f == name]


def test_estimate_reads_a_csv_capture_from_standard_input(tmp_path):
    """``estimate -``: the same numbers as the file, the capture named ``-``; a binary file
    or nothing piped in is one line."""
    csv = os.path.join(SAMPLE, "capture_6V5.csv")
    args = ["estimate", "-", "--pul", "160", "--dt", "1ms", "--format", "json"]
    with open(csv, "rb") as f:
        piped = subprocess.run([sys.executable, "-m", "encspeed_cli", *args], stdin=f,
                               capture_output=True, text=True)
    named = encspeed_here("estimate", csv, *args[2:])
    assert piped.returncode == 0, piped.stderr
    assert piped.stdout == named.stdout.replace(f'"capture": "{csv}"', '"capture": "-"')
    for given, says in [(os.path.join(SAMPLE, "capture_5V.mat"), "only CSV"),
                        (os.devnull, "nothing on standard input")]:
        with open(given, "rb") as f:
            run = subprocess.run([sys.executable, "-m", "encspeed_cli", *args], stdin=f,
                                 capture_output=True, text=True)
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and says in run.stderr


def _tree(tmp_path):
    """a/capture_5V.mat, a/b/capture_12V.mat and a hidden a/b/.old/capture_24V.mat."""
    (tmp_path / "a" / "b" / ".old").mkdir(parents=True)
    for name, where in [("capture_5V.mat", "a"), ("capture_12V.mat", "a/b"),
                        ("capture_24V.mat", "a/b/.old")]:
        shutil.copy(os.path.join(SAMPLE, name), tmp_path / where / name)
    return tmp_path / "a"


def _captures(stdout: str) -> list[str]:
    return [line.split(",")[0] for line in stdout.splitlines()[1:]]


def test_sweep_searches_subfolders_and_quoted_patterns(tmp_path):
    top = _tree(tmp_path)
    sweep = ["--pul", "160", "--dt", "1ms", "--method", "mt", "--jobs", "1", "-o", "-"]
    flat = encspeed_here("sweep", top, *sweep, cwd=tmp_path)
    deep = encspeed_here("sweep", top, "--recursive", *sweep, cwd=tmp_path)
    pattern = encspeed_here("sweep", "a/**/*.mat", "-r", *sweep, cwd=tmp_path)
    assert _captures(flat.stdout) == [f"{top}/capture_5V.mat"], flat.stderr
    assert _captures(deep.stdout) == [f"{top}/capture_5V.mat", f"{top}/b/capture_12V.mat"]
    assert sorted(_captures(pattern.stdout)) == ["a/b/capture_12V.mat", "a/capture_5V.mat"]
    none = encspeed_here("sweep", "a/*.h5", *sweep, cwd=tmp_path)
    assert none.returncode == 2 and none.stderr == "error: a/*.h5: no file matches this pattern\n"
    below = encspeed_here("sweep", top / "b" / ".old" / "..", *sweep[:-2], cwd=tmp_path)
    assert below.returncode == 0  # a folder named with dots is still a folder


def test_sweep_writes_its_rows_to_standard_output(tmp_path):
    """``-o -`` is the rows file's CSV on stdout, ``--format json`` its JSON; the rows are
    those of ``-o rows.csv``/``rows.json``."""
    sweep = ["sweep", os.path.join(SAMPLE, "capture_5V.mat"), "--pul", "160", "--dt", "1ms",
             "--jobs", "1"]
    assert encspeed_here(*sweep, "-o", tmp_path / "rows.csv").returncode == 0
    assert encspeed_here(*sweep, "-o", tmp_path / "rows.json").returncode == 0
    csv = encspeed_here(*sweep, "-o", "-")
    js = encspeed_here(*sweep, "--format", "json")
    assert csv.returncode == 0 and csv.stdout == (tmp_path / "rows.csv").read_text()
    assert js.returncode == 0 and js.stdout == (tmp_path / "rows.json").read_text()
    refused = encspeed_here(*sweep, "-o", "-", "--resume")
    assert refused.returncode == 2 and "--resume needs a rows file" in refused.stderr


def test_two_formats_of_one_simulated_name_keep_their_truths(tmp_path):
    for ext, speed in [(".csv", "5"), (".h5", "6")]:
        run = encspeed_here("simulate", "-o", f"sim{ext}", "--speed", speed, "--duration", "1",
                            cwd=tmp_path)
        assert run.returncode == 0, run.stderr
    import json

    assert json.loads((tmp_path / "sim.truth.json").read_text())["capture"] == "sim.csv"
    assert json.loads((tmp_path / "sim.h5.truth.json").read_text())["capture"] == "sim.h5"
    again = encspeed_here("simulate", "-o", "sim.h5", "--speed", "7", "--duration", "1", "--force",
                          cwd=tmp_path)
    assert again.returncode == 0
    assert json.loads((tmp_path / "sim.h5.truth.json").read_text())["model"]["profile"] == \
        "constant:7.0"


def _tiny_files(folder):
    """Small files that declare gigabytes (the issue's class 3): each name -> the words its
    refusal must hold."""
    import struct
    import zlib

    import h5py

    with h5py.File(folder / "unwritten.h5", "w") as f:  # 20 x 128 MB declared, none stored
        f.attrs["fs"] = 1e5
        for i in range(20):
            f.create_dataset(f"d{i}", shape=(1 << 24,), dtype="f8")
    with h5py.File(folder / "claims.h5", "w") as f:  # 2^40 samples, one chunk written
        f.attrs["fs"] = 1e5
        f.create_dataset("d", shape=(1 << 40,), chunks=(1 << 16,), dtype="f8")[:10] = 1.0
    with h5py.File(folder / "matrix.h5", "w") as f:  # 2^31 x 2^31, one chunk written
        f.attrs["fs"] = 1e5
        f.create_dataset("m", shape=(1 << 31, 1 << 31), chunks=(64, 64), dtype="f8")[:64, :64] = 1
    with h5py.File(folder / "rows.h5", "w") as f:  # traces stored one per row
        f.attrs["fs"] = 1e5
        f.create_dataset("m", data=np.zeros((3, 20_000), dtype=np.int8))
    n = 1 << 26  # a v5 MAT-file whose one variable inflates to 512 MB of zeros
    body = b"".join([struct.pack("<II", 6, 8), struct.pack("<II", 6, 0),
                     struct.pack("<II", 5, 8), struct.pack("<ii", n, 1),
                     struct.pack("<HH4s", 1, 4, b"data"), struct.pack("<II", 9, n * 8)])
    z = zlib.compressobj(9)
    packed = z.compress(struct.pack("<II", 14, len(body) + n * 8) + body)
    zeros = bytes(1 << 24)
    packed += b"".join(z.compress(zeros) for _ in range(n * 8 // len(zeros))) + z.flush()
    fs = b"".join([struct.pack("<II", 6, 8), struct.pack("<II", 6, 0),
                   struct.pack("<II", 5, 8), struct.pack("<ii", 1, 1),
                   struct.pack("<HH4s", 1, 2, b"fs"), struct.pack("<II", 9, 8),
                   struct.pack("<d", 1e5)])
    (folder / "bomb.mat").write_bytes(b"MATLAB 5.0".ljust(124) + b"\x00\x01IM" +
                                      struct.pack("<II", 15, len(packed)) + packed +
                                      struct.pack("<II", 14, len(fs)) + fs)
    import zipfile

    with zipfile.ZipFile(folder / "bomb.sr", "w", zipfile.ZIP_DEFLATED) as z:  # 256 MB chunk
        z.writestr("metadata", "[device 1]\ncapturefile=logic-1\nunitsize=1\n"
                               "samplerate=1 MHz\nprobe1=A\n")
        with z.open("logic-1-1", "w") as member:
            for _ in range(16):
                member.write(bytes(16 << 20))
    with zipfile.ZipFile(folder / "bomb.npz", "w", zipfile.ZIP_DEFLATED) as z:  # 256 MB
        with z.open("data.npy", "w") as member:
            np.lib.format.write_array_header_1_0(member, {
                "descr": "<f8", "fortran_order": False, "shape": (1 << 25,)})
            for _ in range(16):
                member.write(bytes(16 << 20))
        with z.open("fs.npy", "w") as member:
            np.save(member, np.float64(1e5))
    (folder / "line.csv").write_text(",".join(["1.5"] * 400_000))  # 1.6 MB, one line
    (folder / "wide.csv").write_text("\n".join([",".join(["1"] * 5000)] * 20))
    return {"line.csv": "longer than", "wide.csv": "more channels",
            "bomb.sr": "constant", "bomb.npz": "constant", "unwritten.h5": "never written", "claims.h5": "1 of its 16777216 chunks",
            "matrix.h5": "chunks written", "rows.h5": "is it transposed",
            "bomb.mat": "constant"}


def _children_cpu() -> float:
    """CPU seconds of this process's children that ended and were waited for."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def test_tiny_files_that_declare_gigabytes_are_refused_in_bounded_memory(tmp_path):
    """Memory and time bounded by what the file holds: a dataset never written holds no
    samples, one with most chunks unwritten is cut short, a matrix of more columns than
    channels is refused, and a compression bomb is read lazily."""
    work = tmp_path / "work"
    work.mkdir()
    cases = _tiny_files(work)
    for name, says in cases.items():
        assert (work / name).stat().st_size < 2 << 20
        started = _children_cpu()  # CPU, not wall time: a busy machine slows a run, not this
        line = assert_refused(["estimate", name, "--pul", "160", "--dt", "1ms"], tmp_path)
        assert says in line and _children_cpu() - started < 30, line
    swept = encspeed("sweep", work, "--pul", "160", "--dt", "1ms", "--jobs", "1")
    assert swept.returncode == 1 and f"{len(cases)} of {len(cases)} captures failed" in \
        swept.stderr and "Traceback" not in swept.stderr, swept.stderr


def _damaged(blob: bytes, seed: int) -> bytes:
    """``blob`` with 8 bytes flipped past its first 64 (headers and data alike)."""
    rng = np.random.default_rng(seed)
    out = bytearray(blob)
    for at in rng.integers(min(64, len(out) - 1), len(out), 8):
        out[at] ^= 0xFF
    return bytes(out)


def test_every_reader_survives_damaged_files_in_a_subprocess(tmp_path):
    """Every registered format (the registry decides, so a new reader joins this), written
    by the simulator and then damaged: each run reads it (exit 0) or refuses it as promised,
    within the memory budget, and a sweep over all of them goes past every failure."""
    from encspeed_cli.sim import simulate as sim
    from encspeed_cli.io import FORMATS

    work = tmp_path / "work"
    work.mkdir()
    exts = [ext for f in FORMATS if f.writer for ext in f.extensions]
    assert len(exts) >= 8
    for ext in exts:
        whole = tmp_path / f"whole{ext}"
        sim.write(str(whole), sim.Model(profile="constant:5", duration_s=0.2, seed=2))
        for seed in range(3):
            (work / f"bad{seed}{ext}").write_bytes(_damaged(whole.read_bytes(), seed))
    for name in sorted(os.listdir(work)):
        code, err, peak = run_measured(["estimate", name, "--pul", "160", "--dt", "1ms",
                                        "--fs", "100k"], work)
        lines = [line for line in err.splitlines() if line.strip()]
        assert "Traceback" not in err and peak < REFUSAL_MB, (name, err, peak)
        assert code == 0 or (code == 2 and lines[-1].startswith("error: ") and
                             len([x for x in lines if not x.startswith("warning: ")]) == 1), \
            (name, err)
    swept = encspeed("sweep", work, "--pul", "160", "--dt", "1ms", "--fs", "100k",
                     "--jobs", "2")
    assert swept.returncode in (0, 1) and "Traceback" not in swept.stderr, swept.stderr


def test_a_long_capture_that_stops_is_scored_in_bounded_memory(tmp_path):
    """Ten minutes at 100 kS/s: a second of pulses, then the shaft at rest. Found moving
    after its pass, it is scored against its track again; that took 316 MB (every dt tick's
    estimates at once), now a chunk at a time as in the pass."""
    import h5py

    n, chunk = 600 * 100_000, 1 << 18
    with h5py.File(tmp_path / "stops.h5", "w") as f:
        f.attrs["fs"] = 1e5
        d = f.create_dataset("d", shape=(n,), dtype="i2", chunks=(chunk,), compression="gzip")
        pulses = ((np.arange(chunk) // 40) % 2 * 1000).astype(np.int16)
        for a in range(0, n, chunk):
            d[a:a + chunk] = pulses[:min(chunk, n - a)] if a < 100_000 else 0
    code, _, peak, err = run_peak([sys.executable, "-m", "encspeed_cli", "estimate",
                                   "stops.h5", "--pul", "160", "--dt", "1ms", "--format",
                                   "json"], tmp_path)
    assert code == 0 and "Traceback" not in err, err
    assert peak < REFUSAL_MB, f"{peak:.0f} MB"


def _sr(path, meta="", members=None, method=None, flag=None):
    """A small sigrok session: 2000 samples of a pulse train on probe A, with ``meta``
    lines added to its device section, ``members`` replacing its chunks, and the first
    chunk's compression ``method`` or flag bits patched in both zip headers."""
    import zipfile

    data = (np.arange(2000) // 20 % 2).astype(np.uint8).tobytes()
    members = {"logic-1-1": data} if members is None else members
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        z.writestr("metadata", "[device 1]\ncapturefile=logic-1\nsamplerate=1 MHz\n" +
                   ("unitsize=1\nprobe1=A\n" if "unitsize" not in meta else "probe1=A\n") +
                   meta)
        for name, blob in members.items():
            z.writestr(name, blob)
    if method is not None or flag is not None:
        blob = bytearray(path.read_bytes())
        for sig, at in ((b"PK\x03\x04", 6), (b"PK\x01\x02", 8)):
            i = blob.find(sig, blob.find(b"logic-1-1") - 60 if sig == b"PK\x03\x04" else 0)
            i = blob.find(sig, i)
            while i >= 0 and b"logic-1-1" not in blob[i:i + 80]:
                i = blob.find(sig, i + 4)
            if flag is not None:
                blob[i + at:i + at + 2] = (flag).to_bytes(2, "little")
            if method is not None:
                blob[i + at + 2:i + at + 4] = (method).to_bytes(2, "little")
        path.write_bytes(bytes(blob))


def _reader_cases(folder):
    """Files that once gave tracebacks from their readers (the issue's class 1): name ->
    the words of the one line that refuses each."""
    import struct
    import zipfile

    cases = {}

    def sr(name, says, **kw):
        _sr(folder / name, **kw)
        cases[name] = says
    sr("unitsize0.sr", "unitsize", meta="unitsize=0\n")
    sr("unitsize_abc.sr", "unitsize", meta="unitsize=abc\n")
    sr("odd_chunk.sr", "whole number", meta="unitsize=2\n", members={"logic-1-1": bytes(3)})
    sr("member_abc.sr", "not a logic chunk", members={
        "logic-1-1": bytes(100), "logic-1-abc": bytes(100)})
    sr("rate.sr", "not a rate", meta="samplerate=1.2.3 MHz\n")
    sr("method99.sr", "damaged", method=99)
    sr("encrypted.sr", "damaged", flag=1)
    sr("probe99.sr", "does not fit", meta="probe99=Z\n")
    with zipfile.ZipFile(folder / "object.npz", "w") as z:
        with z.open("data.npy", "w") as f:
            np.lib.format.write_array(f, np.array([{"a": 1}, None], dtype=object),
                                      allow_pickle=True)
    cases["object.npz"] = "pickle"
    with zipfile.ZipFile(folder / "notes.npz", "w") as z:
        z.writestr("notes.txt", "x")
    cases["notes.npz"] = "not a NumPy array"
    np.savez(folder / "crc.npz", data=np.arange(5000.0), fs=1e5)
    blob = bytearray((folder / "crc.npz").read_bytes())
    blob[200] ^= 0xFF  # inside the stored data of the first member
    (folder / "crc.npz").write_bytes(bytes(blob))
    cases["crc.npz"] = "NumPy"
    wav = b"RIFF" + struct.pack("<I", 36 + 2000) + b"WAVE" + b"fmt " + struct.pack(
        "<IHHIIHH", 16, 1, 1, 100000, 200000, 2, 16) + b"data" + struct.pack("<I", 2000)
    (folder / "header_only.wav").write_bytes(wav)
    cases["header_only.wav"] = "truncated"
    (folder / "fs_1e.csv").write_text("# fs = 1e\n" + "\n".join(["0", "5"] * 500))
    cases["fs_1e.csv"] = "no sample rate"
    np.save(folder / "huge_values.npy", np.where(np.arange(5000) // 20 % 2, 1e308, -1e308))
    cases["huge_values.npy"] = "beyond any trace"
    return cases


def test_damaged_reader_inputs_are_one_line(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    for name, says in _reader_cases(work).items():
        args = ["estimate", name, "--pul", "160", "--dt", "1ms"]
        line = assert_refused(args + (["--fs", "1e5"] if name.endswith(".npy") else []),
                              tmp_path)
        assert says in line, (name, line)
