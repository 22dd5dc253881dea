"""What every reader shares: turning named arrays and scalars into a :class:`Capture`."""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager

import numpy as np

from encspeed_cli.capture import Capture, Channel
from encspeed_cli.errors import InputError

#: Names of a scalar sample rate in Hz, and of a scalar sample period in s (SPEC section 5).
RATE_NAMES = ("fs", "Fs", "sample_rate", "sampling_rate", "samplerate")
PERIOD_NAMES = ("ts", "Ts", "sample_period")
#: Names of a time vector.
TIME_NAMES = ("t", "time", "Time")
#: Names that are metadata, never channels.
META_NAMES = set(RATE_NAMES) | set(PERIOD_NAMES) | {"scale", "offset", "voltage"}
#: A group (HDF5) or struct (MATLAB) of this name holds the simulator's truth, not channels.
TRUTH_GROUP = "truth"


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
                return 1.0 / ts, f"{name} = {ts:g} s in the file"
    return None, ""


def rate_from_time(path: str, name: str, t: np.ndarray) -> float:
    """The sample rate of a time vector, checked to be uniform to 1 % of a sample period."""
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if t.size < 2:
        raise InputError(f"{path}: time vector {name!r} has fewer than 2 samples")
    span = t[-1] - t[0]
    if not span > 0:
        raise InputError(f"{path}: time vector {name!r} does not increase: give --fs HZ")
    ts = span / (t.size - 1)
    step = np.diff(t)
    if np.max(np.abs(step - ts)) > 0.01 * ts:
        raise InputError(f"{path}: time vector {name!r} is not uniform (steps from "
                         f"{step.min():g} to {step.max():g} s): resample it or give --fs HZ")
    return snap_rate(1.0 / ts)


def snap_rate(fs: float) -> float:
    """Round a rate computed from a time vector to a whole number of Hz when within 1e-6."""
    r = round(fs)
    return float(r) if r > 0 and abs(fs - r) <= 1e-6 * fs else fs


def build_capture(path: str, arrays: dict, scalars: dict, attrs: dict | None = None) -> Capture:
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

    Returns
    -------
    Capture
        With ``fs`` set when the file gives it, else None.
    """
    attrs = attrs or {}
    fs, source = rate_from_scalars(scalars)
    channels: list[Channel] = []
    time_arrays = {}
    for name, arr in arrays.items():
        arr = np.asarray(arr)
        base = name.rsplit("/", 1)[-1]
        if arr.dtype.kind not in "biuf" or arr.size < 2:
            continue
        if base in TIME_NAMES:
            time_arrays[name] = arr
            continue
        if base in META_NAMES:
            continue
        own = attrs.get(name, {})
        if fs is None:
            fs_own, source_own = rate_from_scalars(own)
            if fs_own is not None:
                fs, source = fs_own, source_own.replace("in the file", f"on {name}")
        gain = _scalar(own.get("scale", scalars.get("scale", 1.0)))
        offset = _scalar(own.get("offset", scalars.get("offset", 0.0)))
        gain = 1.0 if gain is None else gain
        offset = 0.0 if offset is None else offset
        if arr.ndim == 1 or (arr.ndim == 2 and 1 in arr.shape):
            channels.append(Channel(name, arr.reshape(-1), gain, offset))
        elif arr.ndim == 2:
            for j in range(arr.shape[1]):
                channels.append(Channel(f"{name}[{j}]", np.ascontiguousarray(arr[:, j]),
                                        gain, offset))
    if fs is None and time_arrays:
        name, t = next(iter(time_arrays.items()))
        fs = rate_from_time(path, name, t)
        source = f"time vector {name!r}"
    if not channels:
        raise InputError(f"{path}: no numeric trace found (need a vector or an N x C matrix of "
                         f"samples)")
    lengths = {len(c.raw) for c in channels}
    if len(lengths) > 1:
        longest = max(lengths)
        channels = [c for c in channels if len(c.raw) == longest]
    if channels[0].raw.size < 2:
        raise InputError(f"{path}: the trace is empty")
    metadata = {k: v for k, v in scalars.items() if k not in RATE_NAMES + PERIOD_NAMES}
    return Capture(path=path, channels=channels, fs=fs, fs_source=source, metadata=metadata)


@contextmanager
def atomic_output(path: str, mode: str = "wb"):
    """Open a temporary file beside ``path``; rename it onto ``path`` only on success.

    Yields the temporary file's path when ``mode`` is None (for libraries that open files
    themselves), else an open file object.
    """
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=folder)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        if mode is None:
            os.close(fd)
            yield tmp
        else:
            with os.fdopen(fd, mode) as handle:
                yield handle
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
