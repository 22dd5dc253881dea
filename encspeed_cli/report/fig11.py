"""The paper's Fig. 11 from a sweep's rows: each method's max relative error against speed.

One panel per chosen (dt, k) with every method overlaid (``layout="dt"``, the paper's way),
or one per (method, k) with every chosen dt overlaid (``layout="methods"``). In each: the
paper's bound dotted, the sampled bound a thin line, the measured errors as markers drawn
over the lines; one logarithmic error axis shared by every panel; a marker shape and a colour
per series, told apart in print and in grey. An error of exactly 0 sits at the axis floor
with a marker of its own, and a point whose error is mostly the reference's own error is
ringed (docs/method.md §4.7).
"""

from __future__ import annotations

import math

from encspeed_cli.errors import InputError
from encspeed_cli.report.figures import _pyplot, save

#: Marker shapes, one per series (told apart without colour).
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">", "h", "p", "8", "d")
#: Colours of distinct lightness (Okabe-Ito order, darkest first, so that grey keeps them
#: apart as well as the shapes do).
COLOURS = ("#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#56B4E9", "#E69F00",
           "#7F7F7F", "#F0E442")
#: Reference methods of a capture whose speed moved: its rows have no bound.
MOVING = ("track", "file", "truth")
#: A point whose reference's own error is at least this share of its error is ringed.
MOSTLY_REFERENCE = 0.5
#: Errors and bounds at or under this are a rounding 0 (an exactly periodic pulse train's
#: 1e-16): drawn at the axis floor, and left out of the axis range.
TINY = 1e-12


#: The options that choose what the figure draws, and their defaults.
FIGURE_OPTIONS = {"plot_dts": ("--plot-dt", None), "plot_ks": ("--plot-k", None),
                  "plot_layout": ("--plot-layout", "dt")}


def check_figure(have_dt, have_k, plot, **chosen) -> None:
    """Refuse, before a sweep runs, a figure option without ``--plot`` and a chosen dt (s) or
    k the sweep does not have (``chosen``: :data:`FIGURE_OPTIONS`' keys).

    Raises
    ------
    InputError
    """
    given = [flag for key, (flag, default) in FIGURE_OPTIONS.items()
             if chosen.get(key, default) != default]
    if given and not plot:
        raise InputError(f"{given[0]} chooses what --plot draws: give --plot FILE")
    check_choices(have_dt, have_k, chosen.get("plot_dts"), chosen.get("plot_ks"))


def check_choices(have_dt, have_k, dts=None, ks=None) -> None:
    """Refuse a chosen dt (s) or k that the sweep does not have (before it runs).

    Raises
    ------
    InputError
    """
    have_dt, have_k = sorted(have_dt), sorted(have_k)
    for dt in dts or ():
        if not any(math.isclose(dt, d, rel_tol=1e-9) for d in have_dt):
            raise InputError(f"--plot-dt {dt * 1e3:g}ms: not a dt of this sweep ("
                             f"{', '.join(f'{d * 1e3:g}' for d in have_dt)} ms)")
    for k in ks or ():
        if k not in have_k:
            raise InputError(f"--plot-k {k}: not a k of this sweep "
                             f"({', '.join(map(str, have_k))})")


def choose(rows: list, dts=None, ks=None) -> list:
    """The rows of the chosen dt (s) and k (all when None); InputError for a chosen dt or k
    that no row has."""
    check_choices({r["dt_s"] for r in rows}, {r["k"] for r in rows}, dts, ks)
    return [r for r in rows
            if (not dts or any(math.isclose(r["dt_s"], d, rel_tol=1e-9) for d in dts))
            and (not ks or r["k"] in ks)]


def sweep_figure(rows: list, path: str, records: dict | None = None, plot_dts=None,
                 plot_ks=None, plot_layout: str = "dt") -> dict:
    """Draw the figure; returns ``{"axes", "series"}`` (the matplotlib axes, and for each
    series its marker and colour) for the tests.

    Parameters
    ----------
    rows : list of dict
        Sweep rows.
    path : str
        PNG, SVG or PDF.
    records : dict, optional
        capture -> its record (the reference's own error, to ring the points it dominates).
    plot_dts : sequence of float, optional
        dt drawn, s (default all).
    plot_ks : sequence of int, optional
        k drawn (default all).
    plot_layout : {"dt", "methods"}
    """
    from encspeed_cli.theory.verdict import reference_error

    rows = [r for r in choose(rows, plot_dts, plot_ks) if r["reference_rev_s"]]
    if not rows:
        raise InputError(f"{path}: no row with a reference speed to draw")
    methods = list(dict.fromkeys(r["method"] for r in rows))
    dts = sorted({r["dt_s"] for r in rows})
    ks = sorted({r["k"] for r in rows})
    outer, inner = (dts, methods) if plot_layout == "dt" else (methods, dts)
    style = {s: (MARKERS[i % len(MARKERS)], COLOURS[i % len(COLOURS)],
                 max(3.0, 8.0 - 1.5 * i)) for i, s in enumerate(inner)}  # nested when equal
    plt = _pyplot()
    panels = [(o, k) for o in outer for k in ks]
    cols = len(ks) if len(ks) > 1 else min(3, len(panels))
    nrows = -(-len(panels) // cols)
    size = (10, 6) if len(panels) == 1 else (5.2 * cols, 3.6 * nrows)
    fig, axes = plt.subplots(nrows, cols, figsize=size, squeeze=False, sharey=True)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    speeds = [abs(r["reference_rev_s"]) for r in rows]
    lo, hi = min(speeds) / 1.1, max(speeds) * 1.1
    values, seen = [], set()
    for ax, (o, k) in zip(axes.ravel(), panels):
        for s in inner:
            method, dt = (s, o) if plot_layout == "dt" else (o, s)
            pts = [r for r in rows if r["method"] == method and r["dt_s"] == dt and r["k"] == k]
            values += _series(ax, pts, method, style[s], lo, hi, records or {},
                              reference_error, seen)
        ax.set_title(_title(o, k, rows, plot_layout), fontsize=9)
    floor = _finish_axes(axes, panels, values, lo, hi, rows)
    for ax in axes.ravel()[:len(panels)]:
        for line in ax.get_lines():
            if line.get_gid() == "zero":  # an error of exactly 0, at the axis floor
                line.set_ydata([floor] * len(line.get_xdata()))
    _legend_and_save(fig, _legend(inner, style, plot_layout, seen), path)
    return {"axes": [ax for ax in axes.ravel()[:len(panels)]], "series": style}


def _legend_and_save(fig, handles: list, path: str) -> None:
    """The legend under the panels, the title, and the file."""
    ncol = min(5, len(handles))
    fig.legend(handles=handles, loc="lower center", fontsize=8, ncol=ncol,
               bbox_to_anchor=(0.5, 0.0), frameon=False)
    fig.suptitle("max |relative error| against the reference speed (the paper's Fig. 11)",
                 fontsize=11)
    legend_in = 0.22 * -(-len(handles) // ncol) + 0.15  # its height, inches
    height = fig.get_figheight()
    fig.tight_layout(rect=(0, legend_in / height, 1, 1 - 0.35 / height))  # the title's room
    save(fig, path)


def _title(o, k, rows, layout) -> str:
    if layout == "dt":
        lim = next(r["omega_lim_rev_s"] for r in rows if r["dt_s"] == o and r["k"] == k)
        return f"dt {o * 1e3:g} ms, k {k} (omega_lim {lim:.4g} {_per(rows)}/s)"
    return f"{o}, k {k}"


def _series(ax, pts: list, method: str, style, lo: float, hi: float, records: dict,
            reference_error, seen: set) -> list:
    """One series of a panel: its bounds as lines, its errors as markers over them; the
    values drawn (for the shared axis). ``seen`` gets the kinds of point drawn (``zero``,
    ``ringed``, ``moving``), for the legend."""
    import numpy as np

    from encspeed_cli.theory.bounds import bound_table

    if not pts:
        return []
    marker, colour, size = style
    first = pts[0]
    D = int(round(first["dt_s"] * first["fs_hz"]))
    grid = np.unique(np.concatenate([np.geomspace(lo, hi, 240),
                                     [abs(r["reference_rev_s"]) for r in pts]]))
    curves = bound_table([method], grid, first["omega_lim_rev_s"], D)[method]
    ax.plot(grid, curves["paper"], ":", color=colour, lw=1.4, zorder=2)
    ax.plot(grid, curves["sampled"], "-", color=colour, lw=0.5, alpha=0.7, zorder=2)
    drawn = [v for v in np.concatenate([curves["paper"], curves["sampled"]]) if v > TINY]
    measured = [r for r in pts if r["max_abs_rel_error"] is not None]
    for moving in (False, True):
        group = [r for r in measured if (r["reference_method"] in MOVING and
                                         r["bound_sampled_rel_error"] is None) == moving]
        w = [abs(r["reference_rev_s"]) for r in group if r["max_abs_rel_error"] > TINY]
        e = [r["max_abs_rel_error"] for r in group if r["max_abs_rel_error"] > TINY]
        ax.plot(w, e, marker, ls="none", ms=size, mew=1.1, mec=colour,
                mfc=colour if moving else "white", zorder=4)
        drawn += e
        if moving and group:
            seen.add("moving")
    zeros = [abs(r["reference_rev_s"]) for r in measured if r["max_abs_rel_error"] <= TINY]
    if zeros:
        seen.add("zero")
        ax.plot(zeros, [1.0] * len(zeros), "v", ls="none", ms=6, color=colour, mfc=colour,
                zorder=5, gid="zero", clip_on=False)
    ringed = [r for r in measured if r["max_abs_rel_error"] > TINY and reference_error(
        r, records) >= MOSTLY_REFERENCE * r["max_abs_rel_error"]]
    if ringed:
        seen.add("ringed")
        ax.plot([abs(r["reference_rev_s"]) for r in ringed],
                [r["max_abs_rel_error"] for r in ringed], "o", ls="none", ms=11, mfc="none",
                mec="#7F7F7F", mew=0.9, zorder=3)
    return drawn


def _per(rows: list) -> str:
    """What the rows' rev is: their ``per`` (a sweep with ``--per mm``), else rev."""
    return rows[0].get("per") or "rev" if rows else "rev"


def _finish_axes(axes, panels, values: list, lo: float, hi: float, rows=()) -> float:
    """The shared log error axis (its floor returned) and each panel's speed axis."""
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    positive = [v for v in values if v > 0 and math.isfinite(v)] or [1e-3]
    floor = 10 ** math.floor(math.log10(min(positive)) - 0.3)
    top = 10 ** math.ceil(math.log10(max(positive)) + 0.1)
    for i, ax in enumerate(axes.ravel()[:len(panels)]):
        ax.set_yscale("log")
        ax.set_ylim(floor, top)
        if hi / lo > 5:
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(ScalarFormatter())
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks([t for t in (1, 2, 3, 5, 10, 20, 30, 50, 100, 200) if lo <= t <= hi])
        ax.set_xlim(lo, hi)
        ax.set_xlabel(f"reference speed ({_per(rows)}/s)", fontsize=8)
        if i % axes.shape[1] == 0:
            ax.set_ylabel("max |relative error|", fontsize=8)
        ax.grid(True, which="major", alpha=0.25)
        ax.tick_params(labelsize=7)
    return floor


def _legend(inner, style, layout, seen: set) -> list:
    """A line per series, the two bounds, and the kinds of point drawn (``seen``)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, marker=m, mfc="white", mec=c, ls="-", lw=0.6,
                      label=(s if layout == "dt" else f"dt {s * 1e3:g} ms"))
               for s, (m, c, _) in style.items()]
    grey = "#555555"
    handles += [Line2D([], [], color=grey, ls=":", lw=1.4, label="paper's bound"),
                Line2D([], [], color=grey, ls="-", lw=0.6, label="sampled bound")]
    kinds = {"zero": Line2D([], [], color=grey, marker="v", ls="none",
                            label="error 0 (under 1e-12), at the floor"),
             "ringed": Line2D([], [], color="#7F7F7F", marker="o", ms=11, mfc="none", ls="none",
                              label="mostly the reference's own error"),
             "moving": Line2D([], [], color=grey, marker="o", mfc=grey, ls="none",
                              label="filled: not steady, against its moving reference")}
    return handles + [h for kind, h in kinds.items() if kind in seen]
