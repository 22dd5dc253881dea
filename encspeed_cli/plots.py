"""Figures (matplotlib, imported only when a figure is asked for). PNG, SVG or PDF."""

from __future__ import annotations

import os

from encspeed_cli.errors import InputError
from encspeed_cli.io.common import atomic_output
from encspeed_cli.units import to_unit

FIGURE_EXTENSIONS = (".png", ".svg", ".pdf")


def check_figure_path(path: str) -> None:
    """Refuse a figure path whose extension matplotlib will not be asked to write."""
    if os.path.splitext(path)[1].lower() not in FIGURE_EXTENSIONS:
        raise InputError(f"{path}: figures are {', '.join(FIGURE_EXTENSIONS)}")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str) -> None:
    """Save a figure atomically in the format of its extension."""
    check_figure_path(path)
    with atomic_output(path, mode=None) as tmp:
        fig.savefig(tmp, format=os.path.splitext(path)[1][1:].lower(), dpi=120,
                    bbox_inches="tight")
    _pyplot().close(fig)


def estimate_figure(result, path: str, units: str = "rev/s") -> None:
    """Estimates against time, one line per method, with the reference speed as a line.

    Top: the whole capture, scaled to the reference +- four sampled bounds of sync-harmonic
    (methods that swing further run off the scale, as the title says). Bottom: the first
    cycles at full scale, where fixed-time's alternation and the synchronised methods'
    steadiness show.
    """
    from encspeed_cli.bounds import sampled_bound

    plt = _pyplot()
    fig, (top, zoom) = plt.subplots(2, 1, figsize=(9, 7.5), gridspec_kw={"height_ratios": [3, 2]})
    fs = result.capture.fs
    ref = result.reference
    ref_u = to_unit(ref.speed_rev_s, units)
    spread = sampled_bound("sync-harmonic", ref.speed_rev_s, result.omega_lim, result.D) or 0.05
    half = max(4 * spread, 0.05) * ref_u
    start = min((e.time[0] for e in result.estimates.values() if len(e)), default=0) / fs
    span = 40 * result.settings.dt
    clipped = []
    for name, est in result.estimates.items():
        if not len(est):
            continue
        t, v = est.time / fs, to_unit(est.speed, units)
        top.step(t, v, where="post", lw=0.9, label=name)
        window = (t >= start) & (t <= start + span)
        zoom.step(t[window], v[window], where="post", lw=1.0, marker=".", ms=3, label=name)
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
    s = result.settings
    top.set_title(f"{os.path.basename(result.capture.path)}: pul {s.pul}, k {s.k}, "
                  f"dt {s.dt * 1e3:g} ms, omega_lim {to_unit(result.omega_lim, units):.4g} {units}"
                  + (f"\noff scale: {', '.join(clipped)}" if clipped else ""), fontsize=10)
    zoom.set_title(f"the first {span * 1e3:g} ms of estimates, full scale", fontsize=9)
    top.legend(loc="upper right", fontsize=7, ncol=2)
    save(fig, path)
