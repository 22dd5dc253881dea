"""A large CSV's columns, spilled to anonymous temporary files as they are parsed and read
back on demand (:mod:`~encspeed_cli.io.csvfile`, :mod:`~encspeed_cli.io.csvblocks`): a
:class:`FileColumn` per column of one parsing process, a :class:`JoinedColumn` of the pieces
the processes wrote, in file order. Both read into the buffers of
:meth:`~encspeed_cli.capture.columns.Column.chunks` (a ``preadv`` out of the page cache)."""

from __future__ import annotations

import numpy as np

from encspeed_cli.capture.columns import Column, Spill


class FileColumn(Column):
    """A float64 trace spilled to an anonymous temporary file (a large CSV's columns), a
    :class:`~encspeed_cli.capture.columns.Spill` that goes to its file at once."""

    reread_cheap = True  # its file stays in the page cache
    read_ahead = True  # a pread (a copy out of the page cache) releases the GIL
    reads_into = True  # into a buffer given (preadv)

    def __init__(self):
        self.spill, self.dtype = Spill(np.float64, 0), np.dtype(np.float64)

    @property
    def n(self) -> int:
        return self.spill.size

    @classmethod
    def on_file(cls) -> "FileColumn":
        """An empty column with its file already open (to be shared with a forked child)."""
        import tempfile

        col = cls()
        col.spill.file = tempfile.TemporaryFile()
        return col

    def append(self, x: np.ndarray) -> None:
        self.spill.append(np.ascontiguousarray(x, dtype=np.float64))

    def flush(self) -> None:
        if self.spill.file is not None:
            self.spill.file.flush()

    def close(self) -> None:
        """Remove its file (the column is then empty)."""
        if self.spill.file is not None:
            self.spill.file.close()
        self.spill = Spill(np.float64, 0)

    def _read(self, a: int, b: int) -> np.ndarray:
        return self.spill.read(a, b)

    def _read_into(self, a: int, b: int, out: np.ndarray) -> np.ndarray:
        return self.spill.read(a, b, out)


class JoinedColumn(Column):
    """Pieces of spilled columns one after another, read on demand with nothing copied (a
    CSV parsed on two processes: each block's values where its process wrote them).

    Parameters
    ----------
    pieces : list of (FileColumn, int, int)
        Each piece's column, its first value there and its count, in order.
    steps : list of (float, float, float, float), optional
        Each piece's first and last value and its smallest and largest step between
        neighbours (all positive), found where the piece was parsed: a time vector's
        uniformity check (:func:`~encspeed_cli.io.common.rate_from_time`) then needs no pass.
    """

    reread_cheap = read_ahead = reads_into = True  # as a FileColumn's

    def __init__(self, pieces: list, steps: list | None = None):
        self.pieces, self.dtype, self.steps = pieces, np.dtype(np.float64), steps
        self.starts = np.cumsum([0] + [n for _, _, n in pieces])
        self.n = int(self.starts[-1])

    def _read(self, a: int, b: int) -> np.ndarray:
        parts = [col.spill.read(lo, hi) for col, lo, hi in self._parts(a, b)]
        return parts[0] if len(parts) == 1 else np.concatenate(parts) if parts else np.zeros(0)

    def _read_into(self, a: int, b: int, out: np.ndarray) -> np.ndarray:
        at = 0
        for col, lo, hi in self._parts(a, b):
            at += col.spill.read(lo, hi, out[at:at + hi - lo]).size
        return out[:at]

    def _parts(self, a: int, b: int):
        """(column, first, last) of its file for each piece of samples ``a .. b``."""
        i = max(0, int(np.searchsorted(self.starts, a, "right")) - 1)
        while a < b:
            col, first, n = self.pieces[i]
            lo, hi = a - int(self.starts[i]), min(b - int(self.starts[i]), n)
            yield col, first + lo, first + hi
            a, i = int(self.starts[i]) + hi, i + 1
