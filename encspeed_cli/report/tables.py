"""The tables and one-line summaries of each command (nothing here computes)."""

from __future__ import annotations

from encspeed_cli.report.console import fmt_value as _fmt
from encspeed_cli.report.plain import Stack, Table
from encspeed_cli.base.units import per_text, speed_unit, to_unit


def new_table(columns, title: str | None = None, justify: str = "right", pad_edge: bool = True):
    """A table (no outer edge, bold header; :mod:`~encspeed_cli.report.plain`) with
    ``columns``: names, or ``(name, justify)`` pairs."""
    table = Table(title=title, pad_edge=pad_edge)
    for column in columns:
        name, how = (column, justify) if isinstance(column, str) else column
        table.add_column(name, justify=how)
    return table


def stack(*parts):
    """Lines of text and tables, one under the other."""
    return Stack(*parts)


def estimate_table(result, units: str | None = None):
    """A Stack (header and per-method table) for an EstimateResult, speeds in ``units``
    (default rev/s, or the settings' ``per`` per second: mm/s...). Against a
    moving reference the bound columns (no single bound applies) give way to the rms error,
    the error against the speed when each estimate is known, and the mean delay."""
    units = speed_unit(units, result.settings.per)
    doc = result.as_json()
    lines = _estimate_header(result, doc, units)
    parts = [*lines, "", _rows_table(result, doc["estimates"], units)]
    for i, seg in enumerate(result.segments or [], 1):
        ref = seg.reference
        parts += ["", f"plateau {i}  {seg.capture.start_s:.4g} .. "
                      f"{seg.capture.start_s + seg.capture.n / seg.capture.fs:.4g} s  reference "
                      f"{to_unit(ref.speed_rev_s, units):.6g} {units} ({ref.method})  edges "
                      f"{seg.pulses.count}", _rows_table(seg, seg.rows, units)]
    if result.segments == []:
        parts += ["", "plateaus: none found (no stretch of steady speed long enough)"]
    return stack(*parts)


def _rows_table(result, rows, units: str):
    """The per-method table of a result (its bound columns, or against a moving reference the
    rms error, the error when known and the delay)."""
    moving = result.reference.moving
    table = new_table(["method", "estimates", f"mean {units}", f"min {units}", f"max {units}",
                       "max |err| %", "mean err %"] + (
        ["rms err %", "|err| known %", "delay ms"] if moving else
        ["paper bound %", "sampled bound %"]), pad_edge=False)
    table.columns[0].justify, table.columns[0].no_wrap, table.columns[0].min_width = \
        "left", True, 13
    for row in rows:
        speeds = [None if row[k] is None else to_unit(row[k], units)
                  for k in ("mean_rev_s", "min_rev_s", "max_rev_s")]
        tail = (_fmt(row["rms_rel_error"], ".4f", 100),
                _fmt(row["max_abs_rel_error_when_known"], ".4f", 100),
                _fmt(row["mean_delay_s"], ".4g", 1e3)) if moving else (
            _fmt(row["bound_rel_error"], ".4f", 100),
            _fmt(row["bound_sampled_rel_error"], ".4f", 100))
        table.add_row(row["method"], str(row["count"]), *[_fmt(s, ".6g") for s in speeds],
                      _fmt(row["max_abs_rel_error"], ".4f", 100),
                      _fmt(row["mean_rel_error"], "+.4f", 100), *tail)
    return table


def _window(doc: dict) -> str:
    w = doc.get("window")
    return f" (window {w['start_s']:g} .. {w['stop_s']:g} s)" if w else ""


def _estimate_header(result, doc, units) -> list[str]:
    p, ref, steady = result.pulses, doc["reference"], doc["steady"]
    lines = [
        f"capture  {doc['capture']}  channel {doc['channel']}  "
        f"{doc['fs_hz']:g} Hz ({doc['fs_source']})  {doc['duration_s']:g} s" + _window(doc),
        f"levels   {p.low:.3f} V / {p.high:.3f} V  threshold {p.threshold:.3f} V  "
        f"hysteresis {p.hysteresis:.3f} V  {p.edge} edges {doc['edges']}"
        + (f"  glitches rejected {p.glitches}" if doc["conditioning"]["min_pulse_s"] else ""),
        f"run      pul {doc['pul']}{_per_words(doc)}  k {doc['k']}  dt {doc['dt_s']:g} s  "
        f"edges used {doc['edges_used']}  omega_lim {to_unit(doc['omega_lim_rev_s'], units):.6g} "
        f"{units}",
    ]
    if result.reference.moving:
        series = result.reference.series
        lines.append(f"reference {ref['method']} (mean {to_unit(ref['speed_rev_s'], units):.6g} "
                     f"{units}; {series.source}" + (
                         f", uncertainty {series.uncertainty_rel * 100:.2g} %)"
                         if series.uncertainty_rel is not None else ")"))
    else:
        lines.append(f"reference {to_unit(ref['speed_rev_s'], units):.6g} {units} "
                     f"({ref['method']}" + (f", dt {ref['dt_s']:g} s" if ref["dt_s"] else "")
                     + (f", {ref['file']}" if ref.get("file") else "")
                     + (f"; its own error up to {ref['error_rel'] * 100:.2g} %"
                        if ref.get("error_rel") else "") + ")")
    if steady and not steady["steady"]:
        from encspeed_cli.reference.choice import unsteady_reason

        lines.append(f"steady   no: {unsteady_reason(steady)}" + (
                         "; each estimate is measured against the reference's mean over its "
                         "own interval" if result.reference.moving else
                         "; errors against one constant reference mean little here"))
    lines.append(quality_line(doc["quality"], result.settings.per) if doc["quality"] else
                 decode_line(doc))
    left = {r["method"]: r["left_out_reversal"] for r in doc["estimates"]
            if r.get("left_out_reversal")}
    if left:
        lines.append("reversal left out (the measurement spans a reversal): "
                     + ", ".join(f"{m} {c}" for m, c in left.items()))
    stops = stops_line((doc["quality"] or _signed(doc) or {}).get("stops"))
    if stops:
        lines.append(stops)
    from encspeed_cli.report.motion import moves_lines

    lines += moves_lines(result.reference.motion, units, result.settings.per)
    return lines + [f"warning  {w}" for w in doc["warnings"]]


def _per_words(doc: dict) -> str:
    """`` per mm`` after the pul of a document whose rev is another unit."""
    return f" per {doc['per']}" if doc.get("per") else ""


def quadrature_line(q: dict) -> str:
    """One line of a quadrature decode: events each way, reversals, invalid transitions."""
    line = (f"quadrature {q['mode']} on {' '.join(q['channels'])}: {q['events_forward']} forward, "
            f"{q['events_backward']} backward, {q['reversals']} reversals, "
            f"{q['invalid_transitions']} invalid transitions, position {q['position_x4']:+d} x4 "
            f"steps")
    index = q.get("index")
    if index:
        line += (f"; index: {index['revolutions']} revolutions, {index['bad_revolutions']} not "
                 f"{index['expected_steps']} steps")
    return line


def _signed(doc: dict) -> dict | None:
    """The block of a signed decode in a report: quadrature, step/direction or code lines."""
    return doc.get("quadrature") or doc.get("step_dir") or doc.get("gray")


def decode_line(doc: dict) -> str | None:
    """The line of a report's signed decode (quadrature, step/direction, code lines)."""
    for key, line in (("quadrature", quadrature_line), ("step_dir", step_dir_line),
                      ("gray", gray_line)):
        if doc.get(key):
            return line(doc[key])
    return None


def gray_line(q: dict) -> str:
    """One line of an absolute code's decode: the code, steps each way, reversals, invalid
    transitions, net position."""
    return (f"{q['code']} code on {' '.join(q['channels'])} ({q['bits']} bits, "
            f"{q['positions_per_turn']} positions per turn): {q['steps_forward']} forward, "
            f"{q['steps_backward']} backward, {q['reversals']} reversals, "
            f"{q['invalid_transitions']} invalid transitions, position "
            f"{q['position_steps']:+d} steps (read {q['start_position']} at the start, "
            f"{q['end_position']} at the end)")


def step_dir_line(q: dict) -> str:
    """One line of a step/direction decode: steps each way, reversals, net position."""
    return (f"step/dir {q['channels'][0]} / {q['channels'][1]}"
            + (" (DIR low is forward)" if q["dir_invert"] else "")
            + f": {q['steps_forward']} forward, {q['steps_backward']} backward, "
              f"{q['reversals']} reversals, position {q['position_steps']:+d} steps")


def stops_line(stops: dict | None) -> str | None:
    """One line of the stops (between edges, and the rest before the first and after the
    last), or None when the shaft never stopped."""
    if not stops:
        return None
    parts = []
    if stops.get("count"):
        parts.append(f"{stops['count']} between edges" + (
            f" ({stops['total_s']:.3g} s in all)" if stops.get("total_s") is not None else ""))
    if stops.get("before_first_s"):
        parts.append(f"at rest {stops['before_first_s']:.3g} s before the first edge")
    if stops.get("after_last_s"):
        parts.append(f"at rest {stops['after_last_s']:.3g} s after the last")
    return "stops    " + "; ".join(parts) if parts else None


def quality_line(q: dict, per: str = "rev") -> str:
    """One line of diagnostics: duty, missed and extra pulses, pitch error (over its count
    of revolutions, ``per`` units)."""
    parts = [f"duty {q['duty_cycle'] * 100:.1f} %" if q.get("duty_cycle") else "duty —",
             f"missed {q['missed_pulses']}"
             + (f" (put back {q['repaired_pulses']})" if q.get("repaired_pulses") is not None
                else ""),
             f"extra {q['extra_pulses']}"]
    pitch = q.get("pitch_error")
    if pitch:
        parts.append(f"pitch error rms {pitch['rms'] * 100:.2f} % "
                     f"max {pitch['max_abs'] * 100:.2f} % "
                     f"over {pitch['revolutions']} {per}")
    why = q.get("pitch_error_reason")
    return "quality  " + ", ".join(parts) + (f"; no pitch error: {why}" if why else "")


def info_table(doc: dict, error: str | None = None):
    """A Stack for ``encspeed info``: every channel as its sampled blocks show it,
    the one analysed (marked *), the suggested pairs, and the analysed channel's figures (or
    ``error``, the document's own in the reader's words, when none was analysed)."""
    title = ("channels (rising/s from the first rising edge to the last, duty over the whole "
             "capture)" if doc["sampled"].get("whole") else
             f"channels (rising/s and duty over {doc['sampled']['blocks']} block(s) spread over "
             f"the capture)")
    ch = new_table(["channel", "dtype", "gain V", "offset V", "samples", "rising/s", "duty"],
                   title=title, justify="left")
    chosen = _analysed(doc)
    for c in doc["channels"]:
        ch.add_row(c["name"] + (" *" if c["name"] in chosen else ""), c["dtype"],
                   f"{c['gain']:g}", f"{c['offset']:g}", str(c["samples"]),
                   f"{c['rising_per_s']:.4g}" if c["pulse_like"] else "—",
                   f"{c['duty'] * 100:.1f} %" if c["duty"] is not None else "constant")
    lines = [f"capture   {doc['capture']}",
             f"rate      {doc['fs_hz']:g} Hz ({doc['fs_source']}), {doc['duration_s']:g} s"
             + _window(doc)]
    lines += [_pair_line(p) for p in doc["pairs"]]
    if doc["error"]:
        return stack(ch, "", *lines, f"analysed  none: {error or doc['error']}")
    c, per = doc["conditioning"], doc.get("per", "rev")
    lines += [
        f"channel   {doc['channel']} (* above): {doc['chosen_because']}",
        f"levels    {c['low_v']:.4g} V / {c['high_v']:.4g} V, threshold {c['threshold_v']:.4g} V, "
        f"hysteresis {c['hysteresis_v']:.4g} V",
        f"edges     {doc['edges']} {c['edge']}, glitches rejected {c['glitches_rejected']}",
        f"pulses    {doc['edge_rate_hz']:.6g} per s from the first edge to the last"
        + (f", about {doc['speed_rev_s']:.6g} {per_text('rev/s', per)} at pul {doc['pul']}"
           f"{_per_words(doc)}" if doc.get("pul") else
           f" (give --pul for {per_text('rev/s', per)})")]
    block = _signed(doc)
    if doc["quality"]:
        lines.append(quality_line(doc["quality"], per).replace("quality  ", "quality   "))
    elif block:
        lines.append(decode_line(doc))
    stops = stops_line((doc["quality"] or block or {}).get("stops"))
    if stops:
        lines.append(stops.replace("stops    ", "stops     "))
    return stack(ch, "", *lines)


def _pair_line(p: dict) -> str:
    """One suggested pair of ``info`` (or a line it does not pair: an enable)."""
    a, b = p["channels"][:2]
    if p["kind"] in ("step-dir", "gray"):
        return f"pair      --{p['kind']} {','.join(p['channels'])}? {p['why']}"
    if p["kind"] == "enable":
        return f"enable    {b} beside {a}, an enable? {p['why']}"
    return f"pair      --quadrature x4 --channel-a {a} --channel-b {b}? {p['why']}"


def _analysed(doc: dict) -> list[str]:
    """The channel names analysed: one, or a pair's."""
    block = _signed(doc)
    return block["channels"] if block else [doc["channel"]]


def sweep_summary(summary: list):
    """The table of :func:`encspeed_cli.batch.summary.summary`: per dt x k x method the
    captures, the worst and the median max |err|, how many exceed their sampled bound (the
    reference's own error counted in) and, where it is at least 10 % of the bound it checks,
    the reference's own error as a share of that bound."""
    shares = any(g.get("reference_share") is not None for g in summary)
    table = Table(title="sweep summary")
    names = ["dt ms", "k", "method", "captures", "worst max |err| %", "median max |err| %",
             "over sampled bound"] + (["ref error / bound"] if shares else [])
    for name in names:
        table.add_column(name, justify="left" if name == "method" else "right",
                         no_wrap=name == "method", min_width=13 if name == "method" else None)
    for g in summary:
        share = g.get("reference_share")
        table.add_row(f"{g['dt_s'] * 1e3:g}", str(g["k"]), g["method"], str(g["captures"]),
                      _fmt(g["worst"], ".4f", 100), _fmt(g["median"], ".4f", 100),
                      "—" if g["over_sampled_bound"] is None else str(g["over_sampled_bound"]),
                      *([_share(share)] if shares else []))
    return table



def bounds_list_table(bl, rows: list, per: str = "rev"):
    """The long table of a BoundsList: dt (ms), k, speed (``per`` units per second), method
    and the method's paper and sampled bound (%), one row per pair, speed and method
    (``rows`` as :func:`~encspeed_cli.report.documents.bounds_list_rows` gives them)."""
    table = new_table(["dt ms", "k", per_text("rev/s", per), ("method", "left"), "paper %",
                       "sampled %"])
    methods = bl.tables[0].methods
    for row in rows:
        for m in methods:
            table.add_row(f"{row['dt_s'] * 1e3:g}", str(row["k"]), f"{row['speed_rev_s']:g}", m,
                          _fmt(row[f"{m}.paper"], ".4g", 100),
                          _fmt(row[f"{m}.sampled"], ".4g", 100))
    return table


#: The columns of a regression's drift, in the order of every form it is shown in.
DRIFT_COLUMNS = ("case", "field", "expected", "got", "tolerance")


def drift_cells(row) -> list[str]:
    """A drifted field ``(case, field, expected, got, tolerance)`` as the texts shown: a
    float as Python writes it back exactly (``repr``), None as ``null``, and the tolerance
    ``exact`` or the relative tolerance."""
    case, field, expected, got, tolerance = row
    return [str(case), str(field), _drift_value(expected), _drift_value(got),
            "exact" if tolerance is None else repr(float(tolerance))]


def _drift_value(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value)) if isinstance(value, float) else str(value)


def drift_lines(drift: list) -> str:
    """A regression's drift for a pipe or a file: a header line, then one line per field,
    the columns of :data:`DRIFT_COLUMNS` separated by tabs (no other tab or newline in a
    cell: they are replaced by spaces), whatever the width."""
    def clean(text):
        return text.replace("\t", " ").replace("\n", " ").replace("\r", " ")

    return "".join("\t".join(clean(c) for c in cells) + "\n"
                   for cells in [list(DRIFT_COLUMNS), *map(drift_cells, drift)])


def _share(share) -> str:
    """The reference's own error as a share of a bound, for the sweep summary."""
    if share is None:
        return ""
    return "over 1000 %" if share > 10 else f"up to {share * 100:.0f} %"


def drift_table(drift: list, update: bool):
    """The fields a regression found changed: case, field, expected, got, tolerance."""
    table = new_table(DRIFT_COLUMNS, title="changed" if update else "drift", justify="left")
    for column in table.columns[:2]:
        column.no_wrap = True
    for row in drift:
        table.add_row(*drift_cells(row))
    return table


def drift_width(drift: list) -> int:
    """The columns :func:`drift_table` takes with no cell wrapped (its title aside)."""
    cells = [list(DRIFT_COLUMNS), *map(drift_cells, drift)]
    return sum(max(len(line) for row in cells for line in row[i].split("\n")) + 2
               for i in range(len(DRIFT_COLUMNS))) + len(DRIFT_COLUMNS) - 1


def drift_blocks(drift: list, update: bool):
    """The drift of :func:`drift_table` as one block per field, for a terminal too narrow for
    the table: each of the field's columns on a line of its own, its name first, so that no
    value is ever shown apart from its case and field."""
    parts = [f"{'changed' if update else 'drift'}: {len(drift)} fields"]
    for row in drift:
        parts += ["", *(f"{name:<10} {cell}" for name, cell in zip(DRIFT_COLUMNS,
                                                                  drift_cells(row)))]
    return stack(*parts)
