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
        click.option("--subsample", is_flag=True,
                     help="Interpolate edge times between samples (period and mt)."),
        click.option("--repair-missing", is_flag=True,
                     help="Put suspected missed pulses back before estimating."),
    ]):
        f = option(f)
    return f


def _settings(pul, dt, k, method, channel, threshold, hysteresis, edge, min_pulse,
              reference_dt=2.0, reference=None, subsample=False, repair_missing=False):
    from encspeed_cli.analysis import Settings
    from encspeed_cli.estimators import parse_methods

    return Settings(pul=pul, dt=dt, k=k, methods=parse_methods(method), channel=channel,
                    threshold=None if threshold in (None, "auto") else threshold,
                    hysteresis=hysteresis, edge=edge, min_pulse=min_pulse or 0.0,
                    reference_dt=reference_dt, reference=reference, subsample=subsample,
                    repair_missing=repair_missing)


@cli.command()
@click.argument("capture", type=click.Path(dir_okay=True))
@click.option("--pul", type=click.IntRange(min=1), required=True, help="Pulses per revolution.")
@click.option("--dt", type=DURATION, required=True, help="Estimator sampling time, e.g. 1ms.")
@click.option("-k", "k", type=click.IntRange(min=1), default=1, show_default=True,
              help="Keep every k-th edge.")
@click.option("--method", default="all", show_default=True,
              help="Comma-separated method names, or all.")
@capture_options
@click.option("--quadrature", type=click.Choice(["x1", "x2", "x4"]), default=None,
              help="Decode quadrature channels A and B; speeds signed by direction.")
@click.option("--channel-a", help="Quadrature channel A (default: found by name).")
@click.option("--channel-b", help="Quadrature channel B (default: found by name).")
@click.option("--channel-z", help="Index channel Z: steps counted per revolution.")
@click.option("--zero-speed", type=click.Choice(["honest", "strict"]), default="honest",
              show_default=True, help="honest: an estimate decays while no pulse comes; "
                                      "strict: the paper's estimators as they are.")
@click.option("--min-speed", type=click.FloatRange(min=0), default=None,
              help="rev/s below which a decaying estimate is reported as 0 (stopped).")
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
             min_pulse, subsample, repair_missing, quadrature, channel_a, channel_b, channel_z,
             zero_speed, min_speed, reference_dt, reference, units, fmt, output, force, series,
             plot):
    """Estimate the speed in CAPTURE with every asked method, and their errors."""
    from encspeed_cli import analysis, report
    from encspeed_cli.io import read_capture

    settings = _settings(pul, dt, k, method, channel, threshold, hysteresis, edge, min_pulse,
                         reference_dt, reference, subsample, repair_missing)
    settings.quadrature, settings.channel_a = quadrature, channel_a
    settings.channel_b, settings.channel_z = channel_b, channel_z
    settings.zero_speed, settings.min_speed = zero_speed, min_speed
    fmt = fmt or (report.format_for_output(output) if output else "table")
    _check_outputs(output, series, plot, force)
    result = analysis.estimate_capture(read_capture(capture, fs=fs, ts=ts), settings,
                                       keep=bool(series or plot))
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


@cli.command()
@click.option("-o", "--output", type=click.Path(), required=True,
              help="Capture file (.mat .csv .h5 .hdf5), or a folder with --voltages.")
@click.option("--speed", type=click.FloatRange(min=0), help="Constant speed, rev/s.")
@click.option("--voltage", type=float, help="Supply voltage, V (through the motor curve).")
@click.option("--voltages", help="A sweep folder, one capture per voltage: 3:24:0.5 or 5,12.")
@click.option("--profile", help="ramp:W0:W1, step:W0:W1[:T], sine:MEAN:AMP:HZ, "
                                "triangle:W0:W1:HZ or constant:W.")
@click.option("--duration", type=DURATION, default=10.0, show_default="10s")
@click.option("--fs", type=click.FloatRange(min=0, min_open=True), default=100_000.0,
              show_default=True, help="Sample rate, Hz.")
@click.option("--pul", type=click.IntRange(min=1), default=160, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--ideal", is_flag=True, help="Turn every imperfection off.")
@click.option("--pitch-error", type=click.FloatRange(min=0), default=0.005, show_default=True,
              help="Slot-edge position error, fraction of a pitch (s.d.).")
@click.option("--duty", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=0.48,
              show_default=True)
@click.option("--ripple", type=click.FloatRange(min=0), default=0.01, show_default=True,
              help="Once-per-revolution relative speed ripple (eccentricity).")
@click.option("--missed", type=click.FloatRange(0, 1), default=0.0, show_default=True,
              help="Probability that a slot pass is missed.")
@click.option("--rise-time", type=DURATION, default=2e-6, show_default="2us")
@click.option("--noise", type=click.FloatRange(min=0), default=0.02, show_default=True,
              help="Gaussian noise, V rms.")
@click.option("--spikes", type=click.FloatRange(min=0), default=0.5, show_default=True,
              help="One-sample spikes per second.")
@click.option("--spike-amplitude", type=click.FloatRange(min=0), default=2.0,
              show_default=True, help="Largest spike, V.")
@click.option("--mat-version", type=click.Choice(["5", "7.3"]), default="5", show_default=True)
@click.option("--ext", type=click.Choice([".mat", ".csv", ".h5", ".hdf5"]), default=".mat",
              show_default=True, help="Format of the files of a --voltages folder.")
@click.option("--quadrature", is_flag=True,
              help="Channels A, B and Z of a quadrature encoder (the shaft may reverse).")
@click.option("--force", is_flag=True, help="Replace existing files.")
def simulate(output, speed, voltage, voltages, profile, duration, fs, pul, seed, ideal,
             pitch_error, duty, ripple, missed, rise_time, noise, spikes, spike_amplitude,
             mat_version, ext, quadrature, force):
    """Simulate a DAQ capture of an encoder on a DC motor, with its true speed."""
    import os

    from encspeed_cli import report, simulate as sim
    from encspeed_cli.units import parse_range

    given = [x is not None for x in (speed, voltage, voltages, profile)]
    if sum(given) != 1:
        raise InputError("give exactly one of --speed, --voltage, --voltages or --profile")
    base = dict(pul=pul, fs_hz=fs, duration_s=duration, pitch_error=pitch_error, duty=duty,
                ripple=ripple, missed=missed, rise_time_s=rise_time, noise_v=noise,
                spikes_per_s=spikes, spike_v=spike_amplitude, seed=seed, quadrature=quadrature)
    jobs = []
    if voltages is not None:
        if os.path.exists(output) and not os.path.isdir(output):
            raise InputError(f"{output} is a file: --voltages writes a folder")
        os.makedirs(output, exist_ok=True)
        for i, v in enumerate(parse_range(voltages, "--voltages")):
            model = sim.Model(**{**base, "seed": seed + i}, voltage_v=v,
                              profile=f"constant:{sim.motor_speed(v)!r}")
            jobs.append((os.path.join(output, sim.sweep_name(v, ext)), model))
    else:
        if voltage is not None:
            profile = f"constant:{sim.motor_speed(voltage)!r}"
        elif speed is not None:
            profile = f"constant:{speed!r}"
        jobs.append((output, sim.Model(**base, voltage_v=voltage, profile=profile)))
    from encspeed_cli.io import format_for

    for path, _ in jobs:
        format_for(path)
    report.check_writable([p for p, _ in jobs] + [sim.truth_path(p) for p, _ in jobs], force)
    for path, model in jobs:
        truth = sim.write(path, model.ideal() if ideal else model, mat_version)
        click.echo(f"wrote {path}  ({truth['mean_speed_rev_s']:.4f} rev/s true mean)", err=True)


@cli.command()
@click.argument("folder", default="sample_data", type=click.Path())
@click.option("--update", is_flag=True, help="Rewrite expected.json and say what changed.")
def regress(folder, update):
    """Run FOLDER/regress.toml and compare with FOLDER/expected.json (exit 1 on drift)."""
    from encspeed_cli import regress as reg, report

    drift, results = reg.regress(folder, update=update)
    if drift:
        from rich.table import Table

        table = Table(title="changed" if update else "drift", show_edge=False)
        for name in ("case", "field", "expected", "got"):
            table.add_column(name)
        for row in drift:
            table.add_row(*[str(x) for x in row])
        report.print_rich(table)
    cases = len(results)
    if update:
        click.echo(f"updated {folder}/expected.json: {cases} cases, {len(drift)} fields changed")
    elif drift:
        click.echo(f"regress: {len(drift)} fields drifted in {cases} cases", err=True)
        sys.exit(1)
    else:
        click.echo(f"regress: {cases} cases, no drift")


def _list(item, what):
    def convert(ctx, param, value):
        from encspeed_cli.units import parse_list

        try:
            return tuple(parse_list(value, item, what)) if value is not None else None
        except InputError as exc:
            raise click.BadParameter(str(exc)) from None
        except ValueError:
            raise click.BadParameter(f"{value!r}: give a comma-separated list") from None

    return convert


def _positive_int(text):
    value = int(text)
    if value < 1:
        raise InputError(f"k must be a positive integer, got {text}")
    return value


def _duration_item(text):
    from encspeed_cli.units import parse_duration

    return parse_duration(text, "--dt")


@cli.command()
@click.argument("inputs", nargs=-1, required=True, type=click.Path())
@click.option("--pul", type=click.IntRange(min=1), required=True, help="Pulses per revolution.")
@click.option("--dt", "dts", required=True, callback=_list(_duration_item, "--dt"),
              help="Comma-separated dt values, e.g. 1ms,2ms,5ms.")
@click.option("-k", "ks", default="1", show_default=True, callback=_list(_positive_int, "-k"),
              help="Comma-separated k values, e.g. 1,40.")
@click.option("--method", default="all", show_default=True)
@capture_options
@click.option("--reference-dt", type=DURATION, default=2.0, show_default="2s")
@click.option("--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes (default: the cores).")
@click.option("-o", "--output", type=click.Path(), help="Rows file: .csv, .json or .h5.")
@click.option("--resume", is_flag=True, help="Keep the rows in -o and skip finished captures.")
@click.option("--force", is_flag=True, help="Replace an existing -o or --plot.")
@click.option("--plot", type=click.Path(), help="The error-versus-speed figure (.png .svg .pdf).")
def sweep(inputs, pul, dts, ks, method, channel, fs, ts, threshold, hysteresis, edge, min_pulse,
          subsample, repair_missing, reference_dt, jobs, output, resume, force, plot):
    """One row per capture x dt x k x method over folders or files of captures."""
    import os

    from encspeed_cli import report, sweep as sw

    if output:
        report.format_for_output(output, sw.OUTPUT_FORMATS)
    if plot:
        from encspeed_cli.plots import check_figure_path

        check_figure_path(plot)
    report.check_writable([None if resume else output, plot], force)
    settings = _settings(pul, dts[0], 1, method, channel, threshold, hysteresis, edge,
                         min_pulse, reference_dt, None, subsample, repair_missing)
    plan = sw.Plan(settings, dts, ks, fs if fs else (1 / ts if ts else None))
    captures, skipped = sw.collect(inputs)
    if skipped:
        import os.path

        names = [os.path.basename(p) for p in skipped]
        shown = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
        click.echo(f"skipped {len(names)} file(s) that are not captures: {shown}", err=True)
    jobs = jobs or os.cpu_count() or 1
    with report.progress_bar(len(captures), "sweep") as advance:
        result = sw.run(inputs, plan, output=output, jobs=jobs, resume=resume,
                        progress=lambda path, ok: advance())
    for path, message in result.failed:
        click.echo(f"failed {path}: {message}", err=True)
    if result.rows:
        report.print_rich(report.sweep_summary(result.rows))
    if output:
        click.echo(f"wrote {output} ({len(result.rows)} rows"
                   + (f", {result.resumed} captures resumed" if result.resumed else "") + ")",
                   err=True)
    if plot and result.rows:
        from encspeed_cli import plots

        plots.sweep_figure(result.rows, plot)
        click.echo(f"wrote {plot}", err=True)
    if result.failed:
        click.echo(f"sweep: {len(result.failed)} of {len(captures)} captures failed", err=True)
        sys.exit(1)


@cli.command()
@click.option("--pul", type=click.IntRange(min=1), required=True, help="Pulses per revolution.")
@click.option("--dt", type=DURATION, help="Estimator sampling time (not with --target).")
@click.option("-k", "k", type=click.IntRange(min=1), default=1, show_default=True)
@click.option("--speeds", default="1:30:0.5", show_default=True,
              help="Speeds, rev/s: start:stop:step or a,b,c.")
@click.option("--method", default="all", show_default=True)
@click.option("--fs", type=click.FloatRange(min=0, min_open=True), default=100_000.0,
              show_default=True, help="Sample rate of the sampled bound, Hz.")
@click.option("--target", help="Design: the smallest dt (and k) keeping sync-harmonic under "
                               "this error over --speeds, e.g. 1%.")
@click.option("--accel", is_flag=True, help="How fast may the speed change before "
                                            "sync-harmonic leaves its bound (simulated ramps)?")
@click.option("--accels", default="1,2,5,10,20,50,100,200,500,1000,2000,5000,10000",
              show_default=True, help="Accelerations tried by --accel, rev/s^2.")
@click.option("--format", "fmt", type=click.Choice(["table", "csv", "json"]), default="table")
@click.option("-o", "--output", type=click.Path(), help="Write the table (.csv .json .txt).")
@click.option("--plot", type=click.Path(), help="Bounds against speed (.png .svg .pdf).")
@click.option("--force", is_flag=True)
def bounds(pul, dt, k, speeds, method, fs, target, accel, accels, fmt, output, plot, force):
    """Every method's theoretical max relative error against speed, a dt design (--target),
    or the acceleration the synchronized estimator tolerates (--accel)."""
    from encspeed_cli import bounds as bd, report
    from encspeed_cli.estimators import parse_methods
    from encspeed_cli.units import parse_range, samples_per

    values = parse_range(speeds, "--speeds")
    if not values or min(values) <= 0:
        raise InputError("--speeds must be positive rev/s")
    _check_outputs(output, None, plot, force)
    if accel:
        from encspeed_cli import accel as ac
        from encspeed_cli.units import parse_range as pr

        if dt is None:
            raise InputError("--accel needs --dt")
        samples_per(dt, 1 / fs, "--dt")
        tried = [a for a in pr(accels, "--accels") if a > 0]
        rows, answers = ac.study(pul, dt, k, min(values), max(values), tried, fs)
        text = report.accel_text(rows, answers, pul, dt, k, min(values), max(values), fmt)
        if plot:
            from encspeed_cli import plots

            plots.accel_figure(rows, plot, f"sync-harmonic, pul {pul}, k {k}, dt {dt * 1e3:g} ms, "
                                           f"{min(values):g}..{max(values):g} rev/s, fs {fs:g} Hz")
            click.echo(f"wrote {plot}", err=True)
    elif target is not None:
        goal = float(target.rstrip("%")) / (100 if target.endswith("%") else 1)
        rows = bd.design(pul, min(values), max(values), goal, fs,
                         None if k == 1 else [k])
        text = report.design_text(rows, pul, min(values), max(values), goal, fs, fmt)
    else:
        if dt is None:
            raise InputError("give --dt (or --target to choose one)")
        D = samples_per(dt, 1 / fs, "--dt")
        omega_lim = k / (pul * dt)
        methods = parse_methods(method)
        table = bd.bound_table(methods, values, omega_lim, D)
        text = report.bounds_text(table, values, omega_lim, bd.segment_edges(
            min(values), max(values), omega_lim), fmt, pul, k, dt)
        if plot:
            from encspeed_cli import plots

            grid = __import__("numpy").linspace(min(values), max(values), 1200)
            plots.bounds_figure(bd.bound_table(methods, grid, omega_lim, D), grid, omega_lim,
                                plot, f"pul {pul}, k {k}, dt {dt * 1e3:g} ms, "
                                      f"omega_lim {omega_lim:.4g} rev/s, fs {fs:g} Hz")
            click.echo(f"wrote {plot}", err=True)
    if output:
        report.write_text(output, text)
        click.echo(f"wrote {output}", err=True)
    else:
        click.echo(text, nl=False)


@cli.command()
@click.argument("capture", type=click.Path())
@capture_options
@click.option("--pul", type=click.IntRange(min=1), help="Pulses per revolution (for rev/s).")
@click.option("--format", "fmt", type=click.Choice(["table", "json"]), default="table")
@click.option("--plot", type=click.Path(), help="The first milliseconds of the trace.")
@click.option("--span", type=DURATION, default=None, help="Time drawn by --plot (default: ~6 pulses).")
@click.option("--force", is_flag=True)
def info(capture, channel, fs, ts, threshold, hysteresis, edge, min_pulse, subsample,
         repair_missing, pul, fmt, plot, span, force):
    """What a capture holds: channels, sample rate, levels, edges, a rough speed."""
    import json

    from encspeed_cli import analysis, report
    from encspeed_cli.io import read_capture

    _check_outputs(None, None, plot, force)
    cap = read_capture(capture, fs=fs, ts=ts)
    facts = analysis.describe(cap, channel, None if threshold in (None, "auto") else threshold,
                              hysteresis, edge, min_pulse or 0.0, pul)
    if fmt == "json":
        click.echo(json.dumps(facts["json"], indent=2))
    else:
        report.print_rich(report.info_table(facts["json"]))
    if plot:
        from encspeed_cli import plots

        plots.trace_figure(cap, facts["channel"], facts["pulses"], plot, span)
        click.echo(f"wrote {plot}", err=True)


def main():
    """Console-script entry point."""
    cli(prog_name="encspeed")


if __name__ == "__main__":
    main()
