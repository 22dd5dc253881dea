"""io/csvblocks.py and forked.py: a large CSV parsed in blocks on two processes gives the
values one ``loadtxt`` of the whole file gives, whatever its layout; what the blocks cannot
take (bad rows, comment-only blocks, a child that dies) goes the plain way, with the plain
way's message; and the forked child reports its value, its error or its death."""

import os
import signal

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from encspeed_cli.base import forked
from encspeed_cli.analysis.pipeline import Settings, estimate_capture
from encspeed_cli.errors import InputError
from encspeed_cli.io import csvblocks, csvfile, read_capture

pytestmark = pytest.mark.skipif(not csvblocks.usable(), reason="Linux only")


@pytest.fixture
def small_blocks(monkeypatch):
    """Every CSV over 1 kB is parsed in blocks of ~500 bytes."""
    monkeypatch.setattr(csvblocks, "PARALLEL_BYTES", 1000)
    monkeypatch.setattr(csvblocks, "BLOCK_BYTES", 500)


def plain(path, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(csvblocks, "PARALLEL_BYTES", 1 << 62)
        return read_capture(path, fs=1000.0)


def columns(capture):
    return {ch.name: np.asarray(ch.raw) for ch in capture.channels}


@settings(max_examples=40, deadline=None)
@given(rows=st.integers(300, 3000), width=st.integers(1, 4), seed=st.integers(0, 10**6),
       header=st.booleans(), crlf=st.booleans(), bom=st.booleans(),
       delimiter=st.sampled_from([",", ";", "\t", " "]), comments=st.integers(0, 5),
       blanks=st.integers(0, 5), last_newline=st.booleans())
def test_blocks_give_the_values_of_one_loadtxt(tmp_path_factory, rows, width, seed, header,
                                               crlf, bom, delimiter, comments, blanks,
                                               last_newline):
    rng = np.random.default_rng(seed)
    values = rng.normal(0, 10 ** rng.uniform(-3, 6), (rows, width))
    lines = [delimiter.join(f"{v:.{rng.integers(1, 17)}g}" for v in row) for row in values]
    for at in rng.integers(0, rows, comments):  # comment lines inside the data, and after
        lines.insert(int(at), f"# note {at}")
    for at in rng.integers(0, rows, blanks):
        lines.insert(int(at), "")
    head = ["# fs = 1000", delimiter.join(f"c{j}" for j in range(width))] if header else []
    end = "\r\n" if crlf else "\n"
    text = end.join(head + lines) + (end if last_newline else "")
    path = tmp_path_factory.mktemp("csv") / "c.csv"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + text.encode())
    with pytest.MonkeyPatch.context() as mp:
        want = columns(plain(str(path), mp))
        mp.setattr(csvblocks, "PARALLEL_BYTES", 1000)
        mp.setattr(csvblocks, "BLOCK_BYTES", 500)
        cap = read_capture(str(path), fs=1000.0)
    got = columns(cap)
    assert list(got) == list(want)
    assert all(np.array_equal(got[k], want[k]) for k in want)
    if path.stat().st_size >= 1000 and not comments and not blanks:
        assert type(cap.channels[0].raw).__name__ == "JoinedColumn"


def test_a_simulated_capture_estimates_the_same(tmp_path, monkeypatch, small_blocks):
    from encspeed_cli.sim import simulate as sim

    path = str(tmp_path / "sim.csv")
    sim.write(path, sim.Model(profile="constant:9", duration_s=1.0, seed=2))
    settings = Settings(pul=160, dt=1e-3)
    with monkeypatch.context() as m:
        m.setattr(csvblocks, "PARALLEL_BYTES", 1 << 62)
        one = estimate_capture(path, settings)
    calls = []
    monkeypatch.setattr(csvblocks, "_in_order", lambda *a: calls.append(1) or
                        _in_order(*a))
    two = estimate_capture(path, settings)
    assert calls and two.rows == one.rows


_in_order = csvblocks._in_order


def test_what_the_blocks_cannot_take_goes_the_plain_way(tmp_path, monkeypatch, small_blocks):
    good = "\n".join(f"{i * 1e-3:.3f},{i % 7}" for i in range(2000)) + "\n"
    bad = tmp_path / "bad.csv"
    bad.write_text(good.replace("1.500,2", "1.500,x"))
    with pytest.raises(InputError) as blocks:
        read_capture(str(bad), fs=1000.0)
    with pytest.raises(InputError) as whole:
        plain(str(bad), monkeypatch)
    assert str(blocks.value) == str(whole.value) and "not all numeric" in str(whole.value)
    ragged = tmp_path / "ragged.csv"
    ragged.write_text(good.replace("1.500,2\n", "1.500,2,3\n"))
    with pytest.raises(InputError, match="same number of columns"):
        read_capture(str(ragged), fs=1000.0)
    quiet = tmp_path / "quiet.csv"  # a block of only comments: no "no data" warning
    lines = good.splitlines()
    quiet.write_text("\n".join(lines[:900] + ["# pause"] * 400 + lines[900:]) + "\n")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cap = read_capture(str(quiet), fs=1000.0)
    assert np.array_equal(columns(cap)["ch1"], columns(plain(str(quiet), monkeypatch))["ch1"])


def test_a_child_that_dies_leaves_the_parse_to_this_process(tmp_path, monkeypatch,
                                                            small_blocks):
    path = tmp_path / "c.csv"
    path.write_text("\n".join(f"{i},{i % 5}" for i in range(3000)) + "\n")
    real = csvblocks._parse_claimed
    parent = os.getpid()

    def dying(*args):
        if os.getpid() != parent:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(*args)

    monkeypatch.setattr(csvblocks, "_parse_claimed", dying)
    assert csvblocks.parse(str(path), ",", 0, 2) is None
    cap = read_capture(str(path), fs=10.0)  # the plain way
    assert np.array_equal(columns(cap)["ch1"], np.arange(3000) % 5)


def test_forked_work_returns_its_value_or_its_failure():
    assert forked.Forked(lambda a, b: {"sum": a + b}, 2, 3).wait() == {"sum": 5}
    with pytest.raises(forked.ChildFailed) as failed:
        forked.Forked(lambda: open("/nonexistent/x")).wait()
    assert failed.value.errno == 2 and "nonexistent" in failed.value.text
    with pytest.raises(forked.ChildFailed) as died:
        forked.Forked(lambda: os._exit(3)).wait()
    assert died.value.status != 0 and died.value.text == ""
    import time

    slow = forked.Forked(time.sleep, 30)
    pid, started = slow.pid, time.monotonic()
    slow.cancel()
    assert time.monotonic() - started < 5
    with pytest.raises(ChildProcessError):  # killed and reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)


def test_what_the_plain_parse_refuses_or_needs_goes_the_plain_way(tmp_path, monkeypatch,
                                                                 small_blocks):
    """A header that is not UTF-8 and a BOM inside the file are refused as the plain parse
    refuses them; with no room for temporary files the plain parse (which needs none) reads
    the file."""
    rows = "".join(f"{i},{i % 5}\n" for i in range(2000)).encode()
    latin = tmp_path / "latin.csv"
    latin.write_bytes(b"time,Temp (\xb0C)\n" + rows)
    bom = tmp_path / "bom.csv"
    bom.write_bytes(rows[:4000] + b"\xef\xbb\xbf" + rows[4000:])
    for path in (latin, bom):
        with pytest.raises(InputError) as blocks:
            read_capture(str(path), fs=10.0)
        with pytest.raises(InputError) as whole:
            plain(str(path), monkeypatch)
        assert str(blocks.value) == str(whole.value)
    good = tmp_path / "good.csv"
    good.write_bytes(rows)

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(csvblocks.FileColumn, "append", full)
    cap = read_capture(str(good), fs=10.0)
    assert np.array_equal(columns(cap)["ch1"], np.arange(2000) % 5)


# Blocks of lines from the bytes pyarrow may take, and a few it may not.
_FIELD = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-10**20, 10**20).map(str),
    st.text(alphabet="0123456789+-.eE", min_size=1, max_size=8),
    st.sampled_from(["-0", "+0", ".5", "5.", "1e5", "1E-5", "00012", " 7", "7 ", "1 2", "",
                     "\t3", "1e400", "4.9e-324", "0.1000000000000000055511151231257827"]))


@settings(max_examples=300, deadline=None)
@given(rows=st.lists(st.lists(_FIELD, min_size=1, max_size=4), min_size=1, max_size=12),
       delimiter=st.sampled_from([",", ";", "\t", "|"]), ending=st.sampled_from(["\n", "\r\n"]),
       blank=st.booleans())
def test_a_block_pyarrow_takes_has_loadtxt_s_values(rows, delimiter, ending, blank):
    """Whatever pyarrow parses, loadtxt parses too, to the same float64 bits; anything else
    is left to loadtxt (None)."""
    import io
    import warnings

    if csvblocks._arrow() is None:
        pytest.skip("pyarrow is not installed")
    lines = [delimiter.join(r) for r in rows]
    if blank:
        lines.insert(len(lines) // 2, "")
    data = (ending.join(lines) + ending).encode()
    width = len(rows[0])
    got = csvblocks._by_arrow(data, delimiter, width)
    if got is None:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        want = np.loadtxt(io.StringIO(data.decode()), delimiter=delimiter, comments="#",
                          ndmin=2, dtype=np.float64)
    assert got.shape == want.shape and got.tobytes() == want.tobytes()


def test_pyarrow_parses_the_blocks_of_a_capture_and_without_it_the_values_are_the_same(
        tmp_path, monkeypatch, small_blocks):
    """A simulated capture's CSV: its blocks go through pyarrow (counted) in the parser
    processes, and with pyarrow missing every block is loadtxt's, with the same values."""
    from encspeed_cli.sim import simulate as sim

    if csvblocks._arrow() is None:
        pytest.skip("pyarrow is not installed")
    path = str(tmp_path / "c.csv")
    sim.write(path, sim.Model(profile="constant:7", duration_s=0.5, seed=2))
    noted = tmp_path / "taken"
    real = csvblocks._by_arrow

    def counted(*args):  # in the parser processes: noted in a file
        rows = real(*args)
        with open(noted, "a") as f:
            f.write("arrow\n" if rows is not None else "loadtxt\n")
        return rows

    monkeypatch.setattr(csvblocks, "_by_arrow", counted)
    fast = columns(read_capture(path))
    taken = noted.read_text().split()
    assert len(taken) > 2 and set(taken) == {"arrow"}
    monkeypatch.setattr(csvblocks, "_arrow", lambda: None)
    slow = columns(read_capture(path))
    assert fast.keys() == slow.keys()
    for name in fast:
        assert fast[name].tobytes() == slow[name].tobytes()


def test_pyarrow_takes_plain_numbers_and_leaves_the_rest_without_importing_pandas(tmp_path):
    """In a fresh process: a block of plain numbers is pyarrow's, one with a comment, a
    nan, a quote or a leading space is left to loadtxt, and pandas (which pyarrow's
    to_numpy imports, 0.25 s) stays out; a CSV read in blocks leaves pyarrow out of the
    reading process (its parsers import it)."""
    import subprocess
    import sys

    code = """
import sys
from encspeed_cli.io import csvblocks as cb
if cb._arrow() is None:
    print("skip"); sys.exit()
ok = cb._by_arrow(b"0.5,1\\n-0,2e-3\\r\\n+7,.25\\n", ",", 2)
assert ok is not None and ok.tolist() == [[0.5, 1.0], [-0.0, 0.002], [7.0, 0.25]], ok
assert str(ok[1, 0]) == "-0.0"
for bad in (b"1,2\\n# c\\n", b"1,nan\\n", b'"1",2\\n', b" 1,2\\n", b"1,2\\n3\\n",
            b"1,2\\r3,4\\n", b"1,,\\n"):
    assert cb._by_arrow(bad, ",", 2) is None, bad
print("pandas" in sys.modules)
"""
    parent = """
import sys
from encspeed_cli.io import csvblocks, read_capture
csvblocks.PARALLEL_BYTES, csvblocks.BLOCK_BYTES = 1000, 500
with open(sys.argv[1], "w") as f:
    f.write("".join(f"{i},{i % 7}.25\\n" for i in range(3000)))
assert read_capture(sys.argv[1], fs=10.0).n == 3000
print("pyarrow" in sys.modules)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    if done.stdout.strip() == "skip":
        pytest.skip("pyarrow is not installed")
    assert done.stdout.strip() == "False"
    here = subprocess.run([sys.executable, "-c", parent, str(tmp_path / "c.csv")],
                          capture_output=True, text=True)
    assert here.returncode == 0, here.stderr
    assert here.stdout.strip() == "False"  # the parsers import pyarrow, never this process


@pytest.mark.parametrize("kind", ["uniform", "jitter", "edge jitter", "backwards", "repeated",
                                  "nan"])
def test_a_time_column_checked_from_the_blocks_steps_is_checked_as_in_one_pass(
        tmp_path, monkeypatch, small_blocks, kind):
    """Each parser process hands over every block's first and last time and its smallest and
    largest step: the rate, or the refusal and its numbers, are those of the one pass over
    the column, for a uniform time vector, one with a step 5 % long inside a block and one
    between two blocks, one that steps back and one with a repeated time (a step that is
    not positive leaves the blocks' steps undecided: the pass decides), and one with a NaN
    (its blocks have no steps)."""
    from encspeed_cli.io import common

    n = 3000
    path = tmp_path / "c.csv"

    def write(t):  # fixed-width lines: the blocks are cut at the same rows whatever t holds
        x = np.where((np.arange(n) // 7) % 2 == 0, 5.0, 0.0)
        with open(path, "w") as f:
            f.write("time,enc\n")
            np.savetxt(f, np.column_stack([t, x]), delimiter=",", fmt="%.6f")

    t = np.arange(n) / 1000.0
    write(t)
    with open(path, "rb") as f:
        f.readline()
        start, size = f.tell(), os.path.getsize(path)
        cut = csvblocks._cuts(f, start, size, csvblocks.BLOCK_BYTES)[1]
    edge = (cut - start) // len(f"{0:.6f},{0:.6f}\n")  # the first row of the second block
    if kind == "jitter":
        t[edge + 7:] += 0.05e-3
    elif kind == "edge jitter":
        t[edge:] += 0.05e-3
    elif kind == "backwards":
        t[2200:] -= 2e-3
    elif kind == "repeated":
        t[1501:] -= 1e-3
    elif kind == "nan":
        t[900] = np.nan
    write(t)

    def outcome(read):
        try:
            return read()
        except InputError as exc:
            return str(exc)

    blocks = outcome(lambda: read_capture(str(path)).fs)
    column = np.loadtxt(path, delimiter=",", skiprows=1)[:, 0]
    assert blocks == outcome(lambda: common.rate_from_time(str(path), "time", column))
    used = []
    real = common._step_range
    monkeypatch.setattr(common, "_step_range",
                        lambda v: used.append(getattr(v, "steps", None)) or real(v))
    outcome(lambda: read_capture(str(path)))
    if kind in ("uniform", "jitter", "edge jitter", "nan"):  # a step back or a repeat: the pass
        assert (used[0] is not None) == (kind != "nan")
    if kind == "uniform":
        assert blocks == 1000.0
    else:
        assert "not uniform" in blocks or "does not increase" in blocks
