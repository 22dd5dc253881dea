"""Every fast path against its library: the same command with ENCSPEED_LIBRARY_PATHS=1 (every
fast path off) and without gives the same bytes (docs/performance.md, "Fast paths")."""

import os

import numpy as np
import pytest

from cli_run import SAMPLE, encspeed
from encspeed_cli.base.fastpaths import ENV, FAST_PATHS, library_path


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fast")
    for name in ("c.wav", "c.csv", "c.npz"):  # a 10 s CSV is 17 MB: parsed in blocks
        assert encspeed("simulate", "-o", d / name, "--voltage", 12, "--duration",
                        "10s").returncode == 0
    from encspeed_cli.io import read_capture

    c = read_capture(os.path.join(SAMPLE, "capture_5V.mat"))  # 9e6 float64 samples, 72 MB:
    volts = np.tile(np.asarray(c.channels[0].raw, np.float64) * c.channels[0].gain, 9)
    np.save(d / "float.npy",  # read lazily, so its levels take the fine histogram
            volts + np.random.default_rng(0).normal(0, 0.01, volts.size))
    return d


#: Each fast path and the commands that take it (a lazy trace for the histogram and the
#: .npy stream: one over the readers' eager size).
CASES = {
    "student-t": lambda d: [["estimate", os.path.join(SAMPLE, "capture_5V.mat")]],
    "histogram": lambda d: [["estimate", d / "float.npy", "--fs", 100000]],
    "wav": lambda d: [["estimate", d / "c.wav"]],
    "csv-blocks": lambda d: [["estimate", d / "c.csv"]],
    "pyarrow": lambda d: [["estimate", d / "c.csv"]],
    "mat5": lambda d: [["estimate", os.path.join(SAMPLE, "capture_5V.mat"), "--reference",
                        "truth"]],
    "npy": lambda d: [["estimate", d / "float.npy", "--fs", 100000],
                      ["estimate", d / "c.npz"]],
}


def test_every_fast_path_has_a_case():
    assert sorted(CASES) == sorted(FAST_PATHS)


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_fast_path_gives_its_library_s_output(name, files):
    for command in CASES[name](files):
        args = [*command, "--pul", 160, "--dt", "1ms", "--format", "json"]
        fast = encspeed(*args, env={k: v for k, v in os.environ.items() if k != ENV})
        for off in ("1", name):  # every fast path off, and this one alone
            library = encspeed(*args, env={**os.environ, ENV: off})
            assert fast.returncode == library.returncode == 0, library.stderr
            assert library.stdout == fast.stdout and library.stderr == fast.stderr


def test_the_switch_reads_one_or_names(monkeypatch):
    monkeypatch.setenv(ENV, "1")
    assert all(library_path(name) for name in FAST_PATHS)
    monkeypatch.setenv(ENV, "wav, histogram")
    assert library_path("wav") and library_path("histogram") and not library_path("pyarrow")
    monkeypatch.delenv(ENV)
    assert not any(library_path(name) for name in FAST_PATHS)
    with pytest.raises(KeyError):
        library_path("no-such-path")
