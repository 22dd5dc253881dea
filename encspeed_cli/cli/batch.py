"""Commands on many captures: ``sweep`` (one row per capture x dt x k x method) and
``regress`` (the regression cases, rerun)."""

from __future__ import annotations

import sys

import click

from encspeed_cli.base.modes import ZERO_SPEED_MODES
from encspeed_cli.cli.options import (DURATION, METHOD, PER, PUL_OR_GRAY, _duration_item, _list,
                                      _positive_int, _reference_value, capture_options, echo_text,
                                      extension_list, init_only, options, output_options, say)
from encspeed_cli.report import FIGURE_FORMATS, ROWS_FORMATS


@click.command(short_help="One row per capture x dt x k x method over folders of captures.")
@click.argument("inputs", nargs=-1, required=True, type=click.Path())
@PUL_OR_GRAY
@PER
@click.option("--dt", "dts", required=True, callback=_list(_duration_item, "--dt"),
              help="Comma-separated dt values, e.g. 1ms,2ms,5ms.")
@click.option("-k", "ks", default="1", show_default=True, callback=_list(_positive_int, "-k"),
              help="Comma-separated k values, e.g. 1,40.")
@METHOD
@capture_options
@click.option("--reference-dt", type=DURATION, default=None,
              help="dt of the sync-harmonic reference run (default 2s, or the track for a "
                   "capture whose speed is not steady).")
@click.option("--reference", default=None, callback=_reference_value,
              help="mt, track, truth (each capture's .truth.json; truth,mt falls back to mt "
                   "where there is none), a speed in rev/s (--per's unit per second), or a "
                   "CSV table of capture,"
                   "reference_rev_s[,reference_rel_error]. Default: the reference run when "
                   "the speed is steady, else track.")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes (default: the cores).")
@click.option("--resume", is_flag=True, help="Keep the rows in -o and skip finished captures.")
@click.option("--segments", type=click.Choice(["auto"]), default=None,
              help="Rows for every plateau (steady stretch) of each capture instead.")
@click.option("--moves", type=click.Path(file_okay=False), default=None,
              help="A folder: each capture's moves and stops list as NAME.moves.csv there.")
@click.option("--scheduler", default=None,
              help="Run the captures on a Dask cluster: its scheduler's address "
                   "(tcp://host:8786), or local:N for a local cluster of N workers (needs "
                   "pip install 'encspeed[dask]'; --jobs is then unused).")
@click.option("-r", "--recursive", is_flag=True,
              help="Also search the subfolders of each folder (and ** in a quoted pattern).")
@click.option("--format", "fmt", type=click.Choice(["table", "csv", "json"]), default="table",
              show_default=True, help="Standard output: the summary table, or the rows "
                                      "themselves as CSV or JSON.")
@options(
    click.option("--plot-dt", "plot_dts", default=None, callback=_list(_duration_item, "--plot-dt"),
                 help="With --plot: the dt drawn (default every dt of the sweep), e.g. 1ms."),
    click.option("--plot-k", "plot_ks", default=None, callback=_list(_positive_int, "--plot-k"),
                 help="With --plot: the k drawn (default every k)."),
    click.option("--plot-layout", type=click.Choice(["dt", "methods"]), default="dt",
                 show_default=True, help="With --plot: a panel per dt and k with the methods "
                                         "overlaid, or a panel per method and k with the dt "
                                         "overlaid."))
@output_options(formats=None, output=f"Rows file: {extension_list(ROWS_FORMATS)}, or - for "
                                     f"standard output (CSV, or JSON with --format json).",
                plot=f"The error-versus-speed figure ({extension_list(FIGURE_FORMATS)}).",
                force="Replace an existing -o or --plot.")
def sweep(inputs, pul, per, dts, ks, methods, conditioning, rate, reference_dt, reference, jobs,
          output, resume, segments, moves, scheduler, recursive, fmt, force, plot, **figure):
    """One row per capture x dt x k x method over folders, files or patterns of captures."""
    from encspeed_cli import report
    from encspeed_cli.batch import sweep as sw
    from encspeed_cli.report import outputs

    plan = sw.plan(pul, dts, ks, methods, reference_dt, reference=reference,
                   segments=segments, per=per, moves_dir=moves, **rate, **conditioning)
    collection = sw.collect(inputs, recursive)
    if moves:
        sw.prepare_moves_folder(moves, collection.captures, force, resume)
    output, fmt = outputs.sweep_destinations(output, fmt, resume, plan, plot, figure)
    report.check_outputs(rows=output, figure=plot, force=force, replace=(output,) * resume,
                         inputs=tuple(c for c in collection.captures if c != output))
    say(outputs.skipped_line(collection.skipped))
    with report.console.progress_bar(len(collection.captures), "sweep") as advance:
        result = sw.sweep(collection, plan, output, jobs, resume, lambda path, ok: advance(),
                          scheduler)
    say(*outputs.sweep_outputs(result, len(collection.captures), output, plot, fmt, echo_text,
                               collection.skipped, figure))
    sys.exit(1 if result.failed else 0)


@click.command(short_help="Rerun the regression cases; exit 1 when a number drifted.")
@click.argument("folder", default="sample_data", type=click.Path())
@click.option("--update", is_flag=True, help="Rewrite expected.json and say what changed.")
@click.option("--init", is_flag=True,
              help="Write a new FOLDER/regress.toml, one case per capture of FOLDER x --dt x "
                   "-k with the settings given, and its expected.json.")
@click.option("--pul", type=click.IntRange(min=1), help="With --init: pulses per revolution.")
@click.option("--dt", "dts", callback=_list(_duration_item, "--dt"),
              help="With --init: comma-separated dt values, e.g. 1ms,2ms.")
@click.option("-k", "ks", default="1", show_default=True, callback=_list(_positive_int, "-k"),
              help="With --init: comma-separated k values, e.g. 1,40.")
@METHOD
@capture_options
@options(
    click.option("--reference-dt", type=DURATION, default=None,
                 help="With --init: dt of the sync-harmonic reference run (default 2s)."),
    click.option("--reference", default=None, callback=_reference_value,
                 help="With --init: mt, track, truth (truth,mt, truth,track), a .truth.json or "
                      "(time, speed) CSV file, or a speed in rev/s."),
    click.option("--zero-speed", type=click.Choice(ZERO_SPEED_MODES), default="honest",
                 show_default=True, help="With --init: honest (decaying) or strict estimates."),
    click.option("--min-speed", type=click.FloatRange(min=0), default=None,
                 help="With --init: rev/s below which a decaying estimate is 0."),
    click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table",
                 show_default=True, help="The drift as a table (lines in a pipe) or the "
                                         "encspeed.regress-report/1 JSON document."),
    click.option("--force", is_flag=True,
                 help="With --init: replace an existing regress.toml and expected.json."),
    click.option("--from-sweep", "from_sweep", type=click.Path(),
                 help="With --init: the captures and settings of the sweep that wrote this "
                      "rows file (from its .settings.json), instead of options."))
def regress(folder, update, init, fmt, force, conditioning, rate, dts, ks, from_sweep,
            **settings):
    """Run FOLDER/regress.toml and compare with FOLDER/expected.json (exit 1 on drift), or
    (--init) write both for the captures of FOLDER (or of a sweep, --from-sweep)."""
    from encspeed_cli.batch import regress as reg
    from encspeed_cli.report import outputs

    init_only(init, update, from_sweep)
    if init and from_sweep:
        from encspeed_cli.batch.regress.from_sweep import from_sweep as swept

        run = reg.init(folder, *swept(from_sweep), force)
    elif init:
        run = reg.init(folder, reg.captures_in(folder), {
            **settings, "dt": dts, "k": ks, **conditioning, **rate}, force)
    else:
        run = reg.regress(folder, update=update)
    sys.exit(outputs.regress_outputs(run, fmt, echo_text, say))
