"""Simulated DAQ captures of an optical encoder on a DC motor (the paper's rig).

The model, stage by stage:

* **speed profile** w(t), rev/s: constant, from a supply voltage through the motor curve
  :func:`~encspeed_cli.sim.profiles.motor_speed`, a ramp, a step, a sine or a triangle;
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
from dataclasses import asdict, dataclass, replace

import numpy as np

from encspeed_cli.sim import seeds
from encspeed_cli.capture.columns import Blocks
from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.files import write_json
from encspeed_cli.reference.truth import truth_document
from encspeed_cli.sim.profiles import (ANGLE_POINTS, check_model, motor_speed, shaft_angle,
                                       speed_profile)

ADC_BITS, ADC_RANGE_V = 12, 10.0
#: Volts per ADC code.
ADC_SCALE = 2 * ADC_RANGE_V / 2 ** ADC_BITS
TRUTH_RATE_HZ = 1000.0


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
    bounce: bool = False
    seed_scheme: str = "index"  # or "params" (encspeed simulate's): see encspeed_cli.sim.seeds

    def ideal(self) -> "Model":
        """The same capture with every imperfection off."""
        return replace(self, pitch_error=0.0, duty=0.5, ripple=0.0, missed=0.0,
                       rise_time_s=0.0, noise_v=0.0, spikes_per_s=0.0, adc=False)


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
#: Samples a simulated capture may have (an hour at 1 MS/s).
MAX_SAMPLES = 3_600_000_000


def _samples(model: Model) -> int:
    """The capture's length, samples (refused below 2 and above :data:`MAX_SAMPLES`)."""
    if model.pul < 1 or not model.fs_hz > 0 or not model.duration_s > 0:
        raise InputError("pul, fs and duration must be positive")
    check_model(model)
    if model.duration_s * model.fs_hz > MAX_SAMPLES:
        raise InputError(f"duration {model.duration_s:g} s at fs {model.fs_hz:g} Hz is "
                         f"{model.duration_s * model.fs_hz:.3g} samples: at most "
                         f"{MAX_SAMPLES:,} (an hour at 1 MS/s)")
    n = int(round(model.duration_s * model.fs_hz))
    if n < 2:
        raise InputError(f"duration {model.duration_s:g} s at fs {model.fs_hz:g} Hz is {n} "
                         f"sample(s): a capture needs at least 2")
    return n


def _spikes(rng, n: int, model: Model):
    """Rare one-sample spikes: (sample of each, volts of each), in the order drawn."""
    count = rng.poisson(model.spikes_per_s * model.duration_s) if model.spikes_per_s else 0
    at = rng.integers(0, n, count)
    return at, rng.choice([-1.0, 1.0], count) * rng.uniform(0.3, 1.0, count) * model.spike_v


def _adc(v: np.ndarray) -> np.ndarray:
    """The 12-bit ADC over +-10 V: volts to int16 codes of ``ADC_SCALE`` V."""
    return np.clip(np.round(v / ADC_SCALE), -(2 ** (ADC_BITS - 1)),
                   2 ** (ADC_BITS - 1) - 1).astype(np.int16)


def _scalars(model: Model) -> dict:
    """``fs``, ``scale`` (V per code, with the ADC) and ``voltage`` (when known)."""
    scalars = {"fs": model.fs_hz}
    if model.adc:
        scalars["scale"] = ADC_SCALE
    if model.voltage_v is not None:
        scalars["voltage"] = model.voltage_v
    return scalars


class _Disc:
    """The shaft and the disc of one capture: angle, pitch errors and the switch times."""

    def __init__(self, model: Model):
        n = _samples(model)
        rng = seeds.stream(model, seeds.SHAFT)
        self.grid, angle = shaft_angle(model.profile, model.duration_s, min(4 * n, ANGLE_POINTS))
        self.ideal = rng.random() + angle
        self.theta = self.ideal + model.ripple / (2 * np.pi) * np.sin(2 * np.pi * self.ideal)
        self.pitch = seeds.disc_pitch(model, rng, (model.pul, 2))
        theta_at = lambda t: float(np.interp(t, self.grid, self.theta))  # noqa: E731
        angles, level, dropped = _transitions(model, theta_at, rng, self.pitch)
        first, last = self.theta[0], self.theta[-1]
        self.missed = int(np.count_nonzero((dropped > first) & (dropped < last)))
        inside = (angles > first) & (angles < last)
        self.level = level[inside]
        self.t_switch = np.interp(angles[inside], self.theta, self.grid)  # theta increases
        self.start_high = ((first * model.pul) % 1.0) < model.duty

    def truth(self, model: Model) -> dict:
        """The true speed at 1 kHz and the disc's facts (see :func:`simulate_blocks`)."""
        t = np.arange(0.0, model.duration_s, 1.0 / TRUTH_RATE_HZ)
        speed = speed_profile(model.profile, t, model.duration_s)
        ideal_at = np.interp(t, self.grid, self.ideal)
        return {"t": t, "speed_rev_s": speed * (1 + model.ripple * np.cos(2 * np.pi * ideal_at)),
                "mean_speed_rev_s": np.array([(self.theta[-1] - self.theta[0]) /
                                              model.duration_s]),
                "rise_pitch_error": self.pitch[:, 0], "missed_pulses": np.array([self.missed])}


def _block_maker(model: Model, disc: _Disc):
    """``block(offset, count)``: the samples of the front end, from the disc's switches."""
    spike_at, spike_v = _spikes(seeds.stream(model, seeds.SPIKES), _samples(model), model)
    spike_at = np.sort(spike_at)
    ts, lo, hi = 1.0 / model.fs_hz, model.low_v, model.high_v

    def block(offset: int, count: int) -> np.ndarray:
        t = (offset + np.arange(count)) * ts
        last = np.searchsorted(disc.t_switch, t, side="right") - 1
        high = np.where(last >= 0, disc.level[np.maximum(last, 0)], disc.start_high) \
            if disc.level.size else np.full(count, disc.start_high)  # a shaft at rest
        v = np.where(high, hi, lo).astype(np.float64)
        if model.rise_time_s > 0 and disc.t_switch.size:
            tau = model.rise_time_s / math.log(9.0)
            since = np.where(last >= 0, t - disc.t_switch[np.maximum(last, 0)], np.inf)
            v -= np.where(high, hi - lo, lo - hi) * np.exp(-since / tau)
        if model.noise_v:  # one stream per block, keyed by the seed and the block's index
            v += seeds.stream(model, seeds.NOISE, offset // BLOCK).normal(0, model.noise_v, count)
        a, b = np.searchsorted(spike_at, [offset, offset + count])
        np.add.at(v, spike_at[a:b] - offset, spike_v[a:b])
        return _adc(v) if model.adc else v

    return block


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
    The shaft, the spikes and each block's noise draw from their own streams, keyed by the
    seed, the stream and the block (:mod:`encspeed_cli.sim.seeds`): the samples are the same
    whether the capture is made at once or written block by block.
    """
    n = _samples(model)
    disc = _Disc(model)
    block = _block_maker(model, disc)
    blocks = Blocks(n, np.int16 if model.adc else np.float64,
                    lambda: ((o, block(o, min(BLOCK, n - o))) for o in range(0, n, BLOCK)))
    return blocks, _scalars(model), disc.truth(model)


def simulate_quadrature(model: Model) -> tuple[dict, dict, dict]:
    """A quadrature encoder: channels A, B (a quarter pitch apart) and index Z (high for a
    quarter pitch once per revolution), on the sample grid, so the shaft may reverse.

    Forward rotation steps (A, B) through 00, 10, 11, 01. Slot pitch error, noise, spikes and
    the ADC apply as in :func:`simulate_blocks` (no rise time: the levels change at samples).
    Returns ``({"A", "B", "Z"}, scalars, truth)``; the truth has ``t``, ``speed_rev_s``
    (signed) and ``position_rev`` at 1 kHz.
    """
    n = _samples(model)
    rng = seeds.stream(model, seeds.QUADRATURE)
    t = np.arange(n) / model.fs_hz
    grid, angle = shaft_angle(model.profile, model.duration_s, min(4 * n, ANGLE_POINTS),
                              signed=True)
    theta = rng.random() + angle
    pitch = seeds.disc_pitch(model, rng, model.pul)
    th = np.interp(t, grid, theta)
    x = th * model.pul  # in pitches; the disc's error warps it continuously (periodic)
    warp = np.interp(np.mod(x, model.pul), np.arange(model.pul + 1), np.append(pitch, pitch[0]))
    q = np.floor(4 * (x - warp)).astype(np.int64) % 4
    levels = {"A": (q == 1) | (q == 2), "B": (q == 2) | (q == 3),
              "Z": (np.mod(th, 1.0) * model.pul) < 0.25}
    if model.bounce:  # a mechanical encoder's contacts: bursts at every switch of A and B
        for i, name in enumerate("AB"):
            levels[name] = _bounce(levels[name], model.fs_hz, seeds.stream(model, seeds.BOUNCE, i))
    arrays = {}
    for i, (name, high) in enumerate(levels.items()):
        v = np.where(high, model.high_v, model.low_v).astype(np.float64)
        arrays[name] = _front_end(v, model, seeds.stream(model, seeds.FRONT_END, i))
    t_truth = np.arange(0.0, model.duration_s, 1.0 / TRUTH_RATE_HZ)
    truth = {"t": t_truth, "speed_rev_s": speed_profile(model.profile, t_truth,
                                                        model.duration_s, signed=True),
             "position_rev": np.interp(t_truth, grid, theta) - theta[0]}
    return arrays, {"fs": model.fs_hz, **({"scale": ADC_SCALE} if model.adc else {})}, truth


#: Contact bounce: 1 to BOUNCE_PULSES full-swing pulses of BOUNCE_S (s) each after a switch.
BOUNCE_PULSES, BOUNCE_S = 3, (20e-6, 200e-6)


def _bounce(high: np.ndarray, fs: float, rng) -> np.ndarray:
    """A contact's level with a burst after every switch: 1 to BOUNCE_PULSES returns to the
    old level, each BOUNCE_S long with as long a gap, within the first half of the new
    level's run (so a burst never reaches the next true switch)."""
    out = high.copy()
    switch = np.flatnonzero(high[1:] != high[:-1]) + 1
    ends = np.append(switch[1:], high.size)
    lo, hi = (max(1, int(round(d * fs))) for d in BOUNCE_S)
    for at, end in zip(switch.tolist(), ends.tolist()):
        room, t = at + (end - at) // 2, at
        for _ in range(int(rng.integers(1, BOUNCE_PULSES + 1))):
            gap, width = (int(w) for w in rng.integers(lo, hi + 1, 2))
            if t + gap + width >= room:
                break
            out[t + gap:t + gap + width] = not high[at]
            t += gap + width
    return out


def _front_end(v: np.ndarray, model: Model, rng) -> np.ndarray:
    """Noise, rare spikes and the ADC of the simulated DAQ, on a whole volts trace."""
    if model.noise_v:
        v = v + rng.normal(0.0, model.noise_v, v.size)
    if model.spikes_per_s:
        at, volts = _spikes(rng, v.size, model)
        v[at] += volts
    return _adc(v) if model.adc else v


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
    model_doc = {k: v for k, v in asdict(model).items()  # new fields: said when set
                 if (k, v) not in (("bounce", False), ("seed_scheme", "index"))}
    sidecar = truth_document(os.path.basename(path), model_doc, truth, TRUTH_RATE_HZ,
                             fmt.name in ("mat", "hdf5"))
    write_json(truth_path(path), sidecar, indent=2)
    return sidecar


def truth_path(path: str) -> str:
    """The sidecar JSON beside a simulated capture: ``sim.truth.json`` for ``sim.h5``, or
    ``sim.h5.truth.json`` when the former holds another capture's truth (``sim.csv``'s)."""
    plain = os.path.splitext(path)[0] + ".truth.json"
    try:
        with open(plain) as f:
            owner = json.load(f).get("capture")
    except (OSError, ValueError, AttributeError):
        owner = None
    return plain if owner in (None, os.path.basename(path)) else path + ".truth.json"


def sweep_name(voltage: float, ext: str = ".mat") -> str:
    """``capture_5.5V.mat`` for 5.5 V."""
    return f"capture_{voltage:g}V{ext}"


def plan_captures(output: str, speed: float | None = None, voltage: float | None = None,
         voltages: str | None = None, profile: str | None = None, ext: str = ".mat",
         ideal: bool = False, force: bool = False, **model) -> list[tuple[str, Model]]:
    """The captures one ``encspeed simulate`` makes: ``(path, Model)`` pairs, checked.

    Parameters
    ----------
    output : str
        The capture file, or with ``voltages`` the folder (made if missing).
    speed, voltage, voltages, profile
        Exactly one: a constant speed (rev/s), a supply voltage (V, through the motor
        curve), a range of voltages (``3:24:0.5`` or ``5,12``: one capture each) or a
        profile string (:func:`speed_profile`).
    ext : str
        Extension of the files of a ``voltages`` folder.
    ideal : bool
        Turn every imperfection off.
    force : bool
        Replace existing files; otherwise they are refused before anything is made.
    **model
        Any other :class:`Model` field; ``seed_scheme`` is ``"params"`` unless given (a
        capture the same in any folder: :mod:`encspeed_cli.sim.seeds`).
    """
    from encspeed_cli.base.files import check_writable
    from encspeed_cli.io import format_for
    from encspeed_cli.base.units import parse_range

    model.setdefault("seed_scheme", "params")
    if sum(x is not None for x in (speed, voltage, voltages, profile)) != 1:
        raise InputError("give exactly one of ", Param("speed"), ", ", Param("voltage"), ", ",
                         Param("voltages"), " or ", Param("profile"))
    jobs = []
    if voltages is not None:
        if os.path.exists(output) and not os.path.isdir(output):
            raise InputError(f"{output} is a file: ", Param("voltages"), " writes a folder")
        for v, seed in seeds.folder_seeds(parse_range(voltages, Param("voltages", None)),
                                          model.pop("seed", 0), model["seed_scheme"]):
            jobs.append((os.path.join(output, sweep_name(v, ext)),
                         Model(**model, seed=seed, voltage_v=v,
                               profile=f"constant:{motor_speed(v)!r}")))
    else:
        if voltage is not None:
            profile = f"constant:{motor_speed(voltage)!r}"
        elif speed is not None:
            profile = f"constant:{speed!r}"
        jobs.append((output, Model(**model, voltage_v=voltage, profile=profile)))
    for path, _ in jobs:
        format_for(path)
    if voltages is None or os.path.isdir(output):  # a new folder holds nothing to replace
        check_writable([p for p, _ in jobs] + [truth_path(p) for p, _ in jobs], force)
    if voltages is not None:
        os.makedirs(output, exist_ok=True)
    return [(path, m.ideal() if ideal else m) for path, m in jobs]
