"""The paper's synchronized estimator: sync-upper, sync-lower, sync-harmonic.

A clock restarts at every synchronising pulse and at every tick it makes. Window j is
``[s_j, s_j + D]`` (closed at both ends); the next synchronising pulse ``s_{j+1}`` is the
first pulse at or after ``s_j + D``. ``Nep`` counts the pulses in the window and ``Ndt`` the
ticks in ``(s_j, s_{j+1}]``, i.e. ``floor((s_{j+1} - s_j) / D)``. One estimate per cycle,
known at ``s_{j+1}``; the cycle before the first pulse is warm-up.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import EMPTY, Estimates

METHODS = ("sync-upper", "sync-lower", "sync-harmonic")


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

    methods = METHODS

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
                for m, v in zip(METHODS, values(nep, ndt, self.omega_lim))}


def cycles(edges: np.ndarray, D: int):
    """The complete cycles of a whole capture: ``(known, nep, ndt)`` arrays."""
    est = Sync(D, 1.0).feed(np.asarray(edges), 0)["sync-upper"]
    est = Estimates.join("sync-upper", est)
    return est.time, est.counts.get("nep", EMPTY), est.counts.get("ndt", EMPTY)


def estimates(edges: np.ndarray, n: int, D: int, omega_lim: float) -> dict[str, Estimates]:
    """All three synchronized outputs over a whole capture."""
    out = Sync(D, omega_lim).feed(np.asarray(edges), n)
    return {m: Estimates.join(m, parts) for m, parts in out.items()}
