"""The ``encspeed`` command line: each command parses options, calls the library, formats.

The shared options, parameter types and the error boundary are in
:mod:`~encspeed_cli.cli.options`. Heavy modules are imported inside the commands so that
``encspeed --help`` stays quick.
"""

from __future__ import annotations

import sys

import click

from encspeed_cli import __version__
from encspeed_cli.errors import InputError
from encspeed_cli.cli.options import (DURATION, METHOD, PER, PUL, PUL_OR_GRAY, RATE, UNITS, Cli,
                                      _duration_item, _list, _positive_int, _reference_value,
                                      capture_options, echo_text, extension_list, init_only,
                                      options, output_options, say, say_written)
from encspeed_cli.estimators import METHODS
from encspeed_cli.io import names as format_names
from encspeed_cli.io import writable_extensions
from encspeed_cli.modes import ZERO_SPEED_MODES
from encspeed_cli.report import FIGURE_FORMATS, REPORT_FORMATS, ROWS_FORMATS, SERIES_FORMATS


@click.group(cls=Cli, context_settings={"help_option_names": ["-h", "--help"]},
             help=f"""Speed estimation from sampled incremental-encoder captures.

    Reads a capture ({format_names()}), finds its pulses and runs the {", ".join(METHODS)}
    estimators, with their errors against a long-dt reference run and the theoretical
    bounds.""")
@click.version_option(__version__, prog_name="encspeed")
def cli():
    pass


@cli.command(short_help="The speed in a capture by every method, with errors and bounds.")
@click.argument("capture", type=click.Path(dir_okay=True))
@PUL_OR_GRAY
@PER
@click.option("--dt", type=DURATION, required=True, help="Estimator sampling time, e.g. 1ms.")
@click.option("-k", "k", type=click.IntRange(min=1), default=1, show_default=True,
              help="Keep every k-th edge.")
@METHOD
@capture_options
@options(
    click.option("--zero-speed", type=click.Choice(ZERO_SPEED_MODES), default="honest",
                 show_default=True, help="honest: an estimate decays while no pulse comes; "
                                         "strict: the paper's estimators as they are."),
    click.option("--min-speed", type=click.FloatRange(min=0), default=None,
                 help="Speed (rev/s: --per's unit per second) below which a decaying "
                      "estimate is reported as 0 (stopped)."),
    click.option("--reference-dt", type=DURATION, default=None,
                 help="dt of the sync-harmonic reference run (default 2s; given, it is used "
                      "even when the speed is not steady)."),
    click.option("--reference", default=None, callback=_reference_value,
                 help="mt (whole-capture M/T), track (the capture's own speed against time), "
                      "truth (the capture's .truth.json, as encspeed simulate writes; truth,mt "
                      "falls back to mt), a .truth.json or (time, speed) CSV file, or a speed "
                      "in rev/s (--per's unit per second, whatever --units says). Default: "
                      "the reference run when the speed is steady, else track."),
    click.option("--reference-units", type=UNITS, default=None,
                 help="Speed unit of a CSV --reference whose header does not say."),
    click.option("--units", type=UNITS, default=None,
                 help="Speed units of the table and figure: rev/s (default), rpm, rad/s, "
                      "deg/s; with --per mm, mm/s (default) or mm/min, in/s... (JSON and CSV "
                      "are always rev/s: --per's unit per second)."),
    click.option("--segments", type=click.Choice(["auto"]), default=None,
                 help="Also estimate on every plateau (steady stretch) of the capture."),
    click.option("--position", type=click.Path(),
                 help="Write the position at every dt tick (.csv): signed with --quadrature, "
                      "--step-dir or --gray, else the unsigned count of the channel's edges."),
    click.option("--series", type=click.Path(),
                 help=f"Write every estimate ({extension_list(SERIES_FORMATS)})."),
    click.option("--moves", type=click.Path(),
                 help="Write the moves and the stops between them, one row each (.csv)."))
@output_options(output=f"Write the report here ({extension_list(REPORT_FORMATS)}).",
                plot=f"Draw estimates against time ({extension_list(FIGURE_FORMATS)}).")
def estimate(capture, conditioning, rate, units, fmt, output, force, series, plot, position,
             moves, **settings):
    """Estimate the speed in CAPTURE with every asked method, and their errors."""
    from encspeed_cli import analysis, report
    from encspeed_cli.report import outputs

    settings = analysis.Settings(**settings, **conditioning, moves=bool(moves))
    units = outputs.table_units(units, settings.per)  # refused before any work
    fmt = outputs.report_format(fmt, output)
    report.check_outputs(report=output, series=series, figure=plot, force=force,
                         position=position, moves=moves, inputs=(capture,))
    result = analysis.estimate_capture(capture, settings, keep=bool(series or plot), **rate,
                                       position=bool(position))
    say_written(outputs.estimate_outputs(result, fmt, units, output, series, plot, echo_text,
                                         say, position, moves))


@cli.command(short_help="Simulate a DAQ capture of an encoder, with its true speed.")
@click.option("-o", "--output", type=click.Path(), required=True,
              help=f"Capture file ({format_names(writable=True)}), or a folder with --voltages.")
@options(
    click.option("--speed", type=click.FloatRange(min=0), help="Constant speed, rev/s."),
    click.option("--voltage", type=float, help="Supply voltage, V (through the motor curve)."),
    click.option("--voltages", help="A sweep folder, one capture per voltage: 3:24:0.5 or 5,12."),
    click.option("--profile", help="ramp:W0:W1, step:W0:W1[:T], sine:MEAN:AMP:HZ, "
                                   "triangle:W0:W1:HZ, stopgo:W:MOVE_S:REST_S (rests and "
                                   "moves), moves:W:ACC:REST:DIST[:REST:DIST...] (a "
                                   "program of moves) or constant:W."),
    click.option("--duration", "duration_s", type=DURATION, default="10s", show_default=True,
                 help="Length of the capture."),
    click.option("--fs", "fs_hz", type=RATE, default=100_000.0, show_default=True,
                 help="Sample rate, Hz."),
    click.option("--pul", type=click.IntRange(min=1), default=160, show_default=True,
                 help="Pulses (slots) per revolution."),
    click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
                 help="Random seed (noise, spikes, disc)."),
    click.option("--seed-scheme", type=click.Choice(["params", "index"]), default="params",
                 show_default=True,
                 help="params: each capture's noise from the seed and its own voltage or "
                      "profile, the disc from the seed alone (one encoder; a capture the same "
                      "in any folder); index: from the seed plus its place in a --voltages "
                      "folder (seed, seed + 1, ...), as sample_data/ was made."),
    click.option("--ideal", is_flag=True, help="Turn every imperfection off."),
    click.option("--pitch-error", type=click.FloatRange(min=0), default=0.005, show_default=True,
                 help="Slot-edge position error, fraction of a pitch (s.d.)."),
    click.option("--duty", type=click.FloatRange(0, 1, min_open=True, max_open=True),
                 default=0.48, show_default=True, help="High fraction of a slot pitch."),
    click.option("--ripple", type=click.FloatRange(min=0), default=0.01, show_default=True,
                 help="Once-per-revolution relative speed ripple (eccentricity)."),
    click.option("--missed", type=click.FloatRange(0, 1), default=0.0, show_default=True,
                 help="Probability that a slot pass is missed."),
    click.option("--rise-time", "rise_time_s", type=DURATION, default="2us", show_default=True,
                 help="10-90 % rise time of the front end."),
    click.option("--noise", "noise_v", type=click.FloatRange(min=0), default=0.02,
                 show_default=True, help="Gaussian noise, V rms."),
    click.option("--spikes", "spikes_per_s", type=click.FloatRange(min=0), default=0.5,
                 show_default=True, help="One-sample spikes per second."),
    click.option("--spike-amplitude", "spike_v", type=click.FloatRange(min=0), default=2.0,
                 show_default=True, help="Largest spike, V."),
    click.option("--mat-version", type=click.Choice(["5", "7.3"]), default="5",
                 show_default=True, help="MAT-file version of a .mat capture."),
    click.option("--ext", type=click.Choice(writable_extensions()), default=".mat",
                 show_default=True, help="Format of the files of a --voltages folder."),
    click.option("--quadrature", is_flag=True,
                 help="Channels A, B and Z of a quadrature encoder (the shaft may reverse)."),
    click.option("--bounce", is_flag=True,
                 help="With --quadrature: contact bounce, bursts of 20-200 us pulses after "
                      "every switch of A and B (a mechanical encoder)."),
    click.option("--force", is_flag=True, help="Replace existing files."))
def simulate(output, mat_version, **model):
    """Simulate a DAQ capture of an encoder on a DC motor, with its true speed."""
    from encspeed_cli import simulate as sim

    for path, m in sim.plan_captures(output, **model):
        truth = sim.write(path, m, mat_version)
        click.echo(f"wrote {path}  ({truth['mean_speed_rev_s']:.4f} rev/s true mean)", err=True)


@cli.command(short_help="Rerun the regression cases; exit 1 when a number drifted.")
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
    from encspeed_cli import regress as reg
    from encspeed_cli.report import outputs

    init_only(init, update, from_sweep)
    if init and from_sweep:
        from encspeed_cli.regress.from_sweep import from_sweep as swept

        run = reg.init(folder, *swept(from_sweep), force)
    elif init:
        run = reg.init(folder, reg.captures_in(folder), {
            **settings, "dt": dts, "k": ks, **conditioning, **rate}, force)
    else:
        run = reg.regress(folder, update=update)
    sys.exit(outputs.regress_outputs(run, fmt, echo_text, say))


@cli.command(short_help="One row per capture x dt x k x method over folders of captures.")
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
    from encspeed_cli import report, sweep as sw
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


def _each(item, flag: str):
    """A callback of ``bounds``: a comma-separated list, each value through ``item`` and
    kept once, as a tuple (None when not given). A bad value or an empty item raises
    InputError, the one ``error:`` line of every bad input (click's refusal would print
    the usage text)."""

    def convert(ctx, param, value):
        if value is None or ctx.resilient_parsing:
            return value
        parts = [p.strip() for p in value.split(",")]
        if not all(parts):
            raise InputError(f"{flag} {value!r} has an empty item: give one value or a "
                             f"comma-separated list")
        return tuple(dict.fromkeys(item(p) for p in parts))

    return convert


def _k_item(text: str) -> int:
    """One k of ``-k``: a whole number, at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"-k {text!r} is not a whole number of edges: write it like 1 or "
                         f"40") from None
    if value < 1:
        raise InputError(f"-k must be at least 1, got {text}")
    return value


def _one(values, flag: str, mode: str):
    """The one value of a list option where ``mode`` takes one (None when not given)."""
    if values is not None and len(values) > 1:
        raise InputError(f"{mode} takes one {flag} value, got {len(values)}: run it once "
                         f"per value")
    return values[0] if values else None


@cli.command(short_help="Error bounds against speed, a dt design, or the acceleration limit.")
@PUL
@PER
@click.option("--dt", "dts", callback=_each(_duration_item, "--dt"),
              help="Estimator sampling time, e.g. 1ms, or a comma-separated list, 1ms,10ms "
                   "(not with --target).")
@click.option("-k", "ks", callback=_each(_k_item, "-k"),
              help="Keep every k-th edge, or a comma-separated list, 1,40 (default 1; with "
                   "--target, try every divisor of --pul). Several (dt, k) pairs: one long "
                   "table with dt and k columns.")
@click.option("--speeds", default="1:30:0.5", show_default=True,
              help="Speeds, rev/s (--per's unit per second): start:stop:step or a,b,c.")
@METHOD
@click.option("--fs", type=RATE, default=100_000.0, show_default=True,
              help="Sample rate of the sampled bound, Hz.")
@click.option("--target", help="Design: the smallest dt (and k) keeping sync-harmonic under "
                               "this error over --speeds, e.g. 1%.")
@click.option("--accel", is_flag=True, help="How fast may the speed change before "
                                            "sync-harmonic leaves its bound (simulated ramps)? "
                                            "One --dt and one -k.")
@click.option("--accels", default="1,2,5,10,20,50,100,200,500,1000,2000,5000,10000",
              show_default=True, help="Accelerations tried by --accel, rev/s^2 (--per's unit "
                                      "per second squared).")
@output_options(output=f"Write the table ({extension_list(REPORT_FORMATS)}).",
                plot=f"Bounds against speed ({extension_list(FIGURE_FORMATS)}); several "
                     f"(dt, k) pairs: a panel each, at most 12.",
                force="Replace existing files.")
def bounds(pul, per, dts, ks, speeds, methods, fs, target, accel, accels, fmt, output, plot,
           force):
    """Every method's theoretical max relative error against speed, for one or several
    (dt, k) pairs, a dt design (--target), or the acceleration the synchronized estimator
    tolerates (--accel)."""
    from encspeed_cli import bounds as bd, report
    from encspeed_cli.report import outputs

    fmt = outputs.report_format(fmt, output)
    report.check_outputs(report=output, figure=plot, force=force)
    if accel:
        from encspeed_cli import accel as ac

        study = ac.study(pul, _one(dts, "--dt", "--accel"), speeds, accels,
                         _one(ks, "-k", "--accel"), fs)
    elif target is not None:
        if dts:
            raise InputError("--target chooses dt itself (the smallest that meets it): "
                             "leave out --dt")
        study = bd.design(pul, speeds, target, fs, ks)  # -k: the k to try
    elif dts and len(dts) * len(ks or (1,)) > 1:
        study = bd.bounds_list(pul, dts, speeds, ks, methods, fs)
    else:  # one (dt, k) pair: the bounds table as it always was
        study = bd.bounds_over(pul, dts and dts[0], speeds, ks and ks[0], methods, fs)
    say_written(outputs.study_outputs(study, fmt, output, plot, echo_text, per))


@cli.command(short_help="Channels, sample rate, levels, edges and a rough speed of a capture.")
@click.argument("capture", type=click.Path())
@capture_options
@click.option("--pul", type=click.IntRange(min=1), help="Pulses per revolution (for rev/s).")
@PER
@click.option("--span", type=DURATION, default=None,
              help="Time drawn by --plot (default: ~6 pulses).")
@output_options(formats=("table", "json"), default="table",
                plot=f"The first milliseconds of the trace ({extension_list(FIGURE_FORMATS)}).")
def info(capture, conditioning, rate, pul, per, span, fmt, plot, force):
    """What a capture holds: channels, sample rate, levels, edges, a rough speed."""
    from encspeed_cli import info as info_, report
    from encspeed_cli.report import outputs

    report.check_outputs(figure=plot, force=force)
    description = info_.describe(capture, pul=pul, **rate, **conditioning)
    say_written(outputs.info_outputs(description, fmt, plot, span, echo_text, per))


def main():
    """Console-script entry point."""
    cli(prog_name="encspeed")


if __name__ == "__main__":
    main()
