"""The captures of a sweep's inputs: folders, files and patterns expanded into capture
files, and the supply voltage each one's name gives."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from encspeed_cli.errors import InputError

_VOLTAGE = re.compile(r"(?<![0-9.])(\d+(?:\.\d+)?)[vV](\d+)?(?![a-zA-Z])")


def voltage_from_name(path: str) -> float | None:
    """The supply voltage in a file name: ``capture_5.5V.mat``, ``5V5.h5``, ``7V.csv``."""
    m = _VOLTAGE.search(os.path.splitext(os.path.basename(path))[0])
    if not m:
        return None
    whole, frac = m.groups()
    return float(f"{whole}.{frac}") if frac and "." not in whole else float(whole)


@dataclass(frozen=True)
class Collection:
    """The captures of a sweep's inputs (folders expanded, not recursively), and the files
    there that are not captures (``skipped``)."""

    captures: tuple
    skipped: tuple


#: The simulator's truth beside a capture: part of it, never reported as skipped.
SIDECAR = ".truth.json"


def collect(paths, recursive: bool = False) -> Collection:
    """Expand folders (and their subfolders, ``recursive``) and patterns (``data/*.mat``,
    ``**`` with ``recursive``; a quoted pattern the shell did not expand) into capture files
    by the format registry's extensions. Other files are listed as skipped, but for the
    simulator's ``.truth.json`` sidecars; hidden folders are not searched.

    Raises
    ------
    InputError
        A path that does not exist and matches nothing, or no capture at all.
    """
    import glob

    from encspeed_cli.io import extensions, is_capture

    captures, skipped = [], []
    for path in paths:
        if os.path.isdir(path):
            found = _files_in(path, recursive)
        elif os.path.exists(path):
            found = [path]
        elif any(c in path for c in "*?["):
            found = [p for p in sorted(glob.glob(path, recursive=recursive))
                     if os.path.isfile(p)]
            if not found:
                raise InputError(f"{path}: no file matches this pattern")
        else:
            raise InputError(f"{path}: no such file or folder")
        for full in found:
            if is_capture(full):
                captures.append(full)
            elif not full.endswith(SIDECAR) or full in paths:
                skipped.append(full)
    if not captures:
        raise InputError(f"no captures ({', '.join(extensions())}) in {', '.join(paths)}" + (
            "" if recursive or not any(map(os.path.isdir, paths)) else
            " (add --recursive to search subfolders)"))
    return Collection(tuple(dict.fromkeys(captures)), tuple(skipped))


def _files_in(folder: str, recursive: bool) -> list[str]:
    """The files of a folder in name order, and with ``recursive`` those of its subfolders
    (hidden ones aside), each folder's files before its subfolders'."""
    if not recursive:
        return [os.path.join(folder, n) for n in sorted(os.listdir(folder))
                if os.path.isfile(os.path.join(folder, n))]
    out = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        out += [os.path.join(root, n) for n in sorted(files)]
    return out
