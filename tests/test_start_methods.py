"""Sweeps under each of multiprocessing's start methods (fork, forkserver, spawn): the same
rows, Ctrl-C and --resume, no worker left alive after the sweep is killed, the Dask path.
Nothing may rest on a worker inheriting the sweep's imports or memory."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from cli_run import START_METHODS, command, default_sigint, encspeed, encspeed_here

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="forkserver and /proc: Linux")


@pytest.fixture(scope="module")
def captures(tmp_path_factory):
    folder = tmp_path_factory.mktemp("start") / "caps"
    assert encspeed_here("simulate", "-o", folder, "--voltages", "3:24:3", "--duration",
                         "2s").returncode == 0  # 8 captures
    (folder / "broken.mat").write_bytes(b"MATLAB 5.0 MAT-file, not one")
    return folder


ARGS = ("--pul", 160, "--dt", "1ms,5ms", "-k", "1,40", "--method", "mt,sync-harmonic,period")


@pytest.fixture(scope="module")
def in_process(captures, tmp_path_factory):
    """The rows of the sweep run in this process (--jobs 1), and its stderr."""
    out = tmp_path_factory.mktemp("one") / "rows.csv"
    r = encspeed_here("sweep", captures, *ARGS, "--jobs", 1, "-o", out)
    assert r.returncode == 1 and "broken.mat" in r.stderr, r.stderr  # one capture failed
    return out.read_bytes(), _failed(r.stderr)


def _failed(stderr: str) -> list:
    return [line for line in stderr.splitlines() if line.startswith("failed")]


@pytest.mark.parametrize("method", START_METHODS)
def test_the_rows_are_the_same_under_every_start_method(method, captures, in_process,
                                                         tmp_path):
    for fmt in (".csv", ".h5"):
        out = tmp_path / f"rows{fmt}"
        r = encspeed("sweep", captures, *ARGS, "--jobs", 2, "-o", out, start_method=method)
        assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
        assert _failed(r.stderr) == in_process[1]
        if fmt == ".csv":
            assert out.read_bytes() == in_process[0]
        else:
            from encspeed_cli.report.rows import read_rows

            assert len(read_rows(str(out))) == in_process[0].count(b"\n") - 1


def _interrupted(captures, out, method: str, preexec) -> tuple[int, str]:
    """The sweep of ``captures`` into ``out`` under ``method`` (``preexec`` run in its process
    first), sent SIGINT to its process group once its first capture's rows are written: its
    status and stderr."""
    proc = subprocess.Popen(command("sweep", captures, *ARGS, "--jobs", 2, "-o", out,
                                    start_method=method),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=preexec)
    deadline = time.time() + 60
    while time.time() < deadline and (not out.exists() or out.read_bytes().count(b"\n") < 9):
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err.decode()


@pytest.mark.parametrize("method", START_METHODS)
def test_ctrl_c_then_resume_under_every_start_method(method, captures, in_process, tmp_path):
    """SIGINT to the process group halfway: status 130, one ``interrupted:`` line, and
    --resume ends with the rows of one clean run."""
    out = tmp_path / "rows.csv"
    status, err = _interrupted(captures, out, method, default_sigint)
    assert status == 130 and "Traceback" not in err, err
    said = re.fullmatch(r"interrupted: (\d+) of 9 captures are recorded in \S+; the same "
                        r"sweep with --resume does the other (\d+).*", err.strip())
    assert said and int(said.group(1)) + int(said.group(2)) == 9, err
    kept = int(said.group(1))
    r = encspeed("sweep", captures, *ARGS, "--jobs", 2, "-o", out, "--resume",
                 start_method=method)
    assert r.returncode == 1, r.stderr
    resumed = re.search(r"(\d+) captures resumed", r.stderr)
    # The count said is taken when the interrupt lands, and may miss by one the capture it
    # caught between its record on disk and the count (the resume keeps what is on disk).
    assert abs((int(resumed.group(1)) if resumed else 0) - kept) <= 1, (err, r.stderr)
    assert out.read_bytes() == in_process[0]


def _descendants(pid: int) -> set:
    """Every live process under ``pid`` (its children, theirs...), from /proc."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                parents.setdefault(int(fields[1]), []).append(int(entry))
    out, todo = set(), [pid]
    while todo:
        for child in parents.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def _alive(pids) -> set:
    out = set()
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] != "Z":
                    out.add(pid)
        except OSError:
            pass
    return out


@pytest.mark.parametrize("method", START_METHODS)
def test_a_killed_sweep_leaves_no_process_under_every_start_method(method, tmp_path):
    """SIGKILL of the sweep (it cleans up nothing): every process it started, its workers
    and under forkserver the server itself, ends within seconds."""
    from encspeed_cli.sim import simulate as sim

    for i in range(4):
        sim.write(str(tmp_path / f"c{i}_{5 + i}V.npy"),
                  sim.Model(profile=f"constant:{8 + i}", duration_s=30.0, seed=i))
    proc = subprocess.Popen(command("sweep", tmp_path, "--fs", "100000", "--pul", "160",
                                    "--dt", "1ms,2ms,5ms,10ms", "-k", "1,2,4,8", "--jobs", "2",
                                    start_method=method),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline, started = time.time() + 60, set()
    while time.time() < deadline and proc.poll() is None and len(started) < 2:
        started = _workers(proc.pid)
        time.sleep(0.05)
    assert len(started) >= 2, "the sweep never started its workers"
    everything = _descendants(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and _alive(everything):
        time.sleep(0.05)
    assert not _alive(everything)


def _workers(sweep: int) -> set:
    """The sweep's pool workers: every process under it but the resource tracker and, under
    forkserver, the server (a child of the sweep; the workers are the server's)."""
    def cmdline(pid):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                return f.read().decode(errors="replace")
        except OSError:
            return ""
    children = _descendants(sweep)
    server = {p for p in children if "forkserver" in cmdline(p) and p in _direct(sweep)}
    return {p for p in children - server if "resource_tracker" not in cmdline(p)}


def _direct(pid: int) -> set:
    out = set()
    for p in _descendants(pid):
        try:
            with open(f"/proc/{p}/stat") as f:
                if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                    out.add(p)
        except OSError:
            pass
    return out


@pytest.mark.parametrize("method", START_METHODS)
def test_a_local_dask_cluster_under_every_start_method(method, captures, in_process,
                                                       tmp_path):
    pytest.importorskip("distributed")
    out = tmp_path / "rows.csv"
    r = encspeed("sweep", captures, *ARGS, "--scheduler", "local:2", "-o", out,
                 start_method=method)
    assert r.returncode == 1 and _failed(r.stderr) == in_process[1], r.stderr
    assert out.read_bytes() == in_process[0]


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize("method", START_METHODS)
def test_a_sweep_started_ignoring_ctrl_c_goes_on_whole(method, captures, in_process, tmp_path):
    """Started with SIGINT ignored (a background job of a script): a Ctrl-C to its process
    group leaves its workers alone too, and the sweep ends with every row."""
    out = tmp_path / "rows.csv"
    status, err = _interrupted(captures, out, method, _ignore_sigint)
    assert status == 1 and _failed(err) == in_process[1], err
    assert out.read_bytes() == in_process[0]
