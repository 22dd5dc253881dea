"""sigrok ``.sr`` logic-analyzer captures, read with the standard library.

A ``.sr`` file is a zip archive: a ``metadata`` text file (``samplerate``, ``unitsize``,
``probeN = name``) and raw chunks ``logic-1`` or ``logic-1-1``, ``logic-1-2``, ... holding one
sample per ``unitsize`` bytes, probe N in bit N-1. Each probe is a channel named by its probe
name, read lazily, one chunk at a time, as 0/1 levels.
"""

from __future__ import annotations

import re
import zipfile

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.capture import Column
from encspeed_cli.io.common import CORRUPT, ZIP_SIGNATURE, build_capture

_RATE = re.compile(r"^\s*([0-9.]+)\s*([kMG]?)(?:Hz)?\s*$", re.IGNORECASE)
_SCALE = {"": 1.0, "k": 1e3, "m": 1e6, "g": 1e9}


def is_sr(head: bytes) -> bool:
    """A zip archive (a session file is one)."""
    return head[:4] == ZIP_SIGNATURE


def parse_samplerate(text: str) -> float:
    """``12 MHz``, ``1 MHz``, ``24 kHz`` or ``48000`` as Hz."""
    m = _RATE.match(text)
    if not m:
        raise InputError(f"sigrok samplerate {text!r} is not a rate: give fs=HZ")
    return float(m.group(1)) * _SCALE[m.group(2).lower()]


def _metadata(text: str) -> dict:
    device = {}
    section = None
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[]")
        elif "=" in line and section and section.startswith("device"):
            key, value = (p.strip() for p in line.split("=", 1))
            device[key] = value
    return device


class _Chunks:
    """The logic chunks of a .sr archive, decompressed one at a time."""

    def __init__(self, path: str, names: list[str], unitsize: int):
        self.zip = zipfile.ZipFile(path)
        self.names, self.unitsize = names, unitsize
        sizes = [self.zip.getinfo(n).file_size // unitsize for n in names]
        self.starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.n = int(self.starts[-1])
        self._cached = (None, None)
        self.dtype = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}[unitsize]

    def words(self, i: int) -> np.ndarray:
        if self._cached[0] != i:
            try:
                raw = self.zip.read(self.names[i])
            except CORRUPT as exc:  # read while scanning: a damaged member shows only now
                raise InputError(f"{self.zip.filename}: logic chunk {self.names[i]!r} is "
                                 f"damaged ({exc})") from None
            self._cached = (i, np.frombuffer(raw, dtype=self.dtype))
        return self._cached[1]

    def read(self, a: int, b: int) -> np.ndarray:
        parts = []
        first = int(np.searchsorted(self.starts, a, side="right") - 1)
        for i in range(max(first, 0), len(self.names)):
            s, e = int(self.starts[i]), int(self.starts[i + 1])
            if s >= b:
                break
            if e > a:
                parts.append(self.words(i)[max(a, s) - s:min(b, e) - s])
        return np.concatenate(parts) if parts else np.zeros(0, self.dtype)


class ProbeColumn(Column):
    """One probe of a .sr capture as 0/1 (uint8)."""

    def __init__(self, chunks: _Chunks, bit: int):
        self.source, self.bit = chunks, bit
        self.n, self.dtype = chunks.n, np.dtype(np.uint8)

    def _read(self, a: int, b: int) -> np.ndarray:
        return ((self.source.read(a, b) >> self.bit) & 1).astype(np.uint8)


def read_sr(path: str):
    """Read a sigrok session file: one lazy 0/1 channel per probe, named by the probe."""
    try:
        z = zipfile.ZipFile(path)
        meta = _metadata(z.read("metadata").decode("utf-8", "replace"))
    except CORRUPT as exc:
        raise InputError(f"{path}: not a readable sigrok .sr file ({exc})") from None
    base = meta.get("capturefile", "logic-1")
    names = sorted((n for n in z.namelist() if n == base or n.startswith(base + "-")),
                   key=lambda n: int(n.rsplit("-", 1)[1]) if n != base else 0)
    if not names:
        raise InputError(f"{path}: no logic data ({base}) in the archive")
    unitsize = int(meta.get("unitsize", "1"))
    try:
        chunks = _Chunks(path, names, unitsize)
    except KeyError:
        raise InputError(f"{path}: unitsize {unitsize} is not 1, 2, 4 or 8 bytes") from None
    probes = sorted(((int(k[5:]), v) for k, v in meta.items() if re.fullmatch(r"probe\d+", k)))
    arrays = {name or str(num): ProbeColumn(chunks, num - 1) for num, name in probes}
    scalars = {}
    if "samplerate" in meta:
        scalars["samplerate"] = parse_samplerate(meta["samplerate"])
    source = f"samplerate = {meta['samplerate']} in the metadata" if scalars else None
    return build_capture(path, arrays, scalars, source=source)
