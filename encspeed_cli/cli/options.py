"""What the commands share: the error boundary, parameter types and option decorators.

Library errors (:class:`~encspeed_cli.errors.InputError`) become one ``error: ...`` line on
stderr and exit status 2 at one place, :class:`Cli.invoke`, which also puts the command
line's words for the library's: a message naming ``fs=HZ`` reads ``--fs HZ`` here.
"""

from __future__ import annotations

import functools

import click

from encspeed_cli.errors import InputError, Interrupted, Param, Said
from encspeed_cli.estimators import METHODS
from encspeed_cli.base.modes import EDGE_MODES, QUADRATURE_MODES
from encspeed_cli.base.units import ALL_SPEED_UNITS, PER_UNITS

def flag_words(message, flags: dict) -> str:
    """A library message in the command line's words: each parameter it names
    (:class:`~encspeed_cli.errors.Param`) as its flag, ``--name VALUE`` (a switch, or a
    name alone, just ``--name``), for the names in ``flags`` (Python name -> flag); text as
    it is."""
    if not isinstance(message, Said):
        return str(message)
    return message.words(lambda p: _flag(p, flags))


def _flag(p: Param, flags: dict) -> str:
    flag = flags.get(p.name)
    if flag is None:
        return str(p)
    return flag if p.value in (None, "", "True") else f"{flag} {p.value}"


def _flags() -> dict:
    """Every option's Python name and its flag, of the command line being run."""
    ctx = click.get_current_context(silent=True)
    return ctx.find_root().command.flags() if ctx is not None else {}


def cli_words():
    """How the command line names a parameter (a :data:`~encspeed_cli.errors.Words`): by its
    flag, for a report that renders a library message itself."""
    flags = _flags()
    return lambda p: _flag(p, flags)


class InputFailure(click.ClickException):
    """Bad input, shown as ``error: <message>`` with exit status 2."""

    exit_code = 2

    def show(self, file=None):
        click.echo(f"error: {self.message}", err=True)


class Cli(click.Group):
    """The group that turns library errors into :class:`InputFailure`."""

    def flags(self) -> dict:
        """Every option's Python name and its long flag (else its short one), over all
        commands."""
        return {p.name: (long or p.opts)[0] for cmd in self.commands.values()
                for p in cmd.params if isinstance(p, click.Option)
                for long in [[o for o in p.opts if o.startswith("--")]]}

    def invoke(self, ctx):
        """Run the command; bad input is one ``error:`` line, an interrupt (Ctrl-C) one
        ``interrupted:`` line and status 130 (outputs are written whole or not at all, so
        the line says only what a sweep kept). Library warnings (numpy's,
        scipy's) are held back: after a refusal they are dropped (the error line says what
        matters), after a run each is one ``warning:`` line, never a source listing."""
        import warnings

        with warnings.catch_warnings(record=True) as caught:  # the filters as they are
            try:
                result = super().invoke(ctx)
            except InputError as exc:
                raise InputFailure(flag_words(exc, self.flags())) from None
            except OSError as exc:
                where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
                raise InputFailure(f"{where}{exc.strerror or exc}") from None
            except KeyboardInterrupt as exc:  # Ctrl-C: one line, the shell's status
                said = flag_words(exc, self.flags()) if isinstance(exc, Interrupted) \
                    else "every output file is whole or absent"
                click.echo(f"\ninterrupted: {said}", err=True)
                raise click.exceptions.Exit(130) from None
        for message in dict.fromkeys(str(w.message) for w in caught):
            click.echo(f"warning: {message}", err=True)
        return result


class Duration(click.ParamType):
    """A duration such as 1ms, 10us, 2s or 0.001 (s)."""

    name = "DURATION"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        from encspeed_cli.base.units import parse_duration

        try:  # click names the option itself
            return parse_duration(value, "")
        except InputError as exc:
            self.fail(str(exc), param, ctx)


DURATION = Duration()


class Rate(click.ParamType):
    """A sample rate such as 100000, 100k, 1.5MHz or 10MS/s (Hz)."""

    name = "RATE"

    def convert(self, value, param, ctx):
        if isinstance(value, float):
            return value
        from encspeed_cli.base.units import parse_rate

        try:
            return parse_rate(value, "")
        except InputError as exc:
            self.fail(str(exc), param, ctx)


RATE = Rate()
UNITS = click.Choice(list(ALL_SPEED_UNITS))
POSITIVE = click.FloatRange(min=0, min_open=True)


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


def _reference_value(ctx, param, value):
    """``--reference``: mt, track, a number (rev/s) or else a file path."""
    if value is None or value in ("mt", "track"):
        return value
    try:
        return float(value)
    except ValueError:
        return value


def _list(item, what):
    """A parameter converter: a comma-separated list, each through ``item``."""

    def convert(ctx, param, value):
        from encspeed_cli.base.units import parse_list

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
    from encspeed_cli.base.units import parse_duration

    return parse_duration(text, "--dt")


def options(*decorators):
    """Several click options as one decorator, in the order written."""

    def apply(f):
        for option in reversed(decorators):
            f = option(f)
        return f

    return apply


#: The conditioning options every command that reads a capture shares: Settings fields.
CONDITIONING = ("channel", "threshold", "hysteresis", "edge", "min_pulse", "subsample",
                "repair_missing", "quadrature", "channel_a", "channel_b", "channel_z",
                "step_dir", "dir_invert", "gray", "gray_binary")


def _pair(ctx, param, value):
    """``--step-dir STEP,DIR``: two channels, by name or index."""
    if value is None:
        return None
    parts = [p.strip() for p in value.split(",")]
    if len(parts) != 2 or not all(parts):
        raise click.BadParameter(f"{value!r}: give two channels, STEP,DIR (names or indices)")
    return tuple(parts)


def _lines(ctx, param, value):
    """``--gray CH0,CH1,...``: the code lines, by name or index; their number and repeats
    are checked by the Settings (one ``error:`` line)."""
    if value is None:
        return None
    parts = tuple(p.strip() for p in value.split(","))
    if not all(parts):
        raise InputError(f"--gray {value!r} has an empty item: give the code lines as "
                         f"CH0,CH1,... (names or indices, least significant bit first)")
    return parts


def capture_options(f):
    """Options shared by every command that reads a capture. The command receives them as
    ``conditioning`` (a dict of Settings fields) and ``rate`` (how to read it: ``fs``,
    ``ts``, the window ``start``, ``stop``, and ``allow_truncated``)."""
    @options(
        click.option("--channel", help="Channel name or index (default: the most pulse-like)."),
        click.option("--fs", type=RATE, help="Sample rate, Hz: 100000, 100k or 1.5MHz "
                     "(overrides the file)."),
        click.option("--ts", type=DURATION, help="Sample period, e.g. 10us (overrides the file)."),
        click.option("--start", type=click.FloatRange(min=0), default=None,
                     help="Use the capture from this time on, s from its first sample."),
        click.option("--stop", type=click.FloatRange(min=0, min_open=True), default=None,
                     help="Use the capture up to this time, s from its first sample."),
        click.option("--threshold", default=None, callback=_number_or("auto"),
                     help="Comparator threshold, V, or auto (state levels)."),
        click.option("--hysteresis", type=click.FloatRange(min=0),
                     help="Hysteresis width, V (default 10 % of the swing, more if noisy)."),
        click.option("--edge", type=click.Choice(list(EDGE_MODES)), default="rising",
                     show_default=True, help="Edges to count."),
        click.option("--min-pulse", type=DURATION, default=None,
                     help="Merge high or low runs shorter than this (glitches)."),
        click.option("--subsample", is_flag=True,
                     help="Interpolate edge times between samples (period and mt)."),
        click.option("--repair-missing", is_flag=True,
                     help="Put suspected missed pulses back before estimating."),
        click.option("--quadrature", type=click.Choice(list(QUADRATURE_MODES)), default=None,
                     help="Decode quadrature channels A and B; speeds signed by direction."),
        click.option("--channel-a", help="Quadrature channel A (default: found by name)."),
        click.option("--channel-b", help="Quadrature channel B (default: found by name)."),
        click.option("--channel-z", help="Index channel Z: steps counted per revolution."),
        click.option("--step-dir", callback=_pair, default=None,
                     help="STEP,DIR channels of a stepper drive (names or indices): a step "
                          "at each rising STEP edge, signed by DIR."),
        click.option("--dir-invert", is_flag=True, help="With --step-dir: DIR low is forward."),
        click.option("--gray", callback=_lines, default=None,
                     help="CH0,CH1,... code lines of an absolute encoder, least significant "
                          "bit first (names or indices): a reflected Gray code decoded into "
                          "signed steps of 1/2^N turn (--pul defaults to 2^N)."),
        click.option("--gray-binary", is_flag=True,
                     help="With --gray: the lines hold a plain binary code."),
        click.option("--allow-truncated", is_flag=True,
                     help="Read a capture cut short (fewer samples than its header says) as "
                          "far as it goes, with a warning, instead of refusing it."))
    @functools.wraps(f)
    def command(**kw):
        conditioning = {name: kw.pop(name) for name in CONDITIONING}
        rate = {name: kw.pop(name) for name in ("fs", "ts", "start", "stop", "allow_truncated")}
        return f(conditioning=conditioning, rate=rate, **kw)

    return command


def output_options(formats=("table", "csv", "json"), default=None, output=None, plot=None,
                   force="Replace existing output files."):
    """``--format``, ``-o/--output``, ``--plot`` and ``--force``, as a command has them."""
    chosen = []
    if formats:
        chosen.append(click.option("--format", "fmt", type=click.Choice(formats),
                                   default=default, help="Output format" + (
                                       "." if default else " (default: from -o's extension, "
                                                           "else table).")))
    if output:
        chosen.append(click.option("-o", "--output", type=click.Path(), help=output))
    if plot:
        chosen.append(click.option("--plot", type=click.Path(), help=plot))
    chosen.append(click.option("--force", is_flag=True, help=force))
    return options(*chosen)


def say(*lines) -> None:
    """Lines on stderr (None: nothing): text as it is, library messages
    (:class:`~encspeed_cli.errors.Said`) in the command line's words."""
    flags = _flags()
    for line in lines:
        if line is not None:
            click.echo(flag_words(line, flags), err=True)


def say_written(paths) -> None:
    """``wrote PATH`` on stderr for every file written."""
    say(*(f"wrote {path}" for path in paths))


def extension_list(kinds: dict) -> str:
    """The extensions of an output kind, for help texts: ``.csv .json .h5 .hdf5``."""
    return " ".join(kinds)


def echo_text(text: str) -> None:
    click.echo(text, nl=False)


class _PulOption(click.Option):
    """``--pul``: required, as click requires an option, except beside ``--gray`` (whose
    positions per revolution are 2^N unless given)."""

    def handle_parse_result(self, ctx, opts, args):
        ctx.meta["encspeed.gray"] = opts.get("gray") is not None
        return super().handle_parse_result(ctx, opts, args)

    def process_value(self, ctx, value):
        if ctx.meta.get("encspeed.gray") and self.value_is_missing(value):
            return None
        return super().process_value(ctx, value)


PUL = click.option("--pul", type=click.IntRange(min=1), required=True,
                   help="Pulses per revolution.")
PUL_OR_GRAY = click.option("--pul", cls=_PulOption, type=click.IntRange(min=1), required=True,
                           help="Pulses per revolution (with --gray: positions, default 2^N).")


def _per_value(ctx, param, value):
    """``--per UNIT``: one of :data:`~encspeed_cli.base.units.PER_UNITS`, else one ``error:``
    line (click's refusal would print the usage text)."""
    from encspeed_cli.base.units import check_per

    return value if ctx.resilient_parsing else check_per(value)


def _complete_per(ctx, param, incomplete: str):
    from click.shell_completion import CompletionItem

    return [CompletionItem(u) for u in PER_UNITS if u.startswith(incomplete)]


PER = click.option("--per", metavar="UNIT", default="rev", show_default=True,
                   callback=_per_value, shell_complete=_complete_per,
                   help=f"What --pul counts pulses per: {', '.join(PER_UNITS)} (a linear "
                        f"axis: mm; speeds are then mm/s, distances mm).")


def _complete_methods(ctx, param, incomplete: str):
    """Shell completion of ``--method``: the names (and ``all``) that continue the last
    comma-separated item, after the items already given."""
    from click.shell_completion import CompletionItem

    done, _, last = incomplete.rpartition(",")
    prefix = f"{done}," if done else ""
    return [CompletionItem(prefix + name) for name in ("all", *METHODS)
            if name.startswith(last) and name not in done.split(",")]


METHOD = click.option("--method", "methods", default="all", show_default=True,
                      shell_complete=_complete_methods,
                      help=f"Comma-separated method names, or all: {', '.join(METHODS)}.")


def init_only(init: bool, update: bool, from_sweep=None) -> None:
    """Refuse ``regress`` options that only ``--init`` reads, given without it, and the
    settings options beside ``--from-sweep``, which takes them all from the sweep."""
    from click.core import ParameterSource

    from encspeed_cli.errors import InputError

    ctx = click.get_current_context()
    given = [max(p.opts, key=len) for p in ctx.command.params
             if isinstance(p, click.Option) and p.name not in ("init", "update", "fmt")
             and ctx.get_parameter_source(p.name) is not ParameterSource.DEFAULT]
    if init and update:
        raise InputError("--init and --update exclude each other (--init records every value)")
    if given and not init:
        raise InputError(f"{given[0]} is for --init: the settings of a regression's cases "
                         f"are in FOLDER/regress.toml")
    beside = [g for g in given if g not in ("--from-sweep", "--force")]
    if from_sweep and beside:
        raise InputError(f"{beside[0]} and --from-sweep exclude each other: the cases take "
                         f"every setting of the sweep")
