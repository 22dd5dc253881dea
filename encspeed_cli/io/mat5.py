"""MATLAB v5 MAT-files (v6 uncompressed, v7 compressed) read with the standard library.

scipy.io reads them too, but importing it costs about 0.3 s (scipy.sparse comes with it),
as much as a whole small estimate, and it inflates every variable whole in memory. This
reader takes what a capture needs and no more:

* numeric and logical arrays, with the type they are stored in (as scipy's
  ``mat_dtype=False``: MATLAB may store a double array of small whole numbers as uint8, and
  a logical one is uint8);
* one level of struct (the simulator's ``truth``) as a dict of arrays;
* everything else (char, cell, sparse, complex, objects) skipped by its declared size.

A variable of more than :data:`~encspeed_cli.io.common.EAGER_LIMIT` samples, or one that
would take the file past :data:`EAGER_BYTES` of eager arrays, is not read here: it becomes
a lazy column that inflates its stream piece by piece on each pass (like a chunked HDF5
dataset), so memory stays flat however much a small file claims to hold. Every size a file
declares is checked against the bytes that really follow; a short stream is a truncated
file, never garbage.
"""

from __future__ import annotations

import struct

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.io.common import ALWAYS_EAGER, EAGER_BYTES, EAGER_LIMIT
from encspeed_cli.io.mat5_streams import LazyMatrix, Mat5Column, _Damaged, _Inflate, _Raw, _Short

__all__ = ["EAGER_BYTES", "LazyMatrix", "Mat5Column", "Var", "read_variables"]

#: Data types of a data element (MAT-file format, table 1-1), as numpy type codes.
_MI = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 9: "f8", 12: "i8",
       13: "u8"}
_MI_MATRIX, _MI_COMPRESSED = 14, 15
#: Array classes read as samples (double, single, int8 .. uint64), and the struct class.
_NUMERIC = set(range(6, 16))
_STRUCT = 2
_COMPLEX = 0x0800
#: Nesting of structs followed (deeper ones are skipped).
_DEPTH = 2


class _Cut(Exception):
    """A vector read as far as a cut file goes (``--allow-truncated``): the last variable."""

    def __init__(self, var):
        self.var = var


def _tag(src, order: str) -> tuple[int, int, bytes | None]:
    """(type, bytes, data of a small element or None) of the next element's tag."""
    tag = src.read(8)
    kind, size = struct.unpack(order + "II", tag)
    if kind >> 16:  # small data element: the size in the upper half, the data in the tag
        size, kind = kind >> 16, kind & 0xFFFF
        if size > 4:
            raise _Damaged("a small data element claims more than 4 bytes")
        return kind, size, tag[4:4 + size]
    return kind, size, None


def _element(src, order: str, limit: int = 1 << 16) -> tuple[int, bytes]:
    """A header element's (type, data) of at most ``limit`` bytes (flags, dims, names)."""
    kind, size, data = _tag(src, order)
    if data is None:
        if size > limit:
            raise _Damaged(f"a header element claims {size} bytes")
        data = src.read(size)
        src.skip(-size % 8)
    return kind, data


class Var:
    """One variable: its name, MATLAB class, dimensions and value (an array, a struct's
    dict, a :class:`Mat5Column`'s place, or None when skipped)."""

    def __init__(self, name: str, cls: int, flags: int, dims: tuple[int, ...]):
        self.name, self.cls, self.flags, self.dims = name, cls, flags, dims
        self.value = None


def _header(src, order: str) -> Var:
    kind, flags = _element(src, order)
    if kind != 6 or len(flags) < 8:
        raise _Damaged("a matrix without array flags")
    word = struct.unpack(order + "I", flags[:4])[0]
    kind, dims = _element(src, order, limit=4 * 32)
    if kind != 5 or len(dims) < 8 or len(dims) % 4:
        raise _Damaged("a matrix without dimensions")
    dims = struct.unpack(order + f"{len(dims) // 4}i", dims)
    if min(dims) < 0:
        raise _Damaged("a matrix with a negative dimension")
    _, name = _element(src, order, limit=1 << 12)
    return Var(name.decode("latin-1"), word & 0xFF, word & 0xFF00, tuple(dims))


def _matrix(src, order: str, size: int, budget: list, place=None, depth: int = 0,
            cut_ok: bool = False) -> Var:
    """One miMATRIX of ``size`` bytes from ``src``, its end skipped to. Data too large to
    read now goes to ``place(var, dtype, count)`` (top level), or is skipped (in a struct).
    A vector that ends early is kept as far as it goes where ``cut_ok`` (raising _Cut)."""
    end = src.used + size
    var = _header(src, order)
    count = 1
    for d in var.dims:
        count *= d
    if var.cls in _NUMERIC and not var.flags & _COMPLEX:
        kind, nbytes, small = _tag(src, order)
        if kind not in _MI or nbytes != count * np.dtype(_MI[kind]).itemsize:
            raise _Damaged(f"variable {var.name!r} holds {nbytes} bytes of data for "
                           f"{'x'.join(map(str, var.dims))} samples")
        if small is None and nbytes > end - src.used:
            raise _Damaged(f"variable {var.name!r} runs past its own end")
        dtype = np.dtype(_MI[kind]).newbyteorder(order)
        if small is not None or count <= ALWAYS_EAGER or (count <= EAGER_LIMIT and
                                                        nbytes <= budget[0]):
            budget[0] -= nbytes
            value = np.frombuffer(small, dtype).copy() if small is not None else _eager(
                src, dtype, count, var, cut_ok)
            var.value = value.reshape(var.dims, order="F")
        elif place is not None:
            place(var, dtype, count)
            return var
    elif var.cls == _STRUCT and depth < _DEPTH:
        var.value = _struct(src, order, budget, var, depth, cut_ok)
    if src.used > end:
        raise _Damaged(f"variable {var.name!r} holds more than its size says")
    src.skip(end - src.used)
    return var


def _eager(src, dtype: np.dtype, count: int, var: Var, cut_ok: bool) -> np.ndarray:
    out = np.empty(count, dtype)
    try:
        src.read_into(memoryview(out.reshape(-1).view(np.uint8)))
    except _Short as exc:
        if not cut_ok or len(var.dims) != 2 or 1 not in var.dims:
            raise
        kept = getattr(exc, "got", 0) // dtype.itemsize  # a vector, as far as it goes
        var.value = out[:kept].reshape((-1, 1) if var.dims[1] == 1 else (1, -1))
        raise _Cut(var) from None
    src.skip(-out.nbytes % 8)
    return out


def _struct(src, order: str, budget: list, var: Var, depth: int, cut_ok: bool) -> dict:
    """A 1 x 1 struct's numeric fields by name (a struct array gives no fields)."""
    _, width = _element(src, order)
    width = struct.unpack(order + "i", width[:4].ljust(4, b"\0"))[0]
    _, names = _element(src, order)
    if width <= 0 or len(names) % width:
        raise _Damaged(f"struct {var.name!r} has damaged field names")
    fields = [names[i:i + width].split(b"\0", 1)[0].decode("latin-1")
              for i in range(0, len(names), width)]
    count = int(np.prod(var.dims))
    if count != 1:
        return {}
    out = {}
    for field in fields:
        kind, size, _ = _tag(src, order)
        if kind != _MI_MATRIX:
            raise _Damaged(f"a field of struct {var.name!r} is not a matrix")
        if size:
            value = _matrix(src, order, size, budget, None, depth + 1, cut_ok).value
            if isinstance(value, np.ndarray):
                out[field] = value
    return out


def read_variables(path: str, allow_truncated: bool = False) -> list[Var]:
    """The variables of a v5 MAT-file, in file order (see the module's notes); a compressed
    vector cut short is kept as far as it goes where ``allow_truncated``.

    Raises
    ------
    InputError
        For a file whose structure is damaged or shorter than it declares.
    """
    from encspeed_cli.io import common

    try:
        with open(path, "rb") as f:
            return _variables(path, f, allow_truncated)
    except _Short as exc:
        if allow_truncated:
            raise InputError(f"{path}: the MAT-file is truncated ({exc}) where only a whole "
                             f"compressed vector can be read") from None
        common.cut_short(path, f"the MAT-file is truncated ({exc})", allow_truncated)
        raise AssertionError("cut_short raises unless truncation is allowed") from None
    except _Damaged as exc:
        raise InputError(f"{path}: not a readable MAT-file ({exc}); check that it was "
                         f"written completely") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read it ({exc.strerror or exc})") from None


def _variables(path: str, f, allow_truncated: bool) -> list[Var]:
    head = f.read(128)
    total = f.seek(0, 2)
    if len(head) < 128:
        raise _Damaged("the file is shorter than its header")
    order = {b"IM": "<", b"MI": ">"}.get(head[126:128])
    if order is None:
        raise _Damaged("no byte-order mark in the header")
    out, budget, at = [], [EAGER_BYTES], 128
    while total - at >= 8:
        top = _Raw(f, at, total - at)
        kind, size, small = _tag(top, order)
        if small is not None:
            raise _Damaged(f"the element at byte {at} has no size")
        whole = size <= total - at - 8
        if not whole:
            if kind != _MI_COMPRESSED or not allow_truncated:
                raise _Short(f"the element at byte {at} claims {size} bytes, more than the "
                             f"file holds")
            size = total - at - 8  # inflated as far as it goes
        start = at + 8
        src = _Inflate(f, start, size, whole) if kind == _MI_COMPRESSED else \
            _Raw(f, start, size)
        if kind == _MI_COMPRESSED:
            kind, inner, _ = _tag(src, order)
        else:
            inner = size
        if kind == _MI_MATRIX and inner:
            def place(var, dtype, count, src=src, start=start, size=size, whole=whole):
                var.value = LazyMatrix.at(path, (start, size, isinstance(src, _Inflate),
                                                 src.used, whole), var.dims, dtype)
            try:
                out.append(_matrix(src, order, inner, budget, place, cut_ok=allow_truncated))
                if not isinstance(out[-1].value, LazyMatrix):
                    src.check()  # what was read of a compressed variable: its checksum
            except _Cut as cut:
                from encspeed_cli.io.common import cut_short

                cut_short(path, f"variable {cut.var.name!r} ends after "
                                f"{cut.var.value.size} of its {'x'.join(map(str, cut.var.dims))} "
                                f"samples", allow_truncated)
                return out + [cut.var]
        at = start + size
    return out
