"""The reference of a capture (docs/method.md §4): which one, and why.

:class:`ReferencePlan` decides, from the settings and, after the scan, from the capture:
a given speed, mt over the whole capture, the paper's sync-harmonic run at a long dt, a file
or the track of :mod:`~encspeed_cli.reference.moving`. :class:`Steadiness` says whether the speed
was steady.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.reference.moving import MovingErrors, SpeedSeries, read_series
from encspeed_cli.reference.track import track
from encspeed_cli.reference.truth import TRUTH_REFERENCES, read_truth

__all__ = ["MovingErrors", "Reference", "ReferencePlan", "SpeedSeries", "Steadiness",
           "mt_whole", "read_series", "track"]


#: A capture is steady when its window means differ by at most this fraction of their mean.
STEADY_SPREAD = 0.02
#: A shorter window is used only when it holds this many edges on average: fewer, and its
#: counting step alone (one edge in a handful) reads as a change of speed.
SHORT_EDGES = 10
#: The reference window when no reference_dt is given, s (the paper's 2 s).
DEFAULT_REFERENCE_DT = 2.0


@dataclass(frozen=True)
class Reference:
    """The "true" speed of a capture (docs/method.md §4).

    Attributes
    ----------
    method : str
        ``sync-harmonic``, ``mt-whole``, ``given``, ``file`` or ``track``.
    dt_s : float or None
        The reference run's dt, s (sync-harmonic).
    speed_rev_s : float
        Its value, or for a moving reference its mean over the capture, rev/s.
    chosen_because : str
        Why this reference.
    file : str or None
        The file a ``file`` reference came from.
    series : SpeedSeries or None
        The reference against time, for ``file`` and ``track``.
    own_track : SpeedSeries or None
        The capture's own track (signed for a quadrature pair), made when the reference is the
        track or plateaus are asked for (settings ``segments``).
    error_rel : float
        The reference's own largest relative error, as far as it is known: the sync-harmonic
        run's bound (the larger of its paper and sampled bounds at its dt and speed), one
        sample over mt's span, a given speed's stated error, 0 for the simulator's truth
        (docs/method.md §4.7).
    motion : Motion or None
        The moves and stops (:mod:`~encspeed_cli.reference.moves`), made with ``own_track``.
    """

    method: str
    dt_s: float | None
    speed_rev_s: float
    chosen_because: str = ""
    file: str | None = None
    series: SpeedSeries | None = None
    own_track: SpeedSeries | None = None
    error_rel: float = 0.0
    motion: object = None

    @property
    def moving(self) -> bool:
        return self.series is not None

    def as_dict(self) -> dict:
        out = {"method": self.method, "dt_s": self.dt_s, "speed_rev_s": self.speed_rev_s,
               "chosen_because": self.chosen_because, "error_rel": self.error_rel}
        if self.file:
            out["file"] = self.file
        if self.series is not None:
            out["uncertainty_rel"] = self.series.uncertainty_rel
        return out


def mt_whole(count: int, first: int, last: int, fs: float, angle: float) -> float:
    """Mean speed from the first to the last edge, rev/s (``angle`` rev between edges)."""
    if count < 2:
        raise InputError("fewer than two edges: no mean speed")
    return (count - 1) * angle * fs / float(last - first)


class Steadiness:
    """Edge counts in consecutive windows (a scan sink): the reference window ``W`` (or half
    the capture when it holds fewer than two of them), and windows of ``W / 4`` and ``W / 10``,
    which see a speed that swings and averages out within ``W`` (a sine, a triangle, a stop
    between two runs)."""

    def __init__(self, window: int, n: int):
        self.W = window if n >= 2 * window else max(1, n // 2)
        self.sizes = [self.W] + [s for s in (self.W // 4, self.W // 10) if s >= 1]
        self.counts = [np.zeros(max(n // s, 1), np.int64) for s in self.sizes]

    def __call__(self, edges: np.ndarray, upto: int, fine=None) -> None:
        for size, counts in zip(self.sizes, self.counts):
            j = edges // size
            j = j[j < counts.size]
            if j.size:
                counts += np.bincount(j, minlength=counts.size)

    def report(self, fs: float, angle: float, reversals: int = 0) -> dict:
        """``steady``, ``spread_rel`` ((max - min) / mean of the reference windows' mean
        speeds), and for the shorter windows ``short_window_s`` and ``short_spread_rel``, their
        worst; a shorter window's spread may exceed 2 % by its counting step, 2 / edges."""
        counts = [self.counts[0]] + [c for c in self.counts[1:] if c.mean() >= SHORT_EDGES]
        spreads = [_spread(c) for c in counts]
        allowed = [STEADY_SPREAD] + [STEADY_SPREAD + (2.0 / c.min() if c.min() else 0.0)
                                     for c in counts[1:]]
        sizes = [self.sizes[0]] + [s for s, c in zip(self.sizes[1:], self.counts[1:])
                                   if c.mean() >= SHORT_EDGES]
        worst = max(range(1, len(spreads)), key=lambda i: spreads[i] - allowed[i], default=0)
        steady = all(sp <= ok for sp, ok in zip(spreads, allowed)) and not reversals
        return {"steady": bool(steady), "spread_rel": spreads[0], "window_s": self.W / fs,
                "windows": int(self.counts[0].size),
                "short_window_s": sizes[worst] / fs, "short_spread_rel": spreads[worst],
                "reversals": int(reversals)}


def unsteady_reason(steady: dict) -> str:
    """Why a capture is not steady: which windows differ and by how much, or its reversals."""
    if steady.get("reversals"):
        return f"it reverses {steady['reversals']} times"
    if steady["spread_rel"] > STEADY_SPREAD:
        return (f"its {steady['window_s']:g} s windows differ by "
                f"{steady['spread_rel'] * 100:.3g} %")
    return (f"its {steady['short_window_s']:g} s windows differ by "
            f"{steady['short_spread_rel'] * 100:.3g} %")


def _mean_with_rest(series: SpeedSeries, pulses) -> float:
    """A track's mean speed over the capture, rev/s: over its edges, and the time the shaft
    stood at rest before the first and after the last (the stops block), at 0."""
    stops = ((pulses.quality or pulses.signed_block or {}).get("stops") or {})
    rest = (stops.get("before_first_s") or 0.0) + (stops.get("after_last_s") or 0.0)
    moving = float(series.t[-1] - series.t[0])
    return series.mean() * moving / (moving + rest) if rest else series.mean()


def _spread(counts: np.ndarray) -> float:
    return float((counts.max() - counts.min()) / counts.mean()) if counts.size >= 2 and \
        counts.mean() > 0 else 0.0


def _kind(given, reference_dt) -> str:
    """``auto`` (nothing given), ``window`` (only reference_dt), ``given`` (a speed), ``mt``,
    ``track`` or ``file``."""
    if given is None:
        return "auto" if reference_dt is None else "window"
    if isinstance(given, (int, float)):
        return "given"
    if given in TRUTH_REFERENCES:
        return "truth"
    return given if given in ("mt", "track") else "file"


class ReferencePlan:
    """How the reference of one scan is found: what it needs during the scan (it reads the edges,
    kept edges, errors against a known series) and, after it, :meth:`decide`.

    The rule (docs/method.md §4): an explicit ``reference`` (a speed, ``mt``, ``track``, a
    file, or ``truth``: the truth file of ``capture``) or an explicit ``reference_dt`` is
    obeyed; with neither, a steady capture gets the paper's sync-harmonic run at 2 s and one
    whose speed changes gets the track.
    """

    def __init__(self, settings, fs: float, angle: float, n: int, direction=None,
                 origin_s: float = 0.0, capture: str | None = None):
        from encspeed_cli.estimators.bank import Bank
        from encspeed_cli.base.units import samples_per

        self.settings, self.fs, self.angle, self.n = settings, fs, angle, n
        self.direction = direction  # a quadrature pair's: the track is signed
        given = settings.reference
        self.kind = _kind(given, settings.reference_dt)
        self.truth = None
        if self.kind == "truth":
            self.kind, self.truth = self._truth(given, capture)
        self.series = None  # on the capture's clock (a window starts at 0)
        if self.kind == "file":
            self.series = read_series(given, settings.reference_units,
                                      settings.per).shifted(-origin_s)
        elif self.truth is not None and not self.truth.constant:
            self.series = self.truth.series().shifted(-origin_s)
        dt_ref = settings.reference_dt or DEFAULT_REFERENCE_DT
        self.D_ref = D_ref = samples_per(dt_ref, 1.0 / fs, Param("reference_dt", None))
        self.bank = Bank(["sync-harmonic"], D_ref, angle * fs / D_ref, keep=False,
                         direction=direction) if self.kind in ("auto", "window") else None
        self.steadiness = Steadiness(D_ref, n)
        self.keep_edges = self.kind in ("auto", "track") or bool(settings.segments) or \
            settings.moves

    @staticmethod
    def _truth(given: str, capture: str | None):
        """``("truth", Truth)``, or where the capture has none and ``given`` names a fallback
        (``truth,mt``), ``(fallback, None)``."""
        fallback = given.partition(",")[2]
        if capture is None:
            if fallback:
                return fallback, None
            raise InputError("reference=truth needs a capture read from a file, beside its "
                             ".truth.json")
        truth = read_truth(capture, fallback=bool(fallback))
        return ("truth", truth) if truth is not None else (fallback, None)

    def __call__(self, edges: np.ndarray, upto: int, fine=None) -> None:
        """The reference run's share of the one pass: its steadiness windows and, for an mt
        reference, its long-dt bank read the edges."""
        self.steadiness(edges, upto, fine)
        if self.bank is not None:
            self.bank.feed(edges, upto)

    def decided_after(self) -> bool:
        """Whether the reference is known only after the scan (the steady run or the track
        of the edges kept), so the estimators run then, once, on the kept edges: against the
        track when it is one, and never twice."""
        return self.kind in ("auto", "track") and self.series is None and self.keep_edges

    def observer(self):
        """``observe`` for the Banks, when the reference is known before the scan."""
        if self.series is None:
            return None
        return lambda method: MovingErrors(self.series, self.fs)

    def decide(self, pulses) -> tuple[Reference, dict]:
        """The reference and the ``steady`` block, once the scan is over."""
        from dataclasses import replace

        reference, steady = self._decide(pulses)
        if reference.method == "track":
            own = reference.series
        elif self.settings.segments or self.settings.moves:
            own = self.track(pulses)
        else:
            return reference, steady
        return replace(reference, own_track=own, motion=self._motion(own, pulses)), steady

    def _motion(self, own: SpeedSeries, pulses):
        """The moves and stops of the kept edges along their track."""
        from encspeed_cli.reference.moves import motion

        signs = self.direction.signs_at(pulses.edges) if self.direction is not None else None
        return motion(own, np.asarray(pulses.edges, np.float64) / self.fs, self.angle, signs)

    def _decide(self, pulses) -> tuple[Reference, dict]:
        s, fs, angle = self.settings, self.fs, self.angle
        reversals = (pulses.signed_block or {}).get("reversals", 0)
        steady = self.steadiness.report(fs, angle, reversals)
        if self.kind == "given":
            return Reference("given", None, float(s.reference), "given",
                             error_rel=s.reference_rel_error or 0.0), steady
        if self.kind == "truth":
            return self._truth_reference(), steady
        if self.kind == "file":
            return Reference("file", None, self._series_mean(), "given as a file",
                             s.reference, self.series), steady
        if self.kind == "track" or (self.kind == "auto" and not steady["steady"]):
            because = "given" if self.kind == "track" else (
                f"the speed is not steady: {unsteady_reason(steady)}")
            series = self.track(pulses)
            return Reference("track", None, _mean_with_rest(series, pulses), because,
                             series=series, error_rel=series.uncertainty_rel or 0.0), steady
        if self.kind == "mt":
            return self._mt_reference(pulses, "given"), steady
        stats = self.bank.stats["sync-harmonic"]
        because = "reference_dt given" if self.kind == "window" else "the speed is steady"
        if stats.count and stats.mean != 0:
            return Reference("sync-harmonic", s.reference_dt or DEFAULT_REFERENCE_DT,
                             stats.mean, because,
                             error_rel=self._run_error(abs(stats.mean))), steady
        return self._mt_reference(pulses, "the capture is shorter than one reference "
                                          "window"), steady

    def _truth_reference(self) -> Reference:
        """The simulator's truth: its mean for a constant profile, else its series."""
        t = self.truth
        if t.constant:
            return Reference("truth", None, t.mean_rev_s, "the simulator's true mean speed "
                             "(a constant profile)", t.path)
        return Reference("truth", None, self._series_mean(),
                         "the simulator's true speed against time", t.path, self.series)

    def _series_mean(self) -> float:
        """A known reference series' mean over the capture (over all of it when they do
        not overlap), rev/s."""
        lo, hi = max(self.series.t[0], 0.0), min(self.series.t[-1], self.n / self.fs)
        return float(self.series.mean_over(lo, hi)) if hi > lo else self.series.mean()

    def _run_error(self, speed: float) -> float:
        """The sync-harmonic reference run's own largest error at ``speed`` (rev/s): the
        larger of its paper and sampled bounds at its dt."""
        from encspeed_cli.theory.bounds import paper_bound, sampled_bound

        omega_lim = self.angle * self.fs / self.D_ref
        found = [b for b in (paper_bound("sync-harmonic", speed, omega_lim),
                             sampled_bound("sync-harmonic", speed, omega_lim, self.D_ref))
                 if b is not None]
        return max(found, default=0.0)

    def _mt_reference(self, pulses, because: str) -> Reference:
        """mt over the whole capture; its own error is one sample over its span."""
        span = pulses.last - pulses.first
        return Reference("mt-whole", None, self._mt_whole(pulses), because,
                         error_rel=1.0 / (span - 1) if span > 1 else 1.0)

    def track(self, pulses) -> SpeedSeries:
        """The track of the kept edges, signed for a quadrature pair."""
        signs = self.direction.signs_at(pulses.edges) if self.direction is not None else None
        return track(pulses.edges, self.fs, self.angle, signs,
                     steps_are_moves=bool(self.settings.step_dir))

    def _mt_whole(self, pulses) -> float:
        """Over the edges passed on (put-back pulses included), first to last; for a
        quadrature pair the net angle (reversals counted back) over that time."""
        whole = mt_whole(pulses.passed or pulses.count, pulses.first, pulses.last, self.fs,
                         self.angle)
        if self.direction is None:
            return whole
        return whole * self.direction.net_intervals() / max(pulses.count - 1, 1)

