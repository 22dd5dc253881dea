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

from encspeed_cli.errors import InputError, Param
from encspeed_cli.capture.columns import Column
from encspeed_cli.io.common import CORRUPT, ZIP_SIGNATURE, build_capture, skip_forward

_RATE = re.compile(r"^\s*([0-9.]+)\s*([kMG]?)(?:Hz)?\s*$", re.IGNORECASE)
_SCALE = {"": 1.0, "k": 1e3, "m": 1e6, "g": 1e9}


def is_sr(head: bytes) -> bool:
    """A zip archive (a session file is one)."""
    return head[:4] == ZIP_SIGNATURE


def parse_samplerate(text: str) -> float:
    """``12 MHz``, ``1 MHz``, ``24 kHz`` or ``48000`` as Hz."""
    m = _RATE.match(text)
    try:
        return float(m.group(1)) * _SCALE[m.group(2).lower()]
    except (AttributeError, ValueError):  # no match, or "1.2.3"
        raise InputError(f"sigrok samplerate {text!r} is not a rate: give ",
                         Param("fs", "HZ")) from None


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


#: The largest metadata member read (bytes): sigrok's is a few hundred.
METADATA_LIMIT = 1 << 20
#: A logic chunk larger than this (bytes, inflated) is read piece by piece, not held whole.
MEMBER_LIMIT = 1 << 26
#: Word changes beyond which a whole-capture survey gives up (9 bytes each at unitsize 1).
#: Words read at a time when the changes are listed.
CHANGES_BLOCK = 1 << 22
CHANGES_LIMIT = 1 << 23
_WORDS = {1: np.uint8, 2: np.uint16, 4: np.uint32, 8: np.uint64}


class _Chunks:
    """The logic chunks of a .sr archive, inflated in order: a chunk of sigrok's own size
    (a few MB) is held while it is read, a larger one is streamed, so that memory follows
    what is asked for, not what a member claims to inflate to."""

    def __init__(self, path: str, names: list[str], unitsize: int):
        self.zip, self.path = zipfile.ZipFile(path), path
        self.names, self.unitsize, self.dtype = names, unitsize, _WORDS[unitsize]
        sizes = [self.zip.getinfo(n).file_size for n in names]
        odd = [n for n, size in zip(names, sizes) if size % unitsize]
        if odd:
            raise InputError(f"{path}: logic chunk {odd[0]!r} is not a whole number of "
                             f"{unitsize}-byte samples")
        self.starts = np.concatenate([[0], np.cumsum(sizes) // unitsize]).astype(np.int64)
        self.n = int(self.starts[-1])
        self._cached, self._stream = (None, None), None

    def _damaged(self, i: int, exc) -> InputError:
        return InputError(f"{self.path}: logic chunk {self.names[i]!r} is damaged ({exc})")

    def words(self, i: int, a: int, b: int) -> np.ndarray:
        """Samples ``a .. b`` of chunk ``i`` (indices within the chunk)."""
        try:
            if int(self.starts[i + 1] - self.starts[i]) * self.unitsize <= MEMBER_LIMIT:
                if self._cached[0] != i:
                    self._cached = (i, np.frombuffer(self.zip.read(self.names[i]), self.dtype))
                return self._cached[1][a:b]
            return self._streamed(i, a, b)
        except (*CORRUPT, zipfile.BadZipFile) as exc:  # a damaged member shows only now
            raise self._damaged(i, exc) from None
        except RuntimeError as exc:  # zipfile: an encrypted member
            raise self._damaged(i, exc) from None

    def _streamed(self, i: int, a: int, b: int) -> np.ndarray:
        size = self.unitsize
        if self._stream is None or self._stream[0] != i or self._stream[2] > a:
            self._stream = (i, self.zip.open(self.names[i]), 0)
        _, member, at = self._stream
        skip_forward(member, (a - at) * size)
        data = member.read((b - a) * size)
        if len(data) < (b - a) * size:
            raise self._damaged(i, "it ends before its declared size")
        self._stream = (i, member, b)
        return np.frombuffer(data, self.dtype)

    def changes(self):
        """Every change of the words over the whole capture, from one read: ``(index, words,
        first)``, the samples at which the word changes (int64), the new words there, and
        the first word; None when there are more than :data:`CHANGES_LIMIT` (a survey then
        reads blocks). Kept for the other probes of the file."""
        if not hasattr(self, "_changes"):
            self._changes = self._all_changes()
        return self._changes

    def _all_changes(self):
        """The changes, member by member and a block of CHANGES_BLOCK words at a time (a
        member's words are never all in memory: a compressed member may declare gigabytes)."""
        index, words, prev, first, total = [], [], None, None, 0
        for i in range(len(self.names)):
            size = int(self.starts[i + 1] - self.starts[i])
            for off in range(0, size, CHANGES_BLOCK):
                w = self.words(i, off, min(off + CHANGES_BLOCK, size))
                if not w.size:
                    continue
                at = np.flatnonzero(w[1:] != w[:-1]) + 1
                if prev is not None and w[0] != prev:
                    at = np.concatenate([[0], at])
                total += at.size
                if total > CHANGES_LIMIT:
                    return None
                index.append(at + self.starts[i] + off)
                words.append(w[at])
                first = w[0] if first is None else first
                prev = w[-1]
        if prev is None:
            return None
        return np.concatenate(index).astype(np.int64), np.concatenate(words), first

    def read(self, a: int, b: int) -> np.ndarray:
        parts = []
        first = int(np.searchsorted(self.starts, a, side="right") - 1)
        for i in range(max(first, 0), len(self.names)):
            s, e = int(self.starts[i]), int(self.starts[i + 1])
            if s >= b:
                break
            if e > a:
                parts.append(self.words(i, max(a, s) - s, min(b, e) - s))
        return np.concatenate(parts) if parts else np.zeros(0, self.dtype)


class ProbeColumn(Column):
    """One probe of a .sr capture as 0/1 (uint8), whose levels are 0 and 1 by definition
    (whatever part of the file is read, at rest or not)."""

    read_ahead = True  # zlib and numpy unpack outside the GIL
    known_levels = (0, 1)

    def __init__(self, chunks: _Chunks, bit: int):
        self.source, self.bit = chunks, bit
        self.n, self.dtype = chunks.n, np.dtype(np.uint8)

    def _read(self, a: int, b: int) -> np.ndarray:
        return ((self.source.read(a, b) >> self.bit) & 1).astype(np.uint8)

    def switches(self):
        """Every switch of this probe over the whole capture: ``(index, rising, first)``,
        the samples at which its level changes (int64), whether to 1 there, and its first
        level; None when the file changes too often to list (:meth:`_Chunks.changes`)."""
        got = self.source.changes()
        if got is None:
            return None
        index, words, first = got
        bits = (words >> self.bit) & 1
        before = np.concatenate([[(first >> self.bit) & 1], bits[:-1]])
        mine = bits != before
        return index[mine], bits[mine].astype(bool), int((first >> self.bit) & 1)


def read_sr(path: str):
    """Read a sigrok session file: one lazy 0/1 channel per probe, named by the probe."""
    try:
        z = zipfile.ZipFile(path)
        with z.open("metadata") as member:  # a few hundred bytes; never more than 1 MB
            text = member.read(METADATA_LIMIT + 1)
        if len(text) > METADATA_LIMIT:
            raise InputError(f"{path}: its metadata is over {METADATA_LIMIT} bytes: not a "
                             f"sigrok session")
        meta = _metadata(text.decode("utf-8", "replace"))
    except InputError:
        raise
    except KeyError:
        raise InputError(f"{path}: a zip archive without sigrok's metadata file: not a "
                         f"sigrok session") from None
    except (*CORRUPT, zipfile.BadZipFile, RuntimeError) as exc:  # RuntimeError: encrypted
        raise InputError(f"{path}: not a readable sigrok .sr file ({exc})") from None
    base = meta.get("capturefile", "logic-1")
    members = z.namelist()
    if base == "metadata" or len(set(members)) < len(members):
        raise InputError(f"{path}: " + ("its capturefile is the metadata itself" if
                                         base == "metadata" else "a member appears twice") +
                         ": a damaged or foreign archive")
    odd = [n for n in z.namelist() if n.startswith(base + "-") and
           not re.fullmatch(re.escape(base) + r"-\d+", n)]
    if odd:
        raise InputError(f"{path}: member {odd[0]!r} is not a logic chunk ({base}-N): a "
                         f"damaged or foreign archive")
    names = sorted((n for n in z.namelist() if n == base or n.startswith(base + "-")),
                   key=lambda n: int(n.rsplit("-", 1)[1]) if n != base else 0)
    if not names:
        raise InputError(f"{path}: no logic data ({base}) in the archive")
    unitsize = meta.get("unitsize", "1")
    if unitsize not in ("1", "2", "4", "8"):
        raise InputError(f"{path}: unitsize {unitsize!r} is not 1, 2, 4 or 8 bytes")
    chunks = _Chunks(path, names, int(unitsize))
    probes = sorted(((int(k[5:]), v) for k, v in meta.items() if re.fullmatch(r"probe\d+", k)))
    wide = [num for num, _ in probes if not 1 <= num <= 8 * int(unitsize)]
    if wide:
        raise InputError(f"{path}: probe{wide[0]} does not fit in unitsize {unitsize} "
                         f"({8 * int(unitsize)} probes)")
    named = [name or str(num) for num, name in probes]
    twice = sorted({n for n in named if named.count(n) > 1})
    if twice:
        raise InputError(f"{path}: probe name {twice[0]!r} is given to two probes")
    arrays = {name: ProbeColumn(chunks, num - 1) for name, (num, _) in zip(named, probes)}
    scalars = {}
    if "samplerate" in meta:
        try:
            scalars["samplerate"] = parse_samplerate(meta["samplerate"])
        except InputError as exc:
            raise InputError(f"{path}: {exc}") from None
    source = f"samplerate = {meta['samplerate']} in the metadata" if scalars else None
    return build_capture(path, arrays, scalars, source=source)
