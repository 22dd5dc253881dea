"""Figures (matplotlib, imported only when a figure is asked for): PNG, SVG or PDF."""

from __future__ import annotations

import os

from encspeed_cli.base.files import atomic_output, extension
from encspeed_cli.report import FIGURE_FORMATS, check_figure_path
from encspeed_cli.base.units import per_text


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path: str) -> None:
    """Save a figure atomically in the format of its extension."""
    check_figure_path(path)
    with atomic_output(path, mode=None) as tmp:
        fig.savefig(tmp, format=FIGURE_FORMATS[extension(path)], dpi=120,
                    bbox_inches="tight")
    _pyplot().close(fig)


def bounds_figure(bt, path: str, per: str = "rev") -> None:
    """Every method's paper (dotted) and sampled (solid) bound against speed, with the
    segment edges n omega_lim and omega_lim / N marked (the paper's Fig. 3 and 7), for a
    :class:`~encspeed_cli.theory.bounds.BoundsTable`; speeds in ``per`` units per second."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5.5))
    _bounds_panel(ax, bt, plt.get_cmap("tab10"), per)
    ax.set_title(per_text(bt.title, per) + " (grey: segment edges)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    save(fig, path)


#: The most (dt, k) pairs one figure of ``bounds --plot`` draws, a panel each.
MOST_PANELS = 12


def bounds_list_figure(bl, path: str, per: str = "rev") -> None:
    """:func:`bounds_figure`'s curves for each (dt, k) pair of a
    :class:`~encspeed_cli.theory.bounds.BoundsList`, a panel per pair (at most
    :data:`MOST_PANELS`), three to a row, one legend under them all; speeds in ``per``
    units per second."""
    from encspeed_cli.errors import InputError, Param

    if len(bl.tables) > MOST_PANELS:
        raise InputError(Param("plot"), f" draws a panel per (dt, k) pair, at most {MOST_PANELS}: "
                         f"{len(bl.tables)} pairs given (fewer dt or k, or no ", Param("plot"), ")")
    plt = _pyplot()
    cols = min(3, len(bl.tables))
    rows = -(-len(bl.tables) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.6 * rows + 0.8),
                             squeeze=False)
    for ax in axes.ravel()[len(bl.tables):]:
        ax.set_visible(False)
    for ax, bt in zip(axes.ravel(), bl.tables):
        _bounds_panel(ax, bt, plt.get_cmap("tab10"), per)
        ax.set_title(f"dt {bt.dt * 1e3:g} ms, k {bt.k}: omega_lim {bt.omega_lim:.4g} "
                     f"{per_text('rev/s', per)}", fontsize=9)
    shown = {}  # a method without a bound in one panel may have one in the next
    for ax in axes.ravel()[:len(bl.tables)]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            shown.setdefault(label, handle)
    fig.suptitle(f"bounds against speed, pul {bl.pul}, fs {bl.fs:g} Hz (grey: segment "
                 f"edges)", fontsize=11)
    fig.tight_layout()
    fig.legend(list(shown.values()), list(shown), loc="upper center",
               bbox_to_anchor=(0.5, 0.0), fontsize=7, ncol=4)
    save(fig, path)


def _bounds_panel(ax, bt, colors, per: str = "rev") -> None:
    """One BoundsTable's curves and segment edges on ``ax`` (log error axis)."""
    import numpy as np

    from encspeed_cli.theory.bounds import segment_edges

    speeds, table = bt.curves()
    for i, (method, b) in enumerate(table.items()):
        if np.isfinite(b["paper"]).any():
            ax.plot(speeds, b["paper"], ls=":", lw=1.6, color=colors(i), label=f"{method} (paper)")
        if np.isfinite(b["sampled"]).any():
            ax.plot(speeds, b["sampled"], ls="-", lw=0.9, color=colors(i),
                    label=f"{method} (sampled)")
    lo, hi = min(speeds), max(speeds)
    for edge in segment_edges(lo, hi, bt.omega_lim):
        ax.axvline(edge, color="grey", lw=0.6, alpha=0.5)
    ax.set_yscale("log")
    ax.set_xlabel(per_text("speed (rev/s)", per))
    ax.set_ylabel("max relative error")
    ax.grid(True, which="both", alpha=0.25)

def trace_figure(capture, channel, pulses, path: str, span: float | None = None) -> None:
    """The first pulses of a trace with the threshold, the hysteresis band and the detected
    edges marked: from one interval (the median of the first ones) before the first edge, or
    from the start when that comes sooner, so that a line at rest for seconds first shows
    where it switches; ``span`` s long (default: up to the 7th edge, and half an interval
    more when the window does not start at the start)."""
    import numpy as np

    plt = _pyplot()
    fs = capture.fs
    edges = pulses.head
    lead = int(np.median(np.diff(edges[:7]))) if edges.size >= 2 else 0
    start = max(0, int(edges[0]) - lead) if edges.size else 0
    if span is None:  # a moved window shows the 7th pulse whole: half an interval more
        tail = lead // 2 if start else 0
        span = (edges[min(6, edges.size - 1)] + 1 + tail - start) / fs if edges.size else 0.005
    count = max(2, min(capture.n - start, int(round(span * fs))))
    v = (channel.raw[start:start + count].astype(np.float64) * channel.gain + channel.offset)
    t = np.arange(count) / fs * 1e3  # from the window's first sample
    fig, ax = plt.subplots(figsize=(9, 4))
    ax.plot(t, v, lw=0.8, color="tab:blue", marker="." if count < 400 else None, ms=2,
            label=f"{channel.name} (V)")
    half = pulses.hysteresis / 2
    ax.axhline(pulses.threshold, color="black", lw=0.8, label=f"threshold {pulses.threshold:.3g} V")
    ax.axhspan(pulses.threshold - half, pulses.threshold + half, color="grey", alpha=0.2,
               label=f"hysteresis {pulses.hysteresis:.3g} V")
    shown = edges[(edges >= start) & (edges < start + count)]
    ax.plot((shown - start) / fs * 1e3, v[shown - start], "v", color="tab:red", ms=7,
            label=f"{pulses.edge} edges ({pulses.count} in all)")
    where = f" from {capture.start_s + start / fs:g} s" if start or capture.start_s else ""
    ax.set_xlabel(f"time{where} (ms)" if start else "time (ms)")
    ax.set_ylabel("volts")
    ax.set_title(f"{os.path.basename(capture.path)}: "
                 + (f"{span * 1e3:.3g} ms" if start else f"first {span * 1e3:.3g} ms") + where,
                 fontsize=10)
    ax.grid(True, alpha=0.3)
    if start:  # a pulse train across the whole window: the legend beside it
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    else:
        ax.legend(fontsize=7, loc="upper right")
    save(fig, path)


def accel_figure(study, path: str, per: str = "rev") -> None:
    """Worst error over bound against acceleration, for the cycle's mean speed and for the
    speed when the estimate is known; the bound is the line at 1 (an
    :class:`~encspeed_cli.analysis.accel.AccelStudy`; accelerations in ``per`` units per s²)."""
    rows, title = study.rows, per_text(study.title, per)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    a = [r["accel"] for r in rows]
    ax.plot(a, [r["worst_ratio"] for r in rows], "o-", label="against its cycle's mean speed")
    ax.plot(a, [r["worst_now_ratio"] for r in rows], "s--", label="against the speed when known")
    ax.axhline(1.0, color="black", lw=1, label="the bound")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(per_text("acceleration (rev/s²)", per))
    ax.set_ylabel("worst |error| / bound")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)
