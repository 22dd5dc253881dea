"""The regress.toml that ``encspeed regress --init`` writes: the shared settings in
``[defaults]``, one ``[[case]]`` per capture x dt x k."""

from __future__ import annotations

import json
import math
import os
from dataclasses import fields

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.batch.regress.cases import CASE_KEYS, DEFAULT_REL_TOL, is_reference_file
from encspeed_cli.base.units import duration_text

#: The settings written as a duration text ("20us") when given as seconds.
DURATIONS = ("dt", "min_pulse", "reference_dt", "ts")


def captures_in(folder: str) -> list[str]:
    """The captures of a folder (by the readers' extensions; not its subfolders), in name
    order."""
    from encspeed_cli.io import extensions, is_capture

    if not os.path.isdir(folder):
        raise InputError(f"{folder}: no such folder")
    found = [os.path.join(folder, n) for n in sorted(os.listdir(folder))
             if is_capture(n) and os.path.isfile(os.path.join(folder, n))]
    if not found:
        raise InputError(f"no captures ({', '.join(extensions())}) in {folder}")
    return found


def _listed(value) -> list:
    if value is None:
        return []
    return list(dict.fromkeys(value if isinstance(value, (list, tuple)) else [value]))


def toml_text(folder: str, captures, settings: dict) -> str:
    """The regress.toml of :func:`init`: the shared settings in ``[defaults]``, then one
    ``[[case]]`` per capture x dt x k (named ``<capture>@<dt>/k<k>``)."""
    from encspeed_cli.analysis.settings import Settings

    unknown = [k for k in settings if k not in CASE_KEYS and k != "rel_tol"
               or k in ("name", "capture")]
    if unknown:
        raise InputError(f"regress init: unknown setting {unknown[0]!r}; use "
                         f"{', '.join(k for k in CASE_KEYS if k not in ('name', 'capture'))}")
    dts, ks = _listed(settings.get("dt")), _listed(settings.get("k")) or [1]
    if settings.get("pul") is None and settings.get("gray"):  # code lines: 2^N positions
        settings = {**settings, "pul": 1 << len(settings["gray"])}
    if settings.get("pul") is None or not dts:
        raise InputError("regress init needs ", Param("pul"), " and ", Param("dt"),
                         " (the cases' pulses per revolution "
                         "and their dt)")
    if not captures:
        raise InputError(f"regress init: no captures for {folder}")
    plain = {f.name: f.default for f in fields(Settings) if f.name not in ("pul", "methods")}
    shared = {k: v for k, v in settings.items() if k not in ("dt", "k") and v is not None
              and v is not False and not (k in plain and v == plain[k])}
    shared.update({k: duration_text(v) for k, v in shared.items()
                   if k in DURATIONS and not isinstance(v, (str, bool))})
    if is_reference_file(shared.get("reference")):
        shared["reference"] = _relative(shared["reference"], folder)  # as regress reads it
    shared.setdefault("rel_tol", DEFAULT_REL_TOL)
    lines = ["# Regression cases of `encspeed regress` (docs/schemas.md, encspeed.regress/1),",
             "# written by `encspeed regress --init`: counts exact, floats to rel_tol.",
             "[defaults]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in shared.items()]
    for capture in dict.fromkeys(captures):
        where = _relative(capture, folder)
        for dt in dts:
            dt = dt if isinstance(dt, str) else duration_text(dt)
            for k in ks:
                lines += ["", "[[case]]", f"name = {_toml_value(f'{where}@{dt}/k{k}')}",
                          f"capture = {_toml_value(where)}", f"dt = {_toml_value(dt)}",
                          f"k = {_toml_value(k)}"]
    return "\n".join(lines) + "\n"


def _relative(path: str, folder: str) -> str:
    """``path`` (as the caller names it) relative to ``folder``, with ``/``."""
    return os.path.relpath(path, folder).replace(os.sep, "/")


def _toml_value(value) -> str:
    """A TOML value: a boolean, an integer, a float, a basic string or an array of them."""
    import numbers

    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real) and math.isfinite(value):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise InputError(f"regress init: {value!r} cannot be a setting in regress.toml")
