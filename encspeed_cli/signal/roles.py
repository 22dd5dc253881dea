"""What a slow logic line beside a STEP line is, from their timing over the whole capture
(docs/method.md §7): a direction (DIR) or an enable (EN). A guess: the file names neither.

Neither line changes during a step pulse (STEP away from its resting level, the level it
holds most): a driver reads DIR at the step's edge, and a line that does change then is
neither. Then:

* A **DIR** line carries steps at both its levels (the machine moved both ways). It changes
  between moves, or between two pulses of a train (a reversal without a stop).
* An **EN** line frames the moves: every step comes with it at one level, and it changes only
  while STEP is idle (it goes active before a burst's first step and stays so across it).

STEP is **idle** around a change when the step interval that holds it is at least
``STOP_RATIO`` times the longer of its two neighbouring intervals (the shaft waited, as the
quality pass calls a stop), or the change comes before the first step or after the last.
A line whose steps all come at one level but which changes within the pulse train is
neither.
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.signal.quality import STOP_RATIO


def levels_at(switch_at: np.ndarray, start_level: int, samples: np.ndarray) -> np.ndarray:
    """The level (0/1) of a line that starts at ``start_level`` and switches at the samples
    ``switch_at`` (each switch holding from its sample on), at ``samples``."""
    return (start_level + np.searchsorted(switch_at, samples, side="right")) % 2


def idle_at(rises: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Whether STEP (rising edges ``rises``) is idle at each of ``samples`` (see the module)."""
    k = np.searchsorted(rises, samples, side="right") - 1  # the step before each sample
    iv = np.diff(rises).astype(np.float64)
    out = (k < 0) | (k >= rises.size - 1)
    inside = np.flatnonzero(~out)
    j = k[inside]
    before = np.where(j >= 1, iv[np.clip(j - 1, 0, None)], 0.0)
    after = np.where(j + 1 < iv.size, iv[np.clip(j + 1, None, iv.size - 1)], 0.0)
    out[inside] = iv[j] >= STOP_RATIO * np.maximum(before, after)
    return out


def role(step, line) -> dict | None:
    """What ``line`` (a :class:`~encspeed_cli.signal.probes.Look` seen whole, switching, not
    pulse-like) is beside ``step`` (one seen whole, pulse-like): ``{"kind": "step-dir" or
    "enable", "channels": [STEP, LINE], "why"}``, or None (neither, see the module)."""
    rises = step.rises[0]
    rest = 0 if (step.duty or 0.0) < 0.5 else 1
    if np.any(levels_at(step.switch_at, step.start_level, line.switch_at) != rest):
        return None  # it changes during a step pulse
    high = int(np.count_nonzero(levels_at(line.switch_at, line.start_level, rises)))
    changes = int(line.switch_at.size)
    quiet = int(np.count_nonzero(idle_at(rises, line.switch_at)))
    timing = (f"{line.name} changes {changes} time(s), never during a step pulse, {quiet} of "
              f"them while {step.name} is idle (the step interval around the change "
              f"{STOP_RATIO:g}x its neighbours, or outside the steps)")
    if high and high < rises.size:
        return {"kind": "step-dir", "channels": [step.name, line.name],
                "why": f"{line.name} carries steps at both its levels ({high} at 1, "
                       f"{rises.size - high} at 0); "
                       f"{timing}: a direction line (a guess from the timing)"}
    if quiet < changes:
        return None
    return {"kind": "enable", "channels": [step.name, line.name],
            "why": f"all {rises.size} steps come with {line.name} at {1 if high else 0}; "
                   f"{timing}: it "
                   f"frames the moves as an enable does, so it is not proposed as DIR (a DIR "
                   f"line carries steps at both levels when the machine moves both ways; one "
                   f"moving one way only looks the same: a guess from the timing)"}
