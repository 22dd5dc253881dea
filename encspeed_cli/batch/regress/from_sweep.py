"""Regression cases from a sweep: the captures and settings its rows file's sidecar records
(``ROWS.settings.json``, docs/schemas.md), for :func:`~encspeed_cli.batch.regress.init`."""

from __future__ import annotations

import os

from encspeed_cli.errors import InputError

#: Sidecar setting -> regress case key (the others are named alike).
KEYS = {"dt_s": "dt", "threshold_v": "threshold", "hysteresis_v": "hysteresis",
        "min_pulse_s": "min_pulse", "reference_dt_s": "reference_dt",
        "min_speed_rev_s": "min_speed", "fs_hz": "fs", "ts_s": "ts", "start_s": "start",
        "stop_s": "stop"}
#: Sidecar settings that are not settings of a case (``per`` names what a rev is and
#: changes no number).
NOT_CASE = ("encspeed", "reference_sha256", "segments", "per")


def from_sweep(rows_path: str) -> tuple[list[str], dict]:
    """``(captures, settings)`` of the sweep that wrote ``rows_path``: every capture it
    finished (as its rows name them) and its settings as regress case keys.

    Raises
    ------
    InputError
        No sidecar; a sweep over plateaus (``--segments``: rows of plateaus, not of cases) or
        with a reference table (one reference per capture); no finished capture.
    """
    from encspeed_cli.report.rows_settings import read_sidecar, same_file, sidecar_path

    if not os.path.isfile(rows_path):
        raise InputError(f"{rows_path}: no such rows file")
    doc = read_sidecar(rows_path)
    if doc is None:
        raise InputError(f"{rows_path}: no {os.path.basename(sidecar_path(rows_path))} beside "
                         f"it: only a sweep's rows file with its settings sidecar can give "
                         f"regression cases")
    recorded = doc["settings"]
    if recorded.get("segments"):
        raise InputError(f"{rows_path}: a sweep over plateaus (--segments): its rows are "
                         f"plateaus, not regression cases")
    if recorded.get("reference_sha256"):
        raise InputError(f"{rows_path}: a sweep against a reference table gives each capture "
                         f"its own reference, and --init writes one shared reference for "
                         f"its cases; write those cases' reference = ... by hand")
    captures = sorted(doc["captures"])
    gone = [c for c in captures if not os.path.isfile(c)]
    changed = [c for c in captures if c not in gone and not same_file(doc["captures"][c], c)]
    if gone or changed:
        raise InputError(f"{rows_path}: " + "; ".join(
            f"{len(cs)} of its captures {what} since the sweep ({', '.join(cs[:3])}"
            f"{' ...' if len(cs) > 3 else ''})" for cs, what in ((gone, "are gone"),
                                                              (changed, "changed")) if cs)
            + ": the cases would not record the sweep's numbers; run the sweep again")
    if not captures:
        raise InputError(f"{rows_path}: its sidecar records no finished capture")
    settings = {KEYS.get(k, k): v for k, v in recorded.items() if k not in NOT_CASE}
    settings["methods"] = ",".join(settings["methods"])
    for key in ("step_dir", "gray"):
        if settings.get(key):
            settings[key] = tuple(settings[key])
    return captures, settings
