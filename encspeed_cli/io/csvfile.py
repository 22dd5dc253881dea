"""CSV captures: optional header row, delimiter detected, optional time column.

Comment lines ``# name = value`` (or ``# name: value``) before the data carry scalars such as
``fs`` or ``voltage``, the CSV counterpart of a MAT-file's scalar variables.
"""

from __future__ import annotations

import os
import re

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.base.fastpaths import library_path
from encspeed_cli.io import common, csvblocks
from encspeed_cli.base.files import atomic_output
from encspeed_cli.io.common import build_capture
from encspeed_cli.io.spilled import FileColumn
from encspeed_cli.base.units import is_number

#: CSV files larger than this are parsed in blocks of about this many bytes and their
#: columns spilled to temporary files, so memory stays bounded.
EAGER_BYTES = 256 << 20
BLOCK_BYTES = 4 << 20  # of lines: their list of str takes about 12 times that

#: The longest line the head of a CSV may have (characters): 4096 columns of long numbers.
LINE_LIMIT = 1 << 17
_DELIMITERS = (";", "\t", ",", "|")  # ";" first: a ";" file may have decimal commas
_COMMENT_KV = re.compile(r"^#\s*([A-Za-z_][A-Za-z0-9_]*)\s*[:=]\s*([-+0-9.eE]+)\s*$")


def is_csv(head: bytes) -> bool:
    """Text: no NUL byte in the first bytes (binary formats have them early)."""
    return b"\x00" not in head


def _split(line: str, delimiter):
    return [p.strip().strip('"') for p in (line.split(delimiter) if delimiter else line.split())]


def _layout(path: str, lines: list[str]):
    """Delimiter (None for whitespace), header names or None, and the comment scalars."""
    scalars, body = {}, []
    for line in lines:
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            m = _COMMENT_KV.match(stripped)
            if m and is_number(m.group(2)):  # "# fs = 1e" is a comment, not a rate
                scalars[m.group(1)] = float(m.group(2))
            continue
        body.append(stripped)
    if not body:
        raise InputError(f"{path}: the CSV file has no data rows")
    sample = body[:20]
    delimiter = None
    for cand in _DELIMITERS:
        counts = {s.count(cand) for s in sample[1:] or sample}
        if len(counts) == 1 and counts.pop() > 0:
            delimiter = cand
            break
    comma = _decimal_commas(sample, delimiter)
    first = _split(body[0], delimiter)
    header = None if all(is_number(p.replace(",", ".") if comma else p) for p in first) \
        else first
    return delimiter, header, scalars, comma


_DECIMAL_COMMA = re.compile(r"^[-+]?[0-9]*,[0-9]+(?:[eE][-+]?[0-9]+)?$")


def _decimal_commas(sample: list[str], delimiter) -> bool:
    """Whether the values are written with decimal commas (``1,5;2,25``): a ``;`` or tab
    delimiter, and a comma inside every field of a data line that has one."""
    if delimiter not in (";", "\t"):
        return False
    rows = [_split(line, delimiter) for line in sample]
    data = [r for r in rows if all(is_number(p.replace(",", ".")) for p in r)]
    fields = [p for r in data for p in r if "," in p]
    return bool(fields) and all(_DECIMAL_COMMA.match(p) for p in fields)


def _points(lines):
    """Lines with their decimal commas turned into points."""
    return (line.replace(",", ".") for line in lines)


def read_csv(path: str):
    """Read a CSV capture: every column but the time column is a channel."""
    try:
        with open(path, "r", encoding="utf-8-sig", errors="replace") as f:
            head = [f.readline(LINE_LIMIT + 1) for _ in range(64)]
    except OSError as exc:
        raise InputError(f"{path}: cannot open ({exc.strerror})") from None
    long = [i for i, line in enumerate(head, 1) if len(line) > LINE_LIMIT]
    if long:
        raise InputError(f"{path}: line {long[0]} is longer than {LINE_LIMIT} characters: not "
                         f"a CSV of samples (one row per sample, at most "
                         f"{common.MAX_CHANNELS} columns)")
    delimiter, header, scalars, comma = _layout(path, head)
    skip = _header_row(head) + 1 if header else 0
    columns = None
    if os.path.getsize(path) >= csvblocks.PARALLEL_BYTES and not comma and csvblocks.usable() \
            and not library_path("csv-blocks"):
        try:
            columns = csvblocks.parse(path, delimiter, skip, _width(head, delimiter))
        except OSError:  # no temporary files to be had: the plain parse needs none
            columns = None
    if columns is None:  # a smaller file, or one the blocks leave to the plain way
        columns = _plain(path, delimiter, skip, comma)
    if not columns or len(columns[0]) == 0:
        raise InputError(f"{path}: the CSV file has no data rows")
    names = header if header and len(header) == len(columns) else [
        f"ch{j}" for j in range(len(columns))]
    return build_capture(path, dict(zip(names, columns)), scalars)


def _plain(path: str, delimiter, skip: int, comma: bool) -> list:
    """The columns by one ``loadtxt`` of the file, or block by block into spilled columns
    for a file over :data:`EAGER_BYTES`."""
    if os.path.getsize(path) > EAGER_BYTES:
        return _spill(path, delimiter, skip, comma)
    if comma:
        with open(path, "r", encoding="utf-8-sig", errors="replace") as f:
            data = _parse(path, _points(f), delimiter, skip)
    else:
        data = _parse(path, path, delimiter, skip)
    return [data[:, j] for j in range(data.shape[1])]


def _parse(path: str, source, delimiter, skip: int) -> np.ndarray:
    try:
        return np.loadtxt(source, delimiter=delimiter, comments="#", ndmin=2, skiprows=skip,
                          dtype=np.float64, encoding="utf-8-sig")
    except ValueError as exc:
        reason = str(exc).splitlines()[0]
        reason = reason if len(reason) <= 200 else reason[:120] + " ... " + reason[-60:]
        raise InputError(f"{path}: the CSV rows are not all numeric with the same number of "
                         f"columns ({reason}); is the file truncated?") from None


def _spill(path: str, delimiter, skip: int, comma: bool = False) -> list:
    """Parse a large CSV in blocks of lines into one :class:`FileColumn` per column."""
    columns = None
    with open(path, "r", encoding="utf-8-sig", errors="replace") as f:
        for _ in range(skip):
            f.readline()
        while True:
            lines = f.readlines(BLOCK_BYTES)
            if not lines:
                break
            block = _parse(path, _points(lines) if comma else lines, delimiter, 0)
            if columns is None:
                columns = [FileColumn() for _ in range(block.shape[1])]
            if block.shape[1] != len(columns):
                raise InputError(f"{path}: the CSV rows do not all have {len(columns)} columns; "
                                 f"is the file truncated?")
            for j, col in enumerate(columns):
                col.append(block[:, j])
    return columns or []


def _width(lines: list[str], delimiter) -> int:
    """Fields in the first line that is neither blank nor a comment (header or data)."""
    return len(_split(lines[_header_row(lines)].strip(), delimiter))


def _header_row(lines: list[str]) -> int:
    """Index of the first line that is neither blank nor a comment."""
    for i, line in enumerate(lines):
        if line.strip() and not line.strip().startswith("#"):
            return i
    return 0


def write_csv(path: str, arrays: dict, scalars: dict, truth: dict | None = None,
              time: bool = True) -> None:
    """Write traces as columns with a header, a ``time`` column and ``# name = value`` lines."""
    names = list(arrays)
    n = len(arrays[names[0]])
    fs = scalars.get("fs")
    columns = [arrays[name] for name in names]
    fmt = ["%.6g" if a.dtype.kind == "f" else "%d" for a in columns]
    if time and fs:
        columns.insert(0, np.arange(n) / fs)
        names.insert(0, "time")
        fmt.insert(0, "%.9g")
    table = np.column_stack([c.astype(np.float64) for c in columns])
    with atomic_output(path, mode="w") as f:
        for key, value in scalars.items():
            if key != "fs" or not time:
                f.write(f"# {key} = {value!r}\n")
        np.savetxt(f, table, fmt=fmt, delimiter=",", header=",".join(names), comments="")
