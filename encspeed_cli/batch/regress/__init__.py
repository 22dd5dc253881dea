"""Regression of every estimator's numbers on a folder of captures.

``DIR/regress.toml`` lists the cases (a capture and any setting of an estimate:
:data:`CASE_KEYS`); ``DIR/expected.json`` holds their results. Counts, and the integer count
sequences behind the count-based estimators (a SHA-256 of their times and counts), must match
exactly; every float must match to ``rel_tol`` (default 1e-9, set in the file's
``[defaults]``). :func:`init` writes both files for a list of captures and one mapping of
settings (docs/schemas.md, encspeed.regress/1).
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.batch.regress.cases import (CASE_KEYS, DEFAULT_REL_TOL, READ_KEYS, case_name,
                                              case_result, case_settings)
from encspeed_cli.batch.regress.write import captures_in, toml_text

__all__ = ["CASE_KEYS", "DEFAULT_REL_TOL", "READ_KEYS", "Run", "captures_in", "case_name",
           "case_result", "case_settings", "compare", "init", "regress", "toml_text"]

SCHEMA = "encspeed.regress/1"
REPORT_SCHEMA = "encspeed.regress-report/1"
EXACT = ("count", "edges", "edges_used", "sequence_sha256")


def _tomllib():
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    return tomllib


def _toml(path: str) -> dict:
    tomllib = _tomllib()
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file; a regression folder needs regress.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


def compare(expected: dict, got: dict, rel_tol: float) -> list[tuple]:
    """The fields that drifted: (field, expected, got, tolerance); tolerance None for a
    field compared exactly, else ``rel_tol``."""
    drift = []
    for key in sorted(set(expected) | set(got)):
        a, b = expected.get(key), got.get(key)
        if key.rsplit(".", 1)[-1] in EXACT or a is None or b is None or isinstance(a, str):
            if a != b:
                drift.append((key, a, b, None))
        elif not np.isclose(a, b, rtol=rel_tol, atol=0.0):
            drift.append((key, a, b, rel_tol))
    return drift


@dataclass(frozen=True)
class Run:
    """What a regression run found.

    Attributes
    ----------
    folder : str
    cases : int
        Cases run.
    drift : tuple of (case, field, expected, got, tolerance)
        The fields that differ from expected.json (``mode`` "check"), or the values an update
        changed; tolerance None: compared exactly, else the relative tolerance. A case
        expected.json does not hold is one row ``(case, "(case)", "absent", "new", None)``
        when checked; one it holds and regress.toml no longer lists ``(case, "(case)",
        "present", "removed", None)``.
    recorded : int
        Values an update or init wrote that expected.json did not hold (new cases' and new
        fields'): counted, not listed in ``drift``.
    new_cases : int
        Cases expected.json did not hold.
    rel_tol : float
    mode : {"check", "update", "init"}
    results : dict
        case name -> result.
    """

    folder: str
    cases: int
    drift: tuple
    recorded: int = 0
    new_cases: int = 0
    rel_tol: float = DEFAULT_REL_TOL
    mode: str = "check"
    results: dict = field(default_factory=dict, repr=False)

    @property
    def verdict(self) -> str:
        """``"pass"``, ``"drift"`` (exit status 1), ``"updated"`` or ``"initialized"``."""
        return {"update": "updated", "init": "initialized"}.get(
            self.mode, "drift" if self.drift else "pass")

    def as_json(self) -> dict:
        """The ``encspeed.regress-report/1`` document (docs/schemas.md)."""
        return {"schema": REPORT_SCHEMA, "folder": self.folder, "mode": self.mode,
                "cases": self.cases, "rel_tol": self.rel_tol,
                "drift": [{"case": c, "field": f, "expected": a, "got": b,
                           "tolerance": "exact" if t is None else t}
                          for c, f, a, b, t in self.drift],
                "recorded": self.recorded, "new_cases": self.new_cases,
                "verdict": self.verdict}


def _spec(folder: str, spec: dict) -> tuple[list, dict, float]:
    """The cases, the defaults and rel_tol of a parsed regress.toml, checked."""
    where = os.path.join(folder, "regress.toml")
    defaults = dict(spec.get("defaults", {}))
    rel_tol = defaults.pop("rel_tol", DEFAULT_REL_TOL)
    if isinstance(rel_tol, bool) or not isinstance(rel_tol, (int, float)) or not \
            0 <= rel_tol < 1:
        raise InputError(f"{where}: rel_tol = {rel_tol!r} must be a number from 0 to 1")
    unknown = [k for k in spec if k not in ("defaults", "case")]
    if unknown:
        raise InputError(f"{where}: unknown table {unknown[0]!r}; use [defaults] and [[case]]")
    cases = spec.get("case", [])
    if not isinstance(cases, list) or not cases:
        raise InputError(f"{where} lists no [[case]]")
    names = [case_name(c, defaults) for c in cases]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"{where}: two cases are named {twice[0]!r}; give each its own name")
    return cases, defaults, rel_tol


def _expected(folder: str) -> dict:
    path = os.path.join(folder, "expected.json")
    if not os.path.exists(path):
        return {}
    try:
        with open(path) as f:
            return json.load(f).get("cases", {})
    except (OSError, ValueError, AttributeError) as exc:
        raise InputError(f"{path}: unreadable ({exc}); rewrite it with ",
                         Param("update", "True")) from None


def regress(folder: str, update: bool = False, spec: dict | None = None,
            mode: str | None = None) -> Run:
    """Run every case of ``folder``; compare with, or (``update``) rewrite, expected.json.

    Parameters
    ----------
    folder : str
    update : bool
        Rewrite expected.json with the results.
    spec : dict, optional
        The parsed regress.toml (default: read ``folder/regress.toml``).
    mode : str, optional
        The Run's mode (default ``"update"`` or ``"check"``; ``"init"``: every value is new,
        whatever expected.json held).

    Returns
    -------
    Run
    """
    cases, defaults, rel_tol = _spec(folder, spec if spec is not None else
                                     _toml(os.path.join(folder, "regress.toml")))
    expected = {} if mode == "init" else _expected(folder)
    results, drift, recorded, new = {}, [], 0, 0
    for case in cases:
        name = case_name(case, defaults)
        results[name] = got = case_result(folder, case, defaults)
        old = expected.get(name)
        if old is None:
            new += 1
            if update:
                recorded += len(got)
            else:
                drift.append((name, "(case)", "absent", "new", None))
            continue
        for row in compare(old, got, rel_tol):
            if update and row[0] not in old:
                recorded += 1
            else:
                drift.append((name, *row))
    drift += [(name, "(case)", "present", "removed", None)
              for name in sorted(set(expected) - set(results))]
    if update:
        from encspeed_cli.base.files import write_json

        write_json(os.path.join(folder, "expected.json"),
                   {"schema": SCHEMA, "rel_tol": rel_tol, "cases": results}, sort_keys=True)
    return Run(folder, len(results), tuple(drift), recorded, new, rel_tol,
               mode or ("update" if update else "check"), results)


def init(folder: str, captures, settings: dict, force: bool = False) -> Run:
    """Write a new ``folder/regress.toml``, one case per capture x dt x k, and its
    expected.json; ``regress(folder)`` then passes.

    Parameters
    ----------
    folder : str
        Where both files go (an existing folder).
    captures : sequence of str
        Capture paths; each case names its capture relative to ``folder``.
    settings : mapping
        Any key of :data:`CASE_KEYS` but ``name`` and ``capture`` (None, and a setting at its
        default, are left out of the file), and ``rel_tol``. ``pul`` and ``dt`` are
        required; ``dt`` (s, or a text such as ``"1ms"``) and ``k`` may each be one value or
        a sequence. A ``reference`` file is named as the caller names it, like the captures
        (it is written relative to ``folder``).
    force : bool
        Replace an existing regress.toml or expected.json.

    Returns
    -------
    Run
        Mode ``"init"``: every value recorded.

    Raises
    ------
    InputError
        Either file exists (without ``force``), an unknown setting, no ``pul`` or ``dt``, or
        a case that does not run (nothing is written then).
    """
    from encspeed_cli.base.files import check_writable, together, write_text

    if not os.path.isdir(folder):
        raise InputError(f"{folder}: no such folder")
    paths = [os.path.join(folder, n) for n in ("regress.toml", "expected.json")]
    text = toml_text(folder, captures, settings)
    check_writable(paths, force)
    spec = _tomllib().loads(text)  # the cases as regress() will read them
    with together():  # both files, or neither
        write_text(paths[0], text)
        return regress(folder, update=True, spec=spec, mode="init")
