"""The range of every number a user gives, in one place, with the reason for it.

Each quantity has the widest range that makes physical sense for an encoder speed
measurement, so that a typo (``1e400``, ``100000000000``) is refused with a sentence before it
reaches an allocation or an integer conversion. :func:`check` is called wherever a number
enters: the settings, the sample rate of a capture, the simulator, the bounds.
"""

from __future__ import annotations

import math

from encspeed_cli.errors import InputError

#: name -> (lowest, highest, unit, why); an open lower end is written as ``(0, "open")``.
LIMITS = {
    "pul": (1, 10_000_000, "pulses per revolution", "the finest encoders, interpolated, "
            "have a few million"),
    "k": (1, 10_000_000, "", "at most the pulses of a revolution"),
    "dt": (1e-9, 86_400.0, "s", "from a nanosecond to a day"),
    "reference_dt": (1e-9, 86_400.0, "s", "from a nanosecond to a day"),
    "min_pulse": (0.0, 3_600.0, "s", "a glitch is shorter than an hour"),
    "fs": (1e-3, 1e11, "Hz", "from one sample in 1000 s to 100 GS/s"),
    "ts": (1e-11, 1e3, "s", "from 10 ps to 1000 s"),
    "speed": (0.0, 1e6, "rev/s", "no shaft turns a million times a second"),
    "voltage": (-10_000.0, 10_000.0, "V", "a motor supply within 10 kV"),
    "threshold": (-1e6, 1e6, "V", "a trace within a megavolt"),
    "hysteresis": (0.0, 1e6, "V", "a trace within a megavolt"),
    "duration": (1e-9, 86_400.0 * 7, "s", "at most a week"),
    "amplitude": (0.0, 1e6, "V", "a trace within a megavolt"),
    "noise": (0.0, 1e6, "V", "a trace within a megavolt"),
    "rate": (0.0, 1e9, "per s", "at most one per nanosecond"),
}


def check(name: str, value, what: str | None = None, open_low: bool = False):
    """``value`` if it is a finite number inside the range of ``name``, else an InputError
    that says the range and why (``what`` names the value in the message; default ``name``).
    """
    low, high, unit, why = LIMITS[name]
    label = what or name
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(label, f" must be a number, got {value!r}") from None
    inside = math.isfinite(number) and (number > low if open_low else number >= low) and \
        number <= high
    if not inside:
        unit = f" {unit}" if unit else ""
        low_word = f"above {_num(low)}" if open_low else f"at least {_num(low)}"
        raise InputError(label, f" must be {low_word} and at most {_num(high)}{unit} ({why}), "
                         f"got {value!r}")
    return value


def _num(x: float) -> str:
    """10,000,000 rather than 1e+07; 1e-09 as it is."""
    return f"{int(x):,}" if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"
