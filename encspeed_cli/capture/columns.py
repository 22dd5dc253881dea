"""The samples of a channel: an array or a lazy trace (a :class:`Column`, read on demand).

:func:`chunks` walks either in order, :data:`CHUNK` samples at a time (a lazy trace that
decompresses reads its next chunk in a thread meanwhile); a :class:`Window` is a stretch of
another trace, a :class:`Blocks` a trace made block by block (the simulator's) for writers
that can stream it, and a :class:`Spill` a trace written to a temporary file as it comes.
"""


from __future__ import annotations

import os
import threading

import numpy as np

from encspeed_cli.errors import InputError

#: Samples per chunk (4 Mi: 8 MB of int16, 32 MB of float64).
CHUNK = 1 << 22

#: Held around every read of a lazy trace: traces of one file may share one stream (a sigrok
#: archive's probes), and a read-ahead thread reads while the main thread may read too.
_READING = threading.RLock()


def chunks(raw, size: int | None = None):
    """(offset, samples) of ``raw`` (an array or a lazy :class:`Column`) in order, ``size``
    (default :data:`CHUNK`) samples at a time."""
    size = size or CHUNK
    if hasattr(raw, "chunks"):
        yield from raw.chunks(size)
        return
    for a in range(0, len(raw), size):
        yield a, np.asarray(raw[a:a + size])


class Column:
    """A 1-D trace read on demand: slicing reads only the samples asked for.

    Subclasses (one per lazy format) give ``n``, ``dtype`` and ``_read(a, b)``; those whose
    reads decompress or wait on the disk outside the GIL set ``read_ahead``, and
    :meth:`chunks` then reads each next chunk in a thread while the caller works on this one
    (the samples, their order and any error are the same; one more chunk is in memory).
    Those that can read into an array they are given set ``reads_into`` and give
    ``_read_into(a, b, out)``: :meth:`chunks` then reads into two buffers made once, in
    turn, instead of a new array per chunk, whose pages the system would fault in afresh
    (3-6 µs each on this project's machine: a 1e8-sample HDF5 estimate faulted 28 400 pages
    with new arrays, 16 500 with the buffers).
    """

    n: int
    dtype: np.dtype
    ndim = 1
    read_ahead = False
    #: A second read costs little beside the work on the samples (a spill file in the page
    #: cache, not a decompression): the levels then take one rather than keeping a fine
    #: histogram (:class:`~encspeed_cli.signal.levels.LevelsTally`).
    reread_cheap = False
    #: ``_read_into`` fills the buffers :meth:`chunks` gives (see above).
    reads_into = False
    #: ``(low, high)`` state levels the trace has by definition, raw units (a logic probe's
    #: 0 and 1), or None: measured from the samples
    #: (:func:`~encspeed_cli.signal.levels.measure_levels`).
    known_levels = None

    @property
    def shape(self):
        return (self.n,)

    @property
    def size(self) -> int:
        return self.n

    def __len__(self) -> int:
        return self.n

    def _read(self, a: int, b: int) -> np.ndarray:
        raise NotImplementedError

    def _room(self, size: int) -> int:
        """Samples a buffer for reads of ``size`` samples needs (``_read_into(a, b, out)``
        gets one of them and returns samples ``a .. b``: a view of it, or another array)."""
        return size

    def _samples(self, a: int, b: int, out: np.ndarray | None = None) -> np.ndarray:
        with _READING:
            return np.asarray(self._read(a, b) if out is None else self._read_into(a, b, out))

    def __getitem__(self, key):
        if isinstance(key, slice) and key.step in (None, 1):
            a, b, _ = key.indices(self.n)
            return self._samples(a, max(a, b))
        return np.asarray(self)[key]

    def __array__(self, dtype=None, copy=None):
        out = self._samples(0, self.n)
        return out if dtype is None else out.astype(dtype)

    def chunks(self, size: int):
        """(offset, samples) in order, ``size`` samples at a time. With ``reads_into``, a
        caller must be done with a chunk when it asks for the next (it copies what it
        keeps): with read-ahead, the chunk's buffer is filled again from then on."""
        starts = range(0, self.n, size)
        room = self._room(min(size, self.n)) if self.reads_into and len(starts) > 1 else 0
        buffers = [np.empty(room, self.dtype) for _ in range(2)] if room else [None, None]
        if not self.read_ahead or len(starts) < 2:
            for i, a in enumerate(starts):
                yield a, self._samples(a, min(self.n, a + size), buffers[i % 2])
            return
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(1, thread_name_prefix="encspeed-read") as reader:
            ahead = reader.submit(self._samples, 0, min(self.n, size), buffers[0])
            for i, a in enumerate(starts):
                x = ahead.result()
                if a + size < self.n:  # into the buffer of the chunk before this one
                    ahead = reader.submit(self._samples, a + size, min(self.n, a + 2 * size),
                                          buffers[(i + 1) % 2])
                yield a, x


class Window(Column):
    """Samples ``a .. b`` of another trace (array or Column), read on demand."""

    def __init__(self, raw, a: int, b: int):
        self.raw, self.a = raw, a
        self.n, self.dtype = b - a, np.dtype(raw.dtype)
        self.read_ahead = getattr(raw, "read_ahead", False)
        self.reread_cheap = getattr(raw, "reread_cheap", True)  # an array's window: yes
        self.known_levels = getattr(raw, "known_levels", None)  # a window of a logic probe

    def _read(self, a: int, b: int) -> np.ndarray:
        return np.asarray(self.raw[self.a + a:self.a + b])


class Blocks:
    """A trace made block by block (the simulator's), for writers that can stream it.

    Parameters
    ----------
    n : int
        Samples.
    dtype : numpy dtype
    make : callable
        ``make()`` returns an iterator of ``(offset, samples)`` in order.
    """

    def __init__(self, n: int, dtype, make):
        self.n, self.dtype, self.make = n, np.dtype(dtype), make
        self.ndim, self.shape = 1, (n,)

    def array(self) -> np.ndarray:
        """The whole trace in memory."""
        out = np.empty(self.n, self.dtype)
        for offset, x in self.make():
            out[offset:offset + x.size] = x
        return out

    def fill(self, dataset, transposed: bool = False) -> None:
        """Write every block into a dataset of shape (n,) or, transposed, (1, n)."""
        for offset, x in self.make():
            if transposed:
                dataset[0, offset:offset + x.size] = x
            else:
                dataset[offset:offset + x.size] = x


class Spill:
    """Chunks of kept values (edges, their sub-sample times, a band record): in memory while
    few, then spilled to an anonymous temporary file; :meth:`array` gives them all,
    memory-mapped when spilled (pages read only when used).

    Parameters
    ----------
    dtype : numpy dtype
    limit : int
        Values kept in memory before the rest go to the file.
    """

    def __init__(self, dtype, limit: int):
        self.dtype, self.parts, self.size, self.file = np.dtype(dtype), [], 0, None
        self.limit = limit

    def append(self, x: np.ndarray) -> None:
        self.size += int(x.size)
        if self.file is None:
            self.parts.append(x)
            if self.size > self.limit:
                import tempfile

                self.file = tempfile.TemporaryFile()
                for part in self.parts:
                    self.file.write(memoryview(np.ascontiguousarray(part, self.dtype)))
                self.parts = []
        else:
            self.file.write(memoryview(np.ascontiguousarray(x, self.dtype)))  # no copy

    def __bool__(self) -> bool:
        return self.size > 0

    def read(self, a: int, b: int, out: np.ndarray | None = None) -> np.ndarray:
        """Values ``a .. b``, read from the file when spilled (no pages stay mapped); into
        ``out`` (of the dtype, at least ``b - a`` long, its first ``b - a`` returned) when
        given."""
        if self.file is None:
            if len(self.parts) > 1:
                self.parts = [np.concatenate(self.parts)]
            values = self.parts[0][a:b] if self.parts else np.zeros(0, self.dtype)
        elif out is None or not hasattr(os, "preadv"):  # preadv: Linux, BSD, macOS 11 on
            self.file.flush()
            size = self.dtype.itemsize
            values = np.frombuffer(os.pread(self.file.fileno(), (b - a) * size, a * size),
                                   dtype=self.dtype)
        else:
            return self._preadv(a, b, out)
        if out is None:
            return values
        out[:values.size] = values
        return out[:values.size]

    def _preadv(self, a: int, b: int, out: np.ndarray) -> np.ndarray:
        """Values ``a .. b`` read from the file straight into ``out``."""
        self.file.flush()
        size = self.dtype.itemsize
        view, done = memoryview(out[:b - a]).cast("B"), 0
        while done < view.nbytes:  # a read from a file may stop short; the rest is asked again
            got = os.preadv(self.file.fileno(), [view[done:]], a * size + done)
            if got == 0:
                raise InputError(f"a temporary file ends {view.nbytes - done} bytes early")
            done += got
        return out[:b - a]

    def array(self) -> np.ndarray:
        if self.file is None:
            return np.concatenate(self.parts).astype(self.dtype, copy=False) if self.parts \
                else np.zeros(0, self.dtype)
        self.file.flush()
        return np.memmap(self.file, dtype=self.dtype, mode="r", shape=(self.size,))
