"""The registry of capture formats and the one entry point, :func:`read_capture`
(docs/method.md §7).

Every format is one row of :data:`FORMATS`: its name and title, its extensions, and by
function name in its module a cheap signature check (``is_<fmt>(head)`` on the first bytes of
the file, as ObsPy's ``_is_format``), a reader that returns a
:class:`~encspeed_cli.capture.records.Capture` and, for the simulator, a writer. The extension
decides the format; the signature turns a file whose contents do not match its extension into a
clear refusal. The command line's lists of formats, its help and the reader tests all come
from this table: a new format is one module and one row.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable

from encspeed_cli.errors import InputError
from encspeed_cli.base.files import extension


#: Bytes of a file's head that the signature checks see.
HEAD_BYTES = 4096


@dataclass(frozen=True)
class Format:
    """One capture format.

    Attributes
    ----------
    name : str
        Short name (``mat``, ``csv``, ...).
    title : str
        What users call it, for help and messages.
    extensions : tuple of str
        Lower-case, with the dot.
    module : str
        The module holding the functions below (imported on first use).
    check : str
        ``check(head: bytes) -> bool``: whether the first :data:`HEAD_BYTES` look like it.
    reader : str
        ``reader(path) -> Capture``.
    writer : str or None
        ``writer(path, arrays, scalars, truth, **kw)``, for the simulator; None: read only.
    magic : bool
        Whether ``check`` looks for a magic number (binary formats); a text format's check is
        too weak to tell a file's format by, so it never names one in a refusal.
    libraries : tuple of str
        What the reader imports on first use (see :func:`preload`).
    """

    name: str
    title: str
    extensions: tuple[str, ...]
    module: str
    check: str
    reader: str
    writer: str | None
    magic: bool = True
    libraries: tuple[str, ...] = ()
    #: Its reader can keep what there is of a file cut short (``allow_truncated``).
    truncates: bool = False

    def _get(self, attr: str) -> Callable:
        import importlib

        return getattr(importlib.import_module(self.module), attr)

    def read(self, path: str, allow_truncated: bool = False):
        if self.truncates:
            return self._get(self.reader)(path, allow_truncated=allow_truncated)
        return self._get(self.reader)(path)

    def matches(self, head: bytes) -> bool:
        """Whether a file's first bytes look like this format."""
        return bool(self._get(self.check)(head))

    def write(self, path: str, arrays: dict, scalars: dict, truth: dict | None = None, **kw):
        if self.writer is None:
            raise InputError(f"{path}: encspeed reads {self.title} files but does not write them")
        return self._get(self.writer)(path, arrays, scalars, truth, **kw)


_IO = "encspeed_cli.io."
#: The formats, in the order help texts list them.
FORMATS = (
    Format("mat", "MATLAB MAT-file, v5 or v7.3", (".mat",), _IO + "matfile", "is_mat",
           "read_mat", "write_mat", truncates=True),  # v5: the standard library; v7.3: h5py
    Format("csv", "CSV text", (".csv",), _IO + "csvfile", "is_csv", "read_csv", "write_csv",
           magic=False),
    Format("hdf5", "HDF5", (".h5", ".hdf5"), _IO + "hdf5file", "is_hdf5", "read_hdf5",
           "write_hdf5", libraries=("h5py",), truncates=True),
    Format("tdms", "LabVIEW TDMS", (".tdms",), _IO + "tdms", "is_tdms", "read_tdms",
           "write_tdms", libraries=("nptdms",), truncates=True),
    Format("sigrok", "sigrok session", (".sr",), _IO + "sigrok", "is_sr", "read_sr", None),
    Format("wav", "WAV audio", (".wav",), _IO + "wavfile", "is_wav", "read_wav", "write_wav",
           truncates=True),
    Format("numpy", "NumPy array or archive", (".npy", ".npz"), _IO + "arrays",
           "is_npy", "read_npy", "write_npy"),
)


def preload(paths) -> None:
    """Import the readers (and their libraries) of the formats of ``paths`` now: a sweep does
    it once before its worker processes fork, so that none of them pays for it."""
    import importlib

    for fmt in {format_for(p) for p in paths if extension(p) in extensions()}:
        for module in (fmt.module, *fmt.libraries):
            importlib.import_module(module)


def extensions() -> list[str]:
    """Every extension a capture may have."""
    return [ext for fmt in FORMATS for ext in fmt.extensions]


def writable_extensions() -> list[str]:
    """Every extension the simulator can write."""
    return [ext for fmt in FORMATS if fmt.writer for ext in fmt.extensions]


def format_for(path: str) -> Format:
    """The format of ``path`` by its extension (case-insensitive)."""
    ext = extension(path)
    for fmt in FORMATS:
        if ext in fmt.extensions:
            return fmt
    raise InputError(f"{path}: unknown capture extension {ext or '(none)'!r}; encspeed reads "
                     f"{', '.join(extensions())}")


def names(writable: bool = False) -> str:
    """The formats as a phrase for help texts: ``.mat (MATLAB ...), .csv (CSV text), ...``;
    only those the simulator can write with ``writable``."""
    return ", ".join(f"{'/'.join(f.extensions)} ({f.title})" for f in FORMATS
                     if f.writer or not writable)


def looks_like(head: bytes, fmt: Format | None = None) -> list[Format]:
    """The formats other than ``fmt`` whose magic number ``head`` (a file's first bytes)
    carries."""
    return [f for f in FORMATS if f is not fmt and f.magic and f.matches(head)]


def check_contents(path: str, fmt: Format) -> None:
    """Refuse a file whose first bytes match another format's signature but not its own.

    A file that matches no signature at all is left to its reader (an old or unusual
    variant may still read), so this only ever turns a confusing reader error into a clear
    one.
    """
    with open(path, "rb") as f:
        head = f.read(HEAD_BYTES)
    if fmt.matches(head):
        return
    like = looks_like(head, fmt)
    if like:
        raise InputError(f"{path}: the contents are not {fmt.title} but look like "
                         f"{' or '.join(f.title for f in like)}; the extension decides the "
                         f"format: rename it to {like[0].extensions[0]}")


def is_capture(path: str) -> bool:
    """True when ``path`` has a capture extension."""
    return extension(path) in extensions()


def read_capture(path: str, fs: float | None = None, ts: float | None = None,
                 allow_truncated: bool = False):
    """Read a capture of any registered format.

    Parameters
    ----------
    path : str
        The file; its extension picks the reader. ``-``: a CSV capture on standard input.
    fs : float, optional
        Sample rate in Hz, overriding the file's.
    ts : float, optional
        Sample period in s, overriding the file's (``fs`` wins when both are given).
    allow_truncated : bool
        Read a capture that holds fewer samples than its header says (WAV, TDMS, a
        compressed MAT-file variable) as far as it goes, with a warning, instead of refusing.

    Returns
    -------
    Capture
        With a known sample rate.

    Raises
    ------
    InputError
        Missing, empty, truncated or unreadable file; no numeric trace; no sample rate.
    """
    return _read(os.fspath(path), fs, ts, allow_truncated)


def _read(path: str, fs, ts, allow_truncated: bool):
    if path == STDIN:
        return _read_stdin().with_rate(fs=fs, ts=ts)
    if os.path.isdir(path):
        raise InputError(f"{path}: is a folder, not a capture file: `encspeed sweep {path}` "
                         f"reads every capture in it")
    if not os.path.exists(path) and any(c in path for c in "*?["):
        raise InputError(f"{path}: a pattern, not a capture file: `encspeed sweep` reads "
                         f"every capture it matches (let the shell expand it)")
    fmt = format_for(path)
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file")
    if os.path.getsize(path) == 0:
        raise InputError(f"{path}: the file is empty")
    check_contents(path, fmt)
    capture = fmt.read(path, allow_truncated)
    return capture.with_rate(fs=fs, ts=ts)


#: The path that names standard input.
STDIN = "-"


def _read_stdin():
    """A CSV capture piped in (``encspeed estimate - ...``): copied as it comes to a
    temporary file, read as CSV, and the file removed (a large one's columns are spilled, as
    for any CSV). Messages and outputs name it ``-``."""
    import dataclasses
    import shutil
    import sys
    import tempfile

    if sys.stdin is None or sys.stdin.isatty():
        raise InputError("-: standard input is a terminal: pipe a CSV capture in, e.g. "
                         "`cat capture.csv | encspeed estimate - ...`")
    with tempfile.NamedTemporaryFile(prefix="encspeed-stdin-", suffix=".csv") as tmp:
        shutil.copyfileobj(sys.stdin.buffer, tmp, 1 << 20)
        tmp.flush()
        if tmp.tell() == 0:
            raise InputError("-: nothing on standard input (pipe a CSV capture in)")
        try:
            fmt = format_for(tmp.name)
            tmp.seek(0)
            head = tmp.read(HEAD_BYTES)
            like = looks_like(head)
            if like:
                raise InputError(f"-: standard input holds a {like[0].title} file; only CSV is "
                                 f"read from standard input: give the file's name instead")
            capture = fmt.read(tmp.name)
        except InputError as exc:
            raise exc.replaced(tmp.name, STDIN) from None
    return dataclasses.replace(capture, path=STDIN)


def write_capture(path: str, arrays: dict, scalars: dict, truth: dict | None = None, **kw):
    """Write a capture in the format its extension names (used by the simulator)."""
    return format_for(path).write(path, arrays, scalars, truth, **kw)
