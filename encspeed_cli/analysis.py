"""From a capture to the numbers of the report: reference speed, estimates, error tables.

:func:`estimate_capture` is the main job (``encspeed estimate``); :func:`analyse_edges` is
the part a sweep repeats for every dt and k on edges found once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from encspeed_cli import bounds, estimators
from encspeed_cli.capture import Capture
from encspeed_cli.errors import InputError
from encspeed_cli.estimators import Estimates
from encspeed_cli.pulses import Pulses, choose_channel, decimate, detect
from encspeed_cli.units import samples_per

SCHEMA = "encspeed.estimate/1"


@dataclass
class Settings:
    """Everything ``encspeed estimate`` needs besides the capture.

    Attributes
    ----------
    pul : int
        Encoder pulses (slots) per revolution.
    dt : float
        Sampling time of the estimators, s.
    k : int
        Keep every k-th edge.
    methods : list of str
    channel : str or int or None
    threshold, hysteresis : float or None
        Comparator mid point and width, V (None: from the state levels).
    edge : str
    min_pulse : float
        Glitch length, s (0: off).
    reference_dt : float
        dt of the long reference run, s.
    reference : None, "mt" or float
        None: sync-harmonic at ``reference_dt``; ``"mt"``: mt over the whole capture; a number:
        that speed in rev/s.
    """

    pul: int
    dt: float
    k: int = 1
    methods: list = field(default_factory=lambda: list(estimators.METHODS))
    channel: str | int | None = None
    threshold: float | None = None
    hysteresis: float | None = None
    edge: str = "rising"
    min_pulse: float = 0.0
    reference_dt: float = 2.0
    reference: object = None

    def __post_init__(self):
        if not (isinstance(self.pul, (int, np.integer)) and self.pul > 0):
            raise InputError(f"pul must be a positive integer, got {self.pul!r}")
        if not (isinstance(self.k, (int, np.integer)) and self.k > 0):
            raise InputError(f"k must be a positive integer, got {self.k!r}")
        if not self.dt > 0:
            raise InputError(f"dt must be positive, got {self.dt!r}")


@dataclass
class Reference:
    """The "true" speed of a capture (SPEC section 4)."""

    method: str
    dt_s: float | None
    speed_rev_s: float

    def as_dict(self) -> dict:
        return {"method": self.method, "dt_s": self.dt_s, "speed_rev_s": self.speed_rev_s}


def condition(capture: Capture, settings: Settings) -> Pulses:
    """Pick the channel and find its edges; refuse a capture with fewer than two."""
    channel = choose_channel(capture, settings.channel)
    min_samples = int(round(settings.min_pulse * capture.fs)) if settings.min_pulse else 0
    pulses = detect(channel, settings.threshold, settings.hysteresis, settings.edge, min_samples)
    if pulses.edges.size < 2:
        raise InputError(
            f"{capture.path}: channel {channel.name!r} has {pulses.edges.size} "
            f"{settings.edge} edge(s) between {pulses.low:.3g} V and {pulses.high:.3g} V: "
            f"check --channel and --threshold")
    return pulses


def mt_whole(edges: np.ndarray, fs: float, angle: float) -> float:
    """Mean speed from the first to the last edge, rev/s (``angle`` rev between edges)."""
    if edges.size < 2:
        raise InputError("fewer than two edges: no mean speed")
    return (edges.size - 1) * angle * fs / float(edges[-1] - edges[0])


def reference_speed(pulses: Pulses, n: int, fs: float, pul: int, settings: Settings) -> Reference:
    """The capture's reference speed: sync-harmonic at ``reference_dt`` on every edge (k = 1),
    the plain mean of its estimates; mt over the whole capture when that run has no complete
    cycle or when asked; or the number given.
    """
    angle = 1.0 / (pul * pulses.edges_per_pulse)
    if isinstance(settings.reference, (int, float)) and not isinstance(settings.reference, bool):
        if not settings.reference > 0:
            raise InputError(f"--reference must be a positive speed in rev/s, got "
                             f"{settings.reference!r}")
        return Reference("given", None, float(settings.reference))
    if settings.reference != "mt":
        D = samples_per(settings.reference_dt, 1.0 / fs, "--reference-dt")
        est = estimators.run(["sync-harmonic"], pulses.edges, n, D, angle * fs / D)
        values = est["sync-harmonic"].speed
        if values.size:
            return Reference("sync-harmonic", settings.reference_dt, float(values.mean()))
    return Reference("mt-whole", None, mt_whole(pulses.edges, fs, angle))


def summarize(est: Estimates, reference: float, omega_lim: float, D: int) -> dict:
    """The statistics of one method's estimates against the reference (rev/s, fractions)."""
    row = {"method": est.method, "count": len(est), "mean_rev_s": None, "min_rev_s": None,
           "max_rev_s": None, "max_abs_rel_error": None, "mean_rel_error": None}
    if len(est):
        rel = (est.speed - reference) / reference
        row.update(mean_rev_s=float(est.speed.mean()), min_rev_s=float(est.speed.min()),
                   max_rev_s=float(est.speed.max()), max_abs_rel_error=float(np.abs(rel).max()),
                   mean_rel_error=float(rel.mean()))
    row["bound_rel_error"] = bounds.paper_bound(est.method, reference, omega_lim)
    row["bound_sampled_rel_error"] = bounds.sampled_bound(est.method, reference, omega_lim, D)
    return row


def analyse_edges(edges: np.ndarray, n: int, fs: float, pul: int, edges_per_pulse: int,
                  dt: float, k: int, methods) -> tuple[int, float, np.ndarray, dict]:
    """Decimate and run the estimators at one (dt, k).

    Returns
    -------
    D : int
        dt in samples.
    omega_lim : float
        ``k / (pul * edges_per_pulse * dt)``, rev/s.
    kept : numpy.ndarray
        The kept edges.
    estimates : dict of str -> Estimates
    """
    D = samples_per(dt, 1.0 / fs, "dt")
    omega_lim = k / (pul * edges_per_pulse * dt)
    kept = decimate(edges, k)
    return D, omega_lim, kept, estimators.run(methods, kept, n, D, omega_lim)


@dataclass
class EstimateResult:
    """Everything ``encspeed estimate`` reports about one capture."""

    capture: Capture
    settings: Settings
    pulses: Pulses
    reference: Reference
    D: int
    omega_lim: float
    edges_used: int
    estimates: dict
    rows: list

    def as_json(self) -> dict:
        """The ``encspeed.estimate/1`` object."""
        c, s, p = self.capture, self.settings, self.pulses
        return {
            "schema": SCHEMA,
            "capture": c.path, "channel": p.channel,
            "fs_hz": c.fs, "fs_source": c.fs_source, "duration_s": c.n / c.fs,
            "edges": int(p.edges.size), "edges_used": self.edges_used,
            "pul": s.pul, "k": s.k, "dt_s": s.dt, "omega_lim_rev_s": self.omega_lim,
            "conditioning": {"low_v": p.low, "high_v": p.high, "threshold_v": p.threshold,
                             "hysteresis_v": p.hysteresis, "edge": p.edge,
                             "min_pulse_s": s.min_pulse or None, "glitches_rejected": p.glitches},
            "reference": self.reference.as_dict(),
            "estimates": self.rows,
        }


def estimate_capture(capture: Capture, settings: Settings) -> EstimateResult:
    """The main job: condition, reference run, every asked estimator, error statistics."""
    D = samples_per(settings.dt, capture.ts, "dt")  # refuse a bad dt before any work
    pulses = condition(capture, settings)
    reference = reference_speed(pulses, capture.n, capture.fs, settings.pul, settings)
    D, omega_lim, kept, est = analyse_edges(pulses.edges, capture.n, capture.fs, settings.pul,
                                            pulses.edges_per_pulse, settings.dt, settings.k,
                                            settings.methods)
    rows = [summarize(e, reference.speed_rev_s, omega_lim, D) for e in est.values()]
    return EstimateResult(capture, settings, pulses, reference, D, omega_lim, int(kept.size),
                          est, rows)


def describe(capture: Capture, channel=None, threshold=None, hysteresis=None, edge="rising",
             min_pulse: float = 0.0, pul: int | None = None) -> dict:
    """What ``encspeed info`` reports: channels, rate, levels, edges and a rough speed.

    Returns
    -------
    dict
        ``json`` (the report), ``channel`` (the chosen Channel) and ``pulses``.
    """
    settings = Settings(pul=pul or 1, dt=1.0, channel=channel, threshold=threshold,
                        hysteresis=hysteresis, edge=edge, min_pulse=min_pulse)
    pulses = condition(capture, settings)
    chosen = choose_channel(capture, channel)
    duration = capture.n / capture.fs
    e = pulses.edges
    rate = (e.size - 1) * capture.fs / float(e[-1] - e[0])
    doc = {
        "schema": "encspeed.info/1", "capture": capture.path, "fs_hz": capture.fs,
        "fs_source": capture.fs_source, "duration_s": duration, "samples": capture.n,
        "channels": [{"name": c.name, "dtype": str(c.raw.dtype), "gain": c.gain,
                      "offset": c.offset, "samples": int(c.raw.size)} for c in capture.channels],
        "channel": pulses.channel,
        "conditioning": {"low_v": pulses.low, "high_v": pulses.high,
                         "threshold_v": pulses.threshold, "hysteresis_v": pulses.hysteresis,
                         "edge": pulses.edge, "min_pulse_s": min_pulse or None,
                         "glitches_rejected": pulses.glitches},
        "edges": int(e.size), "edge_rate_hz": rate, "pul": pul,
        "speed_rev_s": rate / (pul * pulses.edges_per_pulse) if pul else None,
    }
    return {"json": doc, "channel": chosen, "pulses": pulses}
