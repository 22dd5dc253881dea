"""What every reader shares: turning named arrays and scalars into a :class:`Capture`."""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from encspeed_cli.capture.columns import Column, chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.errors import InputError, Param

#: Names of a scalar sample rate in Hz, and of a scalar sample period in s (docs/method.md §7).
RATE_NAMES = ("fs", "Fs", "sample_rate", "sampling_rate", "samplerate")
PERIOD_NAMES = ("ts", "Ts", "sample_period", "wf_increment")
#: Names of a time vector.
TIME_NAMES = ("t", "time", "Time")
#: Names that are metadata, never channels.
META_NAMES = set(RATE_NAMES) | set(PERIOD_NAMES) | {"scale", "offset", "voltage"}
#: Metadata as a scalar (a sweep capture's motor voltage), a trace as an array: a CSV column
#: or MAT variable ``voltage`` holds samples.
TRACE_OR_META = {"voltage"}
#: A group (HDF5) or struct (MATLAB) of this name holds the simulator's truth, not channels.
TRUTH_GROUP = "truth"
#: What a reader's library raises on a damaged, truncated or foreign file (and on one that
#: claims more memory than there is): caught and turned into one InputError by each reader.
#: Anything else is a defect of encspeed and shows as one. The readers of zip archives (.npz,
#: sigrok) add ``zipfile.BadZipFile`` themselves, so that only they import zipfile.
CORRUPT = (OSError, EOFError, ValueError, TypeError, IndexError, KeyError, OverflowError,
           NotImplementedError, MemoryError, struct.error, zlib.error)

def cut_short(path: str, what: str, allowed: bool) -> None:
    """A capture holds fewer samples than its own header says (``what`` says how): an
    error, or where the caller ``allowed`` it (``--allow-truncated``) a warning, and the
    reader keeps what is there."""
    if not allowed:
        raise InputError(f"{path}: {what}; is the copy complete? (--allow-truncated reads "
                         f"the samples that are there)")
    import warnings

    warnings.warn(f"{path}: {what}: read the samples that are there (--allow-truncated)",
                  stacklevel=2)


#: The HDF5 signature, found at byte 0 or at a power of two from 512 on (after a user block,
#: as in a MATLAB v7.3 file).
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
#: A zip archive's first bytes (sigrok .sr, NumPy .npz).
ZIP_SIGNATURE = b"PK\x03\x04"


def skip_forward(stream, n: int) -> int:
    """Read and drop up to ``n`` bytes of a stream that cannot seek (an archive's member,
    inflated as it is read), in pieces; the bytes dropped (fewer at its end)."""
    done = 0
    while done < n:
        got = len(stream.read(min(n - done, 1 << 22)))
        if not got:
            break
        done += got
    return done


def has_hdf5_signature(head: bytes) -> bool:
    """Whether the HDF5 signature stands where HDF5 puts it within ``head``."""
    return any(head[at:at + 8] == HDF5_SIGNATURE for at in (0, 512, 1024, 2048))


#: Datasets with more samples than this are read lazily, chunk by chunk.
EAGER_LIMIT = 1 << 24
#: Bytes of arrays one file may have read eagerly; the datasets past it are read lazily.
EAGER_BYTES = 1 << 26
#: Arrays this small (samples) are always read at once, whatever the budget: scalars such as
#: a rate after large traces, and short vectors.
ALWAYS_EAGER = 4096
#: HDF5's chunk cache per open dataset, bytes: set, since the library's default grew large
#: enough that a file of many datasets held hundreds of MB in caches (reads are of whole
#: chunks anyway, in CHUNK samples).
CHUNK_CACHE = 1 << 20
#: Channels (columns of one N x C matrix) a capture may have.
MAX_CHANNELS = 4096


class LazyArray:
    """An HDF5 dataset holding traces, not read until asked.

    Parameters
    ----------
    dataset : h5py.Dataset
        Kept open with its file.
    transposed : bool
        True for MATLAB v7.3, which stores an N x C matrix as C x N.
    n : int, optional
        The samples of a vector cut short (its first ``n``).
    """

    def __init__(self, dataset, transposed: bool = False, n: int | None = None):
        self.dataset, self.transposed = dataset, transposed
        shape = list(dataset.shape[::-1] if transposed else dataset.shape)
        if n is not None:  # a vector cut short: its first n samples
            shape[int(np.argmax(shape))] = n
        self.shape, self.dtype = tuple(shape), dataset.dtype
        self.ndim, self.size = len(shape), int(np.prod(shape))

    def column(self, j: int | None) -> "LazyColumn":
        """Trace j of an N x C matrix, or the trace of a vector (``j`` None)."""
        return LazyColumn(self, j)


class LazyColumn(Column):
    """One trace of a :class:`LazyArray` (an HDF5 dataset)."""

    read_ahead = True  # h5py inflates chunks outside the GIL

    def __init__(self, array: LazyArray, j: int | None):
        self.array, self.j = array, j
        shape = array.shape
        if j is None:  # a vector, possibly stored 1 x N or N x 1
            self.n = max(shape) if len(shape) == 2 else shape[0]
        else:
            self.n = shape[0]
        self.dtype = array.dtype

    def _read(self, a: int, b: int) -> np.ndarray:
        try:
            return self._slice(a, b)
        except (OSError, RuntimeError, ValueError) as exc:  # a chunk damaged
            ds = self.array.dataset
            raise InputError(f"{ds.file.filename}: dataset {ds.name!r} is damaged where it is "
                             f"read ({exc})") from None

    def _slice(self, a: int, b: int) -> np.ndarray:
        ds, shape = self.array.dataset, self.array.shape
        if len(shape) == 1:
            return ds[a:b]
        j = self.j
        if j is None:
            j = 0
            if shape[0] < shape[1]:  # a 1 x N vector as MATLAB sees it
                return ds[a:b, 0] if self.array.transposed else ds[0, a:b]
        return ds[j, a:b] if self.array.transposed else ds[a:b, j]


class _ColumnAsArray:
    """A Column seen as a 1-D array (for :func:`build_capture`)."""

    def __init__(self, column: Column):
        self.col, self.dtype = column, column.dtype
        self.ndim, self.shape, self.size = 1, (column.n,), column.n

    def column(self, j):
        return self.col


def _scalar(value):
    """``value`` as a Python float if it is one real number, else None."""
    try:
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf" and arr.size == 1:
            return float(arr.reshape(-1)[0])
    except (TypeError, ValueError):
        pass
    return None


def rate_from_scalars(scalars: dict) -> tuple[float | None, str]:
    """The sample rate (Hz) named in ``scalars``, and which name gave it."""
    for name in RATE_NAMES:
        if name in scalars and _scalar(scalars[name]) is not None:
            return _scalar(scalars[name]), f"{name} = {_scalar(scalars[name]):g} Hz in the file"
    for name in PERIOD_NAMES:
        if name in scalars and _scalar(scalars[name]) is not None:
            ts = _scalar(scalars[name])
            if ts > 0:
                return snap_rate(1.0 / ts), f"{name} = {ts:g} s in the file"
    return None, ""


#: Samples of a time vector checked at a time.
TIME_CHUNK = 1 << 20


def rate_from_time(path: str, name: str, t) -> float:
    """The sample rate of a time vector, checked to be uniform to 1 % of a sample period
    (chunk by chunk for a lazy one)."""
    if not hasattr(t, "chunks"):
        t = np.asarray(t, dtype=np.float64).reshape(-1)
    n = len(t)
    if n < 2:
        raise InputError(f"{path}: time vector {name!r} has fewer than 2 samples")
    first, last = float(np.asarray(t[0:1])[0]), float(np.asarray(t[n - 1:n])[0])
    span = last - first
    if not span > 0:
        raise InputError(f"{path}: time vector {name!r} does not increase: give ",
                         Param("fs", "HZ"))
    ts = span / (n - 1)
    lo, hi = _step_range(t)
    if max(abs(hi - ts), abs(lo - ts)) > 0.01 * ts:
        raise InputError(f"{path}: time vector {name!r} is not uniform (steps from "
                         f"{lo:g} to {hi:g} s): resample it or give ", Param("fs", "HZ"))
    return snap_rate(1.0 / ts)


def _step_range(t) -> tuple[float, float]:
    """The smallest and largest step between neighbours of the time vector ``t``: from the
    steps of its pieces where they were parsed (a large CSV's blocks) when every step is
    positive (the minimum and maximum of all steps, in any grouping), else in one pass."""
    lo, hi, prev = np.inf, -np.inf, None
    if getattr(t, "steps", None) is not None:
        for first, last, piece_lo, piece_hi in t.steps:
            if prev is not None:
                lo, hi = min(lo, first - prev), max(hi, first - prev)
            lo, hi, prev = min(lo, piece_lo), max(hi, piece_hi), last
        if lo > 0:
            return lo, hi
        lo, hi, prev = np.inf, -np.inf, None
    for _, x in chunks(t, TIME_CHUNK):  # small pieces: a copy and a difference each, no more
        x = np.asarray(x, dtype=np.float64)
        if prev is not None and x.size:
            gap = float(x[0]) - prev
            lo, hi = min(lo, gap), max(hi, gap)
        if x.size >= 2:
            step = np.diff(x)
            lo, hi = min(lo, float(step.min())), max(hi, float(step.max()))
        if x.size:
            prev = float(x[-1])
    return lo, hi


def snap_rate(fs: float) -> float:
    """Round a rate computed from a time vector to a whole number of Hz when within 1e-6."""
    r = round(fs)
    return float(r) if r > 0 and abs(fs - r) <= 1e-6 * fs else fs


def _channels(path: str, name: str, arr, lazy: bool, own: dict, scalars: dict) -> list[Channel]:
    """The channels of one array: a vector is one, an N x C matrix C (``name[j]``), with the
    array's own ``scale``/``offset`` or else the file's."""
    gain = _scalar(own.get("scale", scalars.get("scale", 1.0)))
    offset = _scalar(own.get("offset", scalars.get("offset", 0.0)))
    gain = 1.0 if gain is None else gain
    offset = 0.0 if offset is None else offset
    if arr.ndim == 1 or (arr.ndim == 2 and 1 in arr.shape):
        return [Channel(name, arr.column(None) if lazy else arr.reshape(-1), gain, offset)]
    if arr.ndim == 2:
        if arr.shape[1] > MAX_CHANNELS:
            raise InputError(f"{path}: {name!r} is an N x C matrix of {arr.shape[1]} columns, "
                             f"more channels than encspeed reads ({MAX_CHANNELS}); is it "
                             f"transposed (one trace per row)?")
        return [Channel(f"{name}[{j}]", arr.column(j) if lazy else
                        np.ascontiguousarray(arr[:, j]), gain, offset)
                for j in range(arr.shape[1])]
    return []


def build_capture(path: str, arrays: dict, scalars: dict, attrs: dict | None = None,
                  source: str | None = None, extra: dict | None = None) -> Capture:
    """Assemble a Capture from what a reader found.

    Parameters
    ----------
    path : str
        Source file.
    arrays : dict of str -> numpy.ndarray
        Numeric arrays by name: vectors (N, 1xN or Nx1) are one channel each, the columns of
        an N x C matrix are C channels named ``name[j]``.
    scalars : dict of str -> object
        File-level scalars and attributes (sample rate, scale, offset, voltage, ...).
    attrs : dict of str -> dict, optional
        Per-array attributes (``scale``, ``offset``, sample rate names).
    source : str, optional
        How to name where the rate came from, when the file gives one (``the WAV header``).
    extra : dict, optional
        More metadata (the simulator's ``truth``).

    Returns
    -------
    Capture
        With ``fs`` set when the file gives it, else None.
    """
    attrs = attrs or {}
    fs, found = rate_from_scalars(scalars)
    channels: list[Channel] = []
    time_arrays = {}
    for name, arr in arrays.items():
        if isinstance(arr, Column):  # a lazy vector: one channel
            arr = _ColumnAsArray(arr)
        lazy = hasattr(arr, "column")  # LazyArray, a v5 LazyMatrix, a Column
        arr = arr if lazy else np.asarray(arr)
        base = name.rsplit("/", 1)[-1]
        if arr.dtype.kind not in "biuf" or arr.size < 2 or (
                base in META_NAMES and base not in TRACE_OR_META):
            continue
        if base in TIME_NAMES:
            time_arrays[name] = arr.column(None) if lazy else arr
            continue
        own = attrs.get(name, {})
        if fs is None:
            fs_own, source_own = rate_from_scalars(own)
            if fs_own is not None:
                fs, found = fs_own, source_own.replace("in the file", f"on {name}")
        channels += _channels(path, name, arr, lazy, own, scalars)
    if fs is None and time_arrays:
        name, t = next(iter(time_arrays.items()))
        fs = rate_from_time(path, name, t)
        found = f"time vector {name!r}"
    if len(channels) > MAX_CHANNELS:
        raise InputError(f"{path}: {len(channels)} traces, more channels than encspeed reads "
                         f"({MAX_CHANNELS})")
    metadata = {k: v for k, v in scalars.items() if k not in RATE_NAMES + PERIOD_NAMES}
    return Capture(path=path, channels=_same_length(path, channels), fs=fs,
                   fs_source=source if source and fs is not None else found,
                   metadata={**metadata, **(extra or {})})


def _same_length(path: str, channels: list[Channel]) -> list[Channel]:
    """The longest channels (a shorter array beside the traces is not one of them)."""
    if not channels:
        raise InputError(f"{path}: no numeric trace found (need a vector or an N x C matrix of "
                         f"samples)")
    longest = max(len(c.raw) for c in channels)
    channels = [c for c in channels if len(c.raw) == longest]
    if longest < 2:
        raise InputError(f"{path}: the trace is empty")
    return channels
