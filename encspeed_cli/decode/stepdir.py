"""Step/direction drives: a STEP line whose rising edges are steps and a DIR line whose level
says which way (docs/method.md §1.9).

A stepper driver moves one step at each rising STEP edge, forward while DIR is high (or low,
``invert``). The steps feed the estimators like a quadrature pair's events, signed by the
DIR level at the step's sample: DIR is set up before STEP by every drive's timing, so the
level at the edge is the one the drive latched. :func:`scan_step_dir` runs both lines
through their comparators in one pass, in time order across the two
(:class:`~encspeed_cli.signal.comparator.Aligned`).
"""

from __future__ import annotations

import numpy as np

from encspeed_cli.capture.columns import chunks
from encspeed_cli.capture.records import Capture, Channel
from encspeed_cli.signal.comparator import Aligned, channel_comparator
from encspeed_cli.decode.direction import Direction
from encspeed_cli.errors import InputError, Param
from encspeed_cli.signal.pulses import EdgeTally, Pulses
from encspeed_cli.signal.quality import Quality


def step_dir_channels(capture: Capture, pair) -> tuple[Channel, Channel]:
    """The STEP and DIR channels of ``pair`` (names or indices).

    Raises
    ------
    InputError
        A channel that does not exist, or STEP and DIR the same channel.
    """
    step, direction = (capture.channel(key) for key in pair)
    if step.name == direction.name:
        raise InputError(f"{capture.path}: STEP and DIR are both {step.name!r}: give two "
                         "different channels (", Param("step_dir", "STEP"), ",DIR)")
    return step, direction


class _DirLevel:
    """The DIR line's level at the steps of each batch, from its switches: the last switch of
    the batches before is kept, and the steps of a batch come after it (both lines go out in
    time order)."""

    def __init__(self, high: bool):
        self.high = high
        self.index, self.rising = np.zeros(0, np.int64), np.zeros(0, bool)

    def add(self, index: np.ndarray, rising: np.ndarray) -> None:
        keep = slice(-1, None) if self.index.size else slice(0, 0)
        self.index = np.concatenate([self.index[keep], index])
        self.rising = np.concatenate([self.rising[keep], rising])

    def at(self, samples: np.ndarray) -> np.ndarray:
        """High (True) or low at each sample: the level after the last switch at or before."""
        if not self.index.size:
            return np.full(samples.size, self.high)
        k = np.searchsorted(self.index, samples, side="right") - 1
        return np.where(k >= 0, self.rising[np.maximum(k, 0)], self.high)


def scan_step_dir(step: Channel, direction_line: Channel, invert: bool = False,
                  threshold: float | None = None, hysteresis: float | None = None,
                  feed=None, direction: Direction | None = None, keep: bool = False,
                  chunk: int | None = None, fs: float | None = None,
                  min_pulse_samples: int = 0) -> Pulses:
    """The signed steps of a STEP/DIR pair, given to ``feed`` as a quadrature pair's events.

    Parameters
    ----------
    step, direction_line : Channel
        STEP (a step at each rising edge) and DIR.
    invert : bool
        DIR low is forward.
    threshold, hysteresis : float, optional
        Of the STEP line's comparator, V (DIR uses its own levels).
    feed : callable, optional
        What reads the steps as they become final: ``feed(steps, upto, None)``.
    direction : Direction, optional
        Records the runs before ``feed`` sees the steps.
    keep : bool
        Keep every step in the result's ``edges``.
    chunk : int, optional
    fs : float, optional
        Sample rate, Hz, for the stops' times.
    min_pulse_samples : int
        Input qualification on both lines: a level held fewer samples is a glitch.

    Returns
    -------
    Pulses
        Of the STEP line's conditioning, ``edge`` ``rising``, and ``step_dir`` the report:
        steps forward and backward, reversals, the net position in steps, glitches merged per
        line and the stops.
    """
    if len(step.raw) != len(direction_line.raw):
        raise InputError("channels STEP and DIR have different lengths")
    conds = [channel_comparator(step, threshold, hysteresis, min_pulse_samples, chunk),
             channel_comparator(direction_line, None, None, min_pulse_samples, chunk,
                                allow_constant=True)]
    run = _StepRun(conds[1].comparator.state > 0, invert, direction, keep, fs, feed)
    aligned = Aligned([c.comparator for c in conds])
    n = len(step.raw)
    for pieces in zip(*[chunks(c.raw, chunk) for c in conds]):
        run.emit(*aligned.feed([x for _, x in pieces], pieces[0][0]))
    run.emit(aligned.finish(n), n)
    run.pace.finish()
    direction, pace = run.direction, run.pace
    report = {"channels": [step.name, direction_line.name], "dir_invert": bool(invert),
              "steps_forward": direction.forward, "steps_backward": direction.backward,
              "reversals": direction.reversals, "position_steps": direction.net,
              "glitches_rejected": {step.name: conds[0].comparator.glitches,
                                    direction_line.name: conds[1].comparator.glitches},
              "stops": pace.stops_block(n)}
    return run.tally.pulses(f"{step.name}/{direction_line.name}", conds[0], "rising",
                            step_dir=report, glitches=conds[0].comparator.glitches)


class _StepRun:
    """The state of one step/direction scan: the DIR level, tallies and what it feeds."""

    def __init__(self, dir_high: bool, invert: bool, direction, keep: bool, fs, feed):
        self.level, self.invert = _DirLevel(dir_high), invert
        self.direction = direction if direction is not None else Direction()
        self.tally, self.pace, self.feed = EdgeTally(keep), Quality(fs=fs), feed

    def emit(self, switches: list, upto: int) -> None:
        """Sign the rising STEP edges that can go by the DIR level and pass them on."""
        (si, su), (di, du) = switches
        steps = si[su]
        self.level.add(di, du)
        forward = self.level.at(steps) != self.invert
        self.direction.add(steps, np.where(forward, 1, -1).astype(np.int8))
        self.tally.found(steps)
        self.tally.passed(steps)
        self.pace.edges(steps)
        if self.feed is not None:
            self.feed(steps, upto, None)
