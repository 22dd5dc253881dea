"""WAV captures (a sound-card DAQ) read with the standard library: RIFF or RF64, PCM of
8, 16, 24 or 32 bits or IEEE float of 32 or 64, plain or WAVE_FORMAT_EXTENSIBLE.

The header is checked against itself and against the file: the block size must be the
channels' samples, the data must be in the file (a copy cut short is truncated, see
:func:`~encspeed_cli.io.common.cut_short`). Samples are read as scipy.io.wavfile gives them
(24-bit left-justified in int32), so full scale is 1.0 through the same gains; a large data
chunk is read lazily, a block of frames at a time. Reading needs no scipy.io import (0.3 s).
"""

from __future__ import annotations

import struct

import numpy as np

from encspeed_cli.capture.columns import Column
from encspeed_cli.errors import InputError
from encspeed_cli.base.fastpaths import library_path
from encspeed_cli.base.files import atomic_output
from encspeed_cli.io import common

_PCM, _FLOAT, _EXTENSIBLE = 1, 3, 0xFFFE
_DTYPES = {(_PCM, 8): "u1", (_PCM, 16): "<i2", (_PCM, 24): "<i4", (_PCM, 32): "<i4",
           (_FLOAT, 32): "<f4", (_FLOAT, 64): "<f8"}


def is_wav(head: bytes) -> bool:
    """A RIFF (or RF64) container of WAVE data."""
    return head[:4] in (b"RIFF", b"RF64") and head[8:12] == b"WAVE"


class Layout:
    """Where a WAV file's samples are: ``offset`` and ``frames`` of ``channels`` samples of
    ``bits`` each (``dtype`` as read), at ``rate`` Hz."""

    def __init__(self, path: str, fmt: bytes, offset: int, size: int, total: int,
                 allow_truncated: bool = False):
        if len(fmt) < 16:
            raise InputError(f"{path}: not a readable WAV file (its fmt chunk is {len(fmt)} "
                             f"bytes)")
        code, channels, rate, _, align, bits = struct.unpack("<HHIIHH", fmt[:16])
        if code == _EXTENSIBLE and len(fmt) >= 26:
            code = struct.unpack("<H", fmt[24:26])[0]  # the sub-format GUID's first field
        if (code, bits) not in _DTYPES:
            raise InputError(f"{path}: a WAV of format {code} with {bits}-bit samples: "
                             f"encspeed reads PCM of 8, 16, 24 or 32 bits and float of 32 or 64")
        if not 1 <= channels <= common.MAX_CHANNELS:
            raise InputError(f"{path}: a WAV header of {channels} channels")
        if align != channels * bits // 8:
            raise InputError(f"{path}: a WAV frame of {align} bytes for {channels} "
                             f"channel(s) of {bits} bits: a damaged header")
        if not rate:
            raise InputError(f"{path}: the WAV header gives a sample rate of 0 Hz")
        self.channels, self.rate, self.bits, self.align = channels, rate, bits, align
        self.dtype, self.offset = np.dtype(_DTYPES[code, bits]), offset
        there = max(0, total - offset)
        if size > there:
            common.cut_short(path, f"the WAV file is truncated: its header promises {size} "
                                   f"bytes of samples and it holds {there}", allow_truncated)
        elif size % align:
            common.cut_short(path, f"the WAV data ({size} bytes) ends inside a frame of "
                                   f"{align} bytes", allow_truncated)
        self.frames = min(size, there) // align

    def decode(self, raw: bytes) -> np.ndarray:
        """Frames as an (n, channels) array of :attr:`dtype`."""
        if self.bits != 24:
            return np.frombuffer(raw, self.dtype).reshape(-1, self.channels)
        wide = np.zeros((len(raw) // 3, 4), np.uint8)  # left-justified, as scipy reads it
        wide[:, 1:] = np.frombuffer(raw, np.uint8).reshape(-1, 3)
        return wide.view("<i4").reshape(-1, self.channels)


def layout(path: str, allow_truncated: bool = False) -> Layout:
    """The samples' place and format, from the RIFF (or RF64) chunks of ``path`` (whose data
    may end early where ``allow_truncated``)."""
    with open(path, "rb") as f:
        total = f.seek(0, 2)
        f.seek(0)
        head = f.read(12)
        if len(head) < 12 or head[8:12] != b"WAVE":
            raise InputError(f"{path}: not a readable WAV file (no RIFF/WAVE header)")
        fmt, big = None, None
        while True:
            tag = f.read(8)
            if len(tag) < 8:
                raise InputError(f"{path}: not a readable WAV file: no data chunk" + (
                    "" if fmt else " and no fmt chunk") + "; is the file truncated?")
            name, size = tag[:4], struct.unpack("<I", tag[4:])[0]
            if name == b"ds64":  # RF64: the 64-bit sizes
                body = f.read(size)
                big = struct.unpack("<Q", body[8:16])[0] if len(body) >= 16 else None
                f.seek(size % 2, 1)
            elif name == b"fmt ":
                fmt = f.read(min(size, 1 << 10))
                f.seek(size - len(fmt) + size % 2, 1)
            elif name == b"data":
                if fmt is None:
                    raise InputError(f"{path}: not a readable WAV file: its data comes before "
                                     f"any fmt chunk")
                size = big if head[:4] == b"RF64" and size == 0xFFFFFFFF and big else size
                return Layout(path, fmt, f.tell(), size, total, allow_truncated)
            else:
                f.seek(size + size % 2, 1)


class WavColumn(Column):
    """Channel ``j`` of a large WAV file, read a block of frames at a time."""

    read_ahead = True  # file reads release the GIL

    def __init__(self, path: str, where: Layout, j: int):
        self.path, self.where, self.j = path, where, j
        self.n, self.dtype = where.frames, where.dtype

    def _read(self, a: int, b: int) -> np.ndarray:
        w = self.where
        with open(self.path, "rb") as f:
            f.seek(w.offset + a * w.align)
            raw = f.read((b - a) * w.align)
        if len(raw) < (b - a) * w.align:
            raise InputError(f"{self.path}: the WAV file ends early: is it still being written?")
        return np.ascontiguousarray(w.decode(raw)[:, self.j])


def read_wav(path: str, allow_truncated: bool = False):
    """A WAV file: channels ``ch0``, ``ch1``, ...; full scale is 1.0 (signed PCM over
    2^(bits-1) as read, 8-bit PCM unsigned and offset by half, float as it is); one cut
    short is refused unless ``allow_truncated``."""
    w = layout(path, allow_truncated)
    if library_path("wav"):  # scipy's reader, memory-mapped where it can be
        arrays = _scipy_read(path, w)
    elif w.frames * w.align <= common.EAGER_BYTES and w.frames <= common.EAGER_LIMIT:
        with open(path, "rb") as f:
            f.seek(w.offset)
            data = w.decode(f.read(w.frames * w.align))
        arrays = {f"ch{j}": data[:, j] for j in range(w.channels)}
    else:
        arrays = {f"ch{j}": WavColumn(path, w, j) for j in range(w.channels)}
    kind = w.dtype
    gain = 1.0 / 128 if kind == np.uint8 else \
        1.0 / (np.iinfo(kind).max + 1) if kind.kind == "i" else 1.0
    offset = -1.0 if kind == np.uint8 else 0.0
    return common.build_capture(path, arrays, {"fs": float(w.rate), "scale": gain,
                                               "offset": offset}, source="the WAV header")


def _scipy_read(path: str, w: Layout) -> dict:
    """The channels as ``scipy.io.wavfile.read`` gives them (memory-mapped but for 24-bit
    PCM, which it cannot map)."""
    import scipy.io.wavfile

    _, data = scipy.io.wavfile.read(path, mmap=w.bits != 24)
    data = data.reshape(len(data), -1)
    return {f"ch{j}": data[:, j] for j in range(data.shape[1])}


def write_wav(path: str, arrays: dict, scalars: dict, truth: dict | None = None) -> None:
    """int16 traces as they are, float traces scaled by 1/10 V (so +-10 V is full scale)."""
    import scipy.io.wavfile

    data = np.column_stack([a if a.dtype == np.int16 else np.clip(a / 10.0, -1, 1)
                            .astype(np.float32) for a in arrays.values()])
    with atomic_output(path, mode=None) as tmp:
        scipy.io.wavfile.write(tmp, int(round(scalars["fs"])), data.squeeze())
