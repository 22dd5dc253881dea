"""Commands on one capture: ``estimate`` (the speed by every method, with errors
and bounds) and ``info`` (what a capture holds)."""

from __future__ import annotations

import click

from encspeed_cli.base.modes import ZERO_SPEED_MODES
from encspeed_cli.cli.options import (DURATION, METHOD, PER, PUL_OR_GRAY, UNITS, _reference_value,
                                      capture_options, cli_words, echo_text, extension_list,
                                      options, output_options, say, say_written)
from encspeed_cli.report import FIGURE_FORMATS, REPORT_FORMATS, SERIES_FORMATS


@click.command(short_help="The speed in a capture by every method, with errors and bounds.")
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
    from encspeed_cli import report
    from encspeed_cli.analysis import pipeline as analysis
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


@click.command(short_help="Channels, sample rate, levels, edges and a rough speed of a capture.")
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
    from encspeed_cli import report
    from encspeed_cli.analysis import info as info_
    from encspeed_cli.report import outputs

    report.check_outputs(figure=plot, force=force)
    description = info_.describe(capture, pul=pul, **rate, **conditioning)
    say_written(outputs.info_outputs(description, fmt, plot, span, echo_text, per,
                                     cli_words()))
