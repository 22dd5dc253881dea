"""A sweep's reference table: one reference speed per capture, from a CSV file.

The file has a header with ``capture`` and ``reference_rev_s`` columns, and optionally
``reference_rel_error``, the stated largest relative error of each value (0 when absent)::

    capture,reference_rev_s,reference_rel_error
    capture_3V.mat,2.0,1e-4
    sweep/capture_5V.mat,5.03,

A capture is matched by its path as the sweep names it, then by its absolute path, then by
its file name when only one row has that name.
"""

from __future__ import annotations

import csv
import hashlib
import math
import os
from dataclasses import dataclass

from encspeed_cli.errors import InputError

COLUMNS = ("capture", "reference_rev_s")


@dataclass(frozen=True)
class ReferenceTable:
    """Reference speeds by capture.

    Attributes
    ----------
    path : str
    values : dict
        capture as written -> (speed rev/s, its relative error).
    sha256 : str
        Of the file's bytes (a sweep records it).
    """

    path: str
    values: dict
    sha256: str

    def lookup(self, capture: str) -> tuple[float, float]:
        """``(speed rev/s, relative error)`` of ``capture``.

        Raises
        ------
        InputError
            The table has no row for it.
        """
        if capture in self.values:
            return self.values[capture]
        here = os.path.dirname(os.path.abspath(self.path))
        absolute = os.path.abspath(capture)
        for name, value in self.values.items():
            if absolute in (os.path.abspath(name), os.path.join(here, name)):
                return value
        named = [v for n, v in self.values.items()
                 if os.path.basename(n) == os.path.basename(capture)]
        if len(named) == 1:
            return named[0]
        raise InputError(f"{capture}: not in the reference table {self.path}"
                         + (" (its file name is there more than once)" if named else ""))


def is_table(path: str) -> bool:
    """Whether ``path`` is a CSV file whose header names the table's columns."""
    if not (isinstance(path, str) and path.lower().endswith(".csv") and os.path.isfile(path)):
        return False
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeError):
        return False
    return all(c in [h.strip() for h in header] for c in COLUMNS)


def read_table(path: str) -> ReferenceTable:
    """Read a reference table (see the module's text).

    Raises
    ------
    InputError
        A missing column, a value that is not a positive finite number, an error outside
        0 .. 1, a capture listed twice.
    """
    try:
        with open(path, "rb") as f:
            data = f.read()
        text = data.decode("utf-8-sig")
    except (OSError, UnicodeError) as exc:
        raise InputError(f"{path}: not a readable reference table ({exc})") from None
    reader = csv.DictReader(text.splitlines())
    fields = [h.strip() for h in reader.fieldnames or []]
    missing = [c for c in COLUMNS if c not in fields]
    if missing:
        raise InputError(f"{path}: a reference table needs the columns "
                         f"{', '.join(COLUMNS)} (missing {', '.join(missing)})")
    values = {}
    for line, row in enumerate(reader, 2):
        row = {(k or "").strip(): (v or "").strip() for k, v in row.items()}
        name = row["capture"]
        if not name or name.startswith("#"):
            continue
        speed = _number(row["reference_rev_s"], path, line, "reference_rev_s")
        eps = _number(row.get("reference_rel_error") or "0", path, line, "reference_rel_error")
        if not speed > 0 or not 0 <= eps < 1:
            raise InputError(f"{path}, line {line}: reference_rev_s must be positive and "
                             f"reference_rel_error from 0 to 1")
        if name in values:
            raise InputError(f"{path}, line {line}: {name} is listed twice")
        values[name] = (speed, eps)
    if not values:
        raise InputError(f"{path}: a reference table with no rows")
    return ReferenceTable(path, values, hashlib.sha256(data).hexdigest())


def _number(text: str, path: str, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InputError(f"{path}, line {line}: {column} {text!r} is not a number")
    return value
