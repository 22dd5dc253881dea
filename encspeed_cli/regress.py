"""Regression of every estimator's numbers on a folder of captures.

``DIR/regress.toml`` lists the cases (capture, pul, dt, k, methods); ``DIR/expected.json``
holds their results. Counts, and the integer count sequences behind the count-based
estimators (a SHA-256 of their times and counts), must match exactly; every float must
match to ``rel_tol`` (default 1e-9, set in the file's ``[defaults]``).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys

import numpy as np

from encspeed_cli.errors import InputError

SCHEMA = "encspeed.regress/1"
EXACT = ("count", "edges", "edges_used", "sequence_sha256")
DEFAULT_REL_TOL = 1e-9


def _toml(path: str) -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file; a regression folder needs regress.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


def _digest(est) -> str:
    h = hashlib.sha256(np.ascontiguousarray(est.time, dtype="<i8").tobytes())
    for name in sorted(est.counts):
        h.update(name.encode())
        h.update(np.ascontiguousarray(est.counts[name], dtype="<i8").tobytes())
    return h.hexdigest()


def case_result(folder: str, case: dict, defaults: dict) -> dict:
    """Run one case; returns its flat result (method fields prefixed ``method.``)."""
    from encspeed_cli.analysis import estimate_capture
    from encspeed_cli.settings import Settings
    from encspeed_cli.units import parse_duration

    c = {**defaults, **case}
    for key in ("capture", "pul", "dt"):
        if key not in c:
            raise InputError(f"regress case {case.get('name', case)!r} has no {key}")
    name = case.get("name", c["capture"])
    settings = Settings(pul=_whole(c["pul"], "pul", name),
                        dt=parse_duration(str(c["dt"]), f"regress case {name!r}: dt"),
                        k=_whole(c.get("k", 1), "k", name), methods=str(c.get("methods", "all")),
                        edge=c.get("edge", "rising"))
    result = estimate_capture(os.path.join(folder, c["capture"]), settings)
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


def _whole(value, key: str, case: str) -> int:
    """A case's whole-number field, or an InputError naming the case and the key."""
    if isinstance(value, bool) or not isinstance(value, int) and not (
            isinstance(value, str) and value.strip().isdigit()):
        raise InputError(f"regress case {case!r}: {key} = {value!r} is not a whole number")
    return int(value)


def compare(expected: dict, got: dict, rel_tol: float) -> list[tuple[str, object, object]]:
    """The fields that drifted: (field, expected, got)."""
    drift = []
    for key in sorted(set(expected) | set(got)):
        a, b = expected.get(key), got.get(key)
        if key.rsplit(".", 1)[-1] in EXACT or a is None or b is None or isinstance(a, str):
            if a != b:
                drift.append((key, a, b))
        elif not np.isclose(a, b, rtol=rel_tol, atol=0.0):
            drift.append((key, a, b))
    return drift


def regress(folder: str, update: bool = False) -> tuple[list, dict]:
    """Run every case of ``folder``; compare with, or (``update``) rewrite, expected.json.

    Returns
    -------
    drift : list of (case, field, expected, got)
    results : dict
        case name -> result.
    """
    spec = _toml(os.path.join(folder, "regress.toml"))
    defaults = spec.get("defaults", {})
    rel_tol = defaults.pop("rel_tol", DEFAULT_REL_TOL)
    if isinstance(rel_tol, bool) or not isinstance(rel_tol, (int, float)) or not \
            0 <= rel_tol < 1:
        raise InputError(f"{folder}/regress.toml: rel_tol = {rel_tol!r} must be a number "
                         f"from 0 to 1")
    cases = spec.get("case", [])
    if not cases:
        raise InputError(f"{folder}/regress.toml lists no [[case]]")
    expected_path = os.path.join(folder, "expected.json")
    expected = {}
    if os.path.exists(expected_path):
        try:
            with open(expected_path) as f:
                expected = json.load(f).get("cases", {})
        except (OSError, ValueError) as exc:
            raise InputError(f"{expected_path}: unreadable ({exc}); rewrite it with update=True") from None
    results, drift = {}, []
    for case in cases:
        name = case.get("name") or f"{case.get('capture')}@{case.get('dt')}/k{case.get('k', 1)}"
        results[name] = case_result(folder, case, defaults)
        for field, a, b in compare(expected.get(name, {}), results[name], rel_tol):
            drift.append((name, field, a, b))
    for name in sorted(set(expected) - set(results)):
        drift.append((name, "(case)", "present", "removed"))
    if update:
        from encspeed_cli.files import write_json

        write_json(expected_path, {"schema": SCHEMA, "rel_tol": rel_tol, "cases": results},
                   sort_keys=True)
    return drift, results
