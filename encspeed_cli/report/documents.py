"""Each command's report as text: a rich table, CSV or JSON (docs/schemas.md)."""

from __future__ import annotations

import json

from encspeed_cli.report.console import fmt_value as _fmt
from encspeed_cli.report.console import render_text
from encspeed_cli.report.rows import per_line, rows_csv
from encspeed_cli.report.tables import bounds_list_table, estimate_table, new_table, stack
from encspeed_cli.base.units import per_text


def json_text(doc: dict, indent: int = 1) -> str:
    """A JSON document as text with a final newline (``json.dumps``'s text)."""
    return json.dumps(doc, indent=indent) + "\n"


def with_per(doc: dict, per: str = "rev") -> dict:
    """A document with ``"per"`` after its ``"pul"`` (at its end if it has none): the unit
    its rev is, when not rev (a document with ``--per rev`` is as it always was)."""
    if per == "rev":
        return doc
    items = list(doc.items())
    at = next((i + 1 for i, (key, _) in enumerate(items) if key == "pul"), len(items))
    return dict(items[:at] + [("per", per)] + items[at:])


def estimate_csv(result) -> str:
    """One CSV row per method with the capture's figures repeated on each row; with plateaus
    (``--segments``), then one row per plateau and method, with ``segment``,
    ``segment_start_s`` and ``segment_end_s`` (empty on the whole capture's rows)."""
    doc = result.as_json()
    head = {"capture": doc["capture"], "channel": doc["channel"], "fs_hz": doc["fs_hz"],
            "duration_s": doc["duration_s"], "edges": doc["edges"],
            "edges_used": doc["edges_used"], "pul": doc["pul"], "k": doc["k"],
            "dt_s": doc["dt_s"], "omega_lim_rev_s": doc["omega_lim_rev_s"],
            "reference_method": doc["reference"]["method"],
            "reference_rev_s": doc["reference"]["speed_rev_s"]}
    rows = [{**head, **row} for row in doc["estimates"]]
    if doc["segments"] is None:
        return per_line(doc.get("per", "rev")) + rows_csv(rows)
    for i, seg in enumerate(doc["segments"], 1):
        where = {**head, "duration_s": seg["end_s"] - seg["start_s"], "edges": seg["edges"],
                 "edges_used": seg["edges_used"], "reference_method": seg["reference_method"],
                 "reference_rev_s": seg["reference_rev_s"], "segment": i,
                 "segment_start_s": seg["start_s"], "segment_end_s": seg["end_s"]}
        rows += [{**where, **row} for row in seg["estimates"]]
    fields = list(rows[0]) + ["segment", "segment_start_s", "segment_end_s"]
    return per_line(doc.get("per", "rev")) + rows_csv(rows, fields)


def estimate_text(result, fmt: str, units: str = "rev/s") -> str:
    """The estimate report in ``fmt`` (``table``, ``csv`` or ``json``) as text."""
    if fmt == "json":
        return json_text(result.as_json(), indent=2)
    if fmt == "csv":
        return estimate_csv(result)
    return render_text(estimate_table(result, units))


def bounds_rows(bt) -> list[dict]:
    """A BoundsTable as rows: ``speed_rev_s`` and ``<method>.paper``/``.sampled`` (None where
    the method has no bound)."""
    rows = []
    for i, w in enumerate(bt.speeds):
        row = {"speed_rev_s": w}
        for method, b in bt.table.items():
            for kind in ("paper", "sampled"):
                v = float(b[kind][i])
                row[f"{method}.{kind}"] = None if v != v else v
        rows.append(row)
    return rows


def _shown(doc, fmt: str, width: int):
    """A study's table as text ``width`` columns wide, or for ``fmt`` "terminal" as the
    renderable itself (printed to fit the terminal, see :func:`~encspeed_cli.report.console.
    narrow`)."""
    return doc if fmt == "terminal" else render_text(doc, width=width)


def bounds_text(bt, fmt: str, per: str = "rev") -> str:
    """The bounds table of a :class:`~encspeed_cli.theory.bounds.BoundsTable` in ``fmt``, speeds in
    ``per`` units per second (rev/s, mm/s...)."""
    rows, u = bounds_rows(bt), per_text("rev/s", per)
    if fmt == "json":
        return json_text(with_per({"schema": "encspeed.bounds/1", "pul": bt.pul, "k": bt.k,
                                   "dt_s": bt.dt, "omega_lim_rev_s": bt.omega_lim,
                                   "segment_edges_rev_s": bt.segment_edges, "rows": rows}, per))
    if fmt == "csv":
        return per_line(per) + rows_csv(rows)
    t = new_table([u] + [f"{m} %\npaper / sampled" for m in bt.table])
    for row in rows:
        t.add_row(f"{row['speed_rev_s']:g}", *[
            f"{_fmt(row[f'{m}.paper'], '.4g', 100)} / {_fmt(row[f'{m}.sampled'], '.4g', 100)}"
            for m in bt.table])
    edges = bt.segment_edges
    shown = ", ".join(f"{e:.4g}" for e in edges[:12]) + (" ..." if len(edges) > 12 else "")
    head = (f"pul {bt.pul}{_per_words(per)}, k {bt.k}, dt {bt.dt:g} s: omega_lim "
            f"{bt.omega_lim:.6g} {u}\nsegment edges in range ({u}): {shown or 'none'}")
    return _shown(stack(head, "", t), fmt, width=60 + 26 * len(bt.table))


def bounds_list_rows(bl) -> list[dict]:
    """A :class:`~encspeed_cli.theory.bounds.BoundsList` as one long list of rows: ``dt_s``, ``k``,
    ``omega_lim_rev_s``, then each pair's :func:`bounds_rows` row."""
    return [{"dt_s": bt.dt, "k": bt.k, "omega_lim_rev_s": bt.omega_lim, **row}
            for bt in bl.tables for row in bounds_rows(bt)]


def bounds_list_text(bl, fmt: str, per: str = "rev") -> str:
    """The bounds of several (dt, k) pairs (a :class:`~encspeed_cli.theory.bounds.BoundsList`) in
    ``fmt``; the table has a row per pair, speed and method, to read in 80 columns (speeds
    in ``per`` units per second)."""
    rows = bounds_list_rows(bl)
    if fmt == "json":
        pairs = [{"dt_s": bt.dt, "k": bt.k, "omega_lim_rev_s": bt.omega_lim,
                  "segment_edges_rev_s": bt.segment_edges} for bt in bl.tables]
        return json_text(with_per({"schema": "encspeed.bounds-list/1", "pul": bl.pul,
                                   "fs_hz": bl.fs, "pairs": pairs, "rows": rows}, per))
    if fmt == "csv":
        return per_line(per) + rows_csv(rows)
    return _shown(stack(*_pairs_head(bl, per=per), "", bounds_list_table(bl, rows, per)), fmt,
                  width=80)


def _per_words(per: str) -> str:
    """`` per mm`` after a pul, for a count per another unit than rev."""
    return "" if per == "rev" else f" per {per}"


def _pairs_head(bl, width: int = 80, per: str = "rev") -> list[str]:
    """The lines over a BoundsList's table: pul and fs, then each pair's omega_lim and as
    many of its segment edges as fit ``width`` columns."""
    lines = [f"pul {bl.pul}{_per_words(per)}, fs {bl.fs:g} Hz: {len(bl.tables)} (dt, k) "
             f"pairs, bounds in %"]
    for bt in bl.tables:
        line = (f"dt {bt.dt * 1e3:g} ms, k {bt.k}: omega_lim {bt.omega_lim:.6g} "
                f"{per_text('rev/s', per)}, segment edges")
        edges, shown = [f"{e:.4g}" for e in bt.segment_edges], []
        for edge in edges:
            if len(line) + len(", ".join(shown + [edge])) + 5 > width:
                break
            shown.append(edge)
        more = " ..." if len(shown) < len(edges) else ""
        lines.append(f"{line} {', '.join(shown) or ('none' if not edges else '')}{more}"
                     .replace("  ...", " ..."))
    return lines


def design_text(d, fmt: str, per: str = "rev") -> str:
    """The answer of ``bounds --target`` (a :class:`~encspeed_cli.theory.bounds.Design`) in ``fmt``:
    per k the smallest dt, and the recommendation (speeds in ``per`` units per second)."""
    best, quickest, u = d.smallest_dt, d.shortest_delay, per_text("rev/s", per)
    if fmt == "json":
        return json_text(with_per({"schema": "encspeed.design/1", "pul": d.pul,
                                   "speeds_rev_s": [d.lo, d.hi], "target": d.target,
                                   "fs_hz": d.fs, "candidates": d.candidates,
                                   "smallest_dt": best, "shortest_delay": quickest}, per))
    if fmt == "csv":
        return per_line(per) + rows_csv(d.candidates)
    t = new_table(["k", "dt", "samples", "regime", "worst paper %", "worst sampled %",
                   "delay ms"])
    for r in d.candidates:
        t.add_row(str(r["k"]), f"{r['dt_s'] * 1e3:.6g} ms", str(r["D"]), r["regime"],
                  f"{r['paper'] * 100:.4f}", f"{r['sampled'] * 100:.4f}",
                  f"{r['delay_s'] * 1e3:.4g}")
    if best is None:
        answer = (f"no dt keeps sync-harmonic under {d.target:.4g} on {d.lo:g}..{d.hi:g} {u} "
                  f"at {d.fs:g} Hz with these k")
    else:
        answer = (f"smallest dt: {best['dt_s'] * 1e3:.6g} ms with k {best['k']} "
                  f"({best['regime']} speed everywhere, worst "
                  f"{max(best['paper'], best['sampled']) * 100:.3f} %, "
                  f"delay up to {best['delay_s'] * 1e3:.4g} ms); shortest delay: k "
                  f"{quickest['k']}, dt {quickest['dt_s'] * 1e3:.6g} ms, "
                  f"{quickest['delay_s'] * 1e3:.4g} ms")
    head = (f"sync-harmonic under {d.target * 100:g} % for {d.lo:g}..{d.hi:g} {u}, pul "
            f"{d.pul}{_per_words(per)}, fs {d.fs:g} Hz (both the paper's and the sampled "
            f"bound)")
    return _shown(stack(head, "", t, "", answer), fmt, width=140)


def accel_text(study, fmt: str, per: str = "rev") -> str:
    """The answer of ``bounds --accel`` (an :class:`~encspeed_cli.analysis.accel.AccelStudy`) in
    ``fmt`` (speeds in ``per`` units per second, accelerations per s²)."""
    s, u = study, per_text("rev/s", per)
    if fmt == "json":
        return json_text(with_per({"schema": "encspeed.accel/1", "pul": s.pul, "dt_s": s.dt,
                                   "k": s.k, "speeds_rev_s": [s.lo, s.hi], "rows": s.rows,
                                   "max_accel_rev_s2": s.answers}, per))
    if fmt == "csv":
        return per_line(per) + rows_csv(s.rows)
    t = new_table([f"{u}²", "estimates", "worst err / bound\n(cycle mean)", "beyond bound %",
                   "worst err / bound\n(speed when known)", "beyond bound %"])
    for r in s.rows:
        t.add_row(f"{r['accel']:g}", str(r["estimates"]), f"{r['worst_ratio']:.3f}",
                  f"{r['out'] * 100:.2f}", f"{r['worst_now_ratio']:.3f}",
                  f"{r['out_now'] * 100:.2f}")
    say = lambda a: "none of those tried" if a is None else f"up to {a:g} {u}²"  # noqa: E731
    answer = (f"sync-harmonic stays within its bound as a measure of its cycle's mean speed "
              f"{say(s.answers['measured'])}, and as an estimate of the speed when it is known "
              f"{say(s.answers['now'])}")
    head = (f"pul {s.pul}{_per_words(per)}, k {s.k}, dt {s.dt * 1e3:g} ms, speed swept "
            f"{s.lo:g}..{s.hi:g} {u} "
            f"and back at each acceleration (simulated, no imperfections)")
    return _shown(stack(head, "", t, "", answer), fmt, width=120)
