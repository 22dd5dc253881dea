"""How fast may the speed change before the synchronized estimator leaves its bound?

The paper's bounds hold at constant speed. For each acceleration a, a noiseless capture is
simulated (every imperfection off) whose speed runs from ``lo`` to ``hi`` and back at
constant |a| (the simulator's ``triangle`` profile), and run through sync-harmonic. Each
estimate is compared with

* the true mean speed over its own cycle ``[s_j, s_{j+1})``: what it measures;
* the true speed when it became known: what a controller gets (the measurement and its
  delay).

The bound at a speed is the larger of the paper's and the sampled bound: the guarantee at
constant speed on sampled data. The answer is the largest acceleration tried at and below
which no estimate left its bound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.theory.bounds import checked, paper_bound, positive_speeds, sampled_bound
from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.units import samples_per

#: Simulated time per acceleration, s: at least MIN_S, about CYCLES estimator cycles.
MIN_S, MAX_S, CYCLES = 1.0, 8.0, 2000


def triangle_errors(pul: int, dt: float, k: int, lo: float, hi: float, accel: float,
                    fs: float = 100_000.0) -> dict:
    """Errors of sync-harmonic while the speed sweeps ``lo..hi`` at ``accel`` rev/s^2.

    Returns
    -------
    dict
        ``accel``, ``estimates``, ``worst_ratio`` (largest |error| against the cycle's mean
        speed, over the bound there), ``worst_now_ratio`` (the same against the speed when
        known), and the fractions of estimates beyond their bound, ``out`` and ``out_now``.
    """
    from encspeed_cli.analysis.pipeline import Settings, scan_capture
    from encspeed_cli.capture.records import Capture, Channel
    from encspeed_cli.sim.profiles import shaft_angle, speed_profile
    from encspeed_cli.sim.simulate import Model, simulate

    cycle = dt + k / (pul * lo)
    duration = float(np.clip(CYCLES * cycle, MIN_S, MAX_S))
    profile = f"triangle:{lo!r}:{hi!r}:{accel / (2 * (hi - lo))!r}"
    model = Model(pul=pul, fs_hz=fs, duration_s=duration, profile=profile).ideal()
    arrays, scalars, _ = simulate(model)
    cap = Capture("triangle", [Channel("data", arrays["data"])], fs=scalars["fs"])
    settings = Settings(pul=pul, dt=dt, k=k, methods=["sync-harmonic"], reference="mt",
                        zero_speed="strict")  # the estimator itself, as the paper has it
    (estimation,) = scan_capture(cap, settings, [(dt, k)], keep=True).estimations
    est = estimation.bank.estimates()["sync-harmonic"]
    grid, angle = shaft_angle(profile, duration, 400_000)
    t1 = est.time[1:] / fs
    t0 = est.time[:-1] / fs  # a cycle starts where the one before ended
    mean = (np.interp(t1, grid, angle) - np.interp(t0, grid, angle)) / (t1 - t0)
    now = speed_profile(profile, t1, duration)
    speed = est.speed[1:]

    def ratios(true):
        bound = np.array([max(paper_bound("sync-harmonic", x, estimation.omega_lim) or 0.0,
                              sampled_bound("sync-harmonic", x, estimation.omega_lim,
                                            estimation.D) or 0.0)
                          for x in true])
        return np.abs(speed / true - 1) / bound

    r_mean, r_now = ratios(mean), ratios(now)
    tol = 1 + 1e-9
    return {"accel": float(accel), "estimates": int(speed.size),
            "worst_ratio": float(r_mean.max()), "out": float(np.mean(r_mean > tol)),
            "worst_now_ratio": float(r_now.max()), "out_now": float(np.mean(r_now > tol))}


@dataclass(frozen=True)
class AccelStudy:
    """The answer of ``bounds --accel``.

    Attributes
    ----------
    pul, k : int
    dt : float
        s.
    lo, hi : float
        The speed range swept, rev/s.
    fs : float
        Sample rate of the simulated captures, Hz.
    rows : list of dict
        One :func:`triangle_errors` result per acceleration, in increasing order.
    answers : dict
        ``measured`` and ``now``: the largest acceleration tried (rev/s^2) at and below which
        every estimate stayed within its bound against the cycle's mean speed, and against
        the speed when known; None when even the smallest left it.
    """

    pul: int
    dt: float
    k: int
    lo: float
    hi: float
    fs: float
    rows: list
    answers: dict

    @property
    def title(self) -> str:
        """A one-line description, for figures."""
        return (f"sync-harmonic, pul {self.pul}, k {self.k}, dt {self.dt * 1e3:g} ms, "
                f"{self.lo:g}..{self.hi:g} rev/s, fs {self.fs:g} Hz")


def study(pul: int, dt: float | None, speeds, accels, k: int | None = 1,
          fs: float = 100_000.0) -> AccelStudy:
    """:func:`triangle_errors` for each acceleration, and the answers.

    Parameters
    ----------
    pul : int
    dt : float
        s, a whole number of samples at ``fs``.
    speeds : str or sequence of float
        rev/s: the sweep runs over their range.
    accels : str or sequence of float
        rev/s^2 (``a,b,c`` as text); those not positive are left out.
    k : int, optional
        Default 1.
    fs : float
        Hz.

    Returns
    -------
    AccelStudy
    """
    from encspeed_cli.base.units import parse_range

    if dt is None:
        raise InputError(Param("accel", "True"), " needs ", Param("dt"))
    checked(pul, k, fs, dt)
    speeds, k = positive_speeds(speeds), k or 1
    accels = parse_range(accels, Param("accels", None)) if isinstance(accels, str) else accels
    if not any(a > 0 for a in accels):
        raise InputError(Param("accels"), " has no positive acceleration (rev/s^2)")
    samples_per(dt, 1 / fs, "dt")
    lo, hi = min(speeds), max(speeds)
    rows = [triangle_errors(pul, dt, k, lo, hi, a, fs) for a in sorted(a for a in accels if a > 0)]
    answers = {}
    for key, field in (("measured", "worst_ratio"), ("now", "worst_now_ratio")):
        answers[key] = None
        for row in rows:
            if row[field] > 1 + 1e-9:
                break
            answers[key] = row["accel"]
    return AccelStudy(pul, dt, k, lo, hi, fs, rows, answers)
