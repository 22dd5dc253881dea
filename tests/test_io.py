"""Every reader: same capture, every format and layout, same edges; sample-rate sources."""

import numpy as np
import pytest

import captures
from encspeed_cli.capture import Channel
from encspeed_cli.errors import InputError
from encspeed_cli.io import FORMATS, extensions, read_capture, write_capture
from encspeed_cli.pulses import choose_channel, detect

X = captures.trace()
EXPECTED = detect(Channel("x", X)).edges


def edges_of(capture):
    return detect(choose_channel(capture)).edges


@pytest.mark.parametrize("kind", sorted(captures.FOREIGN))
def test_foreign_layouts_give_the_same_edges(tmp_path, kind):
    path = str(tmp_path / f"cap{captures.FOREIGN[kind]}")
    captures.write_foreign(path, kind, X)
    # a headerless CSV has nowhere to keep its rate: the user gives it
    cap = read_capture(path, fs=captures.FS if kind == "csv-semicolon-noheader" else None)
    assert cap.fs == pytest.approx(captures.FS)
    assert cap.n == X.size
    got = edges_of(cap)
    # float32, 5-decimal text and 12-bit codes move no edge of a 5 V train with 50 mV noise
    assert got.tolist() == EXPECTED.tolist()


@pytest.mark.parametrize("ext,extra", [(".mat", {}), (".mat", {"version": "7.3"}), (".csv", {}),
                                       (".h5", {}), (".hdf5", {})])
@pytest.mark.parametrize("dtype", ["float64", "float32", "int16"])
def test_writers_round_trip(tmp_path, ext, extra, dtype):
    scale = 20 / 4096
    data = np.round(X / scale).astype(np.int16) if dtype == "int16" else X.astype(dtype)
    scalars = {"fs": captures.FS, "voltage": 7.0}
    if dtype == "int16":
        scalars["scale"] = scale
    path = str(tmp_path / f"c{ext}")
    write_capture(path, {"data": data}, scalars, {"t": np.arange(3.0), "speed_rev_s": np.ones(3)},
                  **extra)
    cap = read_capture(path)
    assert [c.name for c in cap.channels] == ["data"]
    assert cap.fs == captures.FS and cap.metadata["voltage"] == 7.0
    if ext != ".csv":
        assert cap.channels[0].raw.dtype == data.dtype  # native dtype kept
        np.testing.assert_array_equal(cap.channels[0].raw, data)
        assert cap.metadata["truth"]["speed_rev_s"].tolist() == [1, 1, 1]
    assert edges_of(cap).tolist() == EXPECTED.tolist()


def test_mat_v73_is_column_major(tmp_path):
    path = str(tmp_path / "m.mat")
    write_capture(path, {"two": np.column_stack([X, 5 - X])}, {"fs": 1000.0}, version="7.3")
    cap = read_capture(path)
    assert [c.name for c in cap.channels] == ["two[0]", "two[1]"]
    np.testing.assert_array_equal(cap.channels[1].raw, 5 - X)


def test_rate_precedence_and_missing(tmp_path):
    path = str(tmp_path / "c.csv")
    np.savetxt(path, X[:1000], fmt="%.4f")
    with pytest.raises(InputError, match="fs=HZ"):
        read_capture(path)
    assert read_capture(path, fs=123.0).fs_source == "--fs"
    assert read_capture(path, ts=1e-3).fs == pytest.approx(1000.0)
    path2 = str(tmp_path / "c2.mat")
    captures.write_foreign(path2, "mat-time", X)
    cap = read_capture(path2)
    assert cap.fs == captures.FS and "time vector" in cap.fs_source
    assert read_capture(path2, fs=50.0).fs == 50.0  # the user wins over the file


def test_non_uniform_time_refused(tmp_path):
    t = np.cumsum(np.r_[0, np.full(999, 1e-4)])
    t[500:] += 5e-5
    path = str(tmp_path / "t.csv")
    np.savetxt(path, np.column_stack([t, X[:1000]]), delimiter=",", header="t,x", comments="")
    with pytest.raises(InputError, match="not uniform"):
        read_capture(path)


@pytest.mark.parametrize("content,match", [
    (b"", "empty"),
    (b"MATLAB 5.0 MAT-file garbage" + bytes(200), "not a readable MAT-file"),
])
def test_bad_mat(tmp_path, content, match):
    path = tmp_path / "bad.mat"
    path.write_bytes(content)
    with pytest.raises(InputError, match=match):
        read_capture(str(path))


def test_truncated_files(tmp_path):
    for ext in (".mat", ".h5"):
        good = str(tmp_path / f"g{ext}")
        write_capture(good, {"data": X}, {"fs": 1000.0})
        blob = open(good, "rb").read()
        bad = tmp_path / f"t{ext}"
        bad.write_bytes(blob[: len(blob) // 2])
        with pytest.raises(InputError, match="readable"):
            read_capture(str(bad))
    csv = tmp_path / "t.csv"
    csv.write_text("time,x\n0,1\n0.001,2\n0.002")
    with pytest.raises(InputError, match="truncated"):
        read_capture(str(csv))


def test_no_numeric_trace(tmp_path):
    import scipy.io

    path = str(tmp_path / "s.mat")
    scipy.io.savemat(path, {"name": "hello", "fs": 100.0})
    with pytest.raises(InputError, match="no numeric trace"):
        read_capture(path)


def test_unknown_extension_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="unknown capture extension"):
        read_capture(str(tmp_path / "x.bin"))
    with pytest.raises(InputError, match="no such file"):
        read_capture(str(tmp_path / "x.mat"))


def test_registry_lists_every_extension():
    assert extensions() == [".mat", ".csv", ".h5", ".hdf5", ".tdms", ".sr", ".wav", ".npy",
                            ".npz"]
    assert [f.name for f in FORMATS if not f.writer] == ["sigrok"]
