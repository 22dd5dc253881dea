"""A capture's own truth: the ``.truth.json`` that ``encspeed simulate`` writes beside it.

``reference="truth"`` measures every estimate against what the simulator made: a capture of
constant speed against its true mean (a constant reference, with both bounds), one whose
speed moves against its true speed in time (a moving reference).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

from encspeed_cli.errors import InputError
from encspeed_cli.reference.moving import SpeedSeries, read_series

SCHEMA = "encspeed.truth/1"
#: ``reference=`` values that ask for the truth: alone, or with the reference used for a
#: capture that has none.
TRUTH_REFERENCES = ("truth", "truth,mt", "truth,track")


@dataclass(frozen=True)
class Truth:
    """What a truth file says of its capture.

    Attributes
    ----------
    path : str
        The ``.truth.json``.
    constant : bool
        The simulated speed profile is constant (``constant:W``, or a supply voltage):
        ripple and pitch error are the rig's imperfections, not a change of speed.
    mean_rev_s : float
        The true mean speed over the capture, rev/s.
    """

    path: str
    constant: bool
    mean_rev_s: float

    def series(self) -> SpeedSeries:
        """The true speed against time (s from the capture's first sample, rev/s)."""
        return read_series(self.path)


def truth_document(capture: str, model: dict, truth: dict, rate_hz: float,
                   stored: bool) -> dict:
    """The ``.truth.json`` of a simulated capture (docs/schemas.md).

    Parameters
    ----------
    capture : str
        The capture's file name.
    model : dict
        The simulator's model.
    truth : dict
        Its true ``speed_rev_s`` (rev/s) at the times ``t`` (s, at ``rate_hz`` from 0),
        ``mean_speed_rev_s`` and ``missed_pulses`` (one-element arrays).
    rate_hz : float
    stored : bool
        The capture's file holds the true speed itself (MAT and HDF5); else, for a speed that
        is not constant, it is written here (``t``, ``speed_rev_s``).
    """
    doc = {"schema": SCHEMA, "capture": capture, "model": model,
           "mean_speed_rev_s": float(truth["mean_speed_rev_s"][0]),
           "profile_rate_hz": rate_hz,
           "speed_rev_s_min": float(truth["speed_rev_s"].min()),
           "speed_rev_s_max": float(truth["speed_rev_s"].max()),
           **({"missed_pulses": int(truth["missed_pulses"][0])} if "missed_pulses" in truth
              else {})}
    if not stored and not str(model.get("profile", "")).startswith("constant:"):
        doc["t"] = [float(t) for t in truth["t"]]
        doc["speed_rev_s"] = [float(w) for w in truth["speed_rev_s"]]
    return doc


def truth_candidates(capture: str) -> list[str]:
    """Where the simulator puts a capture's truth: ``sim.truth.json`` for ``sim.h5``, or
    ``sim.h5.truth.json`` when the former belongs to another capture of the same stem."""
    return [os.path.splitext(capture)[0] + ".truth.json", capture + ".truth.json"]


def present_truth(capture: str) -> str | None:
    """The first of :func:`truth_candidates` that exists, whoever's it is (what a rows file's
    sidecar records, so that a resume sees a truth change, appear or go)."""
    return next((p for p in truth_candidates(capture) if os.path.isfile(p)), None)


def _locate(capture: str) -> tuple[str, dict] | None:
    """``(path, document)`` of the truth file of ``capture`` (one whose ``capture`` names
    it), read once, or None."""
    for path in truth_candidates(capture):
        if not os.path.isfile(path):
            continue
        try:
            with open(path) as f:
                doc = json.load(f)
        except (OSError, UnicodeError, ValueError) as exc:
            raise InputError(f"{path}: not a readable truth file ({exc})") from None
        if not isinstance(doc, dict):
            raise InputError(f"{path}: not a simulator's truth file (not a JSON object)")
        if doc.get("capture") in (None, os.path.basename(capture)):
            return path, doc
    return None


def read_truth(capture: str, fallback: bool = False) -> Truth | None:
    """The truth of ``capture``; with ``fallback``, None where it has none.

    Raises
    ------
    InputError
        No truth file beside it (without ``fallback``), or one that is not a simulator's
        truth.
    """
    found = _locate(capture)
    if found is None:
        if fallback:
            return None
        raise InputError(f"{capture}: no truth beside it (a "
                         f"{os.path.basename(truth_candidates(capture)[0])} naming it, as "
                         f"encspeed simulate writes): use --reference truth,mt to fall back "
                         f"to mt where there is none")
    path, doc = found
    try:
        if doc.get("schema") != SCHEMA:
            raise ValueError(f"schema {doc.get('schema')!r}, not {SCHEMA}")
        mean = float(doc["mean_speed_rev_s"])
        model = doc.get("model") or {}
        profile = str(model.get("profile") or "")
        constant = profile.startswith("constant:")
        if constant and not model.get("ripple"):  # exactly constant: the profile's own
            mean = float(profile.partition(":")[2])  # number, not a sum's rounding
        if not math.isfinite(mean) or constant and (  # a constant truth is the reference
                mean == 0 or mean < 0 and not model.get("quadrature")):
            raise ValueError(f"true mean speed {mean!r} rev/s: a positive number, or signed "
                             f"for a quadrature capture")
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise InputError(f"{path}: not a simulator's truth file ({exc})") from None
    return Truth(path, constant, mean)
