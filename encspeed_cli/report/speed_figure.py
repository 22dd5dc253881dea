"""The estimate figure: speed against time, for a steady capture and for one whose speed moves.

A steady capture (a constant reference) keeps the paper's view: the whole capture zoomed
around the reference, and the first cycles at full scale. A capture whose speed changes
(a track or a file reference) is drawn at full scale with the reference's curve over it, the
plateaus shaded, and a panel of each estimate's error against the reference. Signed speeds
stay signed. A series of more points than the figure has pixel columns is drawn as its
envelope, the min and max in each column, so that a million points stay readable.
"""

from __future__ import annotations

import os

import numpy as np

from encspeed_cli.report.figures import _pyplot, save
from encspeed_cli.base.units import to_unit

#: Pixel columns of a panel: a series with more points than this many is drawn as an envelope.
COLUMNS = 900
#: The error panel's scale: this percentile of |error| (the rest is off scale, and said so).
ERROR_PERCENTILE = 99.0


def estimate_figure(result, path: str, units: str = "rev/s") -> None:
    """Estimates against time, one colour per method, with the reference (docs/method.md §4).

    A steady capture: top, the whole capture scaled to the reference +- four sampled bounds
    of sync-harmonic (methods that swing further run off the scale, as the title says);
    bottom, the first 40 dt at full scale, where fixed-time's alternation and the
    synchronised methods' steadiness show. A moving reference: top, full scale with the
    reference's curve and the plateaus (``--segments``) shaded; bottom, each estimate's error
    against the reference's mean over its own interval, in %.
    """
    if result.reference.moving or not result.steady.get("steady", True):
        _moving_figure(result, path, units)  # a constant reference too, if the speed moves
    else:
        _steady_figure(result, path, units)


def _title(result, units: str) -> str:
    s = result.settings
    per = getattr(s, "per", "rev")
    return (f"{os.path.basename(result.capture.path)}: pul {s.pul}"
            + (f" per {per}" if per != "rev" else "") + f", k {s.k}, "
            f"dt {s.dt * 1e3:g} ms, omega_lim {to_unit(result.omega_lim, units):.4g} {units}")


def _steady_figure(result, path: str, units: str) -> None:
    from encspeed_cli.theory.bounds import sampled_bound

    plt = _pyplot()
    fig, (top, zoom) = plt.subplots(2, 1, figsize=(9, 7.5), gridspec_kw={"height_ratios": [3, 2]})
    fs, ref = result.capture.fs, result.reference
    ref_u = to_unit(ref.speed_rev_s, units)
    spread = sampled_bound("sync-harmonic", ref.speed_rev_s, result.omega_lim, result.D) or 0.05
    half = max(4 * spread, 0.05) * abs(ref_u)
    origin = result.capture.start_s  # a window's start: times stay times of the file
    start = origin + min((e.time[0] for e in result.estimates.values() if len(e)),
                         default=0) / fs
    span = 40 * result.settings.dt
    clipped, banded = [], False
    for i, (name, est) in enumerate(_drawn(result)):
        t, v = origin + est.time / fs, to_unit(est.speed, units)
        banded |= draw_series(top, t, v, f"C{i}", name, rank=_rank(est.speed))
        window = (t >= start) & (t <= start + span)
        zoom.step(t[window], v[window], where="post", lw=1.0, marker=".", ms=3, color=f"C{i}",
                  label=name)
        if v.min() < ref_u - half or v.max() > ref_u + half:
            clipped.append(name)
    for ax in (top, zoom):
        ax.axhline(ref_u, color="black", ls="--", lw=1.2,
                   label=f"reference ({ref.method}) {ref_u:.5g} {units}")
        ax.set_ylabel(f"speed ({units})")
        ax.grid(True, alpha=0.3)
    top.set_ylim(ref_u - half, ref_u + half)
    zoom.set_xlim(start, start + span)
    zoom.set_xlabel("time (s)")
    top.set_title(_title(result, units) + (f"\noff scale: {', '.join(clipped)}" if clipped
                                           else "") + (BANDS if banded else ""), fontsize=10)
    zoom.set_title(f"the first {span * 1e3:g} ms of estimates, full scale", fontsize=9)
    top.legend(loc="upper right", fontsize=7, ncol=2)
    save(fig, path)


#: The title's note when a series is drawn as its envelope.
BANDS = "\nbands: the min and max of the estimates in each pixel column"


def _rank(v: np.ndarray) -> float:
    """A band's drawing order: the widest first, so that narrower ones show over it."""
    return -float(np.ptp(v)) if v.size else 0.0


def _drawn(result):
    """(method, estimates) of every method with estimates, in the table's order."""
    return [(name, est) for name, est in result.estimates.items() if len(est)]


def _moving_figure(result, path: str, units: str) -> None:
    from encspeed_cli.reference.moving import relative_errors

    plt = _pyplot()
    fig, (top, err) = plt.subplots(2, 1, figsize=(10, 8), sharex=True,
                                   gridspec_kw={"height_ratios": [3, 2]})
    from encspeed_cli.reference.moving import SpeedSeries

    fs, ref, origin = result.capture.fs, result.reference, result.capture.start_s
    duration = result.capture.n / fs
    series = ref.series if ref.moving else SpeedSeries(  # a constant reference, drawn as one
        np.array([0.0, duration]), np.full(2, ref.speed_rev_s), ref.method)
    _shade(top, err, result, origin)
    resting = _mark_motion(top, err, ref.motion, origin)
    errors, banded = {}, False
    for i, (name, est) in enumerate(_drawn(result)):
        banded |= draw_series(top, origin + est.time / fs, to_unit(est.speed, units), f"C{i}",
                              name, rank=_rank(est.speed))
        scored = relative_errors(series, est, fs)
        if scored is not None and scored.error.size:
            t_known, e = origin + scored.t_known, 100 * scored.error
            draw_series(err, t_known, e, f"C{i}", name, dots=True, rank=_rank(e))
            errors[name] = np.abs(e)
    top.plot(origin + series.t, to_unit(series.w, units), color="black",
             lw=1.1, ls="--", label=f"reference ({ref.method}), mean "
             f"{to_unit(ref.speed_rev_s, units):.5g} {units}")
    if series.w.min() < 0 < series.w.max():
        top.axhline(0, color="grey", lw=0.8)
    off = _speed_scale(top, series, units, result)
    lo, hi = max(series.span[0], 0.0), min(series.span[1], duration)
    greyed = lo > 0 or hi < duration
    for ax in (top, err):
        if lo > 0:
            ax.axvspan(origin, origin + lo, color="grey", alpha=0.1, lw=0)
        if hi < duration:
            ax.axvspan(origin + hi, origin + duration, color="grey", alpha=0.1, lw=0)
        ax.grid(True, alpha=0.3)
    top.set_ylabel(f"speed ({units})")
    note = _error_scale(err, errors)
    err.axhline(0, color="black", lw=0.8)
    err.set_ylabel("error (%)")
    err.set_xlabel("time (s)")
    err.set_title(("the error of each estimate against the reference's mean over its own "
                   "interval, at the time it is known" if ref.moving else
                   "the error of each estimate against one constant reference: for a speed "
                   "that is not steady, mostly the change of speed") + note, fontsize=9)
    notes = (["grey: not scored"] if greyed else []) + (["yellow: plateaus"]
                                                         if result.segments else []) + (
        ["blue: at rest, read 0 and not scored"] if resting else [])
    top.set_title(_title(result, units) + "\nthe speed is not steady: full scale, against the "
                  f"reference's {ref.method}" + ("" if ref.moving else " (one constant speed)")
                  + (f" ({'; '.join(notes)})" if notes else "")
                  + (f"\noff scale: {', '.join(off)}" if off else "")
                  + (BANDS if banded else ""), fontsize=10, pad=12 if resting else 6)
    top.legend(loc="best", fontsize=7, ncol=2)
    save(fig, path)


def _speed_scale(ax, series, units: str, result) -> list[str]:
    """Full scale of the motion: the reference's range with 0 and a margin; the methods whose
    estimates run off it (fixed-time's 0 / omega_lim at few pulses per dt)."""
    w = to_unit(series.w, units)
    if not result.reference.moving:  # one constant speed: the scale of the estimates
        every = np.concatenate([to_unit(e.speed, units) for _, e in _drawn(result)] + [w])
        w = np.percentile(every, [1, 99])
    lo, hi = min(float(w.min()), 0.0), max(float(w.max()), 0.0)
    pad = 0.15 * (hi - lo) or 1.0
    ax.set_ylim(lo - pad, hi + pad)
    off = []
    for name, est in _drawn(result):
        v = to_unit(est.speed, units)
        if np.count_nonzero((v < lo - pad) | (v > hi + pad)) > 0.01 * v.size:
            off.append(name)
    return off


def _shade(top, err, result, origin: float) -> None:
    """The plateaus of ``--segments``, shaded on both panels (yellow)."""
    for i, seg in enumerate(result.segments or []):
        a = seg.capture.start_s
        b = a + seg.capture.n / seg.capture.fs
        for ax in (top, err):
            ax.axvspan(a, b, color="#f7e08a", alpha=0.35, lw=0, zorder=0)


def _mark_motion(top, err, motion, origin: float) -> bool:
    """The stops of a capture that stops and goes, shaded on both panels (blue: the shaft at
    rest, its estimates 0 and not scored), and each move numbered above the speed panel; True
    when there was a stop."""
    if motion is None or not motion.stops:
        return False
    for stop in motion.stops:
        for ax in (top, err):
            ax.axvspan(origin + stop.start_s, origin + stop.end_s, color="#9ecae1", alpha=0.25,
                       lw=0, zorder=0)
    for i, move in enumerate(motion.moves, 1):
        top.annotate(f"{i}", xy=(origin + 0.5 * (move.start_s + move.end_s), 1.0),
                     xycoords=("data", "axes fraction"), xytext=(0, 2),
                     textcoords="offset points", ha="center", va="bottom", fontsize=7)
    return True


def _error_scale(ax, errors: dict) -> str:
    """Scale the error panel to the ERROR_PERCENTILE of |error| of the methods that are not
    far worse than the rest (a method whose own percentile is over four times the median of
    theirs would flatten every other); the note says what is off scale and whose it is."""
    if not errors:
        return "\n(no estimate inside the reference's span)"
    own = {m: float(np.percentile(e, ERROR_PERCENTILE)) for m, e in errors.items()}
    typical = float(np.median(list(own.values())))
    kept = [v for v in own.values() if v <= 4 * typical] or list(own.values())
    limit = max(kept) * 1.15 or 1.0
    ax.set_ylim(-limit, limit)
    every = np.concatenate(list(errors.values()))
    beyond = int(np.count_nonzero(every > limit))
    if not beyond:
        return ""
    whose = [m for m, e in errors.items() if np.count_nonzero(e > limit) > 0.05 * e.size]
    return (f"\n{beyond} of {every.size} errors off scale, the largest {every.max():.3g} %"
            + (f" (mostly {', '.join(whose)})" if whose else ""))


def draw_series(ax, t, v, color, label, dots: bool = False, rank: float = 0.0) -> bool:
    """A series on an axis: as a step line (or dots), or, when it has more points than
    COLUMNS, as its envelope (the min and max of each of COLUMNS time columns), drawn in the
    order of ``rank`` among the bands; True for an envelope."""
    t, v = np.asarray(t, np.float64), np.asarray(v, np.float64)
    if t.size <= COLUMNS:
        if dots:
            ax.plot(t, v, ".", ms=2.5, color=color, label=label, zorder=3)
        else:
            ax.step(t, v, where="post", lw=0.9, color=color, label=label, zorder=3)
        return False
    centre, lo, hi = envelope(t, v, COLUMNS)
    held = np.isfinite(lo)  # a column without points (a rest, a gap): no band drawn over it
    ax.fill_between(centre, np.where(held, lo, 0), np.where(held, hi, 0), where=held,
                    step="mid", color=color, alpha=0.4, lw=0.4, edgecolor=color, label=label,
                    zorder=2 + 1 / (1 + np.exp(-rank)))
    return True


def envelope(t: np.ndarray, v: np.ndarray, columns: int):
    """The min and max of ``v`` in each of ``columns`` equal time columns over ``t``
    (increasing): ``(centres, lo, hi)`` of every column, NaN where a column holds no point."""
    edges = np.linspace(t[0], t[-1], columns + 1)
    which = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, columns - 1)
    starts = np.flatnonzero(np.concatenate([[True], which[1:] != which[:-1]]))
    lo, hi = np.full(columns, np.nan), np.full(columns, np.nan)
    lo[which[starts]] = np.minimum.reduceat(v, starts)
    hi[which[starts]] = np.maximum.reduceat(v, starts)
    return 0.5 * (edges[:-1] + edges[1:]), lo, hi
