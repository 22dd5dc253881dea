"""Parsing of durations, speed ranges and lists, and conversion of speed units."""

from __future__ import annotations

import math
import re

from encspeed_cli.errors import InputError

_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|ms|us|µs|μs|ns|min)?\s*$")
_SCALE = {None: 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9,
          "min": 60.0}

#: Values a range or list may hold (a table of speeds, a folder of simulated captures).
MAX_VALUES = 100_000

#: Factor from rev/s to each supported speed unit.
SPEED_UNITS = {"rev/s": 1.0, "rpm": 60.0, "rad/s": 2.0 * math.pi}


def parse_duration(text: str, what: str = "duration") -> float:
    """Parse a duration such as ``1ms``, ``10us``, ``10µs``, ``2s`` or ``0.001``.

    Parameters
    ----------
    text : str
        The duration; a bare number is in seconds.
    what : str
        The argument's name, used in the error message ("" for none: the caller names it).

    Returns
    -------
    float
        The duration in seconds (> 0).
    """
    m = _DURATION.match(str(text))
    if not m:
        raise InputError(f"{what} {text!r} is not a duration: write it like 1ms, 10us, 2s or "
                         f"0.001".lstrip())
    value = float(m.group(1)) * _SCALE[m.group(2)]
    if not math.isfinite(value):
        raise InputError(f"{what} {text!r} is not a finite duration".lstrip())
    if not value > 0:
        raise InputError(f"{what} must be positive, got {text!r}".lstrip())
    return value


_RATE = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([kMG]?)\s*(Hz|S/s|Sa/s)?\s*$")
_PREFIX = {"": 1.0, "k": 1e3, "M": 1e6, "G": 1e9}


def parse_rate(text: str, what: str = "rate") -> float:
    """Parse a sample rate such as ``100000``, ``100k``, ``1.5MHz``, ``10 MS/s`` or ``1e5``.

    Returns
    -------
    float
        The rate in Hz (> 0, finite).
    """
    m = _RATE.match(str(text))
    if not m:
        raise InputError(f"{what} {text!r} is not a rate: write it like 100000, 100k, 1.5MHz "
                         f"or 10MS/s".lstrip())
    value = float(m.group(1)) * _PREFIX[m.group(2)]
    if not math.isfinite(value) or not value > 0:
        raise InputError(f"{what} must be a positive, finite rate, got {text!r}".lstrip())
    return value


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a float."""
    try:
        float(text)
        return True
    except ValueError:
        return False


def parse_list(text: str, item, what: str) -> list:
    """Parse a comma-separated list, each item through ``item(str)``."""
    parts = [p for p in str(text).split(",") if p.strip()]
    if not parts:
        raise InputError(f"{what} is empty: give one value or a comma-separated list")
    return [item(p.strip()) for p in parts]


def parse_range(text: str, what: str = "range") -> list[float]:
    """Parse ``start:stop:step`` (stop included) or a comma list of numbers.

    Returns
    -------
    list of float
        The values, in the units the caller gives them.
    """
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) == 2:
                parts.append(1.0)
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not all(math.isfinite(x) for x in parts):
                raise InputError(f"{what} {text!r}: start, stop and step must be finite")
            if step <= 0 or stop < start:
                raise InputError(f"{what} {text!r}: needs start <= stop and a positive step")
            count = (stop - start) / step + 1e-9
            if count >= MAX_VALUES:
                raise InputError(f"{what} {text!r} would be {count:.3g} values: at most "
                                 f"{MAX_VALUES:,} (a larger step?)")
            count = int(math.floor(count)) + 1
            return [round(start + i * step, 12) for i in range(count)]
        values = [float(p) for p in text.split(",") if p.strip()]
        if not all(math.isfinite(x) for x in values):
            raise InputError(f"{what} {text!r}: every value must be a finite number")
        if len(values) > MAX_VALUES:
            raise InputError(f"{what}: {len(values):,} values, at most {MAX_VALUES:,}")
        return values
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{what} {text!r} is not a range: write start:stop:step or a,b,c") from None


def to_unit(rev_s, unit: str):
    """Convert a speed (scalar or array, rev/s) to ``unit`` (``rev/s``, ``rpm``, ``rad/s``)."""
    return rev_s * SPEED_UNITS[unit]


def samples_per(duration_s: float, ts: float, what: str = "dt") -> int:
    """The whole number of samples in ``duration_s`` at sample period ``ts``.

    Raises
    ------
    InputError
        When the duration is not a whole number of samples (to 1e-6 of a sample).
    """
    d = duration_s / ts
    r = round(d)
    if r < 1 or abs(d - r) > 1e-6 * max(1.0, d):
        raise InputError(
            f"{what} = {duration_s:g} s is {d:.6g} samples at ts = {ts:g} s, not a whole number: "
            f"choose a multiple of the sample period")
    return int(r)


def duration_text(seconds) -> str:
    """A duration as the shortest text (``"2.5ms"``, ``"2s"``) that reads back as exactly the
    same float (else the number of seconds, as text)."""
    seconds = float(seconds)
    exact = []
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        text = f"{seconds / scale:.15g}{unit}"
        try:
            if parse_duration(text) == seconds:
                exact.append(text)
        except InputError:
            pass
    return min(exact, key=len) if exact else repr(seconds)
