"""NumPy ``.npy``/``.npz`` captures (``allow_pickle=False``: a pickle is never loaded)."""

from __future__ import annotations

import tokenize
import zipfile

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.base.fastpaths import library_path
from encspeed_cli.base.files import atomic_output, write_npz
from encspeed_cli.io.common import CORRUPT, ZIP_SIGNATURE, build_capture


def is_npy(head: bytes) -> bool:
    """The ``.npy`` magic, or a zip archive (``.npz``)."""
    return head[:6] == b"\x93NUMPY" or head[:4] == ZIP_SIGNATURE


def read_npy(path: str):
    """A ``.npy`` array (a vector or the columns of an N x C matrix; the rate comes from
    ``fs``), or a ``.npz`` archive whose arrays and scalars are read like a MAT-file's.
    Large arrays are read lazily (:mod:`~encspeed_cli.io.npy_stream`); a pickle (an object
    array) is never loaded."""
    from encspeed_cli.io import common

    budget, arrays, scalars = [common.EAGER_BYTES], {}, {}
    try:
        with open(path, "rb") as f:
            single = f.read(6) == b"\x93NUMPY"
        if single:
            return build_capture(path, {"data": _array(path, None, budget)}, {})
        with zipfile.ZipFile(path) as z:
            for member in z.namelist():
                name = member[:-4] if member.endswith(".npy") else member
                if not member.endswith(".npy"):
                    raise InputError(f"{path}: member {name!r} of the archive is not a NumPy "
                                     f"array")
                value = _array(path, member, budget, z)
                if isinstance(value, np.ndarray) and value.dtype.kind in "biuf" and \
                        value.size == 1:
                    scalars[name] = float(value.reshape(-1)[0])
                elif value is not None:
                    arrays[name] = value
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(f"{path}: not a plain numeric NumPy file ({exc})") from None
    except (*CORRUPT, zipfile.BadZipFile, SyntaxError, tokenize.TokenError,
            RuntimeError) as exc:  # a damaged header or archive (RuntimeError: an encrypted
        # member)
        raise InputError(f"{path}: not a readable NumPy file ({exc}); check that it was "
                         f"written completely") from None
    return build_capture(path, arrays, scalars)


def _array(path: str, member: str | None, budget: list, archive=None):
    """The array of a ``.npy`` file or ``.npz`` member: read now while small and within
    ``budget`` (bytes left for eager arrays), else lazy; None for one that is not numbers."""
    from encspeed_cli.io import common, npy_stream

    head = npy_stream.header(path, member, archive)
    what = f"member {member[:-4]!r}" if member else "the array"
    if head.dtype.hasobject:
        raise InputError(f"{path}: {what} holds Python objects (a pickle), which encspeed "
                         f"never loads: save a NumPy array of numbers")
    if head.dtype.kind not in "biuf":
        return None
    if library_path("npy"):  # numpy's own: a .npy memory-mapped, an .npz member read whole
        if member is None:
            return np.load(path, mmap_mode="r", allow_pickle=False)
        with archive.open(member) as stream:
            return np.lib.format.read_array(stream, allow_pickle=False)
    if head.size > common.ALWAYS_EAGER and (head.size > common.EAGER_LIMIT or
                                            head.nbytes > budget[0]):
        return npy_stream.LazyNpy(path, member, head)
    budget[0] -= head.nbytes
    with npy_stream.open_stream(path, member, archive) as stream:
        return np.lib.format.read_array(stream, allow_pickle=False)


def write_npy(path: str, arrays: dict, scalars: dict, truth: dict | None = None) -> None:
    """``.npz`` with the traces and the scalars (the truth is left to the ``.truth.json``
    sidecar); ``.npy`` holds the one trace alone (no rate)."""
    if path.lower().endswith(".npy"):
        with atomic_output(path, mode="wb") as f:
            np.save(f, next(iter(arrays.values())))
    else:
        write_npz(path, {**arrays, **{k: np.float64(v) for k, v in scalars.items()}})
