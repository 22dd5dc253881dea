"""MATLAB ``.mat`` captures: v5 by :mod:`~encspeed_cli.io.mat5`, v7.3 (HDF5 inside) through
h5py; written by scipy.io (v5) and h5py (v7.3)."""

from __future__ import annotations

import datetime

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.base.fastpaths import library_path
from encspeed_cli.io import common
from encspeed_cli.capture.columns import Blocks
from encspeed_cli.base.files import atomic_output, write_hdf5
from encspeed_cli.io.common import CHUNK_CACHE, CORRUPT, TRUTH_GROUP, LazyArray, build_capture

_V73_SKIP = ("#refs#", "#subsystem#")


def is_mat(head: bytes) -> bool:
    """A MAT-file's text header (``MATLAB 5.0 MAT-file``, ``MATLAB 7.3 MAT-file``: a v7.3 file
    is HDF5 behind that header). Plain HDF5 without it is refused as a MAT-file: its
    attributes and layout are not MATLAB's."""
    return head[:6] == b"MATLAB"


def is_v73(path: str) -> bool:
    """True for a MAT-file v7.3: its 128-byte header says so (``MATLAB 7.3``, or bytes 124-125
    hold 0x0200). Read from the header, so v5 files need no h5py import."""
    with open(path, "rb") as f:
        head = f.read(128)
    return head[:6] == b"MATLAB" and (head[:10] == b"MATLAB 7.3" or
                                      head[124:126] in (b"\x00\x02", b"\x02\x00"))


def read_mat(path: str, allow_truncated: bool = False):
    """Read a v5 or v7.3 MAT-file into a Capture (sample rate from the file if it has one);
    one cut short is refused unless ``allow_truncated``."""
    if is_v73(path):
        return _read_v73(path, allow_truncated)
    from encspeed_cli.io import mat5

    arrays, scalars, truth = {}, {}, {}
    variables = _scipy_variables(path) if library_path("mat5") else \
        ((var.name, var.value) for var in mat5.read_variables(path, allow_truncated))
    for name, value in variables:
        if not name or name.startswith("__") or value is None:
            continue
        if name == TRUTH_GROUP and isinstance(value, dict):
            truth = {f: v.reshape(-1) for f, v in value.items()}
        elif isinstance(value, mat5.LazyMatrix):
            arrays[name] = value
        elif isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
            if value.size == 1:
                scalars[name] = float(value.reshape(-1)[0])
            else:
                arrays[name] = value
    return build_capture(path, arrays, scalars,
                         extra={TRUTH_GROUP: truth} if truth else None)


def _scipy_variables(path: str):
    """``(name, value)`` of each variable as ``scipy.io.loadmat`` reads them all at once (a
    struct as a dict of its fields): the library path of :mod:`~encspeed_cli.io.mat5`."""
    import scipy.io

    try:
        doc = scipy.io.loadmat(path)
    except (ValueError, OSError, TypeError, NotImplementedError) as exc:
        raise InputError(f"{path}: not a readable MAT-file ({exc})") from None
    for name, value in doc.items():
        if isinstance(value, np.ndarray) and value.dtype.names and value.size == 1:  # a struct
            value = {f: np.asarray(value.flat[0][f]) for f in value.dtype.names}
        yield name, value


def _read_v73(path: str, allow_truncated: bool):
    import h5py

    from encspeed_cli.io.hdf5file import _closing_unless_lazy, dataset_trace, truth_vector

    arrays, scalars, truth, budget = {}, {}, {}, [common.EAGER_BYTES]
    try:
        f = h5py.File(path, "r", rdcc_nbytes=CHUNK_CACHE)
        with _closing_unless_lazy(f) as lazy:
            for name, obj in list(f.items()):  # iterating holds h5py's lock: not while reading
                if name in _V73_SKIP or obj is None:  # None: a dangling link
                    continue
                if isinstance(obj, h5py.Group):
                    if name == TRUTH_GROUP:
                        truth = {k: truth_vector(v, lazy, transposed=True)
                                 for k, v in list(obj.items()) if isinstance(v, h5py.Dataset)}
                    continue
                cls = obj.attrs.get("MATLAB_class", b"double")
                cls = cls.decode() if isinstance(cls, bytes) else str(cls)
                if cls in ("char", "logical", "cell", "struct") or obj.dtype.kind not in "biuf":
                    continue
                if obj.size == 1:
                    scalars[name] = float(np.asarray(obj[()]).reshape(-1)[0])
                    continue
                trace = dataset_trace(path, name, obj, budget, transposed=True,  # column-major
                                      allow_truncated=allow_truncated)
                if trace is not None:
                    arrays[name] = trace
                    if isinstance(trace, LazyArray):
                        lazy.append(name)
    except InputError:
        raise
    except (*CORRUPT, RuntimeError) as exc:  # h5py: RuntimeError for broken structures
        raise InputError(f"{path}: not a readable MAT-file v7.3 ({exc}); check that it was "
                         f"written completely") from None
    return build_capture(path, arrays, scalars,
                         extra={TRUTH_GROUP: truth} if truth else None)


def write_mat(path: str, arrays: dict, scalars: dict, truth: dict | None = None,
              version: str = "5") -> None:
    """Write a MAT-file: v5 (compressed, scipy) or v7.3 (HDF5 with MATLAB's 512-byte header).

    Parameters
    ----------
    arrays : dict of str -> numpy.ndarray
        Traces, written as N x 1 column vectors (or N x C matrices).
    scalars : dict of str -> float
        Scalars such as ``fs``, ``scale``, ``offset`` and ``voltage``.
    truth : dict of str -> numpy.ndarray, optional
        Stored as a struct (v5) or group (v7.3) named ``truth``.
    version : {"5", "7.3"}
    """
    if version == "7.3":
        _write_v73(path, arrays, scalars, truth)
        return
    import scipy.io

    content = {name: (a.reshape(-1, 1) if a.ndim == 1 else a) for name, a in arrays.items()}
    content.update({name: np.float64(v) for name, v in scalars.items()})
    if truth:
        content[TRUTH_GROUP] = {k: np.asarray(v).reshape(-1, 1) for k, v in truth.items()}
    with atomic_output(path, mode=None) as tmp:
        scipy.io.savemat(tmp, content, do_compression=True, oned_as="column")


def _write_v73(path, arrays, scalars, truth):
    header = (f"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: "
              f"{datetime.datetime.now():%a %b %d %H:%M:%S %Y} HDF5 schema 1.00 .").encode()
    header = header.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02" + b"IM"
    classes = {"f8": "double", "f4": "single", "i2": "int16", "u2": "uint16", "i4": "int32"}
    def fill(f):
        for name, a in arrays.items():
            if isinstance(a, Blocks):  # an N x 1 column, stored 1 x N
                ds = f.create_dataset(name, shape=(1, a.n), dtype=a.dtype, compression="gzip",
                                      shuffle=True, chunks=(1, min(a.n, 1 << 18)))
                a.fill(ds, transposed=True)
            else:
                a = a.reshape(-1, 1) if a.ndim == 1 else a
                ds = f.create_dataset(name, data=a.T, compression="gzip", shuffle=True,
                                      chunks=True)
            ds.attrs["MATLAB_class"] = np.bytes_(classes.get(a.dtype.str[1:], "double"))
        for name, v in scalars.items():
            ds = f.create_dataset(name, data=np.array([[float(v)]]))
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        if truth:
            g = f.create_group(TRUTH_GROUP)
            g.attrs["MATLAB_class"] = np.bytes_("struct")
            for k, v in truth.items():
                ds = g.create_dataset(k, data=np.asarray(v, dtype=np.float64).reshape(1, -1))
                ds.attrs["MATLAB_class"] = np.bytes_("double")

    write_hdf5(path, fill, userblock=header)
