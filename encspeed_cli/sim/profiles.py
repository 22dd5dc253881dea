"""Speed profiles w(t) of a simulated shaft, its angle, and the reference motor's curve.

Profiles are strings ``kind:args`` (rev/s, s, Hz): ``constant:W``, ``ramp:W0:W1``,
``step:W0:W1[:T]``, ``sine:MEAN:AMP:HZ``, ``triangle:W0:W1:HZ``, ``stopgo:W:MOVE:REST`` and
``moves:W:ACC:REST:DIST[:REST:DIST...]``.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.limits import check
from encspeed_cli.sim.seeds import check as check_seed

#: DC-motor curve w(V) = c0 + c1 V + c2 V^2 rev/s, through 2.0 rev/s at 3 V, 5.03 at 5 V
#: (the paper's 5 V bench capture) and 25.0 at 24 V: a friction dead band below 1.75 V and the
#: sag of a real motor at high voltage.
MOTOR_CURVE = (-2.876390977443608, 1.6917418546365914, -0.022092731829573934)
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


def speed_profile(profile: str, t: np.ndarray, duration: float,
                  signed: bool = False) -> np.ndarray:
    """Evaluate a profile ``kind:args`` at times ``t`` (s), rev/s.

    ``constant:W``, ``ramp:W0:W1`` (linear over the capture), ``step:W0:W1[:T]`` (at T,
    default mid-capture), ``sine:MEAN:AMP:HZ``, ``triangle:W0:W1:HZ`` (W0 to W1 and back
    HZ times a second: a constant acceleration of 2 (W1 - W0) HZ, changing sign),
    ``stopgo:W:MOVE:REST`` (a machine that stops and goes: at rest for REST s, then a move of
    MOVE s at W, and again; each move ramps up over its first tenth and down over its last,
    a trapezoid), ``moves:W:ACC:REST:DIST[:REST:DIST...]`` (a program of moves: at rest for
    REST s, then a move of DIST rev at up to W, accelerating and braking at ACC rev/s^2, a
    trapezoid or, when DIST is too short to reach W, a triangle; then the next pair; at rest
    after the last). Negative speeds (reversals) only with ``signed`` (the quadrature simulator).
    """
    kind, *args = profile.split(":")
    try:
        a = [float(x) for x in args]
    except ValueError:
        raise InputError(f"profile {profile!r}: arguments must be numbers") from None
    shapes = {"constant": 1, "ramp": 2, "step": (2, 3), "sine": 3, "triangle": 3, "stopgo": 3}
    want = shapes.get(kind)
    if kind == "moves" and len(a) >= 4 and len(a) % 2 == 0:
        return _moves(np.asarray(t, np.float64), profile, a)
    if want is None or len(a) not in (want if isinstance(want, tuple) else (want,)):
        raise InputError(f"profile {profile!r}: use constant:W, ramp:W0:W1, step:W0:W1[:T], "
                         f"sine:MEAN:AMP:HZ, triangle:W0:W1:HZ, stopgo:W:MOVE:REST or "
                         f"moves:W:ACC:REST:DIST[:REST:DIST...] (rev/s, s, Hz, rev/s^2, "
                         f"rev)")
    if kind == "stopgo" and not (a[1] > 0 and a[2] > 0):
        raise InputError(f"profile {profile!r}: MOVE and REST must be positive, s")
    if kind == "constant":
        w = np.full(t.shape, a[0])
    elif kind == "ramp":
        w = a[0] + (a[1] - a[0]) * t / duration
    elif kind == "step":
        w = np.where(t < (a[2] if len(a) == 3 else duration / 2), a[0], a[1])
    elif kind == "sine":
        w = a[0] + a[1] * np.sin(2 * np.pi * a[2] * t)
    elif kind == "stopgo":
        w = _stop_and_go(t, *a)
    else:
        phase = (a[2] * t) % 1.0
        w = a[0] + (a[1] - a[0]) * (1 - np.abs(2 * phase - 1))
    if not signed and np.any(w < 0):
        raise InputError(f"profile {profile!r} goes below 0 rev/s; a single channel cannot "
                         "show a reversal (use ", Param("quadrature", "True"), ")")
    return w


def _stop_and_go(t: np.ndarray, w: float, move: float, rest: float) -> np.ndarray:
    """``stopgo:W:MOVE:REST`` at times ``t`` (s): rest, then a trapezoid move, repeated."""
    u = np.asarray(t, np.float64) % (move + rest) - rest  # time into the move, s
    ramp = move / 10
    return w * np.clip(np.minimum(u, move - u) / ramp, 0.0, 1.0)


def _moves(t: np.ndarray, profile: str, a: list) -> np.ndarray:
    """``moves:W:ACC:REST:DIST[:REST:DIST...]`` at times ``t`` (s), rev/s."""
    w, acc, pairs = a[0], a[1], list(zip(a[2::2], a[3::2]))
    if not (w > 0 and acc > 0) or any(r < 0 or d <= 0 for r, d in pairs):
        raise InputError(f"profile {profile!r}: W and ACC must be positive, each REST at "
                         f"least 0 s and each DIST positive, rev")
    out, start = np.zeros(t.shape), 0.0
    for rest, dist in pairs:
        start += rest
        ramp = min(w / acc, np.sqrt(dist / acc))  # s to the peak: W, or a triangle's top
        peak = acc * ramp
        span = 2 * ramp + (dist - acc * ramp * ramp) / peak  # ramps and the cruise, s
        u = t - start
        inside = (u > 0) & (u < span)
        out[inside] = np.minimum(peak, acc * np.minimum(u[inside], span - u[inside]))
        start += span
    return out


def moves_program(profile: str) -> list[tuple[float, float, float]]:
    """``(start_s, end_s, distance_rev)`` of each move of a ``moves:...`` profile."""
    a = [float(x) for x in profile.split(":")[1:]]
    w, acc, found, start = a[0], a[1], [], 0.0
    for rest, dist in zip(a[2::2], a[3::2]):
        start += rest
        ramp = min(w / acc, np.sqrt(dist / acc))
        span = 2 * ramp + (dist - acc * ramp * ramp) / (acc * ramp)
        found.append((start, start + span, dist))
        start += span
    return found


#: Points of the grid the shaft angle is integrated on, at most.
ANGLE_POINTS = 1_000_000


def shaft_angle(profile: str, duration: float, points: int, signed: bool = False):
    """The shaft angle of a speed profile, trapezoid-integrated from 0 on an even grid.

    Parameters
    ----------
    profile : str
        See :func:`speed_profile`.
    duration : float
        s.
    points : int
        Grid intervals (the grid has ``points + 1`` times).
    signed : bool
        Allow negative speeds.

    Returns
    -------
    grid : numpy.ndarray
        Times, s.
    angle : numpy.ndarray
        Revolutions turned since time 0 at each grid time.
    """
    grid = np.linspace(0.0, duration, points + 1)
    w = speed_profile(profile, grid, duration, signed=signed)
    return grid, np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(grid))])


def peak_speed(profile: str) -> float:
    """The largest |speed| of a profile ``kind:args`` (see :func:`speed_profile`), rev/s,
    each of its speeds checked in range."""
    kind, *args = profile.split(":")
    try:
        values = [float(x) for x in args]
    except ValueError:
        raise InputError(f"profile {profile!r}: arguments must be numbers") from None
    if kind == "sine" and len(values) == 3:
        values = [abs(values[0]) + abs(values[1])]
    elif kind in ("step", "triangle") and len(values) == 3:
        values = values[:2]
    elif kind in ("stopgo", "moves") and len(values) >= 3:
        values = values[:1]
    for w in values:
        check("speed", abs(w), Param("speed"))
    return max((abs(w) for w in values), default=0.0)


def check_model(model) -> None:
    """Every number of a simulator model (:class:`~encspeed_cli.sim.simulate.Model`) in its
    physical range, pulses its sample rate can show, and its seed and seed scheme."""
    check_seed(model)
    for field_name, limit in (("pul", "pul"), ("fs_hz", "fs"), ("duration_s", "duration"),
                              ("voltage_v", "voltage"), ("noise_v", "noise"),
                              ("spike_v", "amplitude"), ("spikes_per_s", "rate"),
                              ("low_v", "threshold"), ("high_v", "threshold")):
        if getattr(model, field_name) is not None:
            label = "voltage" if field_name == "voltage_v" else field_name  # the CLI's names
            check(limit, getattr(model, field_name), Param(label))
    peak = peak_speed(model.profile)
    if peak * model.pul * 2 > model.fs_hz / 2:
        raise InputError(f"{peak:g} rev/s with {model.pul} pulses per revolution is "
                         f"{peak * model.pul:.3g} pulses/s: more than fs/4 = "
                         f"{model.fs_hz / 4:.3g} Hz, too fast for the sample rate to show "
                         "(a higher ", Param("fs"), " or a lower speed)")
