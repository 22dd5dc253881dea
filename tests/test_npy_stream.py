"""Large .npy arrays and .npz members read lazily: the same samples as numpy.load, in every
order and layout, and refusals for what numpy would load unsafely or could not."""

import zipfile

import numpy as np
import pytest

from encspeed_cli.errors import InputError
from encspeed_cli.io import common
from encspeed_cli.io.arrays import read_npy

SHAPES = [(5000,), (5000, 1), (1, 5000), (5000, 3)]


def _columns(capture):
    return [np.asarray(c.raw) for c in capture.channels]


def _in_pieces(column):
    """Forwards in uneven pieces, then a read behind the last one."""
    n, parts, a = column.n, [], 0
    for size in (1, 13, 1000, 7, 10 ** 6):
        parts.append(column[a:a + size])
        a += size
    whole = np.concatenate(parts)[:n]
    assert np.array_equal(column[100:110], whole[100:110])
    return whole


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("order", ["C", "F"])
@pytest.mark.parametrize("kind", [".npy", ".npz stored", ".npz deflated"])
def test_lazy_arrays_read_what_numpy_loads(tmp_path, monkeypatch, shape, order, kind):
    data = np.asarray(np.arange(np.prod(shape)).reshape(shape) % 97, dtype=np.int16, order=order)
    path = tmp_path / ("x.npy" if kind == ".npy" else "x.npz")
    if kind == ".npy":
        np.save(path, data)
    else:
        (np.savez_compressed if "deflated" in kind else np.savez)(path, trace=data, fs=1e5)
    eager = read_npy(str(path))
    monkeypatch.setattr(common, "EAGER_LIMIT", 10)
    lazy = read_npy(str(path))
    assert not isinstance(lazy.channels[0].raw, np.ndarray)  # read on demand
    assert [c.name for c in lazy.channels] == [c.name for c in eager.channels]
    for want, column in zip(_columns(eager), (c.raw for c in lazy.channels)):
        assert np.array_equal(_in_pieces(column), want)
    if kind != ".npy":
        assert lazy.fs == 1e5


def test_an_object_member_is_refused_without_loading_it(tmp_path):
    path = tmp_path / "o.npz"
    np.savez(path, data=np.array([{"a": 1}, None], dtype=object))
    with pytest.raises(InputError, match="pickle"):
        read_npy(str(path))


def test_a_header_claiming_more_than_the_file_holds(tmp_path, monkeypatch):
    path = tmp_path / "claims.npy"
    with open(path, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": "<f8", "fortran_order": False,
                                                 "shape": (1 << 40,)})
        f.write(bytes(800))
    capture = read_npy(str(path))  # lazy: nothing read yet
    with pytest.raises(InputError, match="truncated"):
        np.asarray(capture.channels[0].raw[:1000])


def test_a_member_that_is_not_an_array(tmp_path):
    path = tmp_path / "m.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("notes.txt", "hello")
    with pytest.raises(InputError, match="not a NumPy array"):
        read_npy(str(path))


def test_a_scalar_after_the_eager_budget_is_still_read(tmp_path, monkeypatch):
    monkeypatch.setattr(common, "EAGER_BYTES", 40_000)  # "a" spends it all
    x = (np.arange(5000) // 50 % 2).astype(np.float64)
    path = tmp_path / "two.npz"
    np.savez(path, a=x, b=x, fs=1e5)
    capture = read_npy(str(path))
    assert capture.fs == 1e5 and len(capture.channels) == 2
