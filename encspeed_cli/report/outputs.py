"""What each command writes or prints, in one call: the report, series and figures."""

from __future__ import annotations

import os
import sys

from encspeed_cli.errors import Message, parts_of
from encspeed_cli.base.files import together, write_text
from encspeed_cli.report import REPORT_FORMATS, kind_for
from encspeed_cli.report.console import print_rich


def _stdout(text: str) -> None:
    sys.stdout.write(text)


def _stderr(*lines) -> None:
    for line in lines:
        print(line, file=sys.stderr)


def report_format(fmt: str | None, output: str | None) -> str:
    """The report's format: as asked, else from the output's extension, else a table."""
    return fmt or (kind_for(output, REPORT_FORMATS) if output else "table")


def table_units(units: str | None, per: str = "rev"):
    """The speed unit of an estimate's table and figure (a
    :class:`~encspeed_cli.base.units.SpeedUnit`): ``units`` if it is a speed of ``per``'s kind
    (else an InputError), else ``per`` per second (rev/s, mm/s, ...)."""
    from encspeed_cli.base.units import speed_unit

    return speed_unit(units, per)


def emit_text(text: str, output: str | None, echo=_stdout) -> list[str]:
    """Write ``text`` to ``output``, or give it to ``echo`` (stdout); the paths written."""
    if output:
        write_text(output, text)
        return [output]
    echo(text)
    return []


def estimate_outputs(result, fmt: str, units: str, output=None, series=None, plot=None,
                     echo=_stdout, say=_stderr, position=None, moves=None) -> list[str]:
    """Everything ``encspeed estimate`` writes for one result.

    Parameters
    ----------
    result : EstimateResult
    fmt : {"table", "csv", "json"}
    units : str or SpeedUnit
        Of the table and the figure: ``rev/s``, ``rpm``, ``rad/s``, ... or, for settings
        ``per`` other than rev, a :class:`~encspeed_cli.base.units.SpeedUnit` of
        :func:`table_units` (``mm/s``, ``mm/min``...).
    output, series, plot, position, moves : str, optional
        Paths of the report, every estimate, the figure, the position log and the moves
        list.
    echo : callable
        Prints a report given as text when there is no ``output``.
    say : callable
        Prints lines on stderr: the warnings, when the report is not a table on stdout.

    Returns
    -------
    list of str
        The files written, in order.
    """
    from encspeed_cli.report.documents import estimate_text
    from encspeed_cli.report.tables import estimate_table

    written = []
    units = table_units(units, result.settings.per)
    if result.warnings and (output or fmt != "table"):  # the table shows them itself
        say(*(f"warning: {w}" for w in result.warnings))
    report = estimate_text(result, fmt, units) if output or fmt != "table" else None
    if report is not None and not output:
        emit_text(report, None, echo)
    elif report is None:
        print_rich(estimate_table(result, units))
    with together():  # renamed into place together, the report last
        written += _estimate_files(result, units, series, position, moves, plot, say)
        if report is not None and output:
            written += emit_text(report, output, echo)
    return written


def _estimate_files(result, units: str, series=None, position=None, moves=None,
                    plot=None, say=_stderr) -> list[str]:
    """The series, the position log, the moves list and the figure of an estimate, those
    asked for; the paths written. Of one channel's position, ``say`` tells it is unsigned."""
    written, per = [], result.settings.per
    if series:
        from encspeed_cli.report.rows import write_series

        write_series(series, result.series(), result.capture.fs, result.capture.start_s, per)
        written.append(series)
    if position:
        from encspeed_cli.report.rows import write_position

        ticks, counts = result.pulses.position
        signed = result.settings.signed
        write_position(position, ticks, counts, result.capture.fs,
                       result.settings.edge_angle, result.capture.start_s, signed, per)
        written.append(position)
        if not signed:
            say(unsigned_position_line(counts, result.settings.edge_angle, per))
    if moves:
        from encspeed_cli.report.motion import write_moves

        write_moves(moves, result.reference.motion, result.capture.start_s, per)
        written.append(moves)
    if plot:
        from encspeed_cli.report.speed_figure import estimate_figure

        estimate_figure(result, plot, units)
        written.append(plot)
    return written


def study_outputs(study, fmt: str, output=None, plot=None, echo=_stdout,
                  per: str = "rev") -> list[str]:
    """What ``encspeed bounds`` writes for a BoundsTable, a BoundsList (several dt, k), a
    Design or an AccelStudy: its text in ``fmt`` (to ``output`` or ``echo``) and, where it
    has one, its figure, speeds in ``per`` units per second (rev/s, mm/s...). The paths
    written."""
    from encspeed_cli.report import documents, figures

    texts = {"BoundsTable": (documents.bounds_text, figures.bounds_figure),
             "BoundsList": (documents.bounds_list_text, figures.bounds_list_figure),
             "Design": (documents.design_text, None),
             "AccelStudy": (documents.accel_text, figures.accel_figure)}
    text, figure = texts[type(study).__name__]
    written = []
    with together():
        if plot and figure is not None:
            figure(study, plot, per)
            written.append(plot)
        if fmt == "table" and not output and sys.stdout.isatty():
            print_rich(text(study, "terminal", per))  # fitted to the terminal, no number cut
            return written
        return written + emit_text(text(study, fmt, per), output, echo)


def unsigned_position_line(counts, angle: float, per: str = "rev") -> str:
    """What the position file of one channel holds: an unsigned count (``per`` units)."""
    last = int(counts[-1]) if len(counts) else 0
    return (f"position unsigned: {last} edges counted ({last * angle:.6g} {per}), one channel "
            f"has no direction (--step-dir STEP,DIR or --quadrature for the signed position)")


def info_outputs(description, fmt: str, plot=None, span=None, echo=_stdout,
                 per: str = "rev", words=str) -> list[str]:
    """What ``encspeed info`` prints and draws for a Description (its speed in ``per`` units
    per second: rev/s, mm/s...; why no channel was analysed with its parameters named by
    ``words``, an :data:`~encspeed_cli.errors.Words`); the paths written."""
    from encspeed_cli.report.documents import json_text, with_per
    from encspeed_cli.report.tables import info_table

    doc = with_per(description.json, per)
    if fmt == "json":
        echo(json_text(doc, indent=2))
    else:
        error = description.error
        print_rich(info_table(doc, None if error is None else error.words(words)))
    if not plot:
        return []
    if description.pulses is None:
        from encspeed_cli.errors import InputError

        raise InputError(f"{plot}: no trace to draw, no channel could be analysed (",
                         *parts_of(description.error), ")")
    from encspeed_cli.report.figures import trace_figure

    trace_figure(description.capture, description.channel, description.pulses, plot, span)
    return [plot]


def sweep_destinations(output, fmt: str, resume: bool, plan=None, plot=None,
                       figure=None) -> tuple:
    """(rows file or None, what standard output gets) for ``sweep -o OUTPUT --format FMT``:
    ``-o -`` is the rows on standard output, as CSV unless FMT says JSON. The figure's
    options (``figure``) are checked against ``plot`` and the ``plan`` first."""
    if plan is not None:
        from encspeed_cli.report.fig11 import check_figure

        check_figure(plan.dts, plan.ks, plot, **(figure or {}))
    if output != "-":
        return output, fmt
    if resume:
        from encspeed_cli.errors import InputError

        raise InputError("--resume needs a rows file to resume from: give -o FILE, not -o -")
    return None, fmt if fmt != "table" else "csv"


def sweep_outputs(result, captures: int, output=None, plot=None, fmt: str = "table",
                  echo=_stdout, skipped=(), figure=None) -> list[str]:
    """The summary table of a finished sweep (or its rows as CSV or JSON, ``fmt``) on
    stdout, with why a method is over its bound nearly everywhere, and its figure
    (``figure``: :func:`~encspeed_cli.report.fig11.sweep_figure`'s choices); returns the
    lines for stderr: each failure, the captures a resume did again, the files written and,
    if any failed, how many."""
    from encspeed_cli.report.tables import sweep_summary

    lines = [f"warning: {message}" if message.startswith(f"{path}:") else
             f"warning: {path}: {message}" for path, message in result.warnings]
    lines += [Message("failed ", *parts_of(message)) if str(message).startswith(f"{path}:") else
              Message(f"failed {path}: ", *parts_of(message)) for path, message in result.failed]
    if fmt != "table":
        from encspeed_cli.report.rows import rows_text

        echo(rows_text(result.rows, fmt, result.failed, skipped))
    elif result.rows:
        groups = result.summary()
        print_rich(sweep_summary(groups))
        echo("".join(f"note: {line}\n" for line in result.why_over(groups)))
    if result.outside:
        lines.append(f"resume: kept the rows of {len(result.outside)} capture(s) the rows file "
                     f"holds that are not among this sweep's inputs: "
                     + ", ".join(os.path.basename(c) for c in result.outside))
    if result.changed:
        names = ", ".join(os.path.basename(c) for c in result.changed)
        lines.append(f"resume: {len(result.changed)} capture(s) changed since their rows "
                     f"were written, done again and their old rows replaced: {names}")
    if output:
        lines.append(f"wrote {output} ({len(result.rows)} rows" + (
            f", {result.resumed} captures resumed" if result.resumed else "") + ")")
    if plot and not result.rows:
        lines.append(f"no figure: no capture gave rows, {plot} not written")
    if plot and result.rows:
        from encspeed_cli.report.fig11 import sweep_figure

        sweep_figure(result.rows, plot, records=result.records, **(figure or {}))
        lines.append(f"wrote {plot}")
    if result.failed:
        lines.append(f"sweep: {len(result.failed)} of {captures} captures failed")
    return lines


def skipped_line(skipped) -> str | None:
    """The files of a sweep's folders that are not captures, as one line (or None)."""
    import os

    if not skipped:
        return None
    names = [os.path.basename(p) for p in skipped]
    shown = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
    return f"skipped {len(names)} file(s) that are not captures: {shown}"


def regress_outputs(run, fmt: str = "table", echo=_stdout, say=_stderr) -> int:
    """What ``encspeed regress`` prints for a :class:`~encspeed_cli.batch.regress.Run`, and its
    exit status: 1 when a number drifted (and expected.json was not rewritten).

    Parameters
    ----------
    run : Run
    fmt : {"table", "json"}
        json: the ``encspeed.regress-report/1`` document on stdout. table: the drift (or
        what an update changed) on a terminal as a table fitted to its width (``COLUMNS``
        when set), or one block per field where the table does not fit; in a pipe or a file
        one tab-separated line per field; then the verdict.
    echo, say : callable
        Print text on stdout, lines on stderr.
    """
    from encspeed_cli.report.documents import json_text

    if fmt == "json":
        echo(json_text(run.as_json(), indent=2))
    elif run.drift:
        _drift_report(run.drift, run.mode != "check", echo)
    if run.verdict == "drift":
        say(_verdict(run))
        return 1
    if fmt != "json":
        echo(_verdict(run) + "\n")
    return 0


def _verdict(run) -> str:
    """The one line that ends a regression's report."""
    n, cases = len(run.drift), _count(run.cases, "case")
    if run.verdict == "drift":
        new = run.new_cases and f" ({_count(run.new_cases, 'case')} not in expected.json: " \
                                f"--update records them)"
        return f"regress: {_count(n, 'field')} drifted in {cases}{new or ''}"
    if run.verdict == "initialized":
        return f"initialized {run.folder}: {cases} in regress.toml, {run.recorded} values in " \
               f"expected.json"
    if run.verdict == "updated":
        recorded = run.recorded and f", {run.recorded} new values recorded" + (
            f" ({_count(run.new_cases, 'new case')})" if run.new_cases else "")
        return f"updated {run.folder}/expected.json: {cases}, {_count(n, 'field')} changed" \
               f"{recorded or ''}"
    return f"regress: {cases}, no drift"


#: Rows of drift a terminal is shown (rich takes about 0.9 ms a row: 11 s for 12 642 rows);
#: a longer drift says how many more there are and how to see them all.
RICH_ROWS = 200


def _drift_report(drift, update: bool, echo) -> None:
    """The drift as a table or blocks on a terminal, as lines in a pipe or a file."""
    import shutil

    from encspeed_cli.report import tables

    if not sys.stdout.isatty():
        echo(tables.drift_lines(drift))
        return
    width = shutil.get_terminal_size().columns  # COLUMNS when set, else the terminal's
    head = drift[:RICH_ROWS]
    shown = tables.drift_table(head, update) if tables.drift_width(head) <= width else \
        tables.drift_blocks(head, update)
    print_rich(shown)
    if len(drift) > RICH_ROWS:
        echo(f"... and {len(drift) - RICH_ROWS} more drifted fields ({len(drift)} in all): "
             f"redirect the output to a file for every one, a line each\n")


def _count(n: int, noun: str) -> str:
    """``1 case``, ``2 cases``."""
    return f"{n} {noun}" + ("" if n == 1 else "s")
