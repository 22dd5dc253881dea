"""What a resumed sweep keeps: the captures of its rows file that have every row of the
plan, made with the same settings from the same files (docs/schemas.md, the sidecar)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

from encspeed_cli.errors import InputError


@dataclass
class Kept:
    """``rows``: capture -> its rows; ``records``: capture -> its sidecar record;
    ``changed``: captures whose file (or truth file) changed since their rows were recorded
    (done again); ``outside``: recorded captures that are not among this run's inputs (their
    rows kept as they are)."""

    rows: dict = field(default_factory=dict)
    records: dict = field(default_factory=dict)
    changed: list = field(default_factory=list)
    outside: list = field(default_factory=list)


def normalized(settings: dict) -> dict:
    """Settings as a JSON file gives them back (tuples as lists)."""
    return json.loads(json.dumps(settings))


def kept(output: str, captures, plan, settings: dict) -> Kept:
    """The captures a resume of ``output`` keeps.

    Raises
    ------
    InputError
        ``output`` has rows but no settings sidecar (made before there was one), or its
        settings differ from ``settings``: one line naming each that differs.
    """
    from encspeed_cli.report.rows import journal_path
    from encspeed_cli.report.rows_settings import (differences, read_sidecar, same_file,
                                                   sidecar_path)

    if not (os.path.exists(output) or os.path.exists(journal_path(output))):
        return Kept()
    name = os.path.basename(output)
    rows = _rows_of(output)  # refuses a file that is not a sweep's
    doc = read_sidecar(output)
    if doc is None:
        raise InputError(f"{output}: no {os.path.basename(sidecar_path(output))} beside it "
                         f"(written by an older encspeed, or not by a sweep), so the settings "
                         f"of its rows are unknown and --resume cannot check them: run the "
                         f"sweep again without --resume, with --force")
    diffs = differences(doc["settings"], normalized(settings), name)
    if diffs:
        raise InputError(f"cannot resume {name}: " + "; ".join(diffs)
                         + f" (resume with the settings of {name}, or start again with "
                           f"--force and no --resume)")
    out = Kept()
    records = doc["captures"]
    inputs = set(captures)
    for capture, kept_rows in _complete(rows, list(records), plan).items():
        if capture not in records:
            continue  # killed between its rows and its record: done again
        if capture not in inputs:  # not among this run's inputs: kept as recorded
            out.rows[capture], out.records[capture] = kept_rows, records[capture]
            out.outside.append(capture)
        elif same_file(records[capture], capture) and _same_truth(records[capture], capture):
            out.rows[capture], out.records[capture] = kept_rows, records[capture]
        else:
            out.changed.append(capture)
    return out


def _same_truth(record: dict, capture: str) -> bool:
    """Whether the truth file a capture's rows were measured against is still the same (or
    still absent); True when the reference was not its truth."""
    from encspeed_cli.report.rows_settings import same_file
    from encspeed_cli.reference.truth import present_truth

    if "truth" not in record:
        return True
    found = present_truth(capture)
    was = record["truth"]
    if was is None or found is None:
        return was is None and found is None
    return found == was.get("path") and same_file(was, found)


def _rows_of(output: str) -> list:
    """The rows of ``output``, or of its journal when a killed JSON or HDF5 sweep left one
    (it holds every row it finished)."""
    from encspeed_cli.report.rows import journal_path, read_journal, read_rows

    return read_journal(output) if os.path.exists(journal_path(output)) else read_rows(output)


def _complete(rows: list, captures, plan) -> dict:
    """The ``captures`` whose ``rows`` are every row of the plan (with segments: every row of
    each of their plateaus, and rows of plateaus only): capture -> rows."""
    want = len(plan.dts) * len(plan.ks) * len(plan.methods)
    captures = set(captures)
    done: dict = {}
    for row in rows:
        if row["capture"] in captures and row["method"] in plan.methods and \
                row["dt_s"] in plan.dts and row["k"] in plan.ks:
            done.setdefault(row["capture"], {}).setdefault(row.get("segment"), []).append(row)
    segmented = bool(plan.settings.segments)
    return {c: [r for part in parts.values() for r in part] for c, parts in done.items()
            if all(len(part) == want for part in parts.values())
            and all((s is not None) == segmented for s in parts)}
