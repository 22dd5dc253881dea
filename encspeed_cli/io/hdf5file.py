"""HDF5 captures (``.h5``, ``.hdf5``) through h5py."""

from __future__ import annotations

import numpy as np

from encspeed_cli.capture.columns import Blocks
from encspeed_cli.errors import InputError
from encspeed_cli.base.files import write_hdf5 as write_hdf5_file
from encspeed_cli.io import common
from encspeed_cli.io.common import (CHUNK_CACHE, CORRUPT, TRUTH_GROUP, LazyArray, build_capture,
                                    has_hdf5_signature)


def is_hdf5(head: bytes) -> bool:
    """The HDF5 signature (see :data:`~encspeed_cli.io.common.HDF5_SIGNATURE`)."""
    return has_hdf5_signature(head)


def _attrs(obj) -> dict:
    out = {}
    for key, value in obj.attrs.items():
        value = value.decode() if isinstance(value, bytes) else value
        if isinstance(value, np.ndarray) and value.size == 1:
            value = value.reshape(-1)[0]
        out[key] = value.item() if isinstance(value, np.generic) else value
    return out


def read_hdf5(path: str, allow_truncated: bool = False):
    """Read every numeric dataset (outside a ``truth`` group) of an HDF5 file (one with
    chunks never written is refused unless ``allow_truncated``).

    Vectors and matrices are traces; scalar datasets and the attributes of the file and of
    each dataset give the sample rate, ``scale``/``offset`` and other metadata.
    """
    import h5py

    arrays, scalars, attrs, truth = {}, {}, {}, {}
    budget, unwritten = [common.EAGER_BYTES], []
    try:
        f = h5py.File(path, "r", rdcc_nbytes=CHUNK_CACHE)
        with _closing_unless_lazy(f) as lazy:
            scalars.update(_attrs(f))

            found = []  # read after the visit
            f.visititems(lambda name, obj: found.append((name, obj)) if isinstance(
                obj, h5py.Dataset) else None)
            for name, obj in found:
                if name == TRUTH_GROUP or name.startswith(TRUTH_GROUP + "/"):
                    if name != TRUTH_GROUP:
                        truth[name.split("/", 1)[1]] = truth_vector(obj, lazy)
                elif obj.dtype.kind in "biuf" and obj.size == 1:
                    scalars[name.rsplit("/", 1)[-1]] = float(np.asarray(obj[()]).reshape(-1)[0])
                elif obj.dtype.kind in "biuf":
                    trace = dataset_trace(path, name, obj, budget,
                                          allow_truncated=allow_truncated)
                    if trace is None:
                        unwritten.append(name)
                    else:
                        arrays[name], attrs[name] = trace, _attrs(obj)
                        if isinstance(trace, LazyArray):
                            lazy.append(name)
    except InputError:
        raise
    except (*CORRUPT, RuntimeError) as exc:  # h5py: RuntimeError for broken structures
        raise InputError(f"{path}: not a readable HDF5 file ({exc}); check that it was "
                         f"written completely") from None
    if unwritten and not arrays:
        raise InputError(f"{path}: no dataset holds samples: {', '.join(unwritten[:5])}"
                         f"{' and more' if len(unwritten) > 5 else ''} declared but never "
                         f"written")
    return build_capture(path, arrays, scalars, attrs,
                         extra={TRUTH_GROUP: truth} if truth else None)


def dataset_trace(path: str, name: str, obj, budget: list, transposed: bool = False,
                  allow_truncated: bool = False):
    """The samples of a numeric dataset (HDF5, or MATLAB v7.3 ``transposed``): an array read
    now while ``budget`` (bytes of eager arrays left in this file) lasts, else a LazyArray;
    None for a dataset never written (it holds no samples, only its declared shape).

    A chunked dataset with chunks never written (a recorder stopped before filling what it
    declared) is cut short: refused, or with ``--allow-truncated`` a vector up to its last
    written chunk. So a small file that declares gigabytes costs neither the memory nor the
    hours of reading its fill values.
    """
    if obj.id.get_storage_size() == 0:
        return None
    n = _written(path, name, obj, allow_truncated)
    if obj.size > common.ALWAYS_EAGER and (obj.size > common.EAGER_LIMIT or
                                           obj.nbytes > budget[0]):
        return LazyArray(obj, transposed=transposed, n=n)
    budget[0] -= obj.nbytes
    data = obj[()]
    data = data.T if transposed else data
    if n is not None:
        data = data.reshape(-1)[:n]
    return data


def truth_vector(obj, lazy: list, transposed: bool = False):
    """A dataset of the simulator's truth as a vector: read now when short, else read on
    demand (an hour's true speed is 58 MB, and only ``--reference`` ever reads it), its
    name added to ``lazy`` so that its file stays open."""
    if obj.size <= common.ALWAYS_EAGER or obj.ndim > 2 or (obj.ndim == 2 and min(obj.shape) > 1):
        return np.asarray(obj[()]).reshape(-1)
    lazy.append(obj.name)
    return LazyArray(obj, transposed=transposed).column(None)


def _written(path: str, name: str, obj, allow_truncated: bool) -> int | None:
    """None for a dataset whose every chunk is written; else (``--allow-truncated``, a
    vector) the samples up to the end of its last written chunk."""
    import math

    if obj.chunks is None:
        return None
    need = math.prod(-(-s // c) for s, c in zip(obj.shape, obj.chunks))
    have = obj.id.get_num_chunks()
    if have >= need:
        return None
    what = f"dataset {name!r} has {have} of its {need} chunks written"
    vector = obj.ndim == 1 or min(obj.shape) == 1
    if allow_truncated and not vector:
        raise InputError(f"{path}: {what}, and only a vector can be read cut short")
    common.cut_short(path, what, allow_truncated)
    axis = int(np.argmax(obj.shape))
    end = max(obj.id.get_chunk_info(i).chunk_offset[axis] for i in range(have))
    return min(end + obj.chunks[axis], obj.shape[axis])


class _closing_unless_lazy:
    """Close an h5py file on leaving, unless a lazy dataset of it was handed out."""

    def __init__(self, f):
        self.f, self.lazy = f, []

    def __enter__(self):
        return self.lazy

    def __exit__(self, kind, value, tb):
        if kind is not None or not self.lazy:
            self.f.close()
        return False


def write_hdf5(path: str, arrays: dict, scalars: dict, truth: dict | None = None) -> None:
    """Write traces as compressed datasets, scalars as file attributes, truth as a group."""
    def fill(f):
        for name, a in arrays.items():
            if isinstance(a, Blocks):
                ds = f.create_dataset(name, shape=a.shape, dtype=a.dtype, compression="gzip",
                                      shuffle=True, chunks=(min(a.n, 1 << 18),))
                a.fill(ds)
            else:
                f.create_dataset(name, data=a, compression="gzip", shuffle=True, chunks=True)
        for name, v in scalars.items():
            f.attrs[name] = float(v)
        if truth:
            g = f.create_group(TRUTH_GROUP)
            for k, v in truth.items():
                g.create_dataset(k, data=np.asarray(v, dtype=np.float64))

    write_hdf5_file(path, fill)
