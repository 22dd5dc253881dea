"""The bytes of a v5 MAT-file element, read in order from the file (:class:`_Raw`) or
inflated from a compressed element (:class:`_Inflate`), and the lazy columns that read a
large variable's samples from them on each pass (:class:`Mat5Column`, :class:`LazyMatrix`).
"""

from __future__ import annotations

import zlib

import numpy as np

from encspeed_cli.capture.columns import Column
from encspeed_cli.errors import InputError

#: Compressed bytes fed to the inflater at a time.
_IN = 1 << 16
#: Inflated bytes read past what is used to reach a stream's end and its checksum.
CHECK_LIMIT = 1 << 20


class _Damaged(Exception):
    """The file's structure is broken: turned into one InputError by :func:`read_variables`."""


class _Short(_Damaged):
    """The file ends before the data it declares."""


class _Raw:
    """Bytes ``start .. start + size`` of an open file, read in order; ``used`` counts them."""

    def __init__(self, f, start: int, size: int):
        self.f, self.left, self.used = f, size, 0
        f.seek(start)

    def _take(self, n: int) -> None:
        if n > self.left:
            raise _Short("an element runs past the end of the file")
        self.left -= n
        self.used += n

    def read(self, n: int) -> bytes:
        self._take(n)
        data = self.f.read(n)
        if len(data) < n:
            raise _Short("the file ends inside an element")
        return data

    def skip(self, n: int) -> None:
        self._take(n)
        self.f.seek(n, 1)

    def read_into(self, out: memoryview) -> None:
        self._take(len(out))
        if self.f.readinto(out) < len(out):
            raise _Short("the file ends inside an array")

    def check(self, limit: int = 0) -> None:
        """Nothing: an element stored as it is has no checksum (see :meth:`_Inflate.check`)."""

    def close(self) -> None:
        self.f.close()


class _Inflate:
    """The zlib stream of a compressed element, inflated in order and never further than
    asked (a stream that would inflate to gigabytes costs only what is read of it)."""

    def __init__(self, f, start: int, size: int, whole: bool = True):
        self.raw, self.z, self.tail, self.used = _Raw(f, start, size), zlib.decompressobj(), \
            b"", 0
        self.whole = whole  # False: the element is cut short by the file's end

    def _some(self, want: int) -> bytes:
        """Up to ``want`` inflated bytes: at least one, or none once the stream has ended
        (a call after that raises _Short)."""
        while True:
            drained = False
            if not self.tail:
                if self.z.eof:
                    raise _Short("the compressed stream ends early: is the file truncated?")
                if self.raw.left:
                    self.tail = self.raw.read(min(_IN, self.raw.left))
                else:  # all fed: what the inflater still holds
                    drained = True
            try:
                out = self.z.decompress(self.tail, want)
            except zlib.error as exc:
                raise _Damaged(f"the compressed stream is damaged ({exc})") from None
            self.tail = self.z.unconsumed_tail
            if out or self.z.eof:  # at the stream's end: nothing (the next call is _Short)
                self.used += len(out)
                return out
            if drained:
                raise _Short("the compressed stream ends early: is the file truncated?")

    def read(self, n: int) -> bytes:
        parts = []
        while n > 0:
            parts.append(self._some(n))
            n -= len(parts[-1])
        return b"".join(parts)

    def skip(self, n: int) -> None:
        while n > 0:
            n -= len(self._some(min(n, 1 << 20)))

    def read_into(self, out: memoryview) -> int:
        """Fill ``out``; a stream that ends first raises _Short with ``got``, the bytes
        filled."""
        at = 0
        while at < len(out):
            try:  # in pieces: never a second copy of a large array
                part = self._some(min(len(out) - at, 1 << 20))
            except _Short as exc:
                exc.got = at
                raise
            out[at:at + len(part)] = part
            at += len(part)
        return at

    def check(self, limit: int = CHECK_LIMIT) -> None:
        """Inflate the rest of the stream, when it ends within ``limit`` more bytes, so that
        zlib's checksum of everything inflated is verified: a flipped bit that still
        inflates is damage (_Damaged), not other samples. A stream that goes on further is
        left unchecked after those ``limit`` bytes."""
        try:
            while not self.z.eof and limit > 0:
                limit -= len(self._some(min(limit, 1 << 20)))
        except _Short:
            if self.whole:  # inside the bytes the element declares: damage
                raise _Damaged("the compressed stream ends before its checksum") from None
            # a file cut short (--allow-truncated): no checksum to check

    def close(self) -> None:
        self.raw.close()


class Mat5Column(Column):
    """One trace of a large v5 variable, read on demand.

    Each pass reads the element again from the file (inflating it for a compressed one),
    in order; a read behind the last one starts again from the element's beginning.

    Parameters
    ----------
    path : str
    start, size : int
        The element's data in the file (bytes).
    compressed : bool
    offset : int
        Bytes of the element's (inflated) contents before the array's first sample of
        column ``j``.
    n : int
        Samples.
    dtype : numpy.dtype
    whole : bool
        False for an element the file's end cuts short (``--allow-truncated``).
    last : bool
        The column ends the element's stream (a vector, or a matrix's last column): a read
        of its last sample checks the stream's zlib checksum. A read that stops before it
        (a time window) or a column before it checks nothing.
    """

    read_ahead = True  # zlib inflates outside the GIL

    _src = None

    def __init__(self, path: str, start: int, size: int, compressed: bool, offset: int,
                 n: int, dtype: np.dtype, whole: bool = True, last: bool = True):
        self.path, self.start, self.span, self.compressed = path, start, size, compressed
        self.offset, self.n, self.dtype, self.whole = offset, n, dtype, whole
        self.last = last
        self._src, self._at = None, 0

    def _open(self):
        f = open(self.path, "rb")
        src = _Inflate(f, self.start, self.span, self.whole) if self.compressed else \
            _Raw(f, self.start, self.span)
        src.skip(self.offset)
        self._src, self._at = src, 0

    def _read(self, a: int, b: int) -> np.ndarray:
        item = self.dtype.itemsize
        try:
            if self._src is None or a < self._at:
                self.close()
                self._open()
            self._src.skip((a - self._at) * item)
            out = np.empty(b - a, self.dtype)
            self._src.read_into(memoryview(out.view(np.uint8)))
            if b == self.n and self.last:
                self._src.check()  # the end of the stream: its checksum
        except _Damaged as exc:
            self.close()  # where the stream stands is unknown: a next read starts again
            raise InputError(f"{self.path}: not a readable MAT-file ({exc})") from None
        self._at = b
        return out

    def close(self) -> None:
        if self._src is not None:
            self._src.close()
            self._src = None

    def __del__(self):
        self.close()


class LazyMatrix:
    """A large vector or N x C matrix of a v5 file, as :func:`~encspeed_cli.io.common.
    build_capture` takes lazy arrays: ``shape``, ``dtype`` and ``column(j)``."""

    def __init__(self, columns: list, shape: tuple[int, ...], dtype: np.dtype):
        self.columns, self.shape, self.dtype = columns, shape, dtype
        self.ndim, self.size = len(shape), columns[0].n * len(columns)

    @classmethod
    def at(cls, path: str, where: tuple, dims: tuple[int, ...], dtype: np.dtype):
        """The columns of an array whose first sample is at ``where`` = (element start,
        element size, compressed, offset, whole: False for an element the file's end cuts
        short); None for an array of more than two dimensions."""
        if len(dims) != 2:
            return None
        start, size, compressed, offset, whole = where
        n, width = (dims[0] * dims[1], 1) if 1 in dims else dims
        return cls([Mat5Column(path, start, size, compressed, offset + j * n * dtype.itemsize,
                               n, dtype, whole, last=j == width - 1) for j in range(width)],
                   tuple(dims), dtype)

    def column(self, j: int | None) -> "Mat5Column":
        return self.columns[0 if j is None else j]
