"""From a capture to the numbers of the report: reference speed, estimates, error tables.

:func:`scan_capture` makes one pass over a capture and feeds its edges to the reference run
and to a :class:`Run` per (dt, k); :func:`estimate_capture` is the main job
(``encspeed estimate``), a sweep asks for many (dt, k) at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from encspeed_cli import bounds, estimators
from encspeed_cli.capture import Capture
from encspeed_cli.errors import InputError
from encspeed_cli.estimators.base import Accumulator
from encspeed_cli.pulses import Decimator, Pulses, choose_channel, scan, scan_quadrature
from encspeed_cli.quality import Quality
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
    subsample : bool
        Interpolate edge times between samples for period and mt (the count-based estimators
        and the reference run keep the sample of each edge).
    repair_missing : bool
        Put suspected missed pulses back (:mod:`encspeed_cli.quality`) before estimating.
    zero_speed : {"honest", "strict"}
        honest: while no pulse arrives an estimate decays as the elapsed time allows
        (:mod:`~encspeed_cli.estimators.decay`); strict: the paper's estimators as they are.
        The reference run is always strict.
    min_speed : float or None
        rev/s below which a decaying estimate is 0 (stopped).
    quadrature : {"x1", "x2", "x4"} or None
        Decode channels A and B (``channel_a``, ``channel_b``, found by name when not given)
        and an optional index ``channel_z``; the speeds are signed by direction.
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
    subsample: bool = False
    repair_missing: bool = False
    zero_speed: str = "honest"
    min_speed: float | None = None
    quadrature: str | None = None
    channel_a: str | int | None = None
    channel_b: str | int | None = None
    channel_z: str | int | None = None

    def __post_init__(self):
        if not (isinstance(self.pul, (int, np.integer)) and self.pul > 0):
            raise InputError(f"pul must be a positive integer, got {self.pul!r}")
        if not (isinstance(self.k, (int, np.integer)) and self.k > 0):
            raise InputError(f"k must be a positive integer, got {self.k!r}")
        if not self.dt > 0:
            raise InputError(f"dt must be positive, got {self.dt!r}")
        if self.zero_speed not in ("honest", "strict"):
            raise InputError(f"zero speed mode {self.zero_speed!r}: use honest or strict")


@dataclass
class Reference:
    """The "true" speed of a capture (SPEC section 4)."""

    method: str
    dt_s: float | None
    speed_rev_s: float

    def as_dict(self) -> dict:
        return {"method": self.method, "dt_s": self.dt_s, "speed_rev_s": self.speed_rev_s}


@dataclass
class Run:
    """The estimators at one (dt, k), fed by a scan."""

    dt: float
    k: int
    D: int
    omega_lim: float
    bank: estimators.Bank
    decimator: Decimator
    edges_used: int = 0

    def __call__(self, edges: np.ndarray, upto: int, fine=None) -> None:
        kept, kept_fine = self.decimator(edges, fine)
        self.edges_used += int(kept.size)
        self.bank.feed(kept, upto, kept_fine)


def make_run(fs: float, pul: int, edges_per_pulse: int, dt: float, k: int, methods,
             keep: bool, signer=None, honest: bool = False, min_speed=None) -> Run:
    """A Run with ``D = dt * fs`` (checked whole) and ``omega_lim = k / (pul e dt)``."""
    D = samples_per(dt, 1.0 / fs, "dt")
    omega_lim = k / (pul * edges_per_pulse * dt)
    bank = estimators.Bank(methods, D, omega_lim, keep, signer, honest, min_speed)
    return Run(dt, k, D, omega_lim, bank, Decimator(k))


def quadrature_channels(capture: Capture, settings: Settings):
    """Channels A, B and (optional) Z: as given, else by name, else the two most pulse-like."""
    from encspeed_cli.quadrature import find_channels

    names = [c.name for c in capture.channels]
    guess_a, guess_b, guess_z = find_channels(names)
    a = settings.channel_a if settings.channel_a is not None else guess_a
    b = settings.channel_b if settings.channel_b is not None else guess_b
    if a is None or b is None:
        if len(names) < 2:
            raise InputError(f"{capture.path}: quadrature needs two channels, A and B; the "
                             f"capture has {len(names)}")
        from encspeed_cli.pulses import pulse_likeness

        ranked = sorted(range(len(names)), key=lambda i: pulse_likeness(capture.channels[i]),
                        reverse=True)
        a, b = names[ranked[0]], names[ranked[1]]
    z = settings.channel_z if settings.channel_z is not None else guess_z
    return capture.channel(a), capture.channel(b), (capture.channel(z) if z is not None else None)


def mt_whole(count: int, first: int, last: int, fs: float, angle: float) -> float:
    """Mean speed from the first to the last edge, rev/s (``angle`` rev between edges)."""
    if count < 2:
        raise InputError("fewer than two edges: no mean speed")
    return (count - 1) * angle * fs / float(last - first)


def scan_capture(capture: Capture, settings: Settings, pairs, keep: bool = False):
    """One pass over a capture: its edges, its reference run and a Run per (dt, k).

    Parameters
    ----------
    capture : Capture
    settings : Settings
        Conditioning, reference and method settings (its dt and k are not used).
    pairs : iterable of (dt, k)
    keep : bool
        Keep every estimate (series, plots, regression digests).

    Returns
    -------
    pulses : Pulses
        With ``pulses.quality``, the diagnostics block.
    reference : Reference
    runs : list of Run
    """
    from encspeed_cli.pulses import EDGES_PER_PULSE

    fs = capture.fs
    mode = settings.quadrature or settings.edge
    per_pulse = EDGES_PER_PULSE.get(mode, 1)  # an unknown edge mode is refused by scan
    angle = 1.0 / (settings.pul * per_pulse)
    direction = None
    if settings.quadrature:
        from encspeed_cli.quadrature import Direction

        if settings.min_pulse:
            raise InputError("--min-pulse is not available with --quadrature")
        direction = Direction()
    signer = direction.sign if direction is not None else None
    honest = settings.zero_speed == "honest"
    runs = [make_run(fs, settings.pul, per_pulse, dt, k, settings.methods, keep, signer, honest,
                     settings.min_speed) for dt, k in pairs]
    given = settings.reference
    if isinstance(given, (int, float)) and not isinstance(given, bool) and not given > 0:
        raise InputError(f"--reference must be a positive speed in rev/s, got {given!r}")
    ref_run = None
    if given is None:
        D_ref = samples_per(settings.reference_dt, 1.0 / fs, "--reference-dt")
        ref_run = estimators.Bank(["sync-harmonic"], D_ref, angle * fs / D_ref, keep=False,
                                  signer=signer)
    sinks = list(runs) + ([lambda e, upto, fine: ref_run.feed(e, upto)] if ref_run else [])
    if settings.quadrature:
        a, b, z = quadrature_channels(capture, settings)
        pulses = scan_quadrature(a, b, z, settings.quadrature, settings.threshold,
                                 settings.hysteresis, sinks, direction)
        if z is not None:
            pulses.quadrature["index"] = pulses.index.report(settings.pul)
        channel = a
    else:
        channel = choose_channel(capture, settings.channel)
        min_samples = int(round(settings.min_pulse * fs)) if settings.min_pulse else 0
        quality = Quality(slots=settings.pul * per_pulse, repair=settings.repair_missing)
        pulses = scan(channel, settings.threshold, settings.hysteresis, settings.edge,
                      min_samples, sinks, subsample=settings.subsample, quality=quality)
        pulses.quality = {"glitches_rejected": pulses.glitches, **quality.report()}
    if pulses.count < 2:
        raise InputError(
            f"{capture.path}: channel {channel.name!r} has {pulses.count} {settings.edge} "
            f"edge(s) between {pulses.low:.3g} V and {pulses.high:.3g} V: check --channel and "
            f"--threshold")
    if isinstance(given, (int, float)) and not isinstance(given, bool):
        reference = Reference("given", None, float(given))
    elif ref_run is not None and ref_run.stats["sync-harmonic"].count \
            and ref_run.stats["sync-harmonic"].mean != 0:
        reference = Reference("sync-harmonic", settings.reference_dt,
                              ref_run.stats["sync-harmonic"].mean)
    else:
        reference = Reference("mt-whole", None,
                              mt_whole(pulses.count, pulses.first, pulses.last, fs, angle))
    return pulses, reference, runs


def summarize(method: str, stats: Accumulator, reference: float, omega_lim: float,
              D: int) -> dict:
    """The statistics of one method's estimates against the reference (rev/s, fractions).

    The largest |relative error| is at the smallest or the largest estimate, so it comes from
    the running min and max; the mean error from the running mean.
    """
    row = {"method": method, "count": stats.count, "mean_rev_s": None, "min_rev_s": None,
           "max_rev_s": None, "max_abs_rel_error": None, "mean_rel_error": None}
    if stats.count:
        row.update(mean_rev_s=stats.mean, min_rev_s=stats.min, max_rev_s=stats.max,
                   max_abs_rel_error=max(abs((stats.min - reference) / reference),
                                         abs((stats.max - reference) / reference)),
                   mean_rel_error=(stats.mean - reference) / reference)
    row["bound_rel_error"] = bounds.paper_bound(method, abs(reference), omega_lim)
    row["bound_sampled_rel_error"] = bounds.sampled_bound(method, abs(reference), omega_lim, D)
    return row


def run_rows(run: Run, reference: Reference) -> list[dict]:
    """One summary row per method of a Run."""
    return [summarize(m, run.bank.stats[m], reference.speed_rev_s, run.omega_lim, run.D)
            for m in run.bank.methods]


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
    decayed: dict = field(default_factory=dict)

    def table(self) -> dict:
        """The per-method table as columns: ``method`` (str array) and each statistic as a
        float array (NaN where a figure does not exist), rev/s and fractions."""
        columns = {"method": np.array([r["method"] for r in self.rows])}
        for key in self.rows[0] if self.rows else ():
            if key != "method":
                columns[key] = np.array([np.nan if r[key] is None else r[key]
                                         for r in self.rows], dtype=np.float64)
        return columns

    def times_s(self, method: str) -> np.ndarray:
        """When each estimate of ``method`` became known, s."""
        return self.estimates[method].time / self.capture.fs

    def as_json(self) -> dict:
        """The ``encspeed.estimate/1`` object."""
        c, s, p = self.capture, self.settings, self.pulses
        return {
            "schema": SCHEMA,
            "capture": c.path, "channel": p.channel,
            "fs_hz": c.fs, "fs_source": c.fs_source, "duration_s": c.n / c.fs,
            "edges": p.count, "edges_used": self.edges_used,
            "pul": s.pul, "k": s.k, "dt_s": s.dt, "omega_lim_rev_s": self.omega_lim,
            "conditioning": {"low_v": p.low, "high_v": p.high, "threshold_v": p.threshold,
                             "hysteresis_v": p.hysteresis, "edge": p.edge,
                             "min_pulse_s": s.min_pulse or None, "glitches_rejected": p.glitches,
                             "subsample": s.subsample},
            "reference": self.reference.as_dict(),
            "quality": p.quality or None,
            "quadrature": p.quadrature,
            "zero_speed": {"mode": s.zero_speed, "min_speed_rev_s": s.min_speed,
                           "decay_estimates": self.decayed},
            "estimates": self.rows,
        }


def estimate_capture(capture: Capture, settings: Settings, keep: bool = True) -> EstimateResult:
    """The main job: condition, reference run, every asked estimator, error statistics.

    ``keep=False`` keeps only the statistics (no per-estimate arrays), for long captures.
    """
    samples_per(settings.dt, capture.ts, "dt")  # refuse a bad dt before any work
    pulses, reference, (run,) = scan_capture(capture, settings, [(settings.dt, settings.k)],
                                             keep)
    return EstimateResult(capture, settings, pulses, reference, run.D, run.omega_lim,
                          run.edges_used, run.bank.estimates() if keep else {},
                          run_rows(run, reference), run.bank.decayed())


def describe(capture: Capture, channel=None, threshold=None, hysteresis=None, edge="rising",
             min_pulse: float = 0.0, pul: int | None = None, subsample: bool = False) -> dict:
    """What ``encspeed info`` reports: channels, rate, levels, edges and a rough speed.

    Returns
    -------
    dict
        ``json`` (the report), ``channel`` (the chosen Channel) and ``pulses``.
    """
    settings = Settings(pul=pul or 1, dt=1.0, channel=channel, threshold=threshold,
                        hysteresis=hysteresis, edge=edge, min_pulse=min_pulse, reference="mt")
    pulses, _, _ = scan_capture(capture, settings, [])
    chosen = choose_channel(capture, channel)
    duration = capture.n / capture.fs
    rate = (pulses.count - 1) * capture.fs / float(pulses.last - pulses.first)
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
        "edges": pulses.count, "edge_rate_hz": rate, "pul": pul,
        "quality": {k: v for k, v in pulses.quality.items() if pul or k != "pitch_error"},
        "speed_rev_s": rate / (pul * pulses.edges_per_pulse) if pul else None,
    }
    return {"json": doc, "channel": chosen, "pulses": pulses}
