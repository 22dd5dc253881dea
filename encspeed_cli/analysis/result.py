"""What ``encspeed estimate`` reports about one capture: :class:`EstimateResult`, its table,
series and ``encspeed.estimate/1`` document (docs/schemas.md)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from encspeed_cli.analysis.settings import Settings
from encspeed_cli.capture.columns import Window
from encspeed_cli.capture.records import Capture
from encspeed_cli.reference.choice import Reference
from encspeed_cli.signal.pulses import Pulses

SCHEMA = "encspeed.estimate/1"


def window_block(capture: Capture) -> dict | None:
    """``{"start_s", "stop_s"}`` of a windowed capture (times in the file, s), else None."""
    if not capture.start_s and not isinstance(capture.channels[0].raw, Window):
        return None
    return {"start_s": capture.start_s, "stop_s": capture.start_s + capture.n / capture.fs}


def conditioning_block(pulses: Pulses, settings: Settings) -> dict:
    """The ``conditioning`` block of the JSON reports: levels, threshold and hysteresis (V),
    the edge mode, the glitch length (s) and the glitches merged."""
    p = pulses
    return {"low_v": p.low, "high_v": p.high, "threshold_v": p.threshold,
            "hysteresis_v": p.hysteresis, "edge": p.edge,
            "min_pulse_s": settings.min_pulse or None, "glitches_rejected": p.glitches}


@dataclass
class EstimateResult:
    """Everything ``encspeed estimate`` reports about one capture."""

    capture: Capture
    settings: Settings
    pulses: Pulses
    reference: Reference
    D: int
    omega_lim: float
    edges_used: int
    estimates: dict
    rows: list
    decayed: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    steady: dict = field(default_factory=dict)
    segments: list | None = None

    def table(self) -> dict:
        """The per-method table as columns: ``method`` (str array) and each statistic as a
        float array (NaN where a figure does not exist), rev/s and fractions."""
        columns = {"method": np.array([r["method"] for r in self.rows])}
        for key in self.rows[0] if self.rows else ():
            if key != "method":
                columns[key] = np.array([np.nan if r[key] is None else r[key]
                                         for r in self.rows], dtype=np.float64)
        return columns

    def times_s(self, method: str) -> np.ndarray:
        """When each estimate of ``method`` became known, s (times of the file)."""
        return self.capture.start_s + self.estimates[method].time / self.capture.fs

    def series(self) -> dict:
        """Every method's estimates and, against a moving reference, the reference at every
        dt tick inside the times it covers (method ``reference``): for ``--series``."""
        out = dict(self.estimates)
        if self.reference.moving:
            from encspeed_cli.estimators.base import Estimates

            ref = self.reference.series
            fs = self.capture.fs
            ticks = np.arange(self.D, self.capture.n, self.D, dtype=np.int64)
            ticks = ticks[(ticks / fs >= ref.t[0]) & (ticks / fs <= ref.t[-1])]
            out["reference"] = Estimates("reference", ticks, ref.at(ticks / fs))
        return out

    def as_json(self) -> dict:
        """The ``encspeed.estimate/1`` object (docs/schemas.md)."""
        c, s, p = self.capture, self.settings, self.pulses
        return {
            "schema": SCHEMA,
            "capture": c.path, "channel": p.channel,
            "fs_hz": c.fs, "fs_source": c.fs_source, "duration_s": c.n / c.fs,
            "window": window_block(c),
            "edges": p.count, "edges_used": self.edges_used,
            "pul": s.pul, **({"per": s.per} if s.per != "rev" else {}),  # what rev is
            "k": s.k, "dt_s": s.dt, "omega_lim_rev_s": self.omega_lim,
            "conditioning": {**conditioning_block(p, s), "subsample": s.subsample},
            "reference": self.reference.as_dict(),
            "steady": self.steady,
            "quality": p.quality or None,
            "quadrature": p.quadrature,
            **{k: v for k, v in (("step_dir", p.step_dir), ("gray", p.gray)) if v is not None},
            "zero_speed": {"mode": s.zero_speed, "min_speed_rev_s": s.min_speed,
                           "decay_estimates": self.decayed},
            "estimates": self.rows,
            "warnings": self.warnings,
            **(self.reference.motion.as_json() if self.reference.motion is not None
               else {"moves": None, "stops": None}),
            "segments": None if self.segments is None else [
                {"start_s": seg.capture.start_s,
                 "end_s": seg.capture.start_s + seg.capture.n / seg.capture.fs,
                 "reference_rev_s": seg.reference.speed_rev_s,
                 "reference_method": seg.reference.method, "edges": seg.pulses.count,
                 "edges_used": seg.edges_used, "estimates": seg.rows}
                for seg in self.segments],
        }
