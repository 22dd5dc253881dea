"""One read of a lazy trace for both its levels and its comparator (docs/method.md §1.1).

A long trace read on demand (HDF5, MATLAB v7.3, TDMS, sigrok, a spilled CSV) spends most of
its time being decompressed. The comparator's thresholds come from the levels, and the levels
from the whole trace, so the plain way reads it twice. :func:`read_once` reads it once:

1. The first chunk gives provisional thresholds (from every :data:`GUESS_STRIDE`-th sample of
   it), and a band around them of a quarter of the provisional swing on each side.
2. While the :class:`~encspeed_cli.signal.levels.LevelsTally` sees every chunk, a
   :class:`BandRecord` keeps, with their indices, every sample inside the band and the
   first sample of every run of samples below it or above it. A comparator whose
   thresholds both lie in the band decides every sample left out as the one kept before it,
   so the record gives it exactly the switches of the whole trace.
3. With the final levels the comparator is set up as before. If its thresholds lie in the
   band (they do unless the levels moved by a quarter swing after the first chunk), it runs
   over the record. If not, or if the record grew past a quarter of the samples (slow
   edges), the trace is read a second time, as it always was. Either way every switch is
   the one the two reads would give.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from encspeed_cli.capture.columns import Spill, chunks
from encspeed_cli.capture.records import Channel
from encspeed_cli.signal.comparator import Conditioner, channel_comparator
from encspeed_cli.errors import InputError
from encspeed_cli.signal.levels import LevelsTally
from encspeed_cli.signal.sides import changes

#: Band half margin beyond each provisional threshold, fraction of the provisional swing.
BAND_MARGIN = 0.25
#: A record longer than this fraction of the samples is given up (a second read is cheaper).
RECORD_LIMIT = 0.25
#: The provisional levels are those of every this many samples of the first chunk: they set
#: only the band, and a float chunk's exact histogram costs a pass of its own (a 1e7-row
#: CSV's scan took 0.29 s with the whole chunk, 0.19 s with this). Samples that do not swing
#: (narrow pulses the stride steps over) take the whole chunk.
GUESS_STRIDE = 8
#: Record entries kept in memory before the rest go to a temporary file.
RECORD_SPILL = 1 << 18


class BandRecord:
    """The samples of a trace that decide any comparator with thresholds in ``[a, b]``.

    Parameters
    ----------
    a, b : float
        The band, raw units.
    dtype : numpy dtype
        Of the samples.
    limit : int
        Entries beyond which the record is given up (:attr:`given_up`).
    """

    def __init__(self, a: float, b: float, dtype, limit: int):
        self.a, self.b, self.limit = a, b, limit
        self.kept = Spill(np.dtype([("i", np.int64), ("v", np.dtype(dtype))]), RECORD_SPILL)
        self.pieces, self.last, self.given_up = [], None, False

    def add(self, offset: int, x: np.ndarray) -> None:
        """Samples ``offset .. offset + x.size``, in order."""
        if self.given_up or not x.size:
            return
        at, _, self.last = changes(x, self.a, self.b, self.last, first=True, inside=True)
        if self.kept.size + at.size > self.limit:
            self.given_up, self.kept = True, None
            return
        entries = np.empty(at.size, self.kept.dtype)
        entries["i"], entries["v"] = at + offset, x[at]
        start = self.kept.size
        self.kept.append(entries)
        self.pieces.append((offset, offset + x.size, start, self.kept.size))

    def replay(self):
        """``(offset, values, indices, upto)`` per chunk read, for ``Comparator.feed``."""
        for offset, upto, a, b in self.pieces:
            part = self.kept.read(a, b)
            yield offset, part["v"], part["i"], upto


def _guess(channel: Channel, x: np.ndarray, threshold, hysteresis, min_pulse_samples):
    """The provisional conditioner from the samples ``x``, or None if they do not swing or
    cannot set one up (the whole trace's read then says what is wrong, as it always did)."""
    try:
        guess = channel_comparator(Channel(channel.name, x, channel.gain, channel.offset),
                                   threshold, hysteresis, min_pulse_samples,
                                   allow_constant=True)
    except InputError:
        return None
    return guess if guess.high > guess.low else None


@dataclass(frozen=True)
class FirstRead:
    """What the one read of a lazy channel gave.

    Attributes
    ----------
    conditioner : Conditioner or None
        The channel's, from that read; None: this trace takes the plain two reads (a negative
        gain, an empty or constant first chunk, one the provisional comparator cannot set
        up, or known levels: then the levels take no read).
    samples : iterator or None
        What to feed the comparator, ``(offset, values, indices, upto)`` (see
        :meth:`BandRecord.replay`); None: the trace must be read again with the conditioner.
    """

    conditioner: Conditioner | None = None
    samples: Iterator | None = None


def read_once(channel: Channel, threshold: float | None, hysteresis: float | None,
              min_pulse_samples: int, chunk: int | None) -> FirstRead:
    """The conditioner of a lazy channel and what to feed its comparator, from one read."""
    raw = channel.raw
    if channel.gain < 0 or getattr(raw, "known_levels", None) is not None:
        return FirstRead()
    pieces = chunks(raw, chunk)
    first = next(pieces, None)
    if first is None or not first[1].size:
        return FirstRead()
    guess = _guess(channel, first[1][::GUESS_STRIDE], threshold, hysteresis, min_pulse_samples)
    if guess is None and GUESS_STRIDE > 1:  # pulses the stride steps over: the whole chunk
        guess = _guess(channel, first[1], threshold, hysteresis, min_pulse_samples)
    if guess is None:
        return FirstRead()
    margin = BAND_MARGIN * (guess.high - guess.low) / channel.gain
    band = BandRecord(guess.comparator.lo - margin, guess.comparator.hi + margin, raw.dtype,
                      int(RECORD_LIMIT * len(raw)) + 1)
    tally = LevelsTally(raw.dtype, len(raw), name=channel.name,
                        fine=not getattr(raw, "reread_cheap", False))
    for offset, x in itertools.chain([first], pieces):
        tally.add(offset, x)
        band.add(offset, x)
    cond = channel_comparator(channel, threshold, hysteresis, min_pulse_samples, chunk,
                              levels=tally.result(raw, chunk))
    covered = band.a <= cond.comparator.lo and cond.comparator.hi <= band.b
    return FirstRead(cond, band.replay() if covered and not band.given_up else None)
