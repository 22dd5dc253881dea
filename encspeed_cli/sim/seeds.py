"""The random streams of a simulated capture, keyed by its seed under one of two schemes.

* ``params`` (what ``encspeed simulate`` uses by default): the disc (its slot pitch errors)
  comes from the seed alone, and every other stream (the shaft's start angle, missed slots,
  noise, spikes, bounce) from the seed and a stable hash of the capture's own parameters (its
  voltage and its speed profile). A capture is then the same whatever folder it is made in,
  and every capture made with one seed is read through one encoder.
* ``index``: the streams are ``[seed, stream, ...]``, the disc drawn from the shaft's stream;
  a folder of voltages gives its captures the seeds ``seed``, ``seed + 1``, ... in order. This
  is the scheme the bundled ``sample_data/`` was made with.
"""

from __future__ import annotations

import hashlib
import json

import numpy as np

from encspeed_cli.errors import InputError

SCHEMES = ("params", "index")
#: The streams of a capture (their numbers are the index scheme's keys).
SHAFT, NOISE, SPIKES, QUADRATURE, FRONT_END, BOUNCE = range(6)
#: The first word of the spawn key of the params scheme's disc and capture streams.
_DISC, _CAPTURE = 0, 1


def check(model) -> None:
    """A known ``seed_scheme`` and a seed numpy can take (a whole number, 0 or more)."""
    if model.seed_scheme not in SCHEMES:
        raise InputError(f"seed_scheme={model.seed_scheme!r}: use one of {', '.join(SCHEMES)}")
    if not isinstance(model.seed, (int, np.integer)) or model.seed < 0:
        raise InputError(f"seed={model.seed!r}: a seed is a whole number, 0 or more")


def params_key(model) -> tuple[int, ...]:
    """Eight 32-bit words of the SHA-256 of a capture's own parameters.

    Parameters
    ----------
    model : Model
        The capture; its ``voltage_v`` (or None) and ``profile`` are hashed, the profile's
        numbers as floats (``ramp:2:20`` and ``ramp:2.0:20.0`` are one capture).

    Returns
    -------
    tuple of int
        The same in every process and on every Python (no ``hash()``, whose strings are
        salted per process).
    """
    kind, *args = model.profile.split(":")
    try:
        numbers = [float(a) for a in args]
    except ValueError:
        raise InputError(f"profile {model.profile!r}: arguments must be numbers") from None
    voltage = None if model.voltage_v is None else float(model.voltage_v)
    text = json.dumps({"profile": [kind, *numbers], "voltage_v": voltage}, sort_keys=True)
    digest = hashlib.sha256(text.encode()).digest()
    return tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 32, 4))


def stream(model, number: int, *more: int) -> np.random.Generator:
    """The generator of one stream of a capture (``number``: :data:`SHAFT`, ...; ``more``:
    a block's or a channel's index)."""
    if model.seed_scheme == "index":
        return np.random.default_rng([model.seed, number, *more])
    return np.random.default_rng(np.random.SeedSequence(
        model.seed, spawn_key=(_CAPTURE, *params_key(model), number, *more)))


def disc_pitch(model, shaft: np.random.Generator, size) -> np.ndarray:
    """The disc's slot pitch errors (pitches, standard deviation ``pitch_error``).

    Parameters
    ----------
    model : Model
        The capture.
    shaft : numpy.random.Generator
        The capture's shaft stream: the index scheme draws the disc from it, after the start
        angle; the params scheme draws it from the seed alone.
    size : int or tuple of int
        ``(pul, 2)`` (rising and falling edges) for one channel, ``pul`` for quadrature (the
        params scheme gives it the rising edges' errors of the same seed's disc).
    """
    if not model.pitch_error:
        return np.zeros(size)
    if model.seed_scheme == "index":
        return shaft.normal(0.0, model.pitch_error, size=size)
    disc = np.random.default_rng(np.random.SeedSequence(model.seed, spawn_key=(_DISC,)))
    pitch = disc.normal(0.0, model.pitch_error, size=(model.pul, 2))
    return pitch if np.ndim(size) else pitch[:, 0]


def folder_seeds(voltages: list[float], seed: int, scheme: str) -> list[tuple[float, int]]:
    """``(voltage, seed)`` of each capture of a folder: every one ``seed`` (params), or
    ``seed``, ``seed + 1``, ... in the folder's order (index)."""
    return [(v, seed if scheme == "params" else seed + i) for i, v in enumerate(voltages)]
