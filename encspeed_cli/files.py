"""Writing files: the one place an output file is opened.

Every file encspeed writes (reports, rows, series, figures, captures, sidecars) goes through
:func:`atomic_output`: it is written to a temporary file beside its destination and renamed
onto it only when complete, so a failure or a kill never leaves a half-written file, and an
existing file is replaced only by a whole new one.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager

from encspeed_cli.errors import InputError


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
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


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
    interrupted by a signal), and what was there before is never touched."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        data = text.encode("utf-8")
        while data:  # a regular file takes it all at once; a full disk would raise
            data = data[os.write(fd, data):]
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
            raise InputError(f"{path} exists: add force=True to replace it, or choose another name")
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise InputError(f"{path}: folder {folder} does not exist")
