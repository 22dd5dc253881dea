"""Parsing of durations, speed ranges and lists, and conversion of speed units."""

from __future__ import annotations

import math
import re

from encspeed_cli.errors import InputError, Param, lead

_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(s|ms|us|µs|μs|ns|min)?\s*$")
_SCALE = {None: 1.0, "s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "μs": 1e-6, "ns": 1e-9,
          "min": 60.0}

#: Values a range or list may hold (a table of speeds, a folder of simulated captures).
MAX_VALUES = 100_000

#: Factor from rev/s to each supported speed unit.
SPEED_UNITS = {"rev/s": 1.0, "rpm": 60.0, "rad/s": 2.0 * math.pi}

#: What ``--per`` may name: the unit ``pul`` pulses are counted per, which is what one "rev"
#: of every output is; each with its kind and its size (in rev, or in mm).
PER_UNITS = {"rev": ("angle", 1.0), "deg": ("angle", 1.0 / 360.0), "mm": ("length", 1.0),
             "um": ("length", 1e-3), "in": ("length", 25.4)}
#: Every speed unit a table may be in: its unit of distance and its factor from that unit
#: per second.
ALL_SPEED_UNITS = {"rev/s": ("rev", 1.0), "rpm": ("rev", 60.0), "rad/s": ("rev", 2.0 * math.pi),
                   "deg/s": ("deg", 1.0), "deg/min": ("deg", 60.0),
                   **{f"{u}/{t}": (u, f) for u in ("mm", "um", "in")
                      for t, f in (("s", 1.0), ("min", 60.0))}}


class SpeedUnit(str):
    """A speed unit of a table, its name as shown (``"mm/min"``), that knows its factor from
    the speeds it shows: one ``per`` unit per second (the "rev/s" of the outputs)."""

    per: str
    factor: float

    def __new__(cls, name: str, per: str = "rev"):
        distance, f = ALL_SPEED_UNITS[name]
        self = super().__new__(cls, name)
        self.per, self.factor = per, PER_UNITS[per][1] / PER_UNITS[distance][1] * f
        return self

    def __reduce__(self):
        return SpeedUnit, (str(self), self.per)


def check_per(per: str) -> str:
    """``per`` if it is one of :data:`PER_UNITS`, else an InputError naming them."""
    if per not in PER_UNITS:
        raise InputError(Param("per"), f" {per!r} is not a unit: use {_either(PER_UNITS)} (what ",
                         Param("pul"), " pulses are counted per)")
    return per


def speed_units(per: str = "rev") -> list[str]:
    """The speed units a ``per`` unit's speeds may be shown in (those of the same kind, an
    angle's or a length's), its own per second first."""
    kind = PER_UNITS[check_per(per)][0]
    own = "rev/s" if per == "rev" else f"{per}/s"
    same = [u for u, (d, _) in ALL_SPEED_UNITS.items() if PER_UNITS[d][0] == kind]
    return sorted(same, key=lambda u: (u != own, ALL_SPEED_UNITS[u][0] != per))


def speed_unit(units: str | None, per: str = "rev") -> SpeedUnit:
    """The speed unit of a table: ``units`` when ``per``'s speeds may be shown in it (the
    same kind: an angle's or a length's), else an InputError; None: ``per`` per second."""
    allowed = speed_units(per)
    if units is None:
        return SpeedUnit(allowed[0], per)
    if units not in allowed:
        raise InputError(Param("units"), f" {units} is not a speed in {per} (", Param("per"),
                         f" {per}): use "
                         f"{_either(allowed)}")
    return SpeedUnit(units, per)


def per_text(text: str, per: str = "rev") -> str:
    """A label of speeds in rev/s (and rev/s², rev/s^2) said in ``per`` units (``mm/s``)."""
    return text if per == "rev" else text.replace("rev/s", f"{per}/s")


def _either(names) -> str:
    names = list(names)
    return ", ".join(names[:-1]) + f" or {names[-1]}" if len(names) > 1 else names[0]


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
        raise InputError(*lead(what, f" {text!r} is not a duration: write it like 1ms, 10us, "
                                     f"2s or 0.001"))
    value = float(m.group(1)) * _SCALE[m.group(2)]
    if not math.isfinite(value):
        raise InputError(*lead(what, f" {text!r} is not a finite duration"))
    if not value > 0:
        raise InputError(*lead(what, f" must be positive, got {text!r}"))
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
        raise InputError(*lead(what, f" {text!r} is not a rate: write it like 100000, 100k, "
                                     f"1.5MHz or 10MS/s"))
    value = float(m.group(1)) * _PREFIX[m.group(2)]
    if not math.isfinite(value) or not value > 0:
        raise InputError(*lead(what, f" must be a positive, finite rate, got {text!r}"))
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
        raise InputError(what, f" is empty: give one value or a comma-separated list")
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
                raise InputError(what, f" {text!r}: start, stop and step must be finite")
            if step <= 0 or stop < start:
                raise InputError(what, f" {text!r}: needs start <= stop and a positive step")
            count = (stop - start) / step + 1e-9
            if count >= MAX_VALUES:
                raise InputError(what, f" {text!r} would be {count:.3g} values: at most "
                                 f"{MAX_VALUES:,} (a larger step?)")
            count = int(math.floor(count)) + 1
            return [round(start + i * step, 12) for i in range(count)]
        values = [float(p) for p in text.split(",") if p.strip()]
        if not all(math.isfinite(x) for x in values):
            raise InputError(what, f" {text!r}: every value must be a finite number")
        if len(values) > MAX_VALUES:
            raise InputError(what, f": {len(values):,} values, at most {MAX_VALUES:,}")
        return values
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(what, f" {text!r} is not a range: write start:stop:step or "
                         f"a,b,c") from None


def to_unit(rev_s, unit: str):
    """Convert a speed (scalar or array, rev/s: one ``--per`` unit per second) to ``unit``
    (:data:`ALL_SPEED_UNITS`: ``rev/s``, ``rpm``, ``mm/s``...); a :class:`SpeedUnit` knows
    its ``per``, a name alone is of speeds in rev/s."""
    factor = unit.factor if isinstance(unit, SpeedUnit) else SpeedUnit(unit).factor
    return rev_s * factor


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
            what, f" = {duration_s:g} s is {d:.6g} samples at ts = {ts:g} s, not a whole number: "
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
