"""The cases of a regression: what each key of ``regress.toml`` may hold, and one case run.

A case is a capture and any setting of an estimate: every
:class:`~encspeed_cli.analysis.settings.Settings` field that changes a number, and how the capture
is read (:data:`READ_KEYS`). Each key has its reader (:data:`CASE_KEYS`), which refuses a value of
the wrong kind with one line naming the case and the key.
"""

from __future__ import annotations

import hashlib
import math
import os

import numpy as np

from encspeed_cli.errors import InputError

#: The relative tolerance of floats when regress.toml does not give one.
DEFAULT_REL_TOL = 1e-9
#: The keys of a case that say how the capture is read (the rest are Settings fields).
READ_KEYS = ("fs", "ts", "start", "stop", "allow_truncated")


def _digest(est) -> str:
    h = hashlib.sha256(np.ascontiguousarray(est.time, dtype="<i8").tobytes())
    for name in sorted(est.counts):
        h.update(name.encode())
        h.update(np.ascontiguousarray(est.counts[name], dtype="<i8").tobytes())
    return h.hexdigest()


# Each key's reader: (value, key, case name) -> the value Settings or the reader takes.

def _whole(value, key: str, case: str) -> int:
    """A case's whole-number field, or an InputError naming the case and the key."""
    if isinstance(value, bool) or not isinstance(value, int) and not (
            isinstance(value, str) and value.strip().isdigit()):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a whole number")
    return int(value)


def _number(value, key: str, case: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a finite number")
    return float(value)


def _text(value, key: str, case: str) -> str:
    if not isinstance(value, str) or not value:
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a text")
    return value


def _flag(value, key: str, case: str) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not true or false")
    return value


def _channel(value, key: str, case: str):
    if isinstance(value, bool) or not isinstance(value, (str, int)):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a channel name "
                         f"or index")
    return value


def _duration(value, key: str, case: str) -> float:
    """A duration: a number of seconds or a text such as ``"1ms"``."""
    from encspeed_cli.base.units import parse_duration

    if isinstance(value, str):
        return parse_duration(value, f"regress case {case!r}: {key}")
    return _number(value, key, case)


def _rate(value, key: str, case: str) -> float:
    from encspeed_cli.base.limits import check
    from encspeed_cli.base.units import parse_rate

    rate = parse_rate(value, f"regress case {case!r}: {key}") if isinstance(value, str) \
        else _number(value, key, case)
    return check("fs", rate, f"regress case {case!r}: {key}")


def _methods(value, key: str, case: str) -> str:
    if isinstance(value, list) and value and all(isinstance(v, str) for v in value):
        return ",".join(value)
    return _text(value, key, case)


def _threshold(value, key: str, case: str):
    return value if value == "auto" else _number(value, key, case)


def _reference(value, key: str, case: str):
    return value if isinstance(value, str) and value else _number(value, key, case)


def _pair(value, key: str, case: str) -> tuple:
    parts = value.split(",") if isinstance(value, str) else value
    if not isinstance(parts, (list, tuple)) or len(parts) != 2:
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not two channels "
                         f"[STEP, DIR]")
    return tuple(_channel(p.strip() if isinstance(p, str) else p, key, case) for p in parts)


def _lines(value, key: str, case: str) -> tuple:
    parts = value.split(",") if isinstance(value, str) else value
    if not isinstance(parts, (list, tuple)):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a list of code "
                         f"lines [CH0, CH1, ...]")
    return tuple(_channel(p.strip() if isinstance(p, str) else p, key, case) for p in parts)


#: Every key a case (or ``[defaults]``) may hold, and its reader: the capture, the case's
#: name, every Settings field that changes a number, and how the capture is read.
CASE_KEYS = {
    "name": _text, "capture": _text, "pul": _whole, "dt": _duration, "k": _whole,
    "methods": _methods, "channel": _channel, "threshold": _threshold, "hysteresis": _number,
    "edge": _text, "min_pulse": _duration, "reference_dt": _duration, "reference": _reference,
    "reference_rel_error": _number, "reference_units": _text, "subsample": _flag,
    "repair_missing": _flag,
    "zero_speed": _text, "min_speed": _number, "quadrature": _text, "channel_a": _channel,
    "channel_b": _channel, "channel_z": _channel, "step_dir": _pair, "dir_invert": _flag,
    "fs": _rate, "ts": _duration, "start": _number, "stop": _number, "allow_truncated": _flag,
    "gray": _lines, "gray_binary": _flag,
}


def is_reference_file(reference) -> bool:
    """Whether a ``reference`` names a file (not mt, track, truth or a speed)."""
    from encspeed_cli.reference.truth import TRUTH_REFERENCES

    return isinstance(reference, str) and reference not in ("mt", "track", *TRUTH_REFERENCES)


def case_name(case: dict, defaults: dict | None = None) -> str:
    """A case's name: its ``name``, else ``<capture>@<dt>/k<k>``."""
    c = {**(defaults or {}), **case}
    return case.get("name") or f"{c.get('capture')}@{c.get('dt')}/k{c.get('k', 1)}"


def case_settings(folder: str, case: dict, defaults: dict):
    """What one case runs: (capture path, Settings, keyword arguments of the reader).

    Raises
    ------
    InputError
        A key that is not one of :data:`CASE_KEYS` (named), a value of the wrong kind, or
        ``capture``, ``pul`` or ``dt`` missing.
    """
    from encspeed_cli.analysis.settings import Settings

    c = {**defaults, **case}
    name = case_name(case, defaults)
    unknown = [key for key in c if key not in CASE_KEYS]
    if unknown:
        import difflib

        close = difflib.get_close_matches(unknown[0].replace("-", "_"), CASE_KEYS, 1)
        raise InputError(f"regress case {name!r}: unknown key {unknown[0]!r}" + (
            f" (did you mean {close[0]}?)" if close else f"; keys: {', '.join(CASE_KEYS)}"))
    for key in ("capture", "pul", "dt"):
        if key not in c:
            raise InputError(f"regress case {name!r} has no {key}")
    values = {key: CASE_KEYS[key](value, key, name) for key, value in c.items()}
    if is_reference_file(values.get("reference")):
        values["reference"] = os.path.join(folder, values["reference"])
    read = {key: values.pop(key) for key in READ_KEYS if key in values}
    path = os.path.join(folder, values.pop("capture"))
    values.pop("name", None)
    try:
        return path, Settings(**values), read
    except InputError as exc:
        raise case_error(name, exc) from None


def case_error(name: str, exc: InputError) -> InputError:
    """A library message about a case, in regress.toml's words: ``hysteresis= must be``
    (which the command line would turn into ``--hysteresis``) reads ``hysteresis must be``,
    ``fs=HZ`` ``fs = HZ``."""
    return InputError(f"regress case {name!r}: {exc.words(_toml_words)}")


def _toml_words(p) -> str:
    """A case key as regress.toml writes it (other parameters as the library does)."""
    import re

    if p.name not in CASE_KEYS or p.value is None:
        return str(p)
    if p.value == "":
        return p.name
    return f"{p.name} = {p.value}" if re.fullmatch(r"[A-Z][A-Z_/]*", p.value) else str(p)


def case_result(folder: str, case: dict, defaults: dict) -> dict:
    """Run one case; returns its flat result (method fields prefixed ``method.``)."""
    from encspeed_cli.analysis.pipeline import estimate_capture

    path, settings, read = case_settings(folder, case, defaults)
    try:
        result = estimate_capture(path, settings, **read)
    except InputError as exc:
        raise case_error(case_name(case, defaults), exc) from None
    out = {"edges": result.pulses.count, "edges_used": result.edges_used,
           "reference_rev_s": result.reference.speed_rev_s}
    for row in result.rows:
        m = row["method"]
        for key in ("count", "mean_rev_s", "min_rev_s", "max_rev_s", "max_abs_rel_error"):
            out[f"{m}.{key}"] = row[key]
        est = result.estimates[m]
        if est.counts:
            out[f"{m}.sequence_sha256"] = _digest(est)
    return out
