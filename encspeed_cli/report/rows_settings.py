"""The settings sidecar of a sweep's rows file: ``ROWS.settings.json`` (docs/schemas.md).

It records what the rows were made with (every setting that changes a number, the dt, k and
method lists, the encspeed version) and, for each capture, which file its rows came from
(path, size, modification time, SHA-256 of its bytes) with what the summary needs of it
beyond its rows (the reference's own error, the disc's pitch error). ``--resume`` refuses
other settings and redoes a capture whose file changed.

While a sweep runs, each finished capture's record is appended to ``ROWS.settings.journal``
in one write (as its rows are to the rows file or its journal); the sidecar is written again,
whole, when the sweep ends, and the journal removed.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading

from encspeed_cli.errors import InputError

SCHEMA = "encspeed.sweep-settings/1"
#: Each recorded setting's option, for the line that says what differs.
FLAGS = {"pul": "--pul", "dt_s": "--dt", "k": "-k", "methods": "--method",
         "reference": "--reference", "reference_sha256": "--reference (its file's content)",
         "reference_dt_s": "--reference-dt", "reference_units": "--reference-units",
         "channel": "--channel", "threshold_v": "--threshold", "hysteresis_v": "--hysteresis",
         "edge": "--edge", "min_pulse_s": "--min-pulse", "subsample": "--subsample",
         "repair_missing": "--repair-missing", "zero_speed": "--zero-speed",
         "min_speed_rev_s": "--min-speed", "quadrature": "--quadrature",
         "channel_a": "--channel-a", "channel_b": "--channel-b", "channel_z": "--channel-z",
         "step_dir": "--step-dir", "dir_invert": "--dir-invert", "segments": "--segments",
         "fs_hz": "--fs", "ts_s": "--ts", "start_s": "--start", "stop_s": "--stop",
         "allow_truncated": "--allow-truncated", "encspeed": "encspeed version",
         "gray": "--gray", "gray_binary": "--gray-binary", "per": "--per"}


def sidecar_path(rows_path: str) -> str:
    """``ROWS.settings.json``."""
    return rows_path + ".settings.json"


def _journal(rows_path: str) -> str:
    return rows_path + ".settings.journal"


def file_identity(path: str) -> dict:
    """``{"size", "mtime_ns", "sha256"}`` of a file (its bytes read in 1 MiB blocks)."""
    st = os.stat(path)
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)  # hashlib lets other threads run while it hashes a block
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "sha256": h.hexdigest()}


class Identity:
    """A file's identity, computed on a thread of its own while the capture is read and
    analysed (the file is in the page cache by then, or read beside the reader)."""

    def __init__(self, path: str):
        self.path, self.value, self.error = path, None, None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        try:
            self.value = file_identity(self.path)
        except OSError as exc:
            self.error = exc

    def result(self) -> dict | None:
        """The identity, or None when the file could not be read."""
        self._thread.join()
        return self.value


def same_file(recorded: dict | None, path: str) -> bool:
    """Whether ``path`` still holds what ``recorded`` says: the same size and modification
    time (taken as unchanged, as make and rsync do), or else the same SHA-256."""
    if not recorded:
        return False
    try:
        st = os.stat(path)
    except OSError:
        return False
    if st.st_size != recorded.get("size"):
        return False
    if st.st_mtime_ns == recorded.get("mtime_ns"):
        return True
    try:
        return file_identity(path)["sha256"] == recorded.get("sha256")
    except OSError:
        return False


class SettingsLog:
    """The sidecar of a sweep being written: ``start`` it with the settings and the records
    kept by a resume, ``add`` each finished capture's record, ``close`` at the end."""

    def __init__(self, rows_path: str, settings: dict, kept: dict):
        from encspeed_cli.base.files import write_json

        self.rows_path, self.settings = rows_path, settings
        self.captures = dict(kept)
        write_json(sidecar_path(rows_path), self._doc())
        if os.path.exists(_journal(rows_path)):
            os.remove(_journal(rows_path))  # its records are in the sidecar now

    def _doc(self) -> dict:
        return {"schema": SCHEMA, "settings": self.settings,  # in path order, not finish order
                "captures": dict(sorted(self.captures.items()))}

    def add(self, capture: str, record: dict) -> None:
        """A finished capture's record, appended in one write."""
        from encspeed_cli.base.files import append_record

        self.captures[capture] = record
        append_record(_journal(self.rows_path), json.dumps({capture: record}) + "\n")

    def close(self) -> None:
        from encspeed_cli.base.files import write_json

        write_json(sidecar_path(self.rows_path), self._doc())
        if os.path.exists(_journal(self.rows_path)):
            os.remove(_journal(self.rows_path))


def read_sidecar(rows_path: str) -> dict | None:
    """The sidecar of ``rows_path`` with the records of its journal (a killed sweep's),
    None when there is none.

    Raises
    ------
    InputError
        A sidecar that is not one.
    """
    path = sidecar_path(rows_path)
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            doc = json.load(f)
        if not isinstance(doc, dict) or doc.get("schema") != SCHEMA or \
                not isinstance(doc.get("settings"), dict) or \
                not isinstance(doc.get("captures"), dict):
            raise ValueError(f"not an {SCHEMA} document")
    except (OSError, UnicodeError, ValueError) as exc:
        raise InputError(f"{path}: not a sweep's settings sidecar ({exc}); its rows' settings "
                         f"are unknown: run the sweep again with --force") from None
    if os.path.exists(_journal(rows_path)):
        with open(_journal(rows_path)) as f:
            for line in f:
                try:
                    doc["captures"].update(json.loads(line))
                except (ValueError, TypeError):
                    break  # a last line cut short by a kill
    return doc


def differences(recorded: dict, wanted: dict, rows_name: str) -> list[str]:
    """``--pul 100 here, 160 in ROWS`` for each setting that differs."""
    out = []
    for key in sorted(set(recorded) | set(wanted), key=lambda k: list(FLAGS).index(k)
                      if k in FLAGS else len(FLAGS)):
        a, b = wanted.get(key), recorded.get(key)
        if a != b:
            flag = FLAGS.get(key, key)
            out.append(f"{flag} {_text(key, a)} here, {_text(key, b)} in {rows_name}")
    return out


def _text(key: str, value) -> str:
    if value is None:
        return "rev" if key == "per" else "not given"  # a sidecar without per: rev
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, list):
        return ",".join(_text(key, v) for v in value)
    if isinstance(value, float) and key.endswith("_s"):
        from encspeed_cli.base.units import duration_text

        return duration_text(value)
    return f"{value:g}" if isinstance(value, float) else str(value)
