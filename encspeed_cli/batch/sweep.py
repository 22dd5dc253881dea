"""Sweeps: every capture of a folder x every dt x every k x every method, one row each.

Each capture is read and conditioned once, its reference run once; then the estimators run
for each (dt, k). Captures run in worker processes (``jobs``). Every finished capture is
recorded at a constant cost (appended to a CSV output, or to a JSON or HDF5 output's journal),
so a sweep killed at any moment keeps every completed capture whole, and ``resume`` skips the
captures already done; the output is written in order once, at the end.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from encspeed_cli.batch.collection import SIDECAR, Collection, collect  # noqa: F401
from encspeed_cli.batch.collection import voltage_from_name  # noqa: F401
from encspeed_cli.errors import InputError, Interrupted, Param
from encspeed_cli.analysis.settings import Settings
from encspeed_cli.batch.plan import Plan, moves_path, plan, prepare_moves_folder  # noqa: F401


def sweep_capture(path: str, plan: Plan) -> tuple[list[dict], dict]:
    """The rows of one capture (raises InputError for a bad capture); with settings
    ``segments``, the rows of each of its plateaus. And what its record keeps beside them:
    ``reference_rel_error`` (segment, or "", -> the reference's own error) and
    ``pitch_error`` (``rms``, ``max_abs``: the diagnostics', or None)."""
    from encspeed_cli.analysis import pipeline as analysis
    from encspeed_cli.reference.segments import PLATEAU_MIN_S

    capture = analysis.open_capture(path, plan.fs, plan.ts, plan.start, plan.stop,
                                    plan.allow_truncated)
    voltage = voltage_from_name(path)
    if voltage is None and isinstance(capture.metadata.get("voltage"), (int, float)):
        voltage = float(capture.metadata["voltage"])
    pairs = [(dt, k) for dt in plan.dts for k in plan.ks]
    settings = plan.settings_for(path)
    if not settings.segments:
        rows, reference, pulses = _rows(path, voltage, capture, settings, pairs)
        _moves_file(plan, path, capture, reference)
        return rows, _record(pulses, {"": reference.error_rel})
    scan = analysis.scan_capture(capture, settings, [])
    pulses, reference = scan.pulses, scan.reference
    _moves_file(plan, path, capture, reference)
    windows = analysis.plateau_windows(reference)
    if not windows:
        raise InputError(f"{path}: no plateau (a steady stretch of at least "
                         f"{PLATEAU_MIN_S:g} s) in this capture")
    inner = analysis.plateau_settings(settings)
    rows, errors = [], {}
    for i, (a, b) in enumerate(windows, 1):
        part, ref, _ = _rows(path, voltage, capture.window(a, b), inner, pairs, i)
        rows += part
        errors[str(i)] = ref.error_rel
    return rows, _record(pulses, errors)


def _moves_file(plan: Plan, path: str, capture, reference) -> None:
    """With ``moves_dir``: the capture's moves list, ``NAME.moves.csv`` in that folder."""
    if plan.moves_dir:
        from encspeed_cli.report.motion import write_moves

        write_moves(moves_path(plan.moves_dir, path), reference.motion, capture.start_s,
                    plan.settings.per)


def _record(pulses, errors: dict) -> dict:
    pitch = (pulses.quality or {}).get("pitch_error")
    return {"reference_rel_error": errors,
            "pitch_error": {"rms": pitch["rms"], "max_abs": pitch["max_abs"]} if pitch else None}


def _rows(path: str, voltage, capture, settings: Settings, pairs, segment=None):
    """The rows of one capture (or of its plateau number ``segment``, a window of it), its
    Reference and its Pulses."""
    from encspeed_cli.analysis import pipeline as analysis

    scan = analysis.scan_capture(capture, settings, pairs)
    pulses, reference, estimations = scan.pulses, scan.reference, scan.estimations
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
                         "edges_used": est.edges_used, **where,
                         **({"per": settings.per} if settings.per != "rev" else {})})
    return rows, reference, pulses


def _sweep_one(path: str, plan: Plan):
    """``(path, rows, None, warnings, record)``, or ``(path, None, message, warnings,
    None)``: whatever goes wrong with one capture is that capture's failure, and the sweep
    goes on; the warnings raised on the way (a capture read though cut short) come back with
    it, from whichever process ran it. The record is what the rows file's sidecar keeps of
    the capture: with ``plan.identify``, its file's identity, hashed on a thread while the
    capture is read (:class:`~encspeed_cli.report.rows_settings.Identity`)."""
    import warnings

    from encspeed_cli.report.rows_settings import Identity

    identity = Identity(path) if plan.identify else None
    truth = _truth_identity(path, plan)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # each capture's own, however often seen before
        for quiet in (ResourceWarning, DeprecationWarning, PendingDeprecationWarning):
            warnings.simplefilter("ignore", quiet)  # ignored by default: not the user's
        path, rows, error, record = _attempt(path, plan)
    if identity is not None and record is not None:
        found = identity.result()
        record = {**found, **record, **truth} if found else None  # unhashed: done again
    return path, rows, error, tuple(dict.fromkeys(str(w.message) for w in caught)), record


def _truth_identity(path: str, plan: Plan) -> dict:
    """``{"truth": identity or None}`` of the capture's truth file when the reference is its
    truth (a resume redoes the capture when it changes, appears or goes), else ``{}``."""
    from encspeed_cli.reference.truth import TRUTH_REFERENCES, present_truth

    if not (plan.identify and plan.settings.reference in TRUTH_REFERENCES):
        return {}
    from encspeed_cli.report.rows_settings import file_identity

    found = present_truth(path)
    try:
        return {"truth": None if found is None else {"path": found, **file_identity(found)}}
    except OSError:
        return {"truth": None}


def _attempt(path: str, plan: Plan):
    try:
        rows, record = sweep_capture(path, plan)
        return path, rows, None, record
    except InputError as exc:  # its parameters named as data, for the CLI to render
        return path, None, exc, None
    except OSError as exc:  # unreadable (permissions, a disk error)
        return path, None, f"{path}: cannot read it ({exc.strerror or exc})", None
    except MemoryError:
        return path, None, f"{path}: not enough memory for this capture", None
    except Exception as exc:  # noqa: BLE001 - a defect of encspeed, shown as one
        return path, None, (f"{path}: encspeed failed on this capture ({type(exc).__name__}: "
                            f"{exc}); this is a bug, please report it with the file"), None


@dataclass
class SweepResult:
    """Rows, failures ``(capture, message)``, warnings ``(capture, message)``, skipped
    files and captures resumed."""

    rows: list = field(default_factory=list)
    failed: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    resumed: int = 0
    #: capture -> its record (the rows file's sidecar entry): the reference's own error,
    #: the disc's pitch error and, with a rows file, the file's identity.
    records: dict = field(default_factory=dict)
    #: Captures a resume did again because their file changed, and those whose rows it
    #: kept though they are not among the inputs.
    changed: list = field(default_factory=list)
    outside: list = field(default_factory=list)

    def summary(self) -> list[dict]:
        """Per (dt, k, method): see :func:`~encspeed_cli.batch.summary.summary`."""
        from encspeed_cli.batch.summary import summary

        return summary(self.rows, self.records)

    def why_over(self, summary: list | None = None) -> list[str]:
        """Why a method is over its bound on nearly every capture, in numbers (from the
        ``summary`` already made, if given)."""
        from encspeed_cli.batch.summary import why_over

        return why_over(self.summary() if summary is None else summary, self.records)


def _row_order(order, methods):
    """The key that puts rows in the order of a rows file: by capture (in ``order``, the
    collection's), plateau, dt, k and method (in ``methods``, the plan's)."""
    rank = {p: i for i, p in enumerate(order)}
    mrank = {m: i for i, m in enumerate(methods)}
    return lambda r: (rank.get(r["capture"], len(rank)), r["capture"], r.get("segment") or 0,
                      r["dt_s"], r["k"], mrank.get(r["method"], 99))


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
        Rows file (.csv, .json, .h5): each capture recorded as it ends (RowsLog, and the
        settings sidecar's SettingsLog), the file written in order at the end.
    jobs : int or None
        Worker processes (1: in this process; None: one per core).
    resume : bool
        Keep the rows of ``output`` and skip the captures that have all of theirs, made with
        the same settings (else InputError) from the same files (else done again).
    progress : callable, optional
        ``progress(path, ok)`` after each capture.
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:8786``) or ``local:N`` to run the captures
        on, with the same rows (:func:`~encspeed_cli.batch.workers.run_on_dask`).

    Raises ``Interrupted`` on Ctrl-C: its message says how many captures are recorded where.
    """
    from dataclasses import replace

    captures = [c for c in collection.captures if not _is_output(c, output)]
    plan = replace(plan, identify=bool(output))
    result, keep = _resumed(collection, captures, plan, output, resume)
    todo = [c for c in captures if c not in keep.rows]
    order = _row_order(captures, plan.methods)
    log, record_log = _logs(output, sorted(result.rows, key=order), plan, keep.records)
    done = [0]  # captures finished and recorded in this run

    def finish(path, rows, error, notes=(), record=None):
        result.warnings.extend((path, note) for note in notes)
        rows = sorted(rows or [], key=order)  # as in the output: its text is made once
        if error is None:
            result.rows.extend(rows)
            result.records[path] = record
        else:
            result.failed.append((path, error))
        if log is not None:  # a constant cost per capture, whatever the rows so far
            log.add(rows, None if error is None else (path, str(error)))
            if error is None and record is not None:  # after its rows: a record vouches
                record_log.add(path, record)
        done[0] += 1  # recorded
        if progress:
            progress(path, error is None)

    _run(todo, plan, jobs, scheduler, finish,
         lambda: _kept(output, len(captures), len(todo), done[0]))
    result.rows = sorted(result.rows, key=order)
    if log is not None:
        log.close(result.rows, result.failed, result.skipped)
        record_log.close()
    return result


def _resumed(collection: Collection, captures: list, plan: Plan, output, resume: bool):
    """A SweepResult holding what a resume keeps of ``output``, and the
    :class:`~encspeed_cli.batch.resume.Kept` (raises InputError for other settings)."""
    from encspeed_cli.batch.resume import Kept, kept

    keep = kept(output, captures, plan, plan.recorded()) if resume and output else Kept()
    result = SweepResult(skipped=list(collection.skipped),
                         rows=[r for c in keep.rows for r in keep.rows[c]],
                         resumed=len(keep.rows), changed=keep.changed,
                         outside=keep.outside, records=dict(keep.records))
    return result, keep


def _logs(output, rows: list, plan: Plan, records: dict):
    """The rows file's log and its sidecar's, started with what a resume kept (None, None
    without a rows file)."""
    if not output:
        return None, None
    from encspeed_cli.report.rows import RowsLog
    from encspeed_cli.report.rows_settings import SettingsLog

    settings = SettingsLog(output, plan.recorded(), records)  # first: if it cannot be
    return RowsLog(output, rows, plan.settings.per), settings  # written, the rows file
    # is left as it was


def _run(todo: list, plan: Plan, jobs, scheduler, finish, kept) -> None:
    """The captures ``todo`` on ``jobs`` processes (None: one per core) or a Dask
    ``scheduler``; an interrupt becomes :class:`~encspeed_cli.errors.Interrupted` saying
    ``kept()``."""
    from encspeed_cli.batch.workers import run

    try:
        run(todo, _sweep_one, plan, jobs or os.cpu_count() or 1, scheduler, finish)
    except KeyboardInterrupt:
        raise Interrupted(*kept()) from None


def _kept(output: str | None, total: int, todo: int, done: int) -> tuple:
    """What an interrupted sweep of ``total`` captures leaves (``todo`` of them to do in this
    run, ``done`` of those finished), and how to finish it: a message's parts."""
    before = total - todo  # kept by a resume
    if not output:
        return (f"{done} of {total} captures were done, and nothing was written",)
    from encspeed_cli.base.files import extension
    from encspeed_cli.report.rows import journal_path

    where = output if extension(output) == ".csv" else journal_path(output)
    return (f"{before + done} of {total} captures are recorded in {where}; the same sweep "
            f"with ", Param("resume", "True"), f" does the other {total - before - done}"
            f"{'' if where == output else f' and writes {output}'}")


def _is_output(path: str, output: str | None) -> bool:
    """Whether ``path`` is the sweep's own rows file (or its journal): never a capture."""
    if not output:
        return False
    from encspeed_cli.report.rows import journal_path

    mine = {os.path.abspath(output), os.path.abspath(journal_path(output))}
    return os.path.abspath(path) in mine
