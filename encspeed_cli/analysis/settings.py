"""The settings of an estimate: one frozen record, checked once when it is made."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from encspeed_cli.errors import InputError, Param
from encspeed_cli.estimators import METHODS, parse_methods
from encspeed_cli.base.limits import check
from encspeed_cli.base.modes import (EDGE_MODES, EDGES_PER_PULSE, GRAY_MODE, QUADRATURE_MODES,
                                     ZERO_SPEED_MODES)
from encspeed_cli.reference.truth import TRUTH_REFERENCES
from encspeed_cli.base.units import check_per, speed_units


@dataclass(frozen=True)
class Settings:
    """Everything an estimate needs besides the capture (units in the descriptions).

    Attributes
    ----------
    pul : int or None
        Encoder pulses (slots) per revolution; with ``gray``, positions per revolution, and
        None means 2^N for N code lines.
    dt : float
        Sampling time of the estimators, s.
    k : int
        Keep every k-th edge.
    methods : tuple of str
        Given as ``"all"``, a comma list or a sequence of names; stored as a tuple of names
        in the order given (docs/method.md §2).
    channel : str or int or None
        The trace, by name or index; None: the only one, else the most pulse-like.
    threshold, hysteresis : float or None
        Comparator mid point and width, V (None: from the state levels).
    edge : {"rising", "falling", "both"}
    min_pulse : float
        Glitch length, s (0: off).
    reference_dt : float or None
        dt of the long reference run, s (docs/method.md §4); None: 2 s, and the reference is
        chosen by the capture (below).
    reference : None, "mt", "track", "truth", a file path or float
        None: sync-harmonic at ``reference_dt`` when the capture is steady or ``reference_dt``
        is given, else the track; ``"mt"``: mt over the whole capture; ``"track"``: the speed of
        the capture's own edges against time; a path: a ``.truth.json`` or a CSV of (time,
        speed); a number: that speed in rev/s.
        ``"truth"``: the capture's own ``.truth.json`` (``"truth,mt"``, ``"truth,track"``: that
        reference where a capture has none).
    reference_rel_error : float or None
        The stated largest relative error of a given speed ``reference`` (None: 0).
    reference_units : str or None
        The speed unit of a CSV reference, when its header does not say: ``rev/s``, ``rpm``,
        ``rad/s`` (with ``per``, a speed of its kind: ``mm/s``, ``mm/min``...).
    subsample : bool
        Interpolate edge times between samples for period and mt (the count-based estimators
        and the reference run keep the sample of each edge).
    repair_missing : bool
        Put suspected missed pulses back (:mod:`encspeed_cli.signal.quality`) before estimating.
    zero_speed : {"honest", "strict"}
        honest: while no pulse arrives an estimate decays as the elapsed time allows
        (docs/method.md §5); strict: the paper's estimators as they are. The reference run is
        always strict.
    min_speed : float or None
        rev/s below which a decaying estimate is 0 (stopped).
    segments : {"auto"} or None
        Also estimate on each plateau (docs/method.md §4.6), with mt over the plateau as its
        reference unless ``reference`` is given.
    moves : bool
        Make the moves and stops list (docs/method.md §4.8) even when the reference is not the
        track (the track is then made for it).
    quadrature : {"x1", "x2", "x4"} or None
        Decode channels A and B (``channel_a``, ``channel_b``, found by name when not given)
        and an optional index ``channel_z``; the speeds are signed by direction.
    step_dir : tuple of (str or int) or None
        ``(STEP, DIR)`` channels of a step/direction drive: each rising STEP edge is a step
        (``pul`` steps per revolution), forward while DIR is high (low with ``dir_invert``).
    dir_invert : bool
        DIR low counts forward.
    gray : tuple of (str or int) or None
        The code lines of an absolute encoder, least significant bit first (at most 24): each
        change of its position by one is a signed event of 1/pul rev (docs/method.md §1.11).
    gray_binary : bool
        The code lines hold a plain binary code, not a reflected Gray code.
    per : {"rev", "deg", "mm", "um", "in"}
        What ``pul`` pulses are counted per: one "rev" of every speed (rev/s), distance and
        position is one of these (a linear axis: ``"mm"``); the numbers are the same, and
        ``min_speed``, a speed ``reference`` and ``reference_units`` are in it.
    """

    pul: int | None
    dt: float
    k: int = 1
    methods: tuple = field(default=METHODS)
    channel: str | int | None = None
    threshold: float | None = None
    hysteresis: float | None = None
    edge: str = "rising"
    min_pulse: float = 0.0
    reference_dt: float | None = None
    reference: object = None
    reference_rel_error: float | None = None
    reference_units: str | None = None
    subsample: bool = False
    repair_missing: bool = False
    zero_speed: str = "honest"
    min_speed: float | None = None
    quadrature: str | None = None
    segments: str | None = None
    moves: bool = False
    channel_a: str | int | None = None
    channel_b: str | int | None = None
    channel_z: str | int | None = None
    step_dir: tuple | None = None
    dir_invert: bool = False
    gray: tuple | None = None
    gray_binary: bool = False
    per: str = "rev"

    def __post_init__(self):
        object.__setattr__(self, "methods", tuple(parse_methods(self.methods)))
        if self.threshold == "auto":
            object.__setattr__(self, "threshold", None)
        object.__setattr__(self, "min_pulse", float(self.min_pulse or 0.0))
        self._check_gray()
        _whole("pul", self.pul)
        _whole("k", self.k)
        if not self.dt > 0:
            raise InputError(f"dt must be positive, got {self.dt!r}")
        for name in ("pul", "k", "dt", "min_pulse"):
            check(name, getattr(self, name), Param(name))
        for name, limit in (("reference_dt", "reference_dt"), ("threshold", "threshold"),
                            ("hysteresis", "hysteresis"), ("min_speed", "speed")):
            if getattr(self, name) is not None:
                check(limit, getattr(self, name), Param(name))
        if self.zero_speed not in ZERO_SPEED_MODES:
            raise InputError(f"zero speed mode {self.zero_speed!r}: use honest or strict")
        if self.edge not in EDGE_MODES:
            raise InputError(f"unknown edge mode {self.edge!r}: use rising, falling or both")
        if self.quadrature is not None and self.quadrature not in QUADRATURE_MODES:
            raise InputError(f"unknown quadrature mode {self.quadrature!r}: use x1, x2 or x4")
        if self.step_dir is not None:
            pair = tuple(self.step_dir)
            if len(pair) != 2 or pair[0] == pair[1]:
                raise InputError(Param("step_dir"),
                                 " must be two different channels (STEP, DIR), got "
                                 f"{self.step_dir!r}")
            object.__setattr__(self, "step_dir", pair)
            if self.quadrature:
                raise InputError(Param("step_dir"), " and ", Param("quadrature"),
                                 " exclude each other")
        given = self.reference
        if isinstance(given, bool) or not (given is None or isinstance(given, str) or (
                isinstance(given, (int, float)) and 0 < given < float("inf"))):
            raise InputError(Param("reference"),
                             " must be mt, track, a file or a positive speed in "
                             f"rev/s, got {given!r}")
        if isinstance(given, (int, float)):
            check("speed", given, Param("reference"), open_low=True)
        if isinstance(given, str) and given.startswith("truth") and \
                given not in TRUTH_REFERENCES:
            raise InputError(f"reference={given!r}: use truth, or truth,mt or truth,track to "
                             f"fall back where a capture has no truth")
        eps = self.reference_rel_error
        if eps is not None and (isinstance(eps, bool) or not isinstance(eps, (int, float))
                                or not 0 <= eps < 1):
            raise InputError(f"reference_rel_error= must be a fraction from 0 to 1, got "
                             f"{eps!r}")
        if self.segments not in (None, "auto"):
            raise InputError(Param("segments"), f" must be auto, got {self.segments!r}")
        allowed = speed_units(check_per(self.per))
        if self.reference_units is not None and self.reference_units not in allowed:
            raise InputError(Param("reference_units"), f" must be one of {', '.join(allowed)}",
                             *((" (", Param("per"), f" {self.per})") if self.per != "rev" else ()))

    def _check_gray(self) -> None:
        """The code lines checked (:func:`~encspeed_cli.decode.gray.check_gray_keys`), alone among
        the decoders, and ``pul`` 2^N when not given."""
        if self.gray is None:
            if self.gray_binary:
                raise InputError(Param("gray_binary", "True"), " is for code lines: give ",
                                 Param("gray"), " too")
            return
        from encspeed_cli.decode.gray import check_gray_keys

        object.__setattr__(self, "gray", check_gray_keys(self.gray))
        if self.quadrature or self.step_dir:
            raise InputError(Param("gray"), " excludes ", Param("quadrature"), " and ",
                             Param("step_dir"))
        if self.pul is None:
            object.__setattr__(self, "pul", 1 << len(self.gray))

    @property
    def mode(self) -> str:
        """The edge mode or, with quadrature, the quadrature mode (step/direction: rising,
        one event per step; code lines: gray, one event per position step)."""
        if self.gray:
            return GRAY_MODE
        return self.quadrature or ("rising" if self.step_dir else self.edge)

    @property
    def signed(self) -> bool:
        """Whether the events have a direction (quadrature, step/direction, code lines)."""
        return bool(self.quadrature or self.step_dir or self.gray)

    @property
    def edge_angle(self) -> float:
        """The angle between consecutive edges (or quadrature events), rev."""
        return 1.0 / (self.pul * EDGES_PER_PULSE[self.mode])

    def replace(self, **changes) -> "Settings":
        """A copy with some fields changed (checked again)."""
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return Settings(**{**values, **changes})


def _whole(name: str, value) -> None:
    import numpy as np

    if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value > 0):
        raise InputError(f"{name} must be a positive integer, got {value!r}")
