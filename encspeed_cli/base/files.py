"""Writing files: the one place an output file is opened.

Every file encspeed writes (reports, rows, series, figures, captures, sidecars) goes through
:func:`atomic_output`: it is written to a temporary file beside its destination and renamed
onto it only when complete, so a failure or a kill never leaves a half-written file, and an
existing file is replaced only by a whole new one.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

from encspeed_cli.errors import InputError, Param


#: Temporary files of a run are named ``TEMP_PREFIX<pid>-...``: a run killed with SIGKILL
#: cannot remove them, the next run beside them does (:func:`remove_stale`).
TEMP_PREFIX = ".tmp-encspeed-"


def remove_stale(folder: str) -> list[str]:
    """Remove the temporary files of encspeed runs that are no longer alive in ``folder``
    (never those of a live process); the paths removed."""
    removed = []
    try:
        names = os.listdir(folder or ".")
    except OSError:
        return removed
    for name in names:
        if not name.startswith(TEMP_PREFIX):
            continue
        pid = name[len(TEMP_PREFIX):].split("-", 1)[0]
        if not pid.isdigit() or _alive(int(pid)):
            continue
        try:
            os.unlink(os.path.join(folder, name))
            removed.append(name)
        except OSError:
            pass
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


#: The outputs of the current :func:`together` block: (temporary, destination).
_batch: list | None = None


@contextmanager
def together():
    """The outputs written inside are one commit: each is written whole to its temporary,
    and only when all are written are they renamed into place, in the order written (the
    report, written last, appears last). A failure part way leaves none of them and every
    file already there as it was; a kill leaves only temporaries, which the next run removes.
    Nested blocks join the outer one."""
    global _batch
    if _batch is not None:
        yield
        return
    _batch = pending = []
    try:
        yield
        _batch = None
        while pending:
            tmp, path = pending[0]
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise OSError(exc.errno, exc.strerror, path) from None
            pending.pop(0)
    finally:
        _batch = None
        for tmp, _ in pending:
            if os.path.exists(tmp):
                os.unlink(tmp)


@contextmanager
def atomic_output(path: str, mode: str | None = "wb"):
    """Open a temporary file beside ``path``; rename it onto ``path`` only on success.

    Parameters
    ----------
    path : str
        The destination.
    mode : str or None
        ``"w"``/``"wb"``: yield an open file object. None: yield the temporary file's path,
        for libraries that open files themselves (h5py, scipy, matplotlib, npTDMS).
    """
    import tempfile  # here: its import (shutil, random) costs 4-5 ms of every command's start

    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{os.getpid()}-",
                               suffix=os.path.splitext(path)[1], dir=folder)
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
        if _batch is not None:
            _batch.append((tmp, path))  # renamed with the others, by together()
        else:
            os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno and exc.filename in (None, tmp):
            raise OSError(exc.errno, exc.strerror, path) from None  # the file the user named
        raise


def write_hdf5(path: str, fill, userblock: bytes = b"") -> None:
    """The one way an HDF5 output is written: ``fill(f)`` fills a new ``h5py.File``, whose
    user block (512 bytes, when given) then holds ``userblock`` (MATLAB v7.3's header), all
    atomically.

    The HDF5 library does not survive a failed write: on a full disk or past ``ulimit -f``
    it prints pages of diagnostics and crashes the process when it next cleans up. So the
    file is written by a forked child process (Linux; in this process elsewhere); a failure
    there, whatever it is, comes back here as one OSError naming the file and the cause,
    and the temporary file is removed.
    """
    def write(tmp):
        import h5py

        with h5py.File(tmp, "w", userblock_size=512 if userblock else 0) as f:
            fill(f)
        if userblock:
            with open(tmp, "r+b") as raw:
                raw.write(userblock[:512])

    with atomic_output(path, mode=None) as tmp:
        _in_child(path, write, tmp)


def write_npz(path: str, arrays: dict) -> None:
    """The one way an ``.npz`` output is written: ``arrays`` as ``numpy.savez_compressed``
    writes them (the same archive, byte for byte), atomically, and the archive closed on a
    failed write too: numpy before 2.2 left it open, and at exit its finalizer printed a
    traceback (a seek of the closed file) under the one error line of a full disk."""
    import zipfile

    import numpy as np

    with atomic_output(path, mode="wb") as f, zipfile.ZipFile(
            f, mode="w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as archive:
        for key, value in arrays.items():
            with archive.open(f"{key}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value))


def _in_child(path: str, work, *args) -> None:
    """``work(*args)`` in a forked child whose output goes nowhere; its failure (an
    exception, or a crash) raised here as OSError."""
    from encspeed_cli.base.forked import ChildFailed, Forked

    try:
        Forked(work, *args).wait()
    except ChildFailed as failed:
        raise _write_failure(path, failed.errno, failed.text) from None


def _write_failure(path: str, code: int | None, text: str) -> OSError:
    """The OSError for a failed HDF5 write: its errno when the child saw one (else the
    likely one: a full file system, or the file-size limit), and a one-line cause."""
    import errno
    import re
    import resource

    found = re.search(r"errno = (\d+)", text)
    code = code or (int(found.group(1)) if found else None)
    if code is None:
        stat = os.statvfs(os.path.dirname(os.path.abspath(path)))
        if stat.f_bavail == 0:
            code = errno.ENOSPC
        elif resource.getrlimit(resource.RLIMIT_FSIZE)[0] != resource.RLIM_INFINITY:
            code = errno.EFBIG
    if code:
        return OSError(code, os.strerror(code), path)
    first = text.splitlines()[0] if text else "the HDF5 library failed"
    return OSError(errno.EIO, f"could not write the HDF5 file ({first})", path)


def write_text(path: str, text: str) -> None:
    """Write text atomically."""
    with atomic_output(path, mode="w") as f:
        f.write(text)


def write_json(path: str, doc, indent: int = 1, sort_keys: bool = False) -> None:
    """Write a JSON document atomically, with a final newline."""
    import json

    write_text(path, json.dumps(doc, indent=indent, sort_keys=sort_keys) + "\n")


def append_record(path: str, text: str) -> None:
    """Append ``text`` to ``path`` (created if missing) in one ``write`` call: a process
    killed at any moment leaves the record whole or absent (a write to a regular file is not
    interrupted by a signal), and what was there before is never touched. A record that does
    not fit (a full disk, ``ulimit -f``) is cut off again: OSError naming ``path``."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        before = os.fstat(fd).st_size
        data = text.encode("utf-8")
        try:
            while data:  # a regular file takes it all at once, or fails part way
                data = data[os.write(fd, data):]
        except OSError as exc:
            os.ftruncate(fd, before)
            raise OSError(exc.errno, exc.strerror, path) from None
    finally:
        os.close(fd)


def extension(path: str) -> str:
    """The lower-case extension of ``path``, with its dot (``""`` when none)."""
    return os.path.splitext(path)[1].lower()


def kind_for(path: str, kinds: dict, what: str = "output") -> str:
    """The kind of output (a value of ``kinds``) an output path's extension names.

    Raises
    ------
    InputError
        When the extension is not a key of ``kinds``.
    """
    ext = extension(path)
    if ext not in kinds:
        raise InputError(f"{path}: unknown {what} extension {ext or '(none)'!r}; use "
                         f"{', '.join(dict.fromkeys(kinds))}")
    return kinds[ext]


def check_writable(paths, force: bool) -> None:
    """Refuse, before any work, outputs that exist (without ``force``) or cannot be made.

    The message names ``force=True``; the command line says ``--force``.
    """
    for path in paths:
        if not path:
            continue
        remove_stale(os.path.dirname(os.path.abspath(path)))
        if os.path.isdir(path):
            raise InputError(f"{path}: is a folder; give a file name")
        if os.path.exists(path) and not force:
            raise InputError(f"{path} exists: add ", Param("force", "True"),
                             " to replace it, or choose another name")
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise InputError(f"{path}: folder {folder} does not exist")
