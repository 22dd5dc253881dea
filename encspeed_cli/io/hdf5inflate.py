"""A deflated HDF5 vector read on two cores: its chunks inflated by threads.

h5py reads a dataset under one lock, so its chunks are inflated one after another on one
core. A chunk's stored bytes can be read as they are (``read_direct_chunk``, in the calling
thread, which may hold h5py's lock) and inflated by :mod:`~encspeed_cli.io.inflate` (ISA-L or
zlib), which runs outside the GIL: two threads then inflate two chunks at a time.
Only the layout HDF5 writers use for traces is taken (a chunked vector, every chunk
written, filtered by deflate alone or by shuffle then deflate); anything else (other
filters, a chunk stored unfiltered, unwritten chunks, a matrix) returns None, and h5py
reads it as before, and so does a type stored other than as its dtype (fewer bits, a bit
offset, padding). Every sample is the one h5py gives: the filters are undone exactly. A
chunk that inflates to another size than its chunk's is damage: RuntimeError, which the
reader reports as an unreadable file (h5py would fill the rest with whatever memory held).

The threads touch nothing of h5py, and no collection of Python's garbage runs while they
work: one in a thread could free an h5py object, which needs the lock h5py's iterations hold
in the calling thread, and wait for it forever. Callers do not read while iterating a file.
"""

from __future__ import annotations

import math

import numpy as np

from encspeed_cli.io import inflate as _inflate

#: HDF5's filter identifiers for the two filters undone here.
SHUFFLE, DEFLATE = 2, 1
#: Threads inflating chunks.
THREADS = 2


def read_vector(obj) -> np.ndarray | None:
    """Every sample of the h5py dataset ``obj`` (a vector: N, 1 x N or N x 1) as a 1-D array
    of its dtype, inflated on :data:`THREADS` threads; None when h5py must read it."""
    axis, chunks = _layout(obj)
    if chunks is None:
        return None
    dtype = obj.dtype  # every h5py call here, in this thread: the threads touch no h5py
    out = np.empty(obj.shape[axis], dtype)
    shuffled = _filters(obj) == [SHUFFLE, DEFLATE]
    width = obj.chunks[axis]

    size = width * dtype.itemsize

    def inflate(offset, stored):
        unzip = _inflate.decompressobj()
        raw = unzip.decompress(stored, size + 1)  # a bomb stops at one byte too many
        if len(raw) != size:
            raise RuntimeError(f"a chunk at sample {offset[axis]} inflates to "
                               f"{'more' if len(raw) > size else len(raw)} bytes, not {size}")
        if not unzip.eof:  # its zlib checksum missing: nothing vouches for these bytes
            raise RuntimeError(f"a chunk at sample {offset[axis]} ends before its checksum")
        start = offset[axis]
        stop = min(start + width, out.size)
        if shuffled:
            _unshuffle_into(raw, dtype, out[start:stop])
        else:
            out[start:stop] = np.frombuffer(raw, dtype)[:stop - start]

    import gc
    from concurrent.futures import ThreadPoolExecutor

    collecting = gc.isenabled()
    gc.disable()  # a collection in a thread may free an h5py object, which takes h5py's lock
    try:
        with ThreadPoolExecutor(THREADS, thread_name_prefix="encspeed-inflate") as pool:
            pending = []
            for offset in chunks:  # read here: h5py's lock may be held by this thread
                mask, stored = obj.id.read_direct_chunk(offset)
                if mask:
                    raise _Unfiltered
                pending.append(pool.submit(inflate, offset, stored))
            for done in pending:
                done.result()
    except (_Unfiltered, *_inflate.ERRORS):
        return None
    finally:
        if collecting:
            gc.enable()
    return out


class _Unfiltered(Exception):
    """A chunk this module does not undo (a filter skipped, an unexpected size)."""


def _layout(obj):
    """(the vector's axis, every chunk's offset) of a chunked vector whose chunks are all
    written and filtered as taken here; (None, None) otherwise."""
    shape = obj.shape
    if obj.chunks is None or len(shape) not in (1, 2) or (len(shape) == 2 and min(shape) != 1):
        return None, None
    if _filters(obj) not in ([DEFLATE], [SHUFFLE, DEFLATE]):
        return None, None
    from h5py import h5t

    if obj.id.get_type() != h5t.py_create(obj.dtype):
        return None, None  # stored with fewer bits, an offset or padding: h5py converts
    axis = int(np.argmax(shape)) if len(shape) == 2 else 0
    width = obj.chunks[axis]
    count = math.ceil(shape[axis] / width)
    if obj.id.get_num_chunks() != count:
        return None, None
    offsets = [tuple(0 if d != axis else i * width for d in range(len(shape)))
               for i in range(count)]
    return axis, offsets


def _filters(obj) -> list[int]:
    plist = obj.id.get_create_plist()
    return [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]


def _unshuffle_into(raw: bytes, dtype, dst: np.ndarray) -> None:
    """HDF5's shuffle undone into ``dst`` (contiguous, of ``dtype``): the chunk ``raw``
    holds every value's first byte, then every second byte, and so on; each byte plane is
    copied to its place in every value, one strided copy per byte (a transposed copy of
    the planes, numpy's way, takes 8-10 times as long, 0.10 s for 1e7 int16)."""
    size = dtype.itemsize
    planes = np.frombuffer(raw, np.uint8).reshape(size, -1)
    values = dst.view(np.uint8).reshape(-1, size)
    for j in range(size):
        values[:, j] = planes[j, :values.shape[0]]
