"""The ``simulate`` command: a DAQ capture of an encoder, with its true speed."""

from __future__ import annotations

import click

from encspeed_cli.cli.options import (DURATION, RATE, options)
from encspeed_cli.io import names as format_names
from encspeed_cli.io import writable_extensions


@click.command(short_help="Simulate a DAQ capture of an encoder, with its true speed.")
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
    from encspeed_cli.sim import simulate as sim

    for path, m in sim.plan_captures(output, **model):
        truth = sim.write(path, m, mat_version)
        click.echo(f"wrote {path}  ({truth['mean_speed_rev_s']:.4f} rev/s true mean)", err=True)
