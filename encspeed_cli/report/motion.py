"""The moves and stops of a capture as text: the table's lines and the ``--moves`` CSV
(docs/schemas.md)."""

from __future__ import annotations

from encspeed_cli.base.files import atomic_output
from encspeed_cli.signal.stops import PACE_INTERVALS, STOP_RATIO
from encspeed_cli.base.units import to_unit

#: How a stop is decided, as the report says it.
STOP_RULE = (f"a stop is a gap over {STOP_RATIO:g} times the median of the {PACE_INTERVALS} "
             f"intervals before it, established (read 0) {STOP_RATIO:g} of them after the "
             f"last edge")
#: The columns of the ``--moves`` CSV.
MOVES_COLUMNS = ("kind", "number", "start_s", "end_s", "edges", "distance_rev", "peak_rev_s",
                 "mean_rev_s", "plateau_start_s", "plateau_end_s", "plateau_rev_s",
                 "established_s", "bound_rev_s")


def moves_lines(motion, units: str = "rev/s", unit_of_angle: str = "rev") -> list[str]:
    """The table's lines: the rule, then one line a move (its plateaus on it) and one a stop,
    in time order; none for a capture of one move and no stop."""
    if motion is None or (len(motion.moves) < 2 and not motion.stops):
        return []
    lines = [f"moves    {len(motion.moves)}, stops {len(motion.stops)} ({STOP_RULE})"]
    for i, move in enumerate(motion.moves):
        cruise = "; ".join(f"plateau {to_unit(p.speed_rev_s, units):.6g} {units} "
                           f"{p.start_s:.4f} .. {p.end_s:.4f} s" for p in move.plateaus)
        lines.append(f"  move {i + 1}  {move.start_s:.4f} .. {move.end_s:.4f} s  "
                     f"{move.distance_rev:.6g} {unit_of_angle}  mean "
                     f"{to_unit(move.mean_rev_s, units):.4g}  peak "
                     f"{to_unit(move.peak_rev_s, units):.4g} {units}" +
                     (f"  {cruise}" if cruise else ""))
        if i < len(motion.stops):
            stop = motion.stops[i]
            lines.append(f"  stop    {stop.start_s:.4f} .. {stop.end_s:.4f} s  "
                         f"({stop.end_s - stop.start_s:.4g} s; reads 0 from "
                         f"{stop.established_s:.4f} s)")
    return lines


def write_moves(path: str, motion, origin_s: float = 0.0, per: str = "rev") -> None:
    """The moves and stops as CSV, one row each in time order (a move with several plateaus:
    one row per plateau); times of the file (``origin_s`` added), s; distances and speeds in
    rev and rev/s, a rev one ``per`` unit (said on a first line ``# per = mm`` when not
    rev)."""
    from encspeed_cli.report.rows import per_line

    from encspeed_cli.errors import InputError

    if motion is None:
        raise InputError(f"{path}: no moves list was made for this capture")
    rows = []
    for i, move in enumerate(motion.moves, 1):
        base = {"kind": "move", "number": i, "start_s": move.start_s + origin_s,
                "end_s": move.end_s + origin_s, "edges": move.edges,
                "distance_rev": move.distance_rev, "peak_rev_s": move.peak_rev_s,
                "mean_rev_s": move.mean_rev_s}
        for p in move.plateaus or (None,):
            rows.append({**base, **({} if p is None else {
                "plateau_start_s": p.start_s + origin_s, "plateau_end_s": p.end_s + origin_s,
                "plateau_rev_s": p.speed_rev_s})})
        if i <= len(motion.stops):
            stop = motion.stops[i - 1]
            rows.append({"kind": "stop", "number": i, "start_s": stop.start_s + origin_s,
                         "end_s": stop.end_s + origin_s,
                         "established_s": stop.established_s + origin_s,
                         "bound_rev_s": stop.bound_rev_s})
    with atomic_output(path, mode="w") as f:
        f.write(per_line(per) + ",".join(MOVES_COLUMNS) + "\n")
        for row in rows:
            f.write(",".join(_cell(row.get(c)) for c in MOVES_COLUMNS) + "\n")


def _cell(value) -> str:
    if value is None:
        return ""
    return repr(float(value)) if isinstance(value, float) else str(value)
