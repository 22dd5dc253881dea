"""The registry of capture formats and the one entry point, :func:`read_capture`.

Every format is one row of :data:`FORMATS`: its extensions, a reader that returns a
:class:`~encspeed_cli.capture.Capture` and, for the simulator, a writer. The command line's
list of formats comes from here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable

from encspeed_cli.errors import InputError


@dataclass(frozen=True)
class Format:
    """One capture format: name, file extensions, reader and writer (by module path)."""

    name: str
    extensions: tuple[str, ...]
    module: str
    reader: str
    writer: str | None

    def _get(self, attr: str) -> Callable:
        import importlib

        return getattr(importlib.import_module(self.module), attr)

    def read(self, path: str):
        return self._get(self.reader)(path)

    def write(self, path: str, arrays: dict, scalars: dict, truth: dict | None = None, **kw):
        if self.writer is None:
            raise InputError(f"{path}: encspeed reads {self.name} files but does not write them")
        return self._get(self.writer)(path, arrays, scalars, truth, **kw)


FORMATS = (
    Format("mat", (".mat",), "encspeed_cli.io.matfile", "read_mat", "write_mat"),
    Format("csv", (".csv",), "encspeed_cli.io.csvfile", "read_csv", "write_csv"),
    Format("hdf5", (".h5", ".hdf5"), "encspeed_cli.io.hdf5file", "read_hdf5", "write_hdf5"),
    Format("tdms", (".tdms",), "encspeed_cli.io.tdms", "read_tdms", "write_tdms"),
    Format("sigrok", (".sr",), "encspeed_cli.io.sigrok", "read_sr", None),
    Format("wav", (".wav",), "encspeed_cli.io.arrays", "read_wav", "write_wav"),
    Format("numpy", (".npy", ".npz"), "encspeed_cli.io.arrays", "read_npy", "write_npy"),
)


def extensions() -> list[str]:
    """Every extension a capture may have."""
    return [ext for fmt in FORMATS for ext in fmt.extensions]


def format_for(path: str) -> Format:
    """The format of ``path`` by its extension (case-insensitive)."""
    ext = os.path.splitext(path)[1].lower()
    for fmt in FORMATS:
        if ext in fmt.extensions:
            return fmt
    raise InputError(f"{path}: unknown capture extension {ext or '(none)'!r}; encspeed reads "
                     f"{', '.join(extensions())}")


def is_capture(path: str) -> bool:
    """True when ``path`` has a capture extension."""
    return os.path.splitext(path)[1].lower() in extensions()


def read_capture(path: str, fs: float | None = None, ts: float | None = None):
    """Read a capture of any registered format.

    Parameters
    ----------
    path : str
        The file; its extension picks the reader.
    fs : float, optional
        Sample rate in Hz, overriding the file's.
    ts : float, optional
        Sample period in s, overriding the file's (``fs`` wins when both are given).

    Returns
    -------
    Capture
        With a known sample rate.

    Raises
    ------
    InputError
        Missing, empty, truncated or unreadable file; no numeric trace; no sample rate.
    """
    fmt = format_for(path)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.isdir(path):
        raise InputError(f"{path}: is a folder, not a capture file")
    if os.path.getsize(path) == 0:
        raise InputError(f"{path}: the file is empty")
    capture = fmt.read(path)
    return capture.with_rate(fs=fs, ts=ts)


def write_capture(path: str, arrays: dict, scalars: dict, truth: dict | None = None, **kw):
    """Write a capture in the format its extension names (used by the simulator)."""
    return format_for(path).write(path, arrays, scalars, truth, **kw)
