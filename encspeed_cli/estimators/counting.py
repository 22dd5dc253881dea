"""Estimators that count on the free-running dt clock, and the period (T) method.

Each is a streaming state machine (see :mod:`encspeed_cli.estimators.base`) built with
``D = dt / ts`` (samples) and ``omega_lim = k / (pul * dt)`` (rev/s). Ticks are at samples
D, 2D, 3D, ...; an estimate known at sample n or later does not exist.

Beside each family stand its methods' bounds (docs/method.md §3), in the two forms the
method table (:data:`encspeed_cli.estimators.TABLE`) names: the paper's, as a function of
the segment (``high``: above omega_lim, ``n`` the segment number), and the sampled one, as the
list of relative errors the method can make at ``r = w / omega_lim`` limit speeds, ``P``
samples per pulse and ``D`` samples per dt, over every phase of the pulses against the samples.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import (EMPTY, Estimates, floor_, sampled_lengths, window_counts)


class FixedTime:
    """M method (docs/method.md §2.1): ``Nep_j * omega_lim`` over windows ``[jD, (j+1)D)``, known
    at ``(j+1)D``.

    Notes
    -----
    The first window starts at the capture start, so it is warm-up and left out. A window
    without a pulse is an estimate of 0. Paper bound: ``1/n`` above omega_lim.

    With signed edges (``signs``: quadrature, step/direction) it is an up/down counter, as a
    hardware M method is: each window counts its net signed edges, whatever reversals it
    holds (``nep`` stays the edges counted, ``net`` is the signed sum).
    """

    #: It counts signed edges itself (the Bank gives it their signs).
    SIGNED = True

    def __init__(self, D: int, omega_lim: float):
        self.D, self.omega_lim = D, omega_lim
        self.pending = EMPTY
        self.pending_signs = None
        self.next_window = 0

    def feed(self, edges: np.ndarray, upto: int, fine=None, signs=None) -> dict:
        D = self.D
        pending = np.concatenate([self.pending, edges]) if self.pending.size else edges
        if signs is not None:
            signs = np.concatenate([self.pending_signs, signs]) \
                if self.pending_signs is not None else signs
        done = (upto - 1) // D  # windows j < done end at (j+1)D <= upto - 1: known
        out = []
        if done > self.next_window:
            first = self.next_window
            counts = np.bincount(pending // D - first, minlength=done - first)[: done - first]
            j = np.arange(first, done, dtype=np.int64)
            keep = j >= 1
            extra = {}
            if signs is None:
                value = counts[keep].astype(np.float64)
            else:
                net = np.bincount(pending // D - first, weights=signs,
                                  minlength=done - first)[: done - first]
                value = net[keep]
                extra = {"net": net[keep].astype(np.int64)}
            out.append(Estimates("fixed-time", (j[keep] + 1) * D, value * self.omega_lim,
                                 {"nep": counts[keep], **extra}, j[keep] * D - 1))
            later = pending >= done * D
            pending = pending[later]
            if signs is not None:
                signs = signs[later]
            self.next_window = done
        self.pending = pending
        self.pending_signs = signs
        return {"fixed-time": out}


class Intervals:
    """Fixed-space and period (docs/method.md §2.2, §2.3): one estimate per pair of consecutive
    edges, known at the later.

    Notes
    -----
    fixed-space (T method on the dt clock): ``omega_lim / Ndt`` with ``Ndt`` the ticks in
    ``(e_{m-1}, e_m]``; none where ``Ndt = 0``. Paper bound ``1/N`` below omega_lim.
    period (T method on the sample clock): ``angle / ((e_m - e_{m-1}) ts)``, which is
    ``omega_lim * D / (e_m - e_{m-1})``; with sub-sample edge times (``fine``) the interval is
    measured between those.
    """


    def __init__(self, D: int, omega_lim: float):
        self.D, self.omega_lim = D, omega_lim
        self.last = None
        self.last_fine = None

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> dict:
        if edges.size == 0:
            return {"fixed-space": [], "period": []}
        e = edges if self.last is None else np.concatenate([[self.last], edges])
        self.last = int(e[-1])
        t = e
        if fine is not None:
            t = fine if self.last_fine is None else np.concatenate([[self.last_fine], fine])
            self.last_fine = float(t[-1])
        ndt = np.diff(e // self.D)
        ok = ndt > 0
        return {"fixed-space": [Estimates("fixed-space", e[1:][ok], self.omega_lim / ndt[ok],
                                          {"ndt": ndt[ok]}, e[:-1][ok])],
                "period": [Estimates("period", e[1:], self.omega_lim * self.D / np.diff(t),
                                     start=e[:-1])]}


class ChangeTicks:
    """S method (Tsuji et al. 2009, the paper's eq. 18) and M/T method (Ohmae 1982), docs/method.md
    §2.5, §2.6.

    Notes
    -----
    ``P(i)`` counts the edges before the tick ``iD``. At a tick where ``P`` changes, with
    ``Ndt`` ticks since the previous change: s-method ``(P(i) - P(i - Ndt)) / Ndt * omega_lim``;
    mt ``(E_i - E_prev) * omega_lim * D / (e[E_i] - e[E_prev])`` with ``E_i`` the last edge
    before the tick. Both known at ``iD``; the first change only starts them. With sub-sample
    edge times (``fine``) mt's span is measured between those.
    """


    def __init__(self, D: int, omega_lim: float):
        self.D, self.omega_lim = D, omega_lim
        self.pending = EMPTY
        self.pending_fine = np.zeros(0)
        self.seen = 0  # edges counted by ticks already processed
        self.prev = None  # (tick, P, time of the last edge) at the last change

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> dict:
        D = self.D
        pending = np.concatenate([self.pending, edges]) if self.pending.size else edges
        times = pending
        if fine is not None:
            times = np.concatenate([self.pending_fine, fine])
        last_tick = (upto - 1) // D  # ticks i with iD <= upto - 1 are known
        first_tick = pending // D + 1  # the first tick after each edge sees it
        used = int(np.searchsorted(first_tick, last_tick, side="right"))
        ticks, first = np.unique(first_tick[:used], return_index=True)
        P = self.seen + np.append(first[1:], used)[: ticks.size]
        last_edge = times[P - self.seen - 1] if ticks.size else times[:0]
        self.seen += used
        self.pending = pending[used:]
        if fine is not None:
            self.pending_fine = times[used:]
        if self.prev is not None and ticks.size:
            ticks = np.concatenate([[self.prev[0]], ticks])
            P = np.concatenate([[self.prev[1]], P])
            last_edge = np.concatenate([[self.prev[2]], last_edge])
        if ticks.size:
            self.prev = (int(ticks[-1]), int(P[-1]), last_edge[-1])
        ndt, dp = np.diff(ticks), np.diff(P)
        known = ticks[1:] * D
        mt_start = np.floor(last_edge[:-1]).astype(np.int64)
        return {"s-method": [Estimates("s-method", known, dp / ndt * self.omega_lim,
                                       {"nep": dp, "ndt": ndt}, ticks[:-1] * D - 1)],
                "mt": [Estimates("mt", known, dp * self.omega_lim * D / np.diff(last_edge),
                                 start=mt_start)]}


def fixed_time_paper(high: bool, n: int) -> float | None:
    """``1/n`` above omega_lim; none below."""
    return 1.0 / n if high else None


def fixed_space_paper(high: bool, n: int) -> float | None:
    """``1/N`` below omega_lim; none above (no estimate there)."""
    return None if high else 1.0 / n


def no_paper_bound(high: bool, n: int) -> None:
    """The paper gives no bound for this method."""
    return None


def fixed_time_errors(r: float, P: float, D: int) -> list[float]:
    """A window holds floor(r) or ceil(r) pulses."""
    return [abs(c / r - 1) for c in window_counts(r)]


def fixed_space_errors(r: float, P: float, D: int) -> list[float]:
    """An interval of floor(P) or ceil(P) samples holds its ticks, one more or not."""
    errors = []
    for L in sampled_lengths(P):
        ticks = {L // D} if L % D == 0 else {L // D, L // D + 1}
        errors += [abs(P / (D * t) - 1) for t in ticks if t > 0]
    return errors


def period_errors(r: float, P: float, D: int) -> list[float]:
    """An interval is seen floor(P) or ceil(P) samples long."""
    return [abs(P / L - 1) for L in sampled_lengths(P)]


def s_method_errors(r: float, P: float, D: int) -> list[float]:
    """As fixed-time above omega_lim, as fixed-space below."""
    return fixed_time_errors(r, P, D) if floor_(r) >= 1 else fixed_space_errors(r, P, D)


def mt_errors(r: float, P: float, D: int) -> list[float]:
    """c whole pulse periods (c pulses a window can hold) seen as floor or ceil samples."""
    counts = window_counts(r) - {0} if floor_(r) >= 1 else {1}
    return [abs(c * P / L - 1) for c in counts for L in sampled_lengths(c * P) if L > 0]
