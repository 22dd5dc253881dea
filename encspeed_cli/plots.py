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
    """Estimates against time, one line per method, with the reference speed as a line."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 5))
    fs = result.capture.fs
    for name, est in result.estimates.items():
        if len(est):
            ax.step(est.time / fs, to_unit(est.speed, units), where="post", lw=1.0, label=name)
    ref = result.reference
    ax.axhline(to_unit(ref.speed_rev_s, units), color="black", ls="--", lw=1.2,
               label=f"reference ({ref.method}) {to_unit(ref.speed_rev_s, units):.5g} {units}")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"speed ({units})")
    s = result.settings
    ax.set_title(f"{os.path.basename(result.capture.path)}: pul {s.pul}, k {s.k}, "
                 f"dt {s.dt * 1e3:g} ms, omega_lim {to_unit(result.omega_lim, units):.4g} {units}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    save(fig, path)
