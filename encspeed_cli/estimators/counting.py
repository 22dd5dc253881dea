"""Estimators that count on the free-running dt clock: fixed-time, fixed-space, s-method.

All take the kept edge samples ``edges`` (int64, increasing), the capture length ``n``
(samples), ``D = dt / ts`` (samples) and ``omega_lim = k / (pul * dt)`` (rev/s). Ticks are
at samples D, 2D, 3D, ...; an estimate known at sample n or later does not exist.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import Estimates


def fixed_time(edges: np.ndarray, n: int, D: int, omega_lim: float) -> Estimates:
    """M method: ``Nep_j * omega_lim`` over windows ``[jD, (j+1)D)``, known at ``(j+1)D``.

    Notes
    -----
    The first window starts at the capture start, so it is warm-up and left out. A window
    without a pulse is an estimate of 0. Paper bound: ``1/n`` above omega_lim.
    """
    windows = (n - 1) // D  # windows j whose end (j+1)D is < n
    counts = np.bincount(edges // D, minlength=windows)[:windows]
    j = np.arange(1, windows, dtype=np.int64)
    return Estimates("fixed-time", (j + 1) * D, counts[1:].astype(np.float64) * omega_lim,
                     {"nep": counts[1:]})


def fixed_space(edges: np.ndarray, n: int, D: int, omega_lim: float) -> Estimates:
    """T method on the dt clock: ``omega_lim / Ndt`` between consecutive edges.

    Notes
    -----
    ``Ndt`` is the number of ticks in ``(e_{m-1}, e_m]``; where it is 0 (more than one pulse
    per dt) there is no estimate. Known at ``e_m``. Paper bound: ``1/N`` below omega_lim.
    """
    ticks = edges // D
    ndt = np.diff(ticks)
    ok = ndt > 0
    return Estimates("fixed-space", edges[1:][ok], omega_lim / ndt[ok], {"ndt": ndt[ok]})


def _change_ticks(edges: np.ndarray, n: int, D: int):
    """Ticks (indices i, tick at iD < n) at which the count P(i) of edges before iD changes.

    Returns
    -------
    ticks : numpy.ndarray of int64
    P : numpy.ndarray of int64
        P at each of those ticks.
    """
    first_tick = edges // D + 1  # the first tick after each edge sees it
    ticks, first = np.unique(first_tick, return_index=True)
    P = np.append(first[1:], first_tick.size)[: ticks.size]
    valid = ticks * D < n
    return ticks[valid], P[valid]


def s_method(edges: np.ndarray, n: int, D: int, omega_lim: float) -> Estimates:
    """Tsuji's S method (the paper's eq. 18): update only when the pulse count changes.

    Notes
    -----
    At a tick i at which ``P`` changes, with ``Ndt`` ticks since the previous change:
    ``(P(i) - P(i - Ndt)) / Ndt * omega_lim``, known at ``iD``. The first change only starts it.
    """
    ticks, P = _change_ticks(edges, n, D)
    ndt = np.diff(ticks)
    dp = np.diff(P)
    return Estimates("s-method", ticks[1:] * D, dp / ndt * omega_lim, {"nep": dp, "ndt": ndt})


def mt(edges: np.ndarray, n: int, D: int, omega_lim: float) -> Estimates:
    """M/T method (Ohmae 1982): pulses counted over a dt, timed on the sample clock.

    Notes
    -----
    At each tick that sees a newer edge ``E_i`` than last time's ``E_prev``:
    ``(E_i - E_prev) * angle / ((e[E_i] - e[E_prev]) * ts)``, which is
    ``(E_i - E_prev) * omega_lim * D / (e[E_i] - e[E_prev])``. Known at the tick; the first
    tick that sees an edge only sets ``E_prev``.
    """
    ticks, P = _change_ticks(edges, n, D)
    last = P - 1
    span = np.diff(edges[last])
    return Estimates("mt", ticks[1:] * D, np.diff(last) * omega_lim * D / span)


def period(edges: np.ndarray, n: int, D: int, omega_lim: float) -> Estimates:
    """T method on the sample clock: ``angle / ((e_m - e_{m-1}) * ts)``, known at ``e_m``."""
    return Estimates("period", edges[1:], omega_lim * D / np.diff(edges))
