"""Every fast path against its library: the same command with ENCSPEED_LIBRARY_PATHS=1 (every
fast path off), with this path's name (it alone off) and without gives the same bytes
(docs/performance.md, "Fast paths"). Real subprocesses: the switch is read once a process."""

import os

import numpy as np
import pytest

from cli_run import SAMPLE, encspeed, encspeed_here
from encspeed_cli.base.fastpaths import ENV, FAST_PATHS, library_path

#: One worker makes the files and runs every command on them (make test: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("fastpaths")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fast")
    for name in ("c.wav", "c.csv", "c.npz"):  # a 10 s CSV is 17 MB: parsed in blocks
        assert encspeed_here("simulate", "-o", d / name, "--voltage", 12, "--duration",
                             "10s").returncode == 0
    from encspeed_cli.io import read_capture

    c = read_capture(os.path.join(SAMPLE, "capture_5V.mat"))  # 9e6 float64 samples, 72 MB:
    volts = np.tile(np.asarray(c.channels[0].raw, np.float64) * c.channels[0].gain, 9)
    np.save(d / "float.npy",  # read lazily, so its levels take the fine histogram
            volts + np.random.default_rng(0).normal(0, 0.01, volts.size))
    return d


FIVE = os.path.join(SAMPLE, "capture_5V.mat")
#: Each fast path and the commands that take it ("{d}": the folder of ``files``; a lazy
#: trace for the histogram and the .npy stream: one over the readers' eager size).
CASES = {
    "student-t": [("estimate", FIVE)],
    "histogram": [("estimate", "{d}/float.npy", "--fs", "100000")],
    "wav": [("estimate", "{d}/c.wav")],
    "csv-blocks": [("estimate", "{d}/c.csv")],
    "pyarrow": [("estimate", "{d}/c.csv")],
    "mat5": [("estimate", FIVE, "--reference", "truth")],
    "npy": [("estimate", "{d}/float.npy", "--fs", "100000"), ("estimate", "{d}/c.npz")],
}
#: Each command once, with the fast paths it takes: its output with every path on and every
#: path off is the same for all of them (each path's case ran both again).
COMMANDS = {}
for _name in sorted(CASES):
    for _command in CASES[_name]:
        COMMANDS.setdefault(_command, []).append(_name)


def test_every_fast_path_has_a_case():
    assert sorted(CASES) == sorted(FAST_PATHS)


@pytest.mark.parametrize("command", list(COMMANDS), ids=lambda c: " ".join(
    os.path.basename(w) for w in c[1:]))
def test_a_fast_path_gives_its_library_s_output(command, files):
    args = [w.format(d=files) for w in command] + ["--pul", 160, "--dt", "1ms", "--format",
                                                   "json"]
    fast = encspeed(*args, env={k: v for k, v in os.environ.items() if k != ENV})
    for off in ("1", *COMMANDS[command]):  # every fast path off, and each of these alone
        library = encspeed(*args, env={**os.environ, ENV: off})
        assert fast.returncode == library.returncode == 0, library.stderr
        assert library.stdout == fast.stdout and library.stderr == fast.stderr, off


def test_the_switch_reads_one_or_names(monkeypatch):
    monkeypatch.setenv(ENV, "1")
    assert all(library_path(name) for name in FAST_PATHS)
    monkeypatch.setenv(ENV, "wav, histogram")
    assert library_path("wav") and library_path("histogram") and not library_path("pyarrow")
    monkeypatch.delenv(ENV)
    assert not any(library_path(name) for name in FAST_PATHS)
    with pytest.raises(KeyError):
        library_path("no-such-path")
