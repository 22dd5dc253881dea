"""The paper's synchronized estimator: sync-upper, sync-lower, sync-harmonic.

A clock restarts at every synchronising pulse and at every tick it makes. Window j is
``[s_j, s_j + D]`` (closed at both ends); the next synchronising pulse ``s_{j+1}`` is the
first pulse at or after ``s_j + D``. ``Nep`` counts the pulses in the window and ``Ndt`` the
ticks in ``(s_j, s_{j+1}]``, i.e. ``floor((s_{j+1} - s_j) / D)``. One estimate per cycle,
known at ``s_{j+1}``; the cycle before the first pulse is warm-up.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.estimators.base import Estimates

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


def cycles(edges: np.ndarray, D: int):
    """The synchronised cycles: ``(s, nep, ndt)`` for each complete cycle.

    Returns
    -------
    known : numpy.ndarray of int64
        ``s_{j+1}``, the sample at which cycle j's estimate is known.
    nep, ndt : numpy.ndarray of int64
        Pulses in ``[s_j, s_j + D]`` and ticks in ``(s_j, s_{j+1}]``.
    """
    nxt = np.searchsorted(edges, edges + D, side="left")
    idx = orbit(nxt)
    s = edges[idx]
    nep = np.searchsorted(edges, s + D, side="right") - idx
    return s[1:], nep[:-1], np.diff(s) // D


def estimates(edges: np.ndarray, n: int, D: int, omega_lim: float) -> dict[str, Estimates]:
    """All three synchronized outputs (eq. 1, the lower estimate and their harmonic mean).

    Notes
    -----
    ``omega_m = Nep / Ndt * omega_lim`` (>= true speed); ``omega_m2 = (Nep - 1) / Ndt *
    omega_lim`` if ``Nep >= 2`` else ``omega_lim / (Ndt + 1)`` (<= true speed);
    ``omega_m3 = 2 omega_m omega_m2 / (omega_m + omega_m2)``, whose worst relative error
    ``1 / (2n + 1)`` is the minimax.
    """
    known, nep, ndt = cycles(edges, D)
    upper = nep / ndt * omega_lim
    lower = np.where(nep >= 2, (nep - 1) / ndt, 1.0 / (ndt + 1)) * omega_lim
    harmonic = 2.0 * upper * lower / (upper + lower)
    counts = {"nep": nep, "ndt": ndt}
    return {name: Estimates(name, known, values, counts)
            for name, values in zip(METHODS, (upper, lower, harmonic))}
