"""The ``encspeed`` command line: each command parses options, calls the library, formats.

Library errors (:class:`~encspeed_cli.errors.InputError`) become one ``error: ...`` line on
stderr and exit status 2 at one place, :class:`Cli.invoke`. Heavy modules are imported inside
the commands so that ``encspeed --help`` stays quick.
"""

from __future__ import annotations

import sys

import click

from encspeed_cli import __version__
from encspeed_cli.errors import InputError


class InputFailure(click.ClickException):
    """Bad input, shown as ``error: <message>`` with exit status 2."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"error: {self.message}", err=True)


class Cli(click.Group):
    """The group that turns library errors into :class:`InputFailure`."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except InputError as exc:
            raise InputFailure(str(exc)) from None
        except OSError as exc:
            where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
            raise InputFailure(f"{where}{exc.strerror or exc}") from None


class Duration(click.ParamType):
    """A duration such as 1ms, 10us, 2s or 0.001 (s)."""

    name = "DURATION"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        from encspeed_cli.units import parse_duration

        try:
            return parse_duration(value, f"--{param.name.replace('_', '-')}" if param else "")
        except InputError as exc:
            self.fail(str(exc), param, ctx)


DURATION = Duration()
UNITS = click.Choice(["rev/s", "rpm", "rad/s"])


def _number_or(word: str):
    """A parameter converter: ``word`` or a float."""

    def convert(ctx, param, value):
        if value is None or value == word:
            return value
        try:
            return float(value)
        except ValueError:
            raise click.BadParameter(f"{value!r} is neither {word} nor a number") from None

    return convert


@click.group(cls=Cli, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="encspeed")
def cli():
    """Speed estimation from sampled incremental-encoder captures.

    Reads a voltage capture (.mat, .csv, .h5), finds its pulses and runs the fixed-time,
    fixed-space, period, synchronized (upper, lower, harmonic), S and M/T estimators,
    with their errors against a long-dt reference run and the theoretical bounds.
    """


def capture_options(f):
    """Options shared by every command that reads a capture."""
    for option in reversed([
        click.option("--channel", help="Channel name or index (default: the most pulse-like)."),
        click.option("--fs", type=click.FloatRange(min=0, min_open=True),
                     help="Sample rate, Hz (overrides the file)."),
        click.option("--ts", type=DURATION, help="Sample period, e.g. 10us (overrides the file)."),
        click.option("--threshold", default=None, callback=_number_or("auto"),
                     help="Comparator threshold, V, or auto (state levels)."),
        click.option("--hysteresis", type=click.FloatRange(min=0),
                     help="Hysteresis width, V (default 10 % of the swing, more if noisy)."),
        click.option("--edge", type=click.Choice(["rising", "falling", "both"]), default="rising",
                     show_default=True, help="Edges to count."),
        click.option("--min-pulse", type=DURATION, default=None,
                     help="Merge high or low runs shorter than this (glitches)."),
    ]):
        f = option(f)
    return f


def _settings(pul, dt, k, method, channel, threshold, hysteresis, edge, min_pulse,
              reference_dt=2.0, reference=None):
    from encspeed_cli.analysis import Settings
    from encspeed_cli.estimators import parse_methods

    return Settings(pul=pul, dt=dt, k=k, methods=parse_methods(method), channel=channel,
                    threshold=None if threshold in (None, "auto") else threshold,
                    hysteresis=hysteresis, edge=edge, min_pulse=min_pulse or 0.0,
                    reference_dt=reference_dt, reference=reference)


@cli.command()
@click.argument("capture", type=click.Path(dir_okay=True))
@click.option("--pul", type=click.IntRange(min=1), required=True, help="Pulses per revolution.")
@click.option("--dt", type=DURATION, required=True, help="Estimator sampling time, e.g. 1ms.")
@click.option("-k", "k", type=click.IntRange(min=1), default=1, show_default=True,
              help="Keep every k-th edge.")
@click.option("--method", default="all", show_default=True,
              help="Comma-separated method names, or all.")
@capture_options
@click.option("--reference-dt", type=DURATION, default=2.0, show_default="2s",
              help="dt of the sync-harmonic reference run.")
@click.option("--reference", default=None, callback=_number_or("mt"),
              help="mt (whole-capture M/T) or a speed in rev/s instead of the reference run.")
@click.option("--units", type=UNITS, default="rev/s", show_default=True,
              help="Speed units of the table (JSON and CSV are always rev/s).")
@click.option("--format", "fmt", type=click.Choice(["table", "csv", "json"]), default=None,
              help="Output format (default: from -o's extension, else table).")
@click.option("-o", "--output", type=click.Path(), help="Write the report here (.json .csv .txt).")
@click.option("--force", is_flag=True, help="Replace existing output files.")
@click.option("--series", type=click.Path(), help="Write every estimate (.csv or .h5).")
@click.option("--plot", type=click.Path(), help="Draw estimates against time (.png .svg .pdf).")
def estimate(capture, pul, dt, k, method, channel, fs, ts, threshold, hysteresis, edge,
             min_pulse, reference_dt, reference, units, fmt, output, force, series, plot):
    """Estimate the speed in CAPTURE with every asked method, and their errors."""
    from encspeed_cli import analysis, report
    from encspeed_cli.io import read_capture

    settings = _settings(pul, dt, k, method, channel, threshold, hysteresis, edge, min_pulse,
                         reference_dt, reference)
    fmt = fmt or (report.format_for_output(output) if output else "table")
    _check_outputs(output, series, plot, force)
    result = analysis.estimate_capture(read_capture(capture, fs=fs, ts=ts), settings)
    if output:
        report.write_text(output, report.estimate_text(result, fmt, units))
        click.echo(f"wrote {output}", err=True)
    elif fmt == "table":
        report.print_rich(report.estimate_table(result, units))
    else:
        click.echo(report.estimate_text(result, fmt, units), nl=False)
    if series:
        report.write_series(series, result.estimates, result.capture.fs)
        click.echo(f"wrote {series}", err=True)
    if plot:
        from encspeed_cli import plots

        plots.estimate_figure(result, plot, units)
        click.echo(f"wrote {plot}", err=True)


def _check_outputs(output, series, plot, force):
    """Every output path checked before any work, so a refusal changes nothing."""
    from encspeed_cli import report

    if output:
        report.format_for_output(output)
    if series:
        report.format_for_output(series, {".csv": "csv", ".h5": "h5", ".hdf5": "h5"})
    if plot:
        from encspeed_cli.plots import check_figure_path

        check_figure_path(plot)
    report.check_writable([output, series, plot], force)


def main():
    """Console-script entry point."""
    cli(prog_name="encspeed")


if __name__ == "__main__":
    main()
