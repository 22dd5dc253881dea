"""One-shot forms of the library's streaming parts, for the tests: each runs a whole capture
(or edge list) through the chunked state machine in one call."""

from __future__ import annotations

import numpy as np

from encspeed_cli.signal.comparator import Comparator
from encspeed_cli.estimators import counting, sync
from encspeed_cli.estimators.base import EMPTY, Estimates
from encspeed_cli.signal.levels import measure_levels
from encspeed_cli.signal.pulses import Decimator, scan


def state_levels(raw) -> tuple[float, float]:
    """Low and high state levels of a whole trace, in its own units."""
    levels = measure_levels(raw)
    return levels.low, levels.high


def merge_glitches(index, rising, min_samples: int):
    """Merge runs shorter than ``min_samples`` of a whole switch list: index, rising, glitches."""
    c = Comparator(0.0, 0.0, True, min_samples)
    index, rising, _ = c._merge(index, rising, 0, final=True)
    return index, rising, c.glitches


def decimate(edges: np.ndarray, k: int) -> np.ndarray:
    """Keep edges 0, k, 2k, ... of a whole capture."""
    return Decimator(k)(edges)[0]


def detect_fine(channel, threshold=None, hysteresis=None, edge="rising", min_pulse_samples=0,
                chunk=None):
    """Every edge and its interpolated crossing time: ``(Pulses, fine)`` (float64 samples)."""
    fine = []
    pulses = scan(channel, threshold, hysteresis, edge, min_pulse_samples,
                  feed=lambda e, upto, f: fine.append(f), keep=True, chunk=chunk,
                  subsample=True)
    return pulses, np.concatenate(fine) if fine else np.zeros(0)


def sync_cycles(edges: np.ndarray, D: int):
    """The complete synchronized cycles of a whole capture: ``(known, nep, ndt)``."""
    est = Estimates.join("sync-upper", sync.Sync(D, 1.0).feed(np.asarray(edges), 0)["sync-upper"])
    return est.time, est.counts.get("nep", EMPTY), est.counts.get("ndt", EMPTY)


def sync_estimates(edges: np.ndarray, n: int, D: int, omega_lim: float) -> dict:
    """All three synchronized outputs over a whole capture."""
    out = sync.Sync(D, omega_lim).feed(np.asarray(edges), n)
    return {m: Estimates.join(m, parts) for m, parts in out.items()}


def _once(cls, method):
    def run(edges, n, D, omega_lim, fine=None):
        return Estimates.join(method, cls(D, omega_lim).feed(np.asarray(edges, np.int64), n,
                                                             fine)[method])

    return run


fixed_time = _once(counting.FixedTime, "fixed-time")
fixed_space = _once(counting.Intervals, "fixed-space")
period = _once(counting.Intervals, "period")
s_method = _once(counting.ChangeTicks, "s-method")
mt = _once(counting.ChangeTicks, "mt")
