"""A sweep's plan: what every capture of it is run with (docs/method.md §4.7 for the
reference table), and where its per-capture files go."""

from __future__ import annotations

import os
from dataclasses import dataclass

from encspeed_cli.errors import InputError
from encspeed_cli.analysis.settings import Settings


@dataclass(frozen=True)
class Plan:
    """What every capture of a sweep is run with: one Settings (conditioning, methods,
    reference; its own dt and k unused), the dt (s) and k lists, and ``fs`` (Hz) or ``ts``
    (s) overriding the files' sample rate."""

    settings: Settings
    dts: tuple
    ks: tuple
    fs: float | None = None
    ts: float | None = None
    start: float | None = None
    stop: float | None = None
    allow_truncated: bool = False
    table: object = None  # a ReferenceTable: each capture's reference speed
    identify: bool = False  # record each capture's file identity (a rows file is written)
    moves_dir: str | None = None  # write each capture's moves list into this folder

    @property
    def methods(self) -> tuple:
        return tuple(self.settings.methods)

    def recorded(self) -> dict:
        """Every setting that changes a number, as a rows file's sidecar records it."""
        from encspeed_cli import __version__

        s = self.settings
        return {"pul": s.pul, "dt_s": sorted(set(self.dts)), "k": sorted(set(self.ks)),
                "methods": list(s.methods),  # their order is the rows' order; dt's and k's not
                "reference": os.path.normpath(self.table.path) if self.table else s.reference,
                "reference_sha256": self.table.sha256 if self.table else None,
                "reference_dt_s": s.reference_dt, "reference_units": s.reference_units,
                "channel": s.channel, "threshold_v": s.threshold, "hysteresis_v": s.hysteresis,
                "edge": s.edge, "min_pulse_s": s.min_pulse, "subsample": s.subsample,
                "repair_missing": s.repair_missing, "zero_speed": s.zero_speed,
                "min_speed_rev_s": s.min_speed, "quadrature": s.quadrature,
                "channel_a": s.channel_a, "channel_b": s.channel_b, "channel_z": s.channel_z,
                "step_dir": list(s.step_dir) if s.step_dir else None,
                "dir_invert": s.dir_invert, "segments": s.segments, "fs_hz": self.fs,
                "ts_s": self.ts, "start_s": self.start, "stop_s": self.stop,
                "allow_truncated": self.allow_truncated, "encspeed": __version__,
                **({"gray": list(s.gray), "gray_binary": s.gray_binary} if s.gray else {}),
                **({"per": s.per} if s.per != "rev" else {})}

    def settings_for(self, path: str) -> Settings:
        """The settings of one capture: with a reference table, its own reference."""
        if self.table is None:
            return self.settings
        speed, eps = self.table.lookup(path)
        return self.settings.replace(reference=speed, reference_rel_error=eps)


def plan(pul: int, dts, ks=(1,), methods="all", reference_dt: float | None = None,
         fs: float | None = None, ts: float | None = None, start: float | None = None,
         stop: float | None = None, allow_truncated: bool = False, reference=None,
         moves_dir: str | None = None, **conditioning) -> Plan:
    """A sweep's Plan: every dt (s) and k with the same conditioning and methods.

    Parameters
    ----------
    pul : int
    dts : sequence of float
        s.
    ks : sequence of int
    methods : str or sequence of str
    reference_dt : float or None
        s (None: 2 s, or the track for a capture whose speed is not steady).
    reference : None, "mt", "track", "truth", "truth,mt", "truth,track", float or str
        As :class:`~encspeed_cli.analysis.settings.Settings` has it, or the path of a reference
        table (:mod:`~encspeed_cli.reference.table`: a CSV of ``capture,reference_rev_s``).
    fs, ts : float, optional
        Sample rate (Hz) or period (s) overriding the files'.
    start, stop : float, optional
        The same time window of every capture, s.
    allow_truncated : bool
        Read captures cut short as far as they go (each with a warning) instead of failing.
    moves_dir : str, optional
        A folder: each capture's moves and stops list goes into ``NAME.moves.csv`` there.
    **conditioning
        :class:`~encspeed_cli.analysis.settings.Settings` fields (``channel``, ``edge``, ...).
    """
    from encspeed_cli.reference.truth import TRUTH_REFERENCES

    table = None
    if isinstance(reference, str) and reference not in ("mt", "track", *TRUTH_REFERENCES):
        from encspeed_cli.reference.table import read_table

        if not os.path.isfile(reference):
            raise InputError(f"{reference}: no such reference table (a CSV of capture,"
                             f"reference_rev_s), nor mt, track, truth or a speed")
        table, reference = read_table(reference), None
    settings = Settings(pul=pul, dt=dts[0], methods=methods, reference_dt=reference_dt,
                        reference=reference, moves=bool(moves_dir),
                        **conditioning)  # its dt is not used
    return Plan(settings, tuple(dts), tuple(ks), fs, ts, start, stop, allow_truncated, table,
                moves_dir=moves_dir)


def moves_path(folder: str, capture: str) -> str:
    """Where a sweep writes the moves list of ``capture``: ``folder/NAME.moves.csv``."""
    return os.path.join(folder, os.path.basename(capture) + ".moves.csv")


def prepare_moves_folder(folder: str, captures, force: bool = False,
                         resume: bool = False) -> None:
    """Make ``folder`` for a sweep's moves lists, before any work: refused when two captures
    share a file name (their lists would share a file), or when a list is there already
    (unless ``force``, or ``resume``, which keeps the lists of the captures it keeps)."""
    names = {}
    for capture in captures:
        other = names.setdefault(os.path.basename(capture), capture)
        if other != capture:
            raise InputError(f"{capture} and {other} share a file name: their moves lists "
                             f"would be one file in {folder}; sweep them apart")
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise InputError(f"{folder}: not a folder (--moves takes a folder for a sweep)")
    there = [moves_path(folder, c) for c in captures if os.path.exists(moves_path(folder, c))]
    if there and not (force or resume):
        raise InputError(f"{there[0]} exists ({len(there)} moves lists in {folder}): use "
                         f"--force to replace them")
    os.makedirs(folder, exist_ok=True)
