"""Regression cases from a sweep: the captures and settings its rows file's sidecar records
(``ROWS.settings.json``, docs/schemas.md), for :func:`~encspeed_cli.regress.init`."""

from __future__ import annotations

import os

from encspeed_cli.errors import InputError

#: Sidecar setting -> regress case key (the others are named alike).
KEYS = {"dt_s": "dt", "threshold_v": "threshold", "hysteresis_v": "hysteresis",
        "min_pulse_s": "min_pulse", "reference_dt_s": "reference_dt",
        "min_speed_rev_s": "min_speed", "fs_hz": "fs", "ts_s": "ts", "start_s": "start",
        "stop_s": "stop"}
#: Sidecar settings that are not settings of a case.
NOT_CASE = ("encspeed", "reference_sha256", "segments")


def from_sweep(rows_path: str) -> tuple[list[str], dict]:
    """``(captures, settings)`` of the sweep that wrote ``rows_path``: every capture it
    finished (as its rows name them) and its settings as regress case keys.

    Raises
    ------
    InputError
        No sidecar; a sweep over plateaus (``--segments``: rows of plateaus, not of cases) or
        with a reference table (one reference per capture); no finished capture.
    """
    from encspeed_cli.report.rows_settings import read_sidecar, sidecar_path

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
                         f"its own reference, which a regression's shared settings cannot "
                         f"hold; give --reference for the cases instead")
    captures = sorted(c for c in doc["captures"] if os.path.isfile(c))
    if not captures:
        raise InputError(f"{rows_path}: none of the captures its sidecar records is there")
    settings = {KEYS.get(k, k): v for k, v in recorded.items() if k not in NOT_CASE}
    settings["methods"] = ",".join(settings["methods"])
    if settings.get("step_dir"):
        settings["step_dir"] = tuple(settings["step_dir"])
    return captures, settings
