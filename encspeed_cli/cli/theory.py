"""The ``bounds`` command: error bounds against speed, a dt design, the acceleration
limit."""

from __future__ import annotations

import click

from encspeed_cli.cli.options import (METHOD, PER, PUL, RATE, _duration_item, echo_text,
                                      extension_list, output_options, say_written)
from encspeed_cli.errors import InputError
from encspeed_cli.report import FIGURE_FORMATS, REPORT_FORMATS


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


@click.command(short_help="Error bounds against speed, a dt design, or the acceleration limit.")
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
    from encspeed_cli.report import check_outputs, outputs
    from encspeed_cli.theory import bounds as bd

    fmt = outputs.report_format(fmt, output)
    check_outputs(report=output, figure=plot, force=force)
    if accel:
        from encspeed_cli.analysis import accel as ac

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
