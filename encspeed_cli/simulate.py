"""Simulated DAQ captures of an optical encoder on a DC motor (the paper's rig).

The model, stage by stage:

* **speed profile** w(t), rev/s: constant, from a supply voltage through the motor curve
  :func:`motor_speed`, a ramp, a step or a sine;
* **shaft angle** theta(t) = integral of w, with a once-per-revolution eccentricity ripple
  (angle error ``ripple / (2 pi) * sin(2 pi theta)``, i.e. a relative speed ripple ``ripple``);
* **encoder disc**: ``pul`` slots, each edge displaced by a fixed random pitch error
  (``pitch_error`` slot pitches, standard deviation), high for ``duty`` of a pitch, and
  optionally missed slots (``missed`` probability each slot pass);
* **front end**: 0/5 V levels reached through a first-order response of 10-90 % rise time
  ``rise_time`` from exact transition times, Gaussian noise, rare one-sample spikes, and a
  12-bit ADC over +-10 V stored as int16 with its scale (volts = code * scale).

``ideal=True`` turns every imperfection off (a clean 0/5 V float trace with 50 % duty).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass

import numpy as np

from encspeed_cli.errors import InputError

#: DC-motor curve w(V) = c0 + c1 V + c2 V^2 rev/s, through 2.0 rev/s at 3 V, 5.03 at 5 V
#: (the SPEC's example capture) and 25.0 at 24 V: a friction dead band below 1.75 V and the
#: sag of a real motor at high voltage.
MOTOR_CURVE = (-2.876390977443608, 1.6917418546365914, -0.022092731829573934)
ADC_BITS = 12
ADC_RANGE_V = 10.0
TRUTH_RATE_HZ = 1000.0


def motor_speed(voltage: float) -> float:
    """Steady-state speed of the reference motor at a supply voltage.

    Parameters
    ----------
    voltage : float
        Supply, V.

    Returns
    -------
    float
        rev/s; 0 inside the friction dead band.

    Examples
    --------
    >>> round(motor_speed(5.0), 2), round(motor_speed(24.0), 2)
    (5.03, 25.0)
    """
    c0, c1, c2 = MOTOR_CURVE
    v = min(float(voltage), -c1 / (2 * c2))  # flat beyond the parabola's top (38 V)
    return max(0.0, c0 + c1 * v + c2 * v * v)


@dataclass
class Model:
    """Every parameter of a simulated capture (units in the names)."""

    pul: int = 160
    fs_hz: float = 100_000.0
    duration_s: float = 10.0
    profile: str = "constant:5"
    voltage_v: float | None = None
    pitch_error: float = 0.005
    duty: float = 0.48
    ripple: float = 0.01
    missed: float = 0.0
    rise_time_s: float = 2e-6
    noise_v: float = 0.02
    spikes_per_s: float = 0.5
    spike_v: float = 2.0
    low_v: float = 0.0
    high_v: float = 5.0
    adc: bool = True
    seed: int = 0
    quadrature: bool = False

    def ideal(self) -> "Model":
        """The same capture with every imperfection off."""
        return Model(pul=self.pul, fs_hz=self.fs_hz, duration_s=self.duration_s,
                     profile=self.profile, voltage_v=self.voltage_v, pitch_error=0.0,
                     duty=0.5, ripple=0.0, missed=0.0, rise_time_s=0.0, noise_v=0.0,
                     spikes_per_s=0.0, low_v=self.low_v, high_v=self.high_v, adc=False,
                     seed=self.seed, quadrature=self.quadrature)


def speed_profile(profile: str, t: np.ndarray, duration: float,
                  signed: bool = False) -> np.ndarray:
    """Evaluate a profile ``kind:args`` at times ``t`` (s), rev/s.

    ``constant:W``, ``ramp:W0:W1`` (linear over the capture), ``step:W0:W1[:T]`` (at T,
    default mid-capture), ``sine:MEAN:AMP:HZ``, ``triangle:W0:W1:HZ`` (W0 to W1 and back
    HZ times a second: a constant acceleration of 2 (W1 - W0) HZ, changing sign). Negative
    speeds (reversals) only with ``signed`` (the quadrature simulator).
    """
    kind, *args = profile.split(":")
    try:
        a = [float(x) for x in args]
    except ValueError:
        raise InputError(f"profile {profile!r}: arguments must be numbers") from None
    shapes = {"constant": 1, "ramp": 2, "step": (2, 3), "sine": 3, "triangle": 3}
    want = shapes.get(kind)
    if want is None or len(a) not in (want if isinstance(want, tuple) else (want,)):
        raise InputError(f"profile {profile!r}: use constant:W, ramp:W0:W1, step:W0:W1[:T], "
                         f"sine:MEAN:AMP:HZ or triangle:W0:W1:HZ (rev/s, s, Hz)")
    if kind == "constant":
        w = np.full(t.shape, a[0])
    elif kind == "ramp":
        w = a[0] + (a[1] - a[0]) * t / duration
    elif kind == "step":
        w = np.where(t < (a[2] if len(a) == 3 else duration / 2), a[0], a[1])
    elif kind == "sine":
        w = a[0] + a[1] * np.sin(2 * np.pi * a[2] * t)
    else:
        phase = (a[2] * t) % 1.0
        w = a[0] + (a[1] - a[0]) * (1 - np.abs(2 * phase - 1))
    if not signed and np.any(w < 0):
        raise InputError(f"profile {profile!r} goes below 0 rev/s; a single channel cannot "
                         f"show a reversal (use --quadrature)")
    return w


def _transitions(model: Model, theta_at, rng, pitch):
    """Exact times of the encoder's switches and the level after each (True = high)."""
    pul = model.pul
    total = theta_at(model.duration_s)
    first, last = 0, int(math.ceil(total * pul)) + 1
    slots = np.arange(first, last)
    rise = (slots + pitch[slots % pul, 0]) / pul
    fall = (slots + model.duty + pitch[slots % pul, 1]) / pul
    dropped = np.zeros(0)
    if model.missed:
        keep = rng.random(slots.size) >= model.missed
        dropped = rise[~keep]
        rise, fall = rise[keep], fall[keep]
    angles = np.column_stack([rise, fall]).reshape(-1)
    level = np.tile([True, False], angles.size // 2)
    order = np.argsort(angles, kind="stable")
    return angles[order], level[order], dropped


#: Samples generated at a time.
BLOCK = 1 << 21


def simulate_blocks(model: Model):
    """Make one capture block by block.

    Returns
    -------
    blocks : Blocks
        The trace, ``n`` samples of int16 ADC codes (float64 volts when ``adc`` is off),
        generated ``BLOCK`` samples at a time when iterated.
    scalars : dict
        ``fs``, ``scale`` (V per code, with the ADC), ``voltage`` (when known).
    truth : dict
        ``t`` (s) and ``speed_rev_s`` at 1 kHz, the true speed profile,
        ``mean_speed_rev_s``, ``rise_pitch_error`` (each slot's rising-edge displacement, in
        pitches) and ``missed_pulses`` (slot passes dropped).

    Notes
    -----
    The disc, the spikes and each block's noise draw from their own streams, keyed by
    ``[seed, stream, block]``: the samples are the same whether the capture is made at once
    or written block by block.
    """
    from encspeed_cli.io.common import Blocks

    if model.pul < 1 or not model.fs_hz > 0 or not model.duration_s > 0:
        raise InputError("pul, fs and duration must be positive")
    disc_rng = np.random.default_rng([model.seed, 0])
    spike_rng = np.random.default_rng([model.seed, 2])
    n = int(round(model.duration_s * model.fs_hz))
    ts = 1.0 / model.fs_hz
    # the angle on a grid of at most 1e6 points (4 per sample), trapezoid-integrated
    grid = np.linspace(0.0, model.duration_s, min(4 * n, 1_000_000) + 1)
    w = speed_profile(model.profile, grid, model.duration_s)
    theta0 = disc_rng.random()
    ideal = theta0 + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(grid))])
    theta = ideal + model.ripple / (2 * np.pi) * np.sin(2 * np.pi * ideal)
    pitch = disc_rng.normal(0.0, model.pitch_error, size=(model.pul, 2)) if model.pitch_error \
        else np.zeros((model.pul, 2))
    angles, level, dropped = _transitions(model, lambda t: float(np.interp(t, grid, theta)),
                                          disc_rng, pitch)
    missed = int(np.count_nonzero((dropped > theta[0]) & (dropped < theta[-1])))
    inside = (angles > theta[0]) & (angles < theta[-1])
    angles, level = angles[inside], level[inside]
    t_switch = np.interp(angles, theta, grid)  # theta increases: invert it
    start_high = ((theta[0] * model.pul) % 1.0) < model.duty
    spikes = spike_rng.poisson(model.spikes_per_s * model.duration_s) if model.spikes_per_s else 0
    spike_at = np.sort(spike_rng.integers(0, n, spikes))
    spike_v = spike_rng.choice([-1.0, 1.0], spikes) * spike_rng.uniform(0.3, 1.0, spikes) * \
        model.spike_v
    scale = 2 * ADC_RANGE_V / 2 ** ADC_BITS
    lo, hi = model.low_v, model.high_v

    def block(offset: int, count: int) -> np.ndarray:
        t = (offset + np.arange(count)) * ts
        last = np.searchsorted(t_switch, t, side="right") - 1
        high = np.where(last >= 0, level[np.maximum(last, 0)], start_high)
        v = np.where(high, hi, lo).astype(np.float64)
        if model.rise_time_s > 0:
            tau = model.rise_time_s / math.log(9.0)
            since = np.where(last >= 0, t - t_switch[np.maximum(last, 0)], np.inf)
            v -= np.where(high, hi - lo, lo - hi) * np.exp(-since / tau)
        if model.noise_v:  # one stream per block, keyed by the seed and the block's index
            v += np.random.default_rng([model.seed, 1, offset // BLOCK]).normal(
                0.0, model.noise_v, count)
        a, b = np.searchsorted(spike_at, [offset, offset + count])
        np.add.at(v, spike_at[a:b] - offset, spike_v[a:b])
        if not model.adc:
            return v
        codes = np.clip(np.round(v / scale), -(2 ** (ADC_BITS - 1)), 2 ** (ADC_BITS - 1) - 1)
        return codes.astype(np.int16)

    dtype = np.int16 if model.adc else np.float64
    blocks = Blocks(n, dtype, lambda: ((o, block(o, min(BLOCK, n - o)))
                                       for o in range(0, n, BLOCK)))
    scalars = {"fs": model.fs_hz}
    if model.adc:
        scalars["scale"] = scale
    if model.voltage_v is not None:
        scalars["voltage"] = model.voltage_v
    t_truth = np.arange(0.0, model.duration_s, 1.0 / TRUTH_RATE_HZ)
    speed = speed_profile(model.profile, t_truth, model.duration_s)
    ideal_at = np.interp(t_truth, grid, ideal)
    truth = {"t": t_truth, "speed_rev_s": speed * (1 + model.ripple * np.cos(2 * np.pi * ideal_at)),
             "mean_speed_rev_s": np.array([(theta[-1] - theta[0]) / model.duration_s]),
             "rise_pitch_error": pitch[:, 0], "missed_pulses": np.array([missed])}
    return blocks, scalars, truth


def simulate_quadrature(model: Model) -> tuple[dict, dict, dict]:
    """A quadrature encoder: channels A, B (a quarter pitch apart) and index Z (high for a
    quarter pitch once per revolution), on the sample grid, so the shaft may reverse.

    Forward rotation steps (A, B) through 00, 10, 11, 01. Slot pitch error, noise, spikes and
    the ADC apply as in :func:`simulate_blocks` (no rise time: the levels change at samples).
    Returns ``({"A", "B", "Z"}, scalars, truth)``; the truth has ``t``, ``speed_rev_s``
    (signed) and ``position_rev`` at 1 kHz.
    """
    rng = np.random.default_rng([model.seed, 3])
    n = int(round(model.duration_s * model.fs_hz))
    t = np.arange(n) / model.fs_hz
    grid = np.linspace(0.0, model.duration_s, min(4 * n, 1_000_000) + 1)
    w = speed_profile(model.profile, grid, model.duration_s, signed=True)
    theta = rng.random() + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) *
                                                             np.diff(grid))])
    pitch = rng.normal(0.0, model.pitch_error, model.pul) if model.pitch_error else \
        np.zeros(model.pul)
    th = np.interp(t, grid, theta)
    x = th * model.pul  # in pitches; the disc's error warps it continuously (periodic)
    warp = np.interp(np.mod(x, model.pul), np.arange(model.pul + 1), np.append(pitch, pitch[0]))
    q = np.floor(4 * (x - warp)).astype(np.int64) % 4
    levels = {"A": (q == 1) | (q == 2), "B": (q == 2) | (q == 3),
              "Z": (np.mod(th, 1.0) * model.pul) < 0.25}
    scalars = {"fs": model.fs_hz}
    arrays = {}
    for i, (name, high) in enumerate(levels.items()):
        v = np.where(high, model.high_v, model.low_v).astype(np.float64)
        arrays[name] = _front_end(v, model, np.random.default_rng([model.seed, 4, i]), scalars)
    t_truth = np.arange(0.0, model.duration_s, 1.0 / TRUTH_RATE_HZ)
    truth = {"t": t_truth, "speed_rev_s": speed_profile(model.profile, t_truth,
                                                        model.duration_s, signed=True),
             "position_rev": np.interp(t_truth, grid, theta) - theta[0]}
    return arrays, scalars, truth


def _front_end(v: np.ndarray, model: Model, rng, scalars: dict) -> np.ndarray:
    """Noise, rare spikes and the ADC of the simulated DAQ, on a volts trace."""
    if model.noise_v:
        v = v + rng.normal(0.0, model.noise_v, v.size)
    if model.spikes_per_s:
        count = rng.poisson(model.spikes_per_s * model.duration_s)
        v[rng.integers(0, v.size, count)] += rng.choice([-1.0, 1.0], count) * \
            rng.uniform(0.3, 1.0, count) * model.spike_v
    if not model.adc:
        return v
    scale = 2 * ADC_RANGE_V / 2 ** ADC_BITS
    scalars["scale"] = scale
    return np.clip(np.round(v / scale), -(2 ** (ADC_BITS - 1)),
                   2 ** (ADC_BITS - 1) - 1).astype(np.int16)


def simulate(model: Model) -> tuple[dict, dict, dict]:
    """Make one capture in memory: ``({"data": trace}, scalars, truth)`` (see
    :func:`simulate_blocks`)."""
    blocks, scalars, truth = simulate_blocks(model)
    return {"data": blocks.array()}, scalars, truth


def write(path: str, model: Model, mat_version: str = "5") -> dict:
    """Simulate and write a capture (format by extension) and its ``.truth.json`` sidecar.

    Returns
    -------
    dict
        The sidecar's content: the model and the true mean speed.
    """
    from encspeed_cli.io import format_for, write_capture

    fmt = format_for(path)
    extra = {"version": mat_version} if fmt.name == "mat" else {}
    if model.quadrature:
        arrays, scalars, truth = simulate_quadrature(model)
        truth["mean_speed_rev_s"] = np.array([float(np.mean(truth["speed_rev_s"]))])
    else:
        blocks, scalars, truth = simulate_blocks(model)
        streams = fmt.name == "hdf5" or (fmt.name == "mat" and mat_version == "7.3")
        arrays = {"data": blocks if streams else blocks.array()}
    if fmt.name == "csv" and "scale" in scalars:  # CSV holds volts, readable by anyone
        scale = scalars.pop("scale")
        arrays = {("volts" if k == "data" else k): v * scale for k, v in arrays.items()}
    write_capture(path, arrays, scalars, truth, **extra)
    sidecar = {"schema": "encspeed.truth/1", "capture": os.path.basename(path),
               "model": asdict(model),
               "mean_speed_rev_s": float(truth["mean_speed_rev_s"][0]),
               "profile_rate_hz": TRUTH_RATE_HZ,
               "speed_rev_s_min": float(truth["speed_rev_s"].min()),
               "speed_rev_s_max": float(truth["speed_rev_s"].max()),
               **({"missed_pulses": int(truth["missed_pulses"][0])} if "missed_pulses" in truth
                  else {})}
    from encspeed_cli.io.common import atomic_output

    with atomic_output(truth_path(path), mode="w") as f:
        json.dump(sidecar, f, indent=2)
        f.write("\n")
    return sidecar


def truth_path(path: str) -> str:
    """The sidecar JSON beside a simulated capture."""
    return os.path.splitext(path)[0] + ".truth.json"


def sweep_name(voltage: float, ext: str = ".mat") -> str:
    """``capture_5.5V.mat`` for 5.5 V."""
    return f"capture_{voltage:g}V{ext}"
