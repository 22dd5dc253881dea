"""Sweeps: every capture of a folder x every dt x every k x every method, one row each.

Each capture is read and conditioned once, its reference run once; then the estimators run
for each (dt, k). Captures run in worker processes (``jobs``). Every finished capture is
recorded at a constant cost (appended to a CSV output, or to a JSON or HDF5 output's journal),
so a sweep killed at any moment keeps every completed capture whole, and ``resume`` skips the
captures already done; the output is written in order once, at the end.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from encspeed_cli.errors import InputError, Interrupted
from encspeed_cli.settings import Settings

_VOLTAGE = re.compile(r"(?<![0-9.])(\d+(?:\.\d+)?)[vV](\d+)?(?![a-zA-Z])")


def voltage_from_name(path: str) -> float | None:
    """The supply voltage in a file name: ``capture_5.5V.mat``, ``5V5.h5``, ``7V.csv``."""
    m = _VOLTAGE.search(os.path.splitext(os.path.basename(path))[0])
    if not m:
        return None
    whole, frac = m.groups()
    return float(f"{whole}.{frac}") if frac and "." not in whole else float(whole)


@dataclass(frozen=True)
class Collection:
    """The captures of a sweep's inputs (folders expanded, not recursively), and the files
    there that are not captures (``skipped``)."""

    captures: tuple
    skipped: tuple


#: The simulator's truth beside a capture: part of it, never reported as skipped.
SIDECAR = ".truth.json"


def collect(paths, recursive: bool = False) -> Collection:
    """Expand folders (and their subfolders, ``recursive``) and patterns (``data/*.mat``,
    ``**`` with ``recursive``; a quoted pattern the shell did not expand) into capture files
    by the format registry's extensions. Other files are listed as skipped, but for the
    simulator's ``.truth.json`` sidecars; hidden folders are not searched.

    Raises
    ------
    InputError
        A path that does not exist and matches nothing, or no capture at all.
    """
    import glob

    from encspeed_cli.io import extensions, is_capture

    captures, skipped = [], []
    for path in paths:
        if os.path.isdir(path):
            found = _files_in(path, recursive)
        elif os.path.exists(path):
            found = [path]
        elif any(c in path for c in "*?["):
            found = [p for p in sorted(glob.glob(path, recursive=recursive))
                     if os.path.isfile(p)]
            if not found:
                raise InputError(f"{path}: no file matches this pattern")
        else:
            raise InputError(f"{path}: no such file or folder")
        for full in found:
            if is_capture(full):
                captures.append(full)
            elif not full.endswith(SIDECAR) or full in paths:
                skipped.append(full)
    if not captures:
        raise InputError(f"no captures ({', '.join(extensions())}) in {', '.join(paths)}" + (
            "" if recursive or not any(map(os.path.isdir, paths)) else
            " (add --recursive to search subfolders)"))
    return Collection(tuple(dict.fromkeys(captures)), tuple(skipped))


def _files_in(folder: str, recursive: bool) -> list[str]:
    """The files of a folder in name order, and with ``recursive`` those of its subfolders
    (hidden ones aside), each folder's files before its subfolders'."""
    if not recursive:
        return [os.path.join(folder, n) for n in sorted(os.listdir(folder))
                if os.path.isfile(os.path.join(folder, n))]
    out = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        out += [os.path.join(root, n) for n in sorted(files)]
    return out


@dataclass(frozen=True)
class Plan:
    """What every capture of a sweep is run with: one Settings (conditioning, methods,
    reference; its own dt and k unused), the dt (s) and k lists, and ``fs`` (Hz) or ``ts``
    (s) overriding the files' sample rate."""

    settings: Settings
    dts: tuple
    ks: tuple
    fs: float | None = None
    ts: float | None = None
    start: float | None = None
    stop: float | None = None
    allow_truncated: bool = False

    @property
    def methods(self) -> tuple:
        return tuple(self.settings.methods)


def plan(pul: int, dts, ks=(1,), methods="all", reference_dt: float | None = None,
         fs: float | None = None, ts: float | None = None, start: float | None = None,
         stop: float | None = None, allow_truncated: bool = False, **conditioning) -> Plan:
    """A sweep's Plan: every dt (s) and k with the same conditioning and methods.

    Parameters
    ----------
    pul : int
    dts : sequence of float
        s.
    ks : sequence of int
    methods : str or sequence of str
    reference_dt : float or None
        s (None: 2 s, or the track for a capture whose speed is not steady).
    fs, ts : float, optional
        Sample rate (Hz) or period (s) overriding the files'.
    start, stop : float, optional
        The same time window of every capture, s.
    allow_truncated : bool
        Read captures cut short as far as they go (each with a warning) instead of failing.
    **conditioning
        :class:`~encspeed_cli.settings.Settings` fields (``channel``, ``edge``, ...).
    """
    settings = Settings(pul=pul, dt=dts[0], methods=methods, reference_dt=reference_dt,
                        **conditioning)  # its dt is checked here, and not used
    return Plan(settings, tuple(dts), tuple(ks), fs, ts, start, stop, allow_truncated)


def sweep_capture(path: str, plan: Plan) -> list[dict]:
    """The rows of one capture (raises InputError for a bad capture); with settings
    ``segments``, the rows of each of its plateaus."""
    from encspeed_cli import analysis

    capture = analysis.open_capture(path, plan.fs, plan.ts, plan.start, plan.stop,
                                    plan.allow_truncated)
    voltage = voltage_from_name(path)
    if voltage is None and isinstance(capture.metadata.get("voltage"), (int, float)):
        voltage = float(capture.metadata["voltage"])
    pairs = [(dt, k) for dt in plan.dts for k in plan.ks]
    if not plan.settings.segments:
        return _rows(path, voltage, capture, plan.settings, pairs)
    _, reference, _, _ = analysis.scan_capture(capture, plan.settings, [])
    windows = analysis.plateau_windows(reference, max(plan.dts))
    if not windows:
        raise InputError(f"{path}: no plateau (a steady stretch of at least "
                         f"{_shortest(plan):g} s) in this capture")
    inner = analysis.plateau_settings(plan.settings)
    return [row for i, (a, b) in enumerate(windows, 1)
            for row in _rows(path, voltage, capture.window(a, b), inner, pairs, i)]


def _shortest(plan: Plan) -> float:
    from encspeed_cli.segments import PLATEAU_MIN_DT, PLATEAU_MIN_S

    return max(PLATEAU_MIN_S, PLATEAU_MIN_DT * max(plan.dts))


def _rows(path: str, voltage, capture, settings: Settings, pairs, segment=None) -> list[dict]:
    """The rows of one capture (or of its plateau number ``segment``, a window of it)."""
    from encspeed_cli import analysis

    pulses, reference, estimations, _ = analysis.scan_capture(capture, settings, pairs)
    where = {"segment": segment, "segment_start_s": None, "segment_end_s": None}
    if segment is not None:
        where.update(segment_start_s=capture.start_s,
                     segment_end_s=capture.start_s + capture.n / capture.fs)
    rows = []
    for est in estimations:
        for row in analysis.summary_rows(est, reference):
            rows.append({"capture": path, "voltage_v": voltage, "dt_s": est.dt, "k": est.k,
                         "reference_rev_s": reference.speed_rev_s,
                         "reference_method": reference.method, **row,
                         "omega_lim_rev_s": est.omega_lim, "fs_hz": capture.fs,
                         "channel": pulses.channel, "edges": pulses.count,
                         "edges_used": est.edges_used, **where})
    return rows


def _sweep_one(path: str, plan: Plan):
    """``(path, rows, None, warnings)``, or ``(path, None, message, warnings)``: whatever
    goes wrong with one capture is that capture's failure, and the sweep goes on; the
    warnings raised on the way (a capture read though cut short) come back with it, from
    whichever process ran it."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # each capture's own, however often seen before
        for quiet in (ResourceWarning, DeprecationWarning, PendingDeprecationWarning):
            warnings.simplefilter("ignore", quiet)  # ignored by default: not the user's
        path, rows, error = _attempt(path, plan)
    return path, rows, error, tuple(dict.fromkeys(str(w.message) for w in caught))


def _attempt(path: str, plan: Plan):
    try:
        return path, sweep_capture(path, plan), None
    except InputError as exc:
        return path, None, str(exc)
    except OSError as exc:  # unreadable (permissions, a disk error)
        return path, None, f"{path}: cannot read it ({exc.strerror or exc})"
    except MemoryError:
        return path, None, f"{path}: not enough memory for this capture"
    except Exception as exc:  # noqa: BLE001 - a defect of encspeed, shown as one
        return path, None, (f"{path}: encspeed failed on this capture ({type(exc).__name__}: "
                            f"{exc}); this is a bug, please report it with the file")


@dataclass
class SweepResult:
    """Rows, failures ``(capture, message)``, warnings ``(capture, message)``, skipped
    files and captures resumed."""

    rows: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    resumed: int = 0

    def summary(self) -> list[dict]:
        """Per (dt, k, method): see :func:`summary`."""
        return summary(self.rows)


def _row_order(order, methods):
    """The key that puts rows in the order of a rows file: by capture (in ``order``, the
    collection's), plateau, dt, k and method (in ``methods``, the plan's)."""
    rank = {p: i for i, p in enumerate(order)}
    mrank = {m: i for i, m in enumerate(methods)}
    return lambda r: (rank.get(r["capture"], len(rank)), r["capture"], r.get("segment") or 0,
                      r["dt_s"], r["k"], mrank.get(r["method"], 99))


def _resumed(output: str, captures, plan: Plan) -> dict:
    """The captures of ``output`` (or of its journal) that have every row of the plan (with
    segments: every row of each of their plateaus, and rows of plateaus only): capture ->
    rows; none when neither exists."""
    from encspeed_cli.report.rows import journal_path, read_journal, read_rows

    if not (os.path.exists(output) or os.path.exists(journal_path(output))):
        return {}
    want = len(plan.dts) * len(plan.ks) * len(plan.methods)
    done: dict = {}  # a killed JSON or HDF5 sweep's journal holds every row it finished
    for row in read_journal(output) if os.path.exists(journal_path(output)) else \
            read_rows(output):
        if row["capture"] in captures and row["method"] in plan.methods and \
                row["dt_s"] in plan.dts and row["k"] in plan.ks:
            done.setdefault(row["capture"], {}).setdefault(row.get("segment"), []).append(row)
    segmented = bool(plan.settings.segments)
    return {c: [r for part in parts.values() for r in part] for c, parts in done.items()
            if all(len(part) == want for part in parts.values())
            and all((s is not None) == segmented for s in parts)}


def sweep(collection: Collection, plan: Plan, output: str | None = None,
          jobs: int | None = 1, resume: bool = False, progress=None,
          scheduler: str | None = None) -> SweepResult:
    """Run a sweep over collected captures.

    Parameters
    ----------
    collection : Collection
        From :func:`collect`.
    plan : Plan
    output : str, optional
        Rows file (.csv, .json, .h5): each capture recorded as it ends, at a constant cost
        (:class:`~encspeed_cli.report.rows.RowsLog`), the file written in order at the end.
    jobs : int or None
        Worker processes (1: in this process; None: one per core).
    resume : bool
        Keep the rows of ``output`` and skip the captures that have all of theirs.
    progress : callable, optional
        ``progress(path, ok)`` after each capture.
    scheduler : str, optional
        A Dask distributed scheduler's address (``tcp://host:8786``) or ``local:N`` to run
        the captures on, with the same rows (:func:`~encspeed_cli.workers.run_on_dask`).

    Raises
    ------
    Interrupted
        On Ctrl-C: its message says how many captures are recorded where.
    """
    from encspeed_cli.report.rows import RowsLog

    captures = [c for c in collection.captures if not _is_output(c, output)]
    result = SweepResult(skipped=list(collection.skipped))
    complete = _resumed(output, captures, plan) if resume and output else {}
    result.rows = [r for c in complete for r in complete[c]]
    result.resumed = len(complete)
    todo = [c for c in captures if c not in complete]
    order = _row_order(captures, plan.methods)
    log = RowsLog(output, sorted(result.rows, key=order)) if output else None
    done = [0]  # captures finished and recorded in this run

    def finish(path, rows, error, notes=()):
        result.warnings.extend((path, note) for note in notes)
        rows = sorted(rows or [], key=order)  # as in the output: its text is made once
        if error is None:
            result.rows.extend(rows)
        else:
            result.failed.append((path, error))
        if log is not None:  # a constant cost per capture, whatever the rows so far
            log.add(rows, None if error is None else (path, error))
        done[0] += 1  # recorded
        if progress:
            progress(path, error is None)

    _run(todo, plan, jobs, scheduler, finish,
         lambda: _kept(output, len(captures), len(todo), done[0]))
    result.rows = sorted(result.rows, key=order)
    if log is not None:
        log.close(result.rows, result.failed, result.skipped)
    return result


def _run(todo: list, plan: Plan, jobs, scheduler, finish, kept) -> None:
    """The captures ``todo`` on ``jobs`` processes (None: one per core) or a Dask
    ``scheduler``; an interrupt becomes :class:`~encspeed_cli.errors.Interrupted` saying
    ``kept()``."""
    from encspeed_cli.workers import run

    try:
        run(todo, _sweep_one, plan, jobs or os.cpu_count() or 1, scheduler, finish)
    except KeyboardInterrupt:
        raise Interrupted(kept()) from None


def _kept(output: str | None, total: int, todo: int, done: int) -> str:
    """What an interrupted sweep of ``total`` captures leaves (``todo`` of them to do in this
    run, ``done`` of those finished), and how to finish it."""
    before = total - todo  # kept by a resume
    if not output:
        return f"{done} of {total} captures were done, and nothing was written"
    from encspeed_cli.files import extension
    from encspeed_cli.report.rows import journal_path

    where = output if extension(output) == ".csv" else journal_path(output)
    return (f"{before + done} of {total} captures are recorded in {where}; the same sweep "
            f"with resume=True does the other {total - before - done}"
            f"{'' if where == output else f' and writes {output}'}")


def _is_output(path: str, output: str | None) -> bool:
    """Whether ``path`` is the sweep's own rows file (or its journal): never a capture."""
    if not output:
        return False
    from encspeed_cli.report.rows import journal_path

    mine = {os.path.abspath(output), os.path.abspath(journal_path(output))}
    return os.path.abspath(path) in mine


def summary(rows: list) -> list[dict]:
    """Per (dt, k, method), in the rows' order: ``captures``, the ``worst`` and the ``median``
    max |relative error| (None when no capture had an estimate), and ``over_sampled_bound``,
    the captures whose error exceeds their sampled bound (by more than 1e-9 of it: an error
    the constant-speed model does not explain)."""
    import statistics

    groups: dict = {}
    for r in rows:
        groups.setdefault((r["dt_s"], r["k"], r["method"]), []).append(r)
    out = []
    for (dt, k, method), group in groups.items():
        errs = [r["max_abs_rel_error"] for r in group if r["max_abs_rel_error"] is not None]
        over = sum(1 for r in group if r["max_abs_rel_error"] is not None
                   and r["bound_sampled_rel_error"] is not None
                   and r["max_abs_rel_error"] > r["bound_sampled_rel_error"] * (1 + 1e-9))
        out.append({"dt_s": dt, "k": k, "method": method, "captures": len(group),
                    "worst": max(errs) if errs else None,
                    "median": statistics.median(errs) if errs else None,
                    "over_sampled_bound": over})
    return out
