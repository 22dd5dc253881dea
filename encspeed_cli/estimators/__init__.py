"""Every speed estimator of SPEC section 2, behind one call: :func:`run`.

Each takes the kept edge samples, the capture length n, ``D = dt / ts`` and ``omega_lim``
(rev/s), and returns :class:`~encspeed_cli.estimators.base.Estimates`.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.estimators import counting, sync
from encspeed_cli.estimators.base import Estimates

#: Method names in the order tables show them.
METHODS = ("fixed-time", "fixed-space", "period", "sync-upper", "sync-lower", "sync-harmonic",
           "s-method", "mt")

_SINGLE = {"fixed-time": counting.fixed_time, "fixed-space": counting.fixed_space,
           "period": counting.period, "s-method": counting.s_method, "mt": counting.mt}


def parse_methods(text: str) -> list[str]:
    """``all`` or a comma list of method names, checked, in the order given."""
    if text.strip() == "all":
        return list(METHODS)
    names = [p.strip() for p in text.split(",") if p.strip()]
    unknown = [p for p in names if p not in METHODS]
    if unknown or not names:
        raise InputError(f"unknown method {', '.join(unknown) or repr(text)}: use all or any of "
                         f"{', '.join(METHODS)}")
    return list(dict.fromkeys(names))


def run(methods, edges: np.ndarray, n: int, D: int, omega_lim: float) -> dict[str, Estimates]:
    """Run the named estimators on one set of kept edges.

    Parameters
    ----------
    methods : iterable of str
    edges : numpy.ndarray of int64
        Kept edge samples, increasing.
    n : int
        Capture length, samples.
    D : int
        dt in samples.
    omega_lim : float
        Limit speed ``k / (pul * dt)``, rev/s.

    Returns
    -------
    dict of str -> Estimates
        In the order of ``methods``.
    """
    edges = np.asarray(edges, dtype=np.int64)
    out: dict[str, Estimates] = {}
    synced = None
    for name in methods:
        if name in sync.METHODS:
            if synced is None:
                synced = sync.estimates(edges, n, D, omega_lim)
            out[name] = synced[name]
        else:
            out[name] = _SINGLE[name](edges, n, D, omega_lim)
    return out


__all__ = ["METHODS", "Estimates", "parse_methods", "run"]
