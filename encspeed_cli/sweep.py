"""Sweeps: every capture of a folder x every dt x every k x every method, one row each.

Each capture is read and conditioned once, its reference run once; then the estimators run
for each (dt, k). Captures run in worker processes (``jobs``). After every finished capture
the whole output is rewritten atomically, so a sweep killed at any moment leaves a readable
file with every completed row, and ``resume`` skips the captures already in it.
"""

from __future__ import annotations

import json
import os
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

from encspeed_cli.errors import InputError

SCHEMA = "encspeed.sweep/1"
ROW_FIELDS = ("capture", "voltage_v", "dt_s", "k", "method", "reference_rev_s",
              "reference_method", "count", "mean_rev_s", "min_rev_s", "max_rev_s",
              "max_abs_rel_error", "mean_rel_error", "bound_rel_error",
              "bound_sampled_rel_error", "omega_lim_rev_s", "fs_hz", "channel", "edges",
              "edges_used")
OUTPUT_FORMATS = {".csv": "csv", ".json": "json", ".h5": "hdf5", ".hdf5": "hdf5"}
_VOLTAGE = re.compile(r"(?<![0-9.])(\d+(?:\.\d+)?)[vV](\d+)?(?![a-zA-Z])")


def voltage_from_name(path: str) -> float | None:
    """The supply voltage in a file name: ``capture_5.5V.mat``, ``5V5.h5``, ``7V.csv``."""
    m = _VOLTAGE.search(os.path.splitext(os.path.basename(path))[0])
    if not m:
        return None
    whole, frac = m.groups()
    return float(f"{whole}.{frac}") if frac and "." not in whole else float(whole)


def collect(paths) -> tuple[list[str], list[str]]:
    """Expand folders (not recursively) into capture files; the rest is skipped.

    Returns
    -------
    captures, skipped : list of str
    """
    from encspeed_cli.io import is_capture

    captures, skipped = [], []
    for path in paths:
        if os.path.isdir(path):
            for name in sorted(os.listdir(path)):
                full = os.path.join(path, name)
                if os.path.isfile(full):
                    (captures if is_capture(full) else skipped).append(full)
        elif is_capture(path):
            captures.append(path)
        elif os.path.exists(path):
            skipped.append(path)
        else:
            raise InputError(f"{path}: no such file or folder")
    if not captures:
        raise InputError(f"no captures ({', '.join(_extensions())}) in {', '.join(paths)}")
    return captures, skipped


def _extensions():
    from encspeed_cli.io import extensions

    return extensions()


@dataclass(frozen=True)
class Plan:
    """What every capture of a sweep is run with: one Settings (conditioning, methods,
    reference; its own dt and k unused), the dt and k lists, and ``--fs``."""

    settings: object
    dts: tuple
    ks: tuple
    fs: float | None = None

    @property
    def methods(self) -> tuple:
        return tuple(self.settings.methods)


def sweep_capture(path: str, plan: Plan) -> list[dict]:
    """The rows of one capture (raises InputError for a bad capture)."""
    from encspeed_cli import analysis
    from encspeed_cli.io import read_capture

    capture = read_capture(path, fs=plan.fs)
    pairs = [(dt, k) for dt in plan.dts for k in plan.ks]
    pulses, reference, runs = analysis.scan_capture(capture, plan.settings, pairs)
    voltage = voltage_from_name(path)
    if voltage is None and isinstance(capture.metadata.get("voltage"), (int, float)):
        voltage = float(capture.metadata["voltage"])
    rows = []
    for run in runs:
        for row in analysis.run_rows(run, reference):
            rows.append({"capture": path, "voltage_v": voltage, "dt_s": run.dt, "k": run.k,
                         "reference_rev_s": reference.speed_rev_s,
                         "reference_method": reference.method, **row,
                         "omega_lim_rev_s": run.omega_lim, "fs_hz": capture.fs,
                         "channel": pulses.channel, "edges": pulses.count,
                         "edges_used": run.edges_used})
    return rows


def _run_one(path: str, plan: Plan):
    try:
        return path, sweep_capture(path, plan), None
    except InputError as exc:
        return path, None, str(exc)


@dataclass
class SweepResult:
    rows: list = field(default_factory=list)
    failed: list = field(default_factory=list)  # (capture, message)
    skipped: list = field(default_factory=list)
    resumed: int = 0


def _ordered(rows: list, order: list[str], methods) -> list:
    rank = {p: i for i, p in enumerate(order)}
    mrank = {m: i for i, m in enumerate(methods)}
    return sorted(rows, key=lambda r: (rank.get(r["capture"], len(rank)), r["capture"],
                                       r["dt_s"], r["k"], mrank.get(r["method"], 99)))


def run(paths, plan: Plan, output: str | None = None, jobs: int = 1, resume: bool = False,
        progress=None) -> SweepResult:
    """Run a sweep.

    Parameters
    ----------
    paths : list of str
        Folders and files.
    plan : Plan
    output : str, optional
        Rows file (.csv, .json, .h5), rewritten atomically after every capture.
    jobs : int
        Worker processes (1: in this process).
    resume : bool
        Keep the rows of ``output`` and skip the captures that have all of theirs.
    progress : callable, optional
        Called as ``progress(path, ok)`` after each capture.
    """
    captures, skipped = collect(paths)
    result = SweepResult(skipped=skipped)
    if resume and output and os.path.exists(output):
        previous = read_rows(output)
        want = len(plan.dts) * len(plan.ks) * len(plan.methods)
        done = {}
        for row in previous:
            if row["capture"] in captures and row["method"] in plan.methods and \
                    row["dt_s"] in plan.dts and row["k"] in plan.ks:
                done.setdefault(row["capture"], []).append(row)
        complete = {c for c, rows in done.items() if len(rows) == want}
        result.rows = [r for c in complete for r in done[c]]
        result.resumed = len(complete)
        captures_todo = [c for c in captures if c not in complete]
    else:
        captures_todo = list(captures)

    def finish(path, rows, error):
        if error is None:
            result.rows.extend(rows)
            if output:
                result.rows = _ordered(result.rows, captures, plan.methods)
                write_rows(output, result)
        else:
            result.failed.append((path, error))
        if progress:
            progress(path, error is None)

    if jobs <= 1 or len(captures_todo) <= 1:
        for path in captures_todo:
            finish(*_run_one(path, plan))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(_run_one, path, plan) for path in captures_todo]
            for future in as_completed(futures):
                finish(*future.result())
    result.rows = _ordered(result.rows, captures, plan.methods)
    if output and not result.rows and not os.path.exists(output):
        write_rows(output, result)
    return result


def write_rows(path: str, result: SweepResult) -> None:
    """Write the rows (and failures, in JSON) atomically in the format of the extension."""
    from encspeed_cli.io.common import atomic_output
    from encspeed_cli.report import rows_csv

    fmt = OUTPUT_FORMATS[os.path.splitext(path)[1].lower()]
    if fmt == "csv":
        with atomic_output(path, mode="w") as f:
            f.write(rows_csv(result.rows, ROW_FIELDS))
    elif fmt == "json":
        doc = {"schema": SCHEMA, "rows": result.rows,
               "failed": [{"capture": c, "error": e} for c, e in result.failed],
               "skipped": result.skipped}
        with atomic_output(path, mode="w") as f:
            json.dump(doc, f, indent=1)
            f.write("\n")
    else:
        import h5py
        import numpy as np

        with atomic_output(path, mode=None) as tmp:
            with h5py.File(tmp, "w") as f:
                f.attrs["schema"] = SCHEMA
                g = f.create_group("rows")
                for name in ROW_FIELDS:
                    values = [r.get(name) for r in result.rows]
                    if name in ("capture", "method", "reference_method", "channel"):
                        g.create_dataset(name, data=np.array([str(v) for v in values],
                                                             dtype=h5py.string_dtype()))
                    else:
                        g.create_dataset(name, data=np.array(
                            [np.nan if v is None else v for v in values], dtype=np.float64))


def read_rows(path: str) -> list[dict]:
    """The rows of a sweep output (for ``--resume`` and for plotting a finished sweep)."""
    fmt = OUTPUT_FORMATS.get(os.path.splitext(path)[1].lower())
    if fmt is None:
        raise InputError(f"{path}: sweep outputs are {', '.join(OUTPUT_FORMATS)}")
    try:
        if fmt == "json":
            with open(path) as f:
                return json.load(f)["rows"]
        if fmt == "csv":
            import csv

            with open(path, newline="") as f:
                return [_typed(row) for row in csv.DictReader(f)]
        import h5py
        import numpy as np

        with h5py.File(path, "r") as f:
            g = f["rows"]
            columns = {name: g[name][()] for name in g}
        n = len(next(iter(columns.values()))) if columns else 0
        rows = []
        for i in range(n):
            row = {}
            for name, col in columns.items():
                v = col[i]
                v = v.decode() if isinstance(v, bytes) else v
                row[name] = None if isinstance(v, (float, np.floating)) and np.isnan(v) else (
                    v.item() if isinstance(v, np.generic) else v)
            rows.append(_typed(row))
        return rows
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path}: not a readable sweep output ({exc}); remove it or use "
                         f"--force") from None


_INTS = ("k", "count", "edges", "edges_used")
_STRS = ("capture", "method", "reference_method", "channel")


def _typed(row: dict) -> dict:
    out = {}
    for key, value in row.items():
        if key in _STRS:
            out[key] = value
        elif value in ("", None):
            out[key] = None
        else:
            out[key] = int(float(value)) if key in _INTS else float(value)
    return out
