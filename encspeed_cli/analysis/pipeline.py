"""From a capture to the numbers of the report: reference speed, estimates, error tables.

:func:`scan_capture` makes one pass over a capture and feeds its edges to the reference run
and to an :class:`Estimation` per (dt, k); :func:`estimate_capture` is the main job
(``encspeed estimate``) and a sweep asks for many (dt, k) at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.theory import bounds
from encspeed_cli.analysis import caveats
from encspeed_cli.capture.records import Capture
from encspeed_cli.errors import InputError, Param
from encspeed_cli.estimators.bank import Bank
from encspeed_cli.estimators.base import Accumulator
from encspeed_cli.signal.pulses import EDGES_PER_PULSE, Decimator, Pulses, choose_channel, scan
from encspeed_cli.signal.quality import Quality
from encspeed_cli.reference.choice import MovingErrors, Reference, ReferencePlan, mt_whole
from encspeed_cli.analysis.result import EstimateResult, conditioning_block, window_block
from encspeed_cli.analysis.settings import Settings
from encspeed_cli.base.units import samples_per

@dataclass
class Estimation:
    """The estimators at one (dt, k), fed edge chunks by a scan (a sink of it).

    Attributes
    ----------
    dt : float
        s.
    k : int
    D : int
        dt in samples.
    omega_lim : float
        rev/s.
    bank : Bank
    decimator : Decimator
    edges_used : int
        Edges kept after decimation so far.
    """

    dt: float
    k: int
    D: int
    omega_lim: float
    bank: Bank
    decimator: Decimator
    edges_used: int = 0

    def __call__(self, edges: np.ndarray, upto: int, fine=None) -> None:
        kept, kept_fine = self.decimator(edges, fine)
        self.edges_used += int(kept.size)
        self.bank.feed(kept, upto, kept_fine)


@dataclass
class EdgeReaders:
    """What the one pass over a capture gives its edges to, in this order, as they become
    final: the estimators of each (dt, k), the reference run, and the position log."""

    estimations: list
    reference: ReferencePlan
    position: object = None  # a decode.direction.Position, with --position

    def __call__(self, edges: np.ndarray, upto: int, fine=None) -> None:
        for estimation in self.estimations:
            estimation(edges, upto, fine)
        self.reference(edges, upto, fine)
        if self.position is not None:
            self.position(edges, upto, fine)


def make_estimation(fs: float, settings: Settings, dt: float, k: int, keep: bool,
                    direction=None, observe=None) -> Estimation:
    """An Estimation with ``D = dt * fs`` (checked whole) and ``omega_lim = k / (pul e dt)``;
    ``observe`` as for :class:`~encspeed_cli.estimators.bank.Bank`."""
    D = samples_per(dt, 1.0 / fs, "dt")
    omega_lim = bounds.omega_lim(settings.pul, k, dt, EDGES_PER_PULSE[settings.mode])
    bank = Bank(settings.methods, D, omega_lim, keep, direction,
                settings.zero_speed == "honest",
                settings.min_speed, observe)
    return Estimation(dt, k, D, omega_lim, bank, Decimator(k))


def _scan_pulses(capture: Capture, settings: Settings, readers: EdgeReaders, direction,
                 keep: bool) -> Pulses:
    """The one pass over the samples: one channel, a quadrature pair, a step/direction
    pair or the code lines of an absolute encoder, its edges given to ``readers``."""
    min_samples = int(round(settings.min_pulse * capture.fs)) if settings.min_pulse else 0
    if settings.quadrature:
        from encspeed_cli.decode.quadrature import quadrature_channels, scan_quadrature

        a, b, z = quadrature_channels(capture, settings.channel_a, settings.channel_b,
                                      settings.channel_z)
        name = f"{a.name}+{b.name}"
        pulses = scan_quadrature(a, b, z, settings.quadrature, settings.threshold,
                                 settings.hysteresis, readers, direction, keep=keep,
                                 pul=settings.pul, fs=capture.fs,
                                 min_pulse_samples=min_samples)
    elif settings.step_dir:
        from encspeed_cli.decode.stepdir import scan_step_dir, step_dir_channels

        step, dir_line = step_dir_channels(capture, settings.step_dir)
        name = f"{step.name}/{dir_line.name}"
        pulses = scan_step_dir(step, dir_line, settings.dir_invert, settings.threshold,
                               settings.hysteresis, readers, direction, keep=keep, fs=capture.fs,
                               min_pulse_samples=min_samples)
    elif settings.gray:
        from encspeed_cli.decode.gray import gray_channels, scan_gray

        pulses = scan_gray(gray_channels(capture, settings.gray), settings.gray_binary,
                           settings.threshold, settings.hysteresis, readers, direction, keep=keep,
                           fs=capture.fs, min_pulse_samples=min_samples)
        name = pulses.channel
    else:
        channel = choose_channel(capture, settings.channel)
        name = channel.name
        quality = Quality(slots=settings.pul * EDGES_PER_PULSE[settings.edge],
                          repair=settings.repair_missing, fs=capture.fs, name=channel.name)
        pulses = scan(channel, settings.threshold, settings.hysteresis, settings.edge,
                      min_samples, readers, keep=keep, subsample=settings.subsample,
                      quality=quality)
    if pulses.count < 2:
        raise InputError(
            f"{capture.path}: channel {name!r} has {pulses.count} "
            f"{settings.mode} edge(s) between {pulses.low:.3g} V and {pulses.high:.3g} V: "
            "check ", Param("channel"), " and ", Param("threshold"))
    return pulses


@dataclass
class Scan:
    """What one pass over a capture gives.

    Attributes
    ----------
    pulses : Pulses
        Its edges, with ``pulses.quality``, the diagnostics block.
    reference : Reference
    estimations : list of Estimation
        One per (dt, k) asked for.
    steady : dict
        ``steady``, ``spread_rel``, ``window_s``, ``windows`` (docs/method.md §4).
    """

    pulses: Pulses
    reference: Reference
    estimations: list
    steady: dict


def scan_capture(capture: Capture, settings: Settings, pairs, keep: bool = False,
                 position=None) -> Scan:
    """One pass over a capture: its edges, its reference run and an Estimation per (dt, k).

    Parameters
    ----------
    capture : Capture
    settings : Settings
        Conditioning, reference and method settings (its dt and k are not used).
    pairs : iterable of (dt, k)
    keep : bool
        Keep every estimate (series, plots, regression digests).
    position : float, optional
        Log the position every ``position`` s (``pulses.position``): signed with signed
        events, else the unsigned count.

    Returns
    -------
    Scan
    """
    from encspeed_cli.decode.direction import Direction, Position

    fs, angle = capture.fs, settings.edge_angle
    direction = Direction() if settings.signed else None
    log = Position(samples_per(position, 1.0 / fs, "dt"), direction) if position else None
    plan = ReferencePlan(settings, fs, angle, capture.n, direction, capture.start_s,
                         capture.path)
    later = plan.decided_after()  # the estimators run on the kept edges once it is known
    estimations = [] if later else [make_estimation(fs, settings, dt, k, keep, direction,
                                                    plan.observer()) for dt, k in pairs]
    pulses = _scan_pulses(capture, settings, EdgeReaders(estimations, plan, log), direction,
                          plan.keep_edges or keep)
    if log is not None:
        from dataclasses import replace

        pulses = replace(pulses, position=log.ticks())
    reference, steady = plan.decide(pulses)
    if later:
        observe = (lambda method: MovingErrors(reference.series, fs)) if reference.moving \
            else None
        estimations = [make_estimation(fs, settings, dt, k, keep, direction, observe)
                       for dt, k in pairs]
        if direction is not None:  # the whole run at once: its events' signs
            direction.replay(pulses.edges)
        _replay(estimations, pulses, capture.n)
    return Scan(pulses, reference, estimations, steady)


def _replay(estimations, pulses: Pulses, n: int) -> None:
    """The kept edges again through each Estimation, a chunk of samples at a time as in the
    pass (an hour given at once held every dt tick's estimates of every method: 1.3 GB)."""
    from encspeed_cli.capture.columns import CHUNK

    edges, fine = pulses.edges, pulses.fine
    cuts = np.searchsorted(edges, np.arange(CHUNK, n, CHUNK))
    bounds_ = list(zip([0, *cuts], [*cuts, edges.size], [*range(CHUNK, n, CHUNK), n]))
    for est in estimations:
        for a, b, upto in bounds_:
            est(edges[a:b], upto, None if fine is None else fine[a:b])


def summarize(method: str, stats: Accumulator, reference: float, omega_lim: float,
              D: int, ts: float, moving=None) -> dict:
    """The statistics of one method's estimates against the reference (rev/s, fractions, s).

    Against a constant reference the largest |relative error| is at the smallest or the
    largest estimate, so it comes from the running min and max, the mean error from the
    running mean, the rms from the sum of squares. Against a moving one (``moving``, a
    :class:`~encspeed_cli.reference.choice.MovingErrors`) every estimate was compared with the
    reference's mean over its own measurement interval, and no single bound applies.
    """
    row = {"method": method, "count": stats.count, "mean_rev_s": None, "min_rev_s": None,
           "max_rev_s": None, "max_abs_rel_error": None, "mean_rel_error": None}
    if stats.count and reference != 0:
        row.update(mean_rev_s=stats.mean, min_rev_s=stats.min, max_rev_s=stats.max,
                   max_abs_rel_error=max(abs((stats.min - reference) / reference),
                                         abs((stats.max - reference) / reference)),
                   mean_rel_error=(stats.mean - reference) / reference)
    row["bound_rel_error"] = bounds.paper_bound(method, abs(reference), omega_lim)
    row["bound_sampled_rel_error"] = bounds.sampled_bound(method, abs(reference), omega_lim, D)
    row["rms_rel_error"] = None if not stats.count or reference == 0 else \
        stats.rms_about(reference) / abs(reference)
    row["max_abs_rel_error_when_known"] = row["max_abs_rel_error"]
    span = stats.mean_span()
    row["mean_delay_s"] = None if span is None else 0.5 * span * ts
    if moving is not None:
        row.update(moving.row(), bound_rel_error=None, bound_sampled_rel_error=None)
    return row


def summary_rows(estimation: Estimation, reference: Reference) -> list[dict]:
    """One summary row per method of an Estimation."""
    bank = estimation.bank
    rows = [summarize(m, bank.stats[m], reference.speed_rev_s, estimation.omega_lim,
                      estimation.D, estimation.dt / estimation.D,
                      bank.observers[m][0] if bank.observers else None) for m in bank.methods]
    for row in rows if bank.left_out else ():  # signed events: what spanned a reversal
        row["left_out_reversal"] = bank.left_out[row["method"]]
    return rows


def open_capture(source, fs: float | None = None, ts: float | None = None,
                 start: float | None = None, stop: float | None = None,
                 allow_truncated: bool = False) -> Capture:
    """A Capture as given, or read from a path (``fs`` Hz / ``ts`` s override the file's;
    ``allow_truncated``: a file cut short is read as far as it goes), cut to the window
    ``start .. stop`` (s) when given."""
    if isinstance(source, Capture):
        capture = source.with_rate(fs=fs, ts=ts) if (fs or ts) else source
    else:
        from encspeed_cli.io import read_capture

        capture = read_capture(str(source), fs=fs, ts=ts, allow_truncated=allow_truncated)
    return capture.window(start, stop)


def estimate_capture(source, settings: Settings, keep: bool = True, fs: float | None = None,
                     ts: float | None = None, start: float | None = None,
                     stop: float | None = None, position: bool = False,
                     allow_truncated: bool = False) -> EstimateResult:
    """The main job: read, condition, reference run, every asked estimator, error statistics.

    Parameters
    ----------
    source : str or Capture
        A capture file (any registered format) or a Capture already read.
    settings : Settings
    keep : bool
        Keep every estimate (series, plots); False keeps only the statistics.
    fs, ts : float, optional
        Sample rate (Hz) or period (s), overriding the file's.
    start, stop : float, optional
        A time window, s from the file's first sample: only those samples are used, and every
        time reported (series, figures) is still a time of the file.
    position : bool
        Log the position at every dt tick (``result.pulses.position``): signed for
        quadrature or step/direction, else the unsigned count of the channel's edges.
    allow_truncated : bool
        Read a file holding fewer samples than its header says, with a warning.

    Returns
    -------
    EstimateResult
    """
    capture = open_capture(source, fs, ts, start, stop, allow_truncated)
    samples_per(settings.dt, capture.ts, "dt")  # refuse a bad dt before any work
    scan = scan_capture(capture, settings, [(settings.dt, settings.k)], keep,
                        settings.dt if position else None)
    (est,), reference = scan.estimations, scan.reference
    rows = summary_rows(est, reference)
    near_rest = {m: obs[0].near_rest for m, obs in (est.bank.observers or {}).items()}
    result = EstimateResult(
        capture=capture, settings=settings, pulses=scan.pulses, reference=reference, D=est.D,
        omega_lim=est.omega_lim, edges_used=est.edges_used,
        estimates=est.bank.estimates() if keep else {}, rows=rows, decayed=est.bank.decayed(),
        warnings=caveats.degraded(capture, settings, reference, rows, near_rest),
        steady=scan.steady)
    if settings.segments:
        result.segments = _on_plateaus(capture, settings, reference, scan.pulses, keep)
    return result


def _on_plateaus(capture: Capture, settings: Settings, reference, pulses, keep: bool) -> list:
    """The estimate again on every plateau of the capture (docs/method.md §4.6)."""
    inner = plateau_settings(settings)
    return [estimate_capture(capture.window(a, b), inner, keep)
            for a, b in plateau_windows(reference)]


def plateau_windows(reference: Reference) -> list[tuple[float, float]]:
    """The plateaus of a capture, ``(start, end)`` s from its first sample, found on its own
    track (``reference.own_track``: scan with settings ``segments``) inside its runs, away
    from their ends by two bandwidths; the same at any estimator dt."""
    from encspeed_cli.reference.segments import plateaus

    return plateaus(reference.own_track)


def plateau_settings(settings: Settings) -> Settings:
    """The settings of the run on a plateau: no plateaus within, and mt over the plateau as
    the reference unless one was given."""
    return settings.replace(segments=None, moves=False, reference=settings.reference or "mt")
