"""Where a result is empty or degraded: one sentence each, which the report prints as a
warning (docs/method.md §4: a short capture, a reference that fell back, estimates that
cannot be scored)."""

from __future__ import annotations

import os

from encspeed_cli.capture.records import Capture
from encspeed_cli.reference.choice import Reference
from encspeed_cli.analysis.settings import Settings

#: A track whose stated uncertainty exceeds this fraction is said to be doubtful.
TRACK_DOUBT = 0.05


def _truth_of_another(capture: Capture, given) -> str | None:
    """The capture a ``.truth.json`` reference was written for, when it is not this one."""
    if not isinstance(given, str) or not given.endswith(".truth.json"):
        return None
    import json

    try:
        with open(given) as f:
            name = json.load(f).get("capture")
    except (OSError, ValueError, AttributeError):
        return None
    return name if name and name != os.path.basename(capture.path) else None


def degraded(capture: Capture, settings: Settings, reference: Reference, rows,
             near_rest: dict | None = None) -> list[str]:
    """Where a result is empty or degraded, one sentence each (the report prints them as
    warnings): dt or the reference's dt longer than the capture, a reference that fell back
    to mt-whole, estimates a moving reference could not score (outside its span, or near rest:
    ``near_rest`` counts them per method), methods with fewer than two estimates."""
    duration = capture.n / capture.fs
    out = []
    if settings.dt >= duration:
        out.append(f"dt ({settings.dt:g} s) is not shorter than the capture ({duration:g} s): "
                   f"the methods that count on the dt clock have no window")
    if settings.reference is None and reference.method == "mt-whole":
        out.append(f"the reference run's dt ({settings.reference_dt or 2.0:g} s) gave no "
                   f"sync-harmonic "
                   f"estimate on this {duration:g} s capture: the reference fell back to mt over "
                   f"the whole capture")
    if reference.moving:
        lo, hi = max(reference.series.span[0], 0.0), min(reference.series.span[1], duration)
        origin = capture.start_s  # said in times of the file, as every other time
        if hi <= lo:
            out.append(f"the reference covers none of this {duration:g} s capture (its span, "
                       f"less the track's margins, is empty): no estimate is scored")
        elif lo > 0.05 * duration or hi < 0.95 * duration:
            out.append(f"the reference covers {origin + lo:.4g} .. {origin + hi:.4g} s of "
                       f"this {duration:g} s capture: estimates outside it are not scored")
        u = reference.series.uncertainty_rel
        if u is not None and u > TRACK_DOUBT:
            out.append(f"the track's own uncertainty is {u * 100:.3g} % (its "
                       f"{reference.series.source} is not short against the motion, or the "
                       f"edges are too few): errors against it mean little")
    other = _truth_of_another(capture, settings.reference)
    if other:
        out.append(f"the reference {settings.reference} is the truth of {other}, not of "
                   f"{os.path.basename(capture.path)}")
    resting = {m: c for m, c in (near_rest or {}).items() if c}
    if resting:
        from encspeed_cli.reference.moving import NEAR_REST

        out.append(f"estimates made near rest (the reference under {NEAR_REST * 100:g} % of its "
                   f"peak speed, or measured into a stop) are not scored, a relative error "
                   f"there having no bound: "
                   + ", ".join(f"{m} {c}" for m, c in resting.items()))
    few = [f"{r['method']} ({r['count']})" for r in rows if r["count"] < 2]
    if few:
        out.append(f"fewer than two estimates: {', '.join(few)}; their errors say little or "
                   f"nothing")
    return out
