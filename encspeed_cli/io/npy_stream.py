"""NumPy ``.npy`` arrays read from a stream: a file or a member of an ``.npz`` archive.

The header (shape, order, dtype) is read first; the samples are read whole only when the
array is small (see :func:`~encspeed_cli.io.common.EAGER_LIMIT` and ``EAGER_BYTES``), and a
large one becomes lazy columns that read their samples on each pass. So an ``.npz`` of a few
megabytes whose member inflates to gigabytes costs only the memory of what is being read,
and a header that claims more samples than the file holds is found when its end is read.
"""

from __future__ import annotations

import zipfile

import numpy as np

from encspeed_cli.capture.columns import Column
from encspeed_cli.errors import InputError
from encspeed_cli.io.common import CORRUPT, skip_forward


class Header:
    """What a ``.npy`` header says: ``shape``, ``fortran`` order, ``dtype``, and ``offset``
    (bytes before the first sample)."""

    def __init__(self, stream):
        from numpy.lib import format as npy

        version = npy.read_magic(stream)
        read = npy.read_array_header_1_0 if version == (1, 0) else npy.read_array_header_2_0
        self.shape, self.fortran, self.dtype = read(stream)
        self.offset = stream.tell()
        self.size = int(np.prod(self.shape, dtype=object))
        self.nbytes = self.size * self.dtype.itemsize


def open_stream(path: str, member: str | None, archive=None):
    """The stream of a ``.npy`` file, or of ``member`` of the archive (``archive``: the
    ``.npz`` already open, so that thousands of members do not each read its directory)."""
    if member is None:
        return open(path, "rb")
    return (archive or zipfile.ZipFile(path)).open(member)


def header(path: str, member: str | None = None, archive=None) -> Header:
    """The header of a ``.npy`` file, or of ``member`` of an ``.npz`` archive."""
    with open_stream(path, member, archive) as stream:
        return Header(stream)


class NpyColumn(Column):
    """Column ``j`` (None: the whole vector) of a large ``.npy`` array, read on demand.

    Each pass reads the stream in order (inflating an ``.npz`` member again); a read behind
    the last one starts from the beginning. A C-order N x C matrix is read in rows, and
    each column's samples taken from them.
    """

    read_ahead = True  # file reads and zlib release the GIL

    _stream = None

    def __init__(self, path: str, member: str | None, head: Header, j: int | None):
        self.path, self.member, self.head, self.j = path, member, head, j
        shape = head.shape
        self.width = 1 if len(shape) == 1 or j is None else shape[1]
        self.n = head.size // self.width
        self.dtype = head.dtype
        self._pos = 0

    def _byte(self, sample: int) -> int:
        """Where ``sample`` of this column (or its row) starts in the stream, bytes."""
        item = self.dtype.itemsize
        if self.width > 1 and self.head.fortran:
            return self.head.offset + (self.j * self.n + sample) * item
        return self.head.offset + sample * self.width * item

    def _read(self, a: int, b: int) -> np.ndarray:
        step = 1 if self.head.fortran else self.width
        start, want = self._byte(a), (b - a) * step * self.dtype.itemsize
        try:
            if self._stream is None or start < self._pos:
                self.close()
                self._stream, self._pos = open_stream(self.path, self.member), 0
            self._advance(start)
            data = self._stream.read(want)
        except (*CORRUPT, zipfile.BadZipFile, RuntimeError) as exc:
            raise InputError(f"{self.path}: not a readable NumPy file ({exc})") from None
        self._pos += len(data)
        if len(data) < want:
            raise InputError(f"{self.path}: the array ends before the {self.n} samples its "
                             f"header declares: is the file truncated?")
        out = np.frombuffer(data, self.dtype)
        return out if step == 1 else out.reshape(-1, self.width)[:, self.j]

    def _advance(self, target: int) -> None:
        """Move the stream to byte ``target``: a seek in a file, reading (inflating) and
        dropping what is before it in an archive's member."""
        if self.member is None:
            self._stream.seek(target)
            self._pos = target
            return
        self._pos += skip_forward(self._stream, target - self._pos)

    def close(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def __del__(self):
        self.close()


class LazyNpy:
    """A large array of a ``.npy`` file or ``.npz`` member, as
    :func:`~encspeed_cli.io.common.build_capture` takes lazy arrays."""

    def __init__(self, path: str, member: str | None, head: Header):
        self.path, self.member, self.head = path, member, head
        self.shape, self.dtype, self.ndim = tuple(head.shape), head.dtype, len(head.shape)
        self.size = head.size

    def column(self, j: int | None) -> NpyColumn:
        vector = self.ndim == 1 or 1 in self.shape
        return NpyColumn(self.path, self.member, self.head, None if vector else j)
