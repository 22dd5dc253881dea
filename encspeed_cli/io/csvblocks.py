"""A large CSV parsed on two cores, a block of lines at a time, into spilled columns.

The rows after the header are cut at line ends into blocks of about :data:`BLOCK_BYTES`.
Two forked processes (:mod:`~encspeed_cli.base.forked`) each take the next block from a pipe
of block numbers until none is left, parse it and append its rows to anonymous temporary
files, one per column; this process waits. A block of plain numbers is parsed by pyarrow's
reader (:func:`_by_arrow`); any other is copied into an in-memory file (``memfd``) that
numpy's ``loadtxt`` reads as a path, ``/proc/self/fd/N`` (its fast way: a file object it
reads line by line, 1.4-2.3 times slower). Each column is then a :class:`JoinedColumn` of
the blocks' pieces in file order, read on demand, so memory stays a few blocks whatever the
file's size, and pyarrow is never imported here.

A block is parsed exactly as the same lines in the whole file (cuts fall after a ``\n``,
never inside a line or a character), so the values are those of one ``loadtxt`` over the
file. Anything the blocks cannot take as the whole file would (a row that is not numeric,
rows of different widths, a block of only comments, a parser that dies) gives None, and
the caller parses the file the plain way, which words its error or warning as it always
did.
"""

from __future__ import annotations

import functools
import os
import sys
import warnings

import numpy as np

from encspeed_cli.io.spilled import FileColumn, JoinedColumn

#: CSV files at least this large are parsed in blocks on two processes.
PARALLEL_BYTES = 16 << 20
#: Bytes of lines per block (more for a file that would have over MAX_BLOCKS).
BLOCK_BYTES = 4 << 20
MAX_BLOCKS = 1 << 14
#: Most columns parsed this way (each process keeps a temporary file open per column).
MAX_WIDTH = 64
#: Forked processes parsing the blocks. This one only waits: pyarrow (28 MB of library
#: once imported) and the parse's memory end with them, before the estimate's peak.
PARSERS = 2


def usable() -> bool:
    """Linux: ``os.fork``, in-memory files (``os.memfd_create``, reopened through
    ``/proc/self/fd``), ``os.sendfile`` and ``os.copy_file_range``."""
    return sys.platform.startswith("linux") and all(
        hasattr(os, name) for name in ("memfd_create", "fork", "sendfile", "copy_file_range"))


def parse(path: str, delimiter, skip: int, width: int) -> list[JoinedColumn] | None:
    """The ``width`` columns of the CSV ``path`` after its first ``skip`` lines (header,
    comments), parsed in blocks on two processes; None when the file must be parsed the
    plain way."""
    with open(path, "rb") as f:
        head = f.read(1 << 20)
        if b"\r" in head.replace(b"\r\n", b""):
            return None  # lines ended by a lone CR: no b"\n" to cut at
        f.seek(0)
        for _ in range(skip):
            f.readline()
        start, size = f.tell(), os.fstat(f.fileno()).st_size
        f.seek(0)
        try:  # the plain parse decodes the lines it skips: so must they decode here
            f.read(start).decode("utf-8-sig")
        except UnicodeDecodeError:
            return None
        cuts = _cuts(f, start, size, max(BLOCK_BYTES, -(-(size - start) // MAX_BLOCKS)))
    blocks = list(zip(cuts[:-1], cuts[1:]))
    if len(blocks) < 2 or not 1 <= width <= MAX_WIDTH:
        return None
    from encspeed_cli.base.forked import ChildFailed, Forked

    sets = [[FileColumn.on_file() for _ in range(width)] for _ in range(PARSERS)]
    fd, claims, joined = os.open(path, os.O_RDONLY), _claims(len(blocks)), None
    try:
        children = [Forked(_parse_claimed, fd, blocks, claims, delimiter, columns)
                    for columns in sets]
        done = []
        try:
            for child in children:
                try:
                    done.append(child.wait())
                except ChildFailed:  # it died, or found no room for its spilled columns
                    done.append(None)
        finally:
            for child in children:
                child.cancel()
        if all(d is not None for d in done):
            joined = _in_order(blocks, [(i, at, n, steps, columns)
                                        for d, columns in zip(done, sets)
                                        for i, at, n, steps in d])
        return joined
    finally:
        os.close(fd)
        os.close(claims)
        if joined is None:
            for col in (c for columns in sets for c in columns):
                col.close()


def _cuts(f, start: int, size: int, step: int) -> list[int]:
    """Offsets of line starts about ``step`` bytes apart from ``start``, and ``size``."""
    cuts, at = [start], start + step
    while at < size:
        f.seek(at)
        f.readline()
        at = f.tell()
        if at >= size:
            break
        cuts.append(at)
        at += step
    cuts.append(size)
    return cuts


def _claims(count: int) -> int:
    """A pipe holding the block numbers ``0 .. count - 1`` (4 bytes each, at most
    :data:`MAX_BLOCKS`: they fit its buffer), its read end returned: each process takes
    the next block by reading 4 bytes, so neither waits while the other has work."""
    read, write = os.pipe()
    os.write(write, b"".join(i.to_bytes(4, "little") for i in range(count)))
    os.close(write)
    return read


def _parse_claimed(fd: int, blocks, claims: int, delimiter, columns) -> list | None:
    """Parse the blocks this process claims, in order, onto ``columns`` (written through to
    their files): ``(block, first value, rows, steps)`` of each (``steps``: :func:`_steps` of
    each column), or None at the first block that is not plain rows of as many numbers as
    there are columns."""
    done, at = [], 0
    scratch = os.memfd_create("encspeed-csv-block")
    try:
        while True:
            claim = os.read(claims, 4)
            if len(claim) < 4:
                break
            i = int.from_bytes(claim, "little")
            rows = _block(fd, *blocks[i], delimiter, scratch, len(columns))
            if rows is None or rows.shape[1] != len(columns):
                return None
            _append(columns, rows)
            done.append((i, at, rows.shape[0], [_steps(column) for column in rows.T]))
            at += rows.shape[0]
    finally:
        os.close(scratch)
    for col in columns:
        col.flush()
    return done


def _in_order(blocks, pieces) -> list[JoinedColumn] | None:
    """The columns of every block in file order, from the pieces ``(block, first value,
    rows, steps, columns)`` the two processes wrote; None unless each block is there once."""
    pieces.sort(key=lambda piece: piece[0])
    if [piece[0] for piece in pieces] != list(range(len(blocks))):
        return None
    return [JoinedColumn([(source[j], at, n) for _, at, n, _, source in pieces],
                         _joined_steps([steps[j] for _, _, _, steps, _ in pieces]))
            for j in range(len(pieces[0][4]))]


def _steps(x: np.ndarray):
    """A block's column as a time vector sees it: ``(first, last, smallest step, largest
    step)`` (the steps of one value: +inf and -inf); None unless every step is positive and
    every value finite (the time check then takes the column's own pass, as before)."""
    with np.errstate(invalid="ignore", over="ignore"):  # inf - inf: None below
        step = np.diff(x)
    lo = float(step.min()) if step.size else np.inf
    hi = float(step.max()) if step.size else -np.inf
    first, last = float(x[0]), float(x[-1])
    if not (np.isfinite(first) and np.isfinite(last) and lo > 0 and hi < np.inf):
        return None
    return first, last, lo, hi


def _joined_steps(steps: list):
    """The blocks' :func:`_steps` of one column in file order, None unless all have one."""
    return None if any(s is None for s in steps) else steps


def _append(columns, rows: np.ndarray) -> None:
    for j, col in enumerate(columns):
        col.append(rows[:, j])


def _block(fd: int, a: int, b: int, delimiter, scratch: int, width: int) -> np.ndarray | None:
    """The rows of bytes ``a .. b`` of the open file ``fd``, or None if ``loadtxt`` refuses
    them or finds no row: parsed by pyarrow where it takes them (:func:`_by_arrow`), else
    by ``loadtxt``, the bytes copied into the in-memory file ``scratch`` first, which
    ``loadtxt`` reads as a path."""
    if a and os.pread(fd, 3, a) == b"\xef\xbb\xbf":
        return None  # a BOM inside the file: utf-8-sig would drop it at a block's start
    if _arrow():
        data = os.pread(fd, b - a, a)
        if len(data) != b - a:
            return None  # the file shrank under us: the plain way says how
        rows = _by_arrow(data, delimiter, width)
        if rows is not None:
            return rows
    os.ftruncate(scratch, 0)
    os.lseek(scratch, 0, os.SEEK_SET)
    while a < b:  # in the kernel, no copy through this process
        moved = os.sendfile(scratch, fd, a, b - a)
        if not moved:
            return None  # the file shrank under us: the plain way says how
        a += moved
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # "input contained no data": the plain way says
            rows = np.loadtxt(f"/proc/self/fd/{scratch}", delimiter=delimiter, comments="#",
                              ndmin=2, dtype=np.float64, encoding="utf-8-sig")
    except (ValueError, UserWarning):
        return None
    return rows if rows.size else None


@functools.cache
def _arrow():
    """pyarrow with its CSV reader (imported by each parser process), or None where pyarrow
    is not installed or ``ENCSPEED_LIBRARY_PATHS`` names it (every block then goes to
    ``loadtxt``)."""
    from encspeed_cli.base.fastpaths import library_path

    if library_path("pyarrow"):
        return None
    try:
        import pyarrow
        import pyarrow.csv
    except ImportError:
        return None
    return pyarrow


#: The bytes a block parsed by pyarrow may hold besides its delimiter: digits, signs,
#: points, exponents, spaces, tabs and line ends. Anything else (a comment, ``nan``, ``inf``,
#: a quote, a letter) goes to ``loadtxt``, whose reading is the reference.
ARROW_BYTES = b"0123456789+-.eE \t\r\n"


def _by_arrow(data: bytes, delimiter, width: int) -> np.ndarray | None:
    """The rows of a block of CSV lines (``width`` numbers each) by pyarrow's C++ reader on
    this thread (2-3 times as fast as ``loadtxt`` on this project's machine), or None where
    ``loadtxt`` must decide: a whitespace-delimited file, a byte other than
    :data:`ARROW_BYTES`, a lone carriage return, a line that starts with a space or a tab (a
    line of them alone may not be skipped alike), or rows pyarrow refuses (ragged, a field
    that is not a number). The values of a block it takes are
    ``loadtxt``'s: both round each decimal number correctly to the nearest float64
    (tests/test_csvblocks.py compares them)."""
    pa = _arrow()
    if delimiter is None or len(delimiter) != 1 or delimiter in "\r\n" or \
            data.translate(None, ARROW_BYTES + delimiter.encode()):
        return None
    if b"\r" in data and b"\r" in data.replace(b"\r\n", b""):
        return None
    if data[:1] in (b" ", b"\t") or b"\n " in data or b"\n\t" in data:
        return None  # a line that starts with a space (a line of spaces alone, maybe)
    csv = pa.csv
    try:
        table = csv.read_csv(
            pa.BufferReader(data),
            read_options=csv.ReadOptions(autogenerate_column_names=True, use_threads=False,
                                         block_size=len(data) + 1),
            parse_options=csv.ParseOptions(delimiter=delimiter, quote_char=False,
                                           double_quote=False, escape_char=False,
                                           newlines_in_values=False, ignore_empty_lines=True),
            convert_options=csv.ConvertOptions(
                column_types={f"f{j}": pa.float64() for j in range(width)}, null_values=[],
                strings_can_be_null=False, quoted_strings_can_be_null=False,
                check_utf8=False))
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError, ValueError):
        return None
    if not table.num_rows or table.num_columns != width or \
            any(c.type != pa.float64() or c.null_count for c in table.columns):
        return None
    rows = np.empty((table.num_rows, width))
    for j, column in enumerate(table.columns):
        at = 0
        for chunk in column.chunks:  # from the buffer: to_numpy would import pandas (0.25 s)
            values = np.frombuffer(chunk.buffers()[1], np.float64, len(chunk), chunk.offset * 8)
            rows[at:at + len(chunk), j] = values
            at += len(chunk)
    return rows
