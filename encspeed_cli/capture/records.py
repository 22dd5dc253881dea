"""The record every reader returns: a :class:`Capture` of one or more :class:`Channel`, each
an array or a lazy trace (:mod:`~encspeed_cli.capture.columns`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from encspeed_cli.capture.columns import Column, Window
from encspeed_cli.errors import InputError, Param


@dataclass
class Channel:
    """One sampled trace in its native dtype.

    Attributes
    ----------
    name : str
        Channel name (variable, dataset, column or probe name).
    raw : numpy.ndarray or LazyColumn
        The samples as stored (float64, float32, int16, ...), 1-D; a long HDF5 or MATLAB
        v7.3 trace, a TDMS channel or a sigrok probe is a :class:`Column`, read chunk by chunk.
    gain, offset : float
        volts = raw * gain + offset.
    """

    name: str
    raw: np.ndarray
    gain: float = 1.0
    offset: float = 0.0

    def volts(self) -> np.ndarray:
        """The trace in volts as float64 (a copy unless the data already are float64 volts)."""
        raw = np.asarray(self.raw)
        if self.gain == 1.0 and self.offset == 0.0 and raw.dtype == np.float64:
            return raw
        return raw.astype(np.float64) * self.gain + self.offset


@dataclass
class Capture:
    """A sampled capture: channels, sample rate and where everything came from.

    Attributes
    ----------
    path : str
        The file it was read from.
    channels : list of Channel
        The traces, all of the same length.
    fs : float or None
        Sample rate in Hz; None until known (see :meth:`with_rate`).
    fs_source : str
        Where ``fs`` came from, e.g. ``"variable fs"`` or ``"--fs"``.
    metadata : dict
        Other scalars and attributes found in the file (``voltage``, simulator truth, ...).
    start_s : float
        The time of sample 0 in the file, s (not 0 for a :meth:`window`).
    """

    path: str
    channels: list[Channel]
    fs: float | None = None
    fs_source: str = ""
    metadata: dict = field(default_factory=dict)
    start_s: float = 0.0

    @property
    def n(self) -> int:
        """Number of samples."""
        return len(self.channels[0].raw) if self.channels else 0

    @property
    def ts(self) -> float:
        """Sample period in seconds."""
        return 1.0 / self.fs

    def with_rate(self, fs: float | None = None, ts: float | None = None) -> "Capture":
        """This capture with ``fs``/``ts`` (Hz, s) applied if given (a copy), insisting that a
        sample rate is known.

        Raises
        ------
        InputError
            When neither the user nor the file gives a sample rate.
        """
        if fs is not None:
            return replace(self, fs=float(fs), fs_source="--fs").with_rate()
        if ts is not None:
            return replace(self, fs=1.0 / float(ts), fs_source="--ts").with_rate()
        if self.fs is None:
            raise InputError(
                f"{self.path}: no sample rate in the file (no fs, ts or time vector): "
                "give it with ", Param("fs", "HZ"), " or ", Param("ts", "DURATION"))
        if not (np.isfinite(self.fs) and self.fs > 0):
            raise InputError(f"{self.path}: sample rate {self.fs!r} Hz is not positive: give ",
                             Param("fs", "HZ"))
        from encspeed_cli.base.limits import check

        check("fs", self.fs, f"{self.path}: the sample rate ({self.fs_source})")
        return self

    def window(self, start: float | None = None, stop: float | None = None) -> "Capture":
        """The samples from ``start`` to ``stop`` (s from this capture's first sample), read
        on demand; the whole capture when both are None. ``start_s`` keeps the time in the
        file.

        Raises
        ------
        InputError
            A window outside the capture, reversed or shorter than two samples.
        """
        if start is None and stop is None:
            return self
        duration = self.n / self.fs
        start = 0.0 if start is None else float(start)
        stop = duration if stop is None else float(stop)
        if not (0 <= start < stop <= duration * (1 + 1e-12)):
            raise InputError(f"{self.path}: the window start={start:g} s .. stop={stop:g} s is "
                             f"not inside the capture (0 .. {duration:g} s)")
        a, b = int(round(start * self.fs)), min(self.n, int(round(stop * self.fs)))
        if b - a < 2:
            raise InputError(f"{self.path}: the window holds {b - a} sample(s)")
        channels = [replace(c, raw=Window(c.raw, a, b)) for c in self.channels]
        return replace(self, channels=channels, start_s=self.start_s + a / self.fs)

    def channel(self, key: str | int) -> Channel:
        """A channel by name or by index (an int or a string of digits)."""
        names = [c.name for c in self.channels]
        if isinstance(key, str) and key in names:
            return self.channels[names.index(key)]
        try:
            index = int(key)
        except (TypeError, ValueError):
            index = None
        if index is not None and -len(names) <= index < len(names):
            return self.channels[index]
        raise InputError(f"{self.path}: no channel {key!r}; the channels are "
                         f"{', '.join(names)} (give ", Param("channel", "NAME"), " or INDEX)")
