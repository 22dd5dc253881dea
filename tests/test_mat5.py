"""The standard-library v5 MAT reader against scipy.io's, and against damaged files.

Files come from scipy.io.savemat (compressed or not, rows or columns) and from a small
writer here that writes what MATLAB writes and scipy does not: big-endian files, doubles
stored as uint8, names in small data elements.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
import scipy.io
from hypothesis import HealthCheck, given, settings, strategies as st

from encspeed_cli.errors import InputError
from encspeed_cli.io import mat5
from encspeed_cli.io.matfile import read_mat


def _same_as_scipy(path):
    """Every variable scipy reads as a numeric array or a 1 x 1 struct, read alike."""
    ref = scipy.io.loadmat(path, squeeze_me=False, mat_dtype=False)
    mine = {v.name: v.value for v in mat5.read_variables(path)}
    checked = 0
    for name, want in ref.items():
        if name.startswith("__"):
            continue
        got = mine[name]
        if isinstance(want, np.ndarray) and want.dtype.names:
            fields = {f: np.asarray(want[f][0, 0]) for f in want.dtype.names} \
                if want.size == 1 else {}
            fields = {f: v for f, v in fields.items() if v.dtype.kind in "biuf"}
            assert set(got) == set(fields)
            for f, v in fields.items():
                assert got[f].dtype == v.dtype and np.array_equal(got[f], v)
            checked += 1
        elif isinstance(want, np.ndarray) and want.dtype.kind in "biuf":
            if isinstance(got, mat5.LazyMatrix):
                vector = 1 in want.shape
                want = want.reshape(-1, 1, order="F") if vector else want
                got = np.column_stack([_in_pieces(c) for c in got.columns])
            elif got is None and want.ndim > 2:
                continue  # a lazy N-D array is not a trace
            assert got.dtype == want.dtype and got.shape == want.shape, name
            assert np.array_equal(got, want), name
            checked += 1
        else:
            assert got is None, name  # char, cell, complex: skipped
    return checked


def _in_pieces(column):
    """A lazy column read forwards in uneven pieces, then once more from an earlier sample
    (a second pass starts the stream again)."""
    n, parts, a = column.n, [], 0
    for size in (1, 7, 1000, 3, 1 << 20):
        parts.append(column[a:a + size])
        a += size
    whole = np.concatenate(parts)[:n]
    assert np.array_equal(column[n // 3:n // 3 + 5], whole[n // 3:n // 3 + 5])
    return whole


_NUMERIC = st.sampled_from(["f8", "f4", "i1", "u1", "i2", "u2", "i4", "u4", "i8", "u8"])


@st.composite
def _contents(draw):
    out = {}
    for i in range(draw(st.integers(1, 4))):
        dtype = np.dtype(draw(_NUMERIC))
        shape = draw(st.sampled_from([(1,), (2,), (5,), (300,), (40, 3), (1, 9), (2, 3, 2)]))
        values = draw(st.lists(st.integers(0, 100), min_size=1, max_size=1))[0]
        out[f"v{i}"] = (np.arange(int(np.prod(shape))) * values % 127).astype(dtype).reshape(shape)
    if draw(st.booleans()):
        out["fs"] = draw(st.floats(1, 1e9))
    if draw(st.booleans()):
        out["truth"] = {"speed": np.arange(4.0), "note": "text"}
    if draw(st.booleans()):
        out["label"] = "a char array"
    if draw(st.booleans()):
        out["flags"] = np.array([True, False, True])
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(content=_contents(), compress=st.booleans(), oned=st.sampled_from(["row", "column"]),
       lazy=st.booleans())
def test_reads_what_scipy_reads(tmp_path, monkeypatch, content, compress, oned, lazy):
    path = tmp_path / "x.mat"
    scipy.io.savemat(path, content, do_compression=compress, oned_as=oned)
    monkeypatch.setattr(mat5, "EAGER_LIMIT", 4 if lazy else 1 << 24)
    assert _same_as_scipy(str(path)) >= 1


def test_the_bundled_captures_read_as_scipy_reads_them():
    import glob

    paths = [p for p in glob.glob("sample_data/*.mat") if "v73" not in p]
    assert len(paths) >= 5
    for path in paths:
        assert _same_as_scipy(path) == 5  # data, fs, scale, voltage and the truth struct


# --- a file as MATLAB writes it ---------------------------------------------------------

def _element(order, kind, data: bytes) -> bytes:
    if len(data) <= 4 and kind != 14:  # a small data element
        return struct.pack(order + "HH" if order == "<" else ">HH",
                           *((kind, len(data)) if order == "<" else (len(data), kind))
                           ) + data.ljust(4, b"\0")
    return struct.pack(order + "II", kind, len(data)) + data + b"\0" * (-len(data) % 8)


def _matrix(order, name, cls, dims, kind, data: bytes) -> bytes:
    body = (_element(order, 6, struct.pack(order + "II", cls, 0)) +
            _element(order, 5, struct.pack(order + f"{len(dims)}i", *dims)) +
            _element(order, 1, name.encode()) + _element(order, kind, data))
    return struct.pack(order + "II", 14, len(body)) + body


def _matlab_file(path, order, variables, compress=True):
    mark = b"IM" if order == "<" else b"MI"
    out = b"MATLAB 5.0 MAT-file, written by the test".ljust(116) + b"\0" * 8 + (
        b"\x00\x01" if order == "<" else b"\x01\x00") + mark
    for v in variables:
        if compress:
            packed = zlib.compress(v)
            out += struct.pack(order + "II", 15, len(packed)) + packed
        else:
            out += v
    path.write_bytes(out)


@pytest.mark.parametrize("order", ["<", ">"])
@pytest.mark.parametrize("compress", [True, False])
def test_matlab_style_files(tmp_path, order, compress):
    trace = (np.arange(2000) // 7 % 2 * 5).astype(np.uint8)  # doubles kept as uint8
    wide = np.arange(12, dtype=np.int16).reshape(4, 3)
    variables = [
        _matrix(order, "data", 6, (2000, 1), 2, trace.tobytes()),
        _matrix(order, "fs", 6, (1, 1), 9, struct.pack(order + "d", 1e5)),
        _matrix(order, "M", 10, (4, 3), 3, wide.astype(wide.dtype.newbyteorder(order))
                .tobytes(order="F")),
    ]
    path = tmp_path / "matlab.mat"
    _matlab_file(path, order, variables, compress)
    assert _same_as_scipy(str(path)) == 3
    capture = read_mat(str(path))
    assert capture.fs == 1e5
    assert np.array_equal(np.asarray(capture.channels[0].raw), trace)


# --- damaged and hostile files ----------------------------------------------------------

@pytest.fixture(scope="module")
def small_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("mat5")
    x = np.round(2.5 + 2.5 * np.sign(np.sin(np.arange(3000) / 20.0))).astype(np.int16)
    out = {}
    for compress in (True, False):
        path = d / f"c{compress}.mat"
        scipy.io.savemat(path, {"data": x, "fs": 1e4, "truth": {"s": np.ones(3)}},
                         do_compression=compress)
        out[compress] = path.read_bytes()
    return d, out


@pytest.mark.parametrize("compress", [True, False])
def test_every_cut_is_refused_or_read_never_a_crash(small_files, compress, monkeypatch):
    d, files = small_files
    whole = files[compress]
    for lazy in (False, True):
        monkeypatch.setattr(mat5, "EAGER_LIMIT", 100 if lazy else 1 << 24)
        for cut in range(0, len(whole), max(1, len(whole) // 300)):
            path = d / "cut.mat"
            path.write_bytes(whole[:cut])
            try:
                capture = read_mat(str(path))
                for c in capture.channels:  # a lazy column finds the cut when read
                    np.asarray(c.raw)
            except InputError as exc:
                assert "MAT-file" in str(exc) or "trace" in str(exc)


@pytest.mark.parametrize("compress", [True, False])
def test_flipped_bytes_are_refused_or_read_never_a_crash(small_files, compress):
    d, files = small_files
    whole = bytearray(files[compress])
    rng = np.random.default_rng(7)
    for trial in range(300):
        damaged = bytearray(whole)
        for at in rng.integers(128, len(whole), size=3):
            damaged[at] ^= 1 << int(rng.integers(0, 8))
        path = d / "flip.mat"
        path.write_bytes(bytes(damaged))
        try:
            for c in read_mat(str(path)).channels:
                np.asarray(c.raw)
        except InputError:
            pass


def test_a_file_claiming_more_than_it_holds_is_refused(tmp_path):
    order = "<"
    body = _matrix(order, "data", 6, (1 << 28, 1), 9, b"")  # no data, 2 GiB declared
    body = body[:-8] + struct.pack("<II", 9, 1 << 31)
    path = tmp_path / "claims.mat"
    _matlab_file(path, order, [body], compress=False)
    with pytest.raises(InputError, match="runs past|more than the file holds"):
        read_mat(str(path))


def test_a_compression_bomb_stays_lazy(tmp_path):
    """A 0.5 MB file that inflates to 512 MB becomes a lazy column: nothing is inflated
    until a pass reads it, and each read holds only its own piece."""
    n = 1 << 26
    header = _matrix("<", "data", 6, (n, 1), 9, b"")[:-8]
    header = struct.pack("<II", 14, len(header) - 8 + 8 + n * 8) + header[8:]
    z = zlib.compressobj(9)
    packed = z.compress(header + struct.pack("<II", 9, n * 8))
    zeros = bytes(1 << 24)
    for _ in range(n * 8 // len(zeros)):
        packed += z.compress(zeros)
    packed += z.flush()
    path = tmp_path / "bomb.mat"
    path.write_bytes(b"MATLAB 5.0".ljust(124) + b"\x00\x01IM" +
                     struct.pack("<II", 15, len(packed)) + packed)
    assert path.stat().st_size < 1 << 20
    (var,) = mat5.read_variables(str(path))
    assert isinstance(var.value, mat5.LazyMatrix) and var.value.size == n
    column = var.value.column(None)
    assert not column[n - 10:n].any()


def test_a_scalar_after_the_eager_budget_is_still_read(tmp_path, monkeypatch):
    """Once large traces have spent the budget of arrays read at once, a rate stored after
    them is still a scalar (it was handed to the lazy reader and lost)."""
    from encspeed_cli.io import mat5 as reader

    monkeypatch.setattr(reader, "EAGER_BYTES", 40_000)  # "a" spends it all
    x = (np.arange(5000) // 50 % 2).astype(np.float64)
    path = tmp_path / "two.mat"
    scipy.io.savemat(path, {"a": x, "b": x, "fs": 1e5})
    capture = read_mat(str(path))
    assert capture.fs == 1e5 and len(capture.channels) == 2
    assert not isinstance(capture.channels[1].raw, np.ndarray)  # "b" went lazy


def _flip_that_still_inflates(data: bytes, stream_at: int, stream_len: int) -> int:
    """A bit (as ``byte * 8 + bit``) of the zlib stream ``data[stream_at:][:stream_len]``
    whose flip still inflates to as many bytes, other ones: only its checksum tells."""
    stream = data[stream_at:stream_at + stream_len]
    want = zlib.decompress(stream)
    for byte in range(len(stream) // 2, len(stream) - 4):
        for bit in range(8):
            bad = bytearray(stream)
            bad[byte] ^= 1 << bit
            try:
                got = zlib.decompressobj(-15).decompress(bytes(bad[2:]))
            except zlib.error:
                continue
            if len(got) >= len(want) and got[:len(want)] != want:
                return (stream_at + byte) * 8 + bit
    raise AssertionError("no flip inflates to as many bytes")


@pytest.mark.parametrize("lazy", [False, True])
def test_a_flip_that_still_inflates_is_damage_not_other_samples(small_files, monkeypatch,
                                                                  lazy):
    """zlib's checksum of a compressed variable is checked once its samples are read (at
    once, or by the pass reaching a lazy column's end): a flipped bit that inflates to other
    samples is one error line, never a capture with those samples."""
    monkeypatch.setattr(mat5, "EAGER_LIMIT", 100 if lazy else 1 << 24)
    d, files = small_files
    whole = files[True]
    at, elements = 128, []
    while at + 8 <= len(whole):  # each variable, a compressed element: its zlib stream
        size = struct.unpack("<I", whole[at + 4:at + 8])[0]
        elements.append((at + 8, size))
        at += 8 + size
    first = elements[0]  # scipy writes "data" first
    assert b"data" in zlib.decompress(whole[first[0]:first[0] + first[1]])[:64]
    flip = _flip_that_still_inflates(whole, *first)
    damaged = bytearray(whole)
    damaged[flip // 8] ^= 1 << (flip % 8)
    path = d / f"inflates_{lazy}.mat"
    path.write_bytes(bytes(damaged))
    with pytest.raises(InputError, match="damaged"):
        for c in read_mat(str(path)).channels:
            np.asarray(c.raw)
    path.write_bytes(whole)  # the same file unflipped reads
    assert [np.asarray(c.raw).size for c in read_mat(str(path)).channels] == [3000]


def test_only_the_column_that_ends_a_lazy_matrix_checks_its_stream(tmp_path, monkeypatch):
    """A lazy N x 3 variable: the last column's last sample ends the zlib stream and checks
    it; the columns before it do not inflate the next ones to look for its end."""
    monkeypatch.setattr(mat5, "EAGER_LIMIT", 100)
    x = np.arange(18_000, dtype=np.int16).reshape(6000, 3)
    path = tmp_path / "m.mat"
    scipy.io.savemat(path, {"data": x, "fs": 1e4}, do_compression=True)
    (var,) = [v for v in mat5.read_variables(str(path)) if v.name == "data"]
    assert [c.last for c in var.value.columns] == [False, False, True]
    checked = []
    monkeypatch.setattr(mat5._Inflate, "check", lambda self, limit=0: checked.append(limit))
    for j, column in enumerate(var.value.columns):
        assert np.array_equal(column[0:6000], x[:, j])
    assert len(checked) == 1
