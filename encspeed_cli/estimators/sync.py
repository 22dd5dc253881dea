"""The paper's synchronized estimator: sync-upper, sync-lower, sync-harmonic.

A clock restarts at every synchronising pulse and at every tick it makes. Window j is
``[s_j, s_j + D]`` (closed at both ends); the next synchronising pulse ``s_{j+1}`` is the
first pulse at or after ``s_j + D``. ``Nep`` counts the pulses in the window and ``Ndt`` the
ticks in ``(s_j, s_{j+1}]``, i.e. ``floor((s_{j+1} - s_j) / D)``. One estimate per cycle,
known at ``s_{j+1}``; the cycle before the first pulse is warm-up (docs/method.md §2.4).
Its bounds (docs/method.md §3) stand at the end of this module.
"""

from __future__ import annotations

import math

import numpy as np

from encspeed_cli.estimators.base import EMPTY, Estimates

#: The three outputs of the one state machine.
OUTPUTS = ("sync-upper", "sync-lower", "sync-harmonic")


def orbit(successor: np.ndarray) -> np.ndarray:
    """Indices 0, s(0), s(s(0)), ... while below ``len(successor)``, by pointer doubling.

    Parameters
    ----------
    successor : numpy.ndarray of int64
        ``successor[i] > i``; values equal to the length mean "no successor".

    Returns
    -------
    numpy.ndarray of int64
        The chain from index 0. Each of the log2(len) steps is one vectorised gather, so no
        Python loop runs per cycle.
    """
    m = successor.size
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    jump = np.append(successor, m).astype(np.int64)
    nodes = np.zeros(1, dtype=np.int64)
    while nodes[-1] < m:
        nodes = np.concatenate([nodes, jump[nodes]])
        jump = jump[jump]
    return nodes[: np.searchsorted(nodes, m)]


def values(nep: np.ndarray, ndt: np.ndarray, omega_lim: float):
    """(upper, lower, harmonic) in rev/s from the counts of each cycle.

    Notes
    -----
    ``omega_m = Nep / Ndt * omega_lim`` (>= true speed); ``omega_m2 = (Nep - 1) / Ndt *
    omega_lim`` if ``Nep >= 2`` else ``omega_lim / (Ndt + 1)`` (<= true speed);
    ``omega_m3 = 2 omega_m omega_m2 / (omega_m + omega_m2)``, whose worst relative error
    ``1 / (2n + 1)`` is the minimax.
    """
    upper = nep / ndt * omega_lim
    lower = np.where(nep >= 2, (nep - 1) / ndt, 1.0 / (ndt + 1)) * omega_lim
    return upper, lower, 2.0 * upper * lower / (upper + lower)


class Sync:
    """The synchronized state machine over edge chunks.

    It keeps the edges from the open cycle's synchronising pulse on; a cycle is final when
    the first edge at or after its window's end has been fed.
    """


    def __init__(self, D: int, omega_lim: float):
        self.D, self.omega_lim = D, omega_lim
        self.carry = EMPTY

    def feed(self, edges: np.ndarray, upto: int, fine=None) -> dict:
        e = np.concatenate([self.carry, edges]) if self.carry.size else edges
        D = self.D
        idx = orbit(np.searchsorted(e, e + D, side="left"))
        s = e[idx]
        nep = np.searchsorted(e, s[:-1] + D, side="right") - idx[:-1]
        ndt = np.diff(s) // D
        self.carry = e[idx[-1]:] if idx.size else EMPTY
        counts = {"nep": nep, "ndt": ndt}
        return {m: [Estimates(m, s[1:], v, counts, s[:-1])]
                for m, v in zip(OUTPUTS, values(nep, ndt, self.omega_lim))}


def sync_upper_paper(high: bool, n: int) -> float:
    """``1/n`` (``n`` or ``N``, the segment)."""
    return 1.0 / n


def sync_lower_paper(high: bool, n: int) -> float:
    """``1/(n+1)``."""
    return 1.0 / (n + 1)


def sync_harmonic_paper(high: bool, n: int) -> float:
    """``1/(2n+1)``: the minimax."""
    return 1.0 / (2 * n + 1)


def _cycle_counts(delta: float, P: float, D: int) -> tuple[int, int]:
    """(Nep, Ndt) of a synchronised cycle whose first pulse is seen ``delta`` samples late."""
    nep = math.floor((D + delta) / P) + 1
    i_next = math.floor((delta + D - 1) / P) + 1
    return nep, math.ceil(i_next * P - delta) // D


def cycle_counts(P: float, D: int) -> set[tuple[int, int]]:
    """Every (Nep, Ndt) a cycle can give, over every phase of the pulses against the samples
    (the counts are piecewise constant in the phase; one point inside each piece)."""
    cands = {0.0}
    for offset in (0, 1):  # where Nep's and the next sync pulse's floors step
        for q in range(math.floor((D - offset) / P), math.ceil((D + 1 - offset) / P) + 1):
            cands.add(q * P - D + offset)
    for i in range(max(1, math.floor((D - 1) / P)), math.ceil(D / P) + 2):
        cands.add((i * P) % 1.0)  # where the next sync pulse's sample steps
    points = sorted(c for c in cands if 0.0 <= c < 1.0) + [1.0]
    return {_cycle_counts(0.5 * (a + b), P, D) for a, b in zip(points[:-1], points[1:]) if b > a}


def _errors(which: int):
    def errors(r: float, P: float, D: int) -> list[float]:
        return [abs(float(values(nep, ndt, 1.0)[which]) / r - 1) for nep, ndt in
                cycle_counts(P, D)]

    errors.__name__ = f"{OUTPUTS[which].replace('-', '_')}_errors"
    errors.__doc__ = f"{OUTPUTS[which]} over every (Nep, Ndt) of :func:`cycle_counts`."
    return errors


sync_upper_errors, sync_lower_errors, sync_harmonic_errors = (_errors(i) for i in range(3))
