"""Output of results: rich tables, CSV and JSON documents, series files.

Nothing here computes; every function formats what :mod:`encspeed_cli.analysis` produced.
Files are written through :func:`~encspeed_cli.io.common.atomic_output`.
"""

from __future__ import annotations

import csv
import io
import json
import os

import numpy as np

from encspeed_cli.errors import InputError
from encspeed_cli.io.common import atomic_output
from encspeed_cli.units import to_unit

#: Output formats of ``estimate`` by file extension.
EXTENSION_FORMATS = {".json": "json", ".csv": "csv", ".txt": "table"}


def format_for_output(path: str, extensions: dict = EXTENSION_FORMATS) -> str:
    """The output format an output path's extension names."""
    ext = os.path.splitext(path)[1].lower()
    if ext not in extensions:
        raise InputError(f"{path}: unknown output extension {ext or '(none)'!r}; use "
                         f"{', '.join(extensions)}")
    return extensions[ext]


def check_writable(paths, force: bool) -> None:
    """Refuse, before any work, outputs that exist (without ``force``) or cannot be made."""
    for path in paths:
        if not path:
            continue
        if os.path.isdir(path):
            raise InputError(f"{path}: is a folder; give a file name")
        if os.path.exists(path) and not force:
            raise InputError(f"{path} exists: add --force to replace it, or choose another name")
        folder = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(folder):
            raise InputError(f"{path}: folder {folder} does not exist")


def _fmt(value, spec: str, scale: float = 1.0) -> str:
    return "—" if value is None else format(value * scale, spec)


def estimate_table(result, units: str = "rev/s"):
    """A rich renderable (header and per-method table) for an EstimateResult."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    doc = result.as_json()
    p, ref = result.pulses, doc["reference"]
    lines = [
        f"capture  {doc['capture']}  channel {doc['channel']}  "
        f"{doc['fs_hz']:g} Hz ({doc['fs_source']})  {doc['duration_s']:g} s",
        f"levels   {p.low:.3f} V / {p.high:.3f} V  threshold {p.threshold:.3f} V  "
        f"hysteresis {p.hysteresis:.3f} V  {p.edge} edges {doc['edges']}"
        + (f"  glitches rejected {p.glitches}" if doc["conditioning"]["min_pulse_s"] else ""),
        f"run      pul {doc['pul']}  k {doc['k']}  dt {doc['dt_s']:g} s  "
        f"edges used {doc['edges_used']}  omega_lim {to_unit(doc['omega_lim_rev_s'], units):.6g} "
        f"{units}",
        f"reference {to_unit(ref['speed_rev_s'], units):.6g} {units} ({ref['method']}"
        + (f", dt {ref['dt_s']:g} s)" if ref["dt_s"] else ")"),
        quality_line(doc["quality"]) if doc["quality"] else quadrature_line(doc["quadrature"]),
    ]
    table = Table(show_edge=False, pad_edge=False, header_style="bold")
    table.add_column("method", justify="left", no_wrap=True, min_width=13)
    for name, justify in (("estimates", "right"), (f"mean {units}", "right"),
                          (f"min {units}", "right"), (f"max {units}", "right"),
                          ("max |err| %", "right"), ("mean err %", "right"),
                          ("paper bound %", "right"), ("sampled bound %", "right")):
        table.add_column(name, justify=justify)
    for row in doc["estimates"]:
        speeds = [None if row[k] is None else to_unit(row[k], units)
                  for k in ("mean_rev_s", "min_rev_s", "max_rev_s")]
        table.add_row(row["method"], str(row["count"]), *[_fmt(s, ".6g") for s in speeds],
                      _fmt(row["max_abs_rel_error"], ".4f", 100),
                      _fmt(row["mean_rel_error"], "+.4f", 100),
                      _fmt(row["bound_rel_error"], ".4f", 100),
                      _fmt(row["bound_sampled_rel_error"], ".4f", 100))
    return Group(*[Text(line) for line in lines], Text(""), table)


def render_text(renderable, width: int = 132) -> str:
    """A rich renderable as plain text (no colour), for files and pipes."""
    from rich.console import Console

    buffer = io.StringIO()
    Console(file=buffer, width=width, color_system=None, force_terminal=False).print(renderable)
    return buffer.getvalue()


def print_rich(renderable) -> None:
    """Print to stdout: styled on a terminal, plain and wide in a pipe."""
    from rich.console import Console

    import sys

    if sys.stdout.isatty():
        Console().print(renderable)
    else:
        sys.stdout.write(render_text(renderable))


def estimate_csv(result) -> str:
    """One CSV row per method with the capture's figures repeated on each row."""
    doc = result.as_json()
    head = {"capture": doc["capture"], "channel": doc["channel"], "fs_hz": doc["fs_hz"],
            "duration_s": doc["duration_s"], "edges": doc["edges"],
            "edges_used": doc["edges_used"], "pul": doc["pul"], "k": doc["k"],
            "dt_s": doc["dt_s"], "omega_lim_rev_s": doc["omega_lim_rev_s"],
            "reference_method": doc["reference"]["method"],
            "reference_rev_s": doc["reference"]["speed_rev_s"]}
    return rows_csv([{**head, **row} for row in doc["estimates"]])


def rows_csv(rows: list[dict], fields=None) -> str:
    """Rows of dicts as CSV text; None becomes an empty cell."""
    fields = list(fields or (rows[0].keys() if rows else []))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n",
                            extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in fields})
    return buffer.getvalue()


def estimate_text(result, fmt: str, units: str) -> str:
    """The estimate report in ``fmt`` (``table``, ``csv`` or ``json``) as text."""
    if fmt == "json":
        return json.dumps(result.as_json(), indent=2) + "\n"
    if fmt == "csv":
        return estimate_csv(result)
    return render_text(estimate_table(result, units))


def write_text(path: str, text: str) -> None:
    """Write text atomically."""
    with atomic_output(path, mode="w") as f:
        f.write(text)


def write_series(path: str, estimates: dict, fs: float) -> None:
    """Every estimate of every method: CSV long form (``method,time_s,speed_rev_s``) or HDF5
    (one group per method with ``time_s`` and ``speed_rev_s``), by extension."""
    ext = os.path.splitext(path)[1].lower()
    if ext in (".h5", ".hdf5"):
        import h5py

        with atomic_output(path, mode=None) as tmp:
            with h5py.File(tmp, "w") as f:
                f.attrs["schema"] = "encspeed.series/1"
                for name, est in estimates.items():
                    g = f.create_group(name)
                    g.create_dataset("time_s", data=est.time / fs)
                    g.create_dataset("speed_rev_s", data=est.speed)
        return
    if ext != ".csv":
        raise InputError(f"{path}: series files are .csv or .h5/.hdf5")
    with atomic_output(path, mode="w") as f:
        f.write("method,time_s,speed_rev_s\n")
        for name, est in estimates.items():
            if len(est):
                np.savetxt(f, np.column_stack([est.time / fs, est.speed]),
                           fmt=f"{name},%.10g,%.17g")


class _NoProgress:
    def __enter__(self):
        return lambda: None

    def __exit__(self, *exc):
        return False


class _RichProgress:
    def __init__(self, total: int, label: str):
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        self.progress = Progress("[progress.description]{task.description}", BarColumn(),
                                 MofNCompleteColumn(), TimeRemainingColumn(),
                                 console=Console(stderr=True), transient=True)
        self.total, self.label = total, label

    def __enter__(self):
        self.progress.start()
        task = self.progress.add_task(self.label, total=self.total)
        return lambda: self.progress.advance(task)

    def __exit__(self, *exc):
        self.progress.stop()
        return False


def progress_bar(total: int, label: str):
    """A rich progress bar on stderr when it is a terminal; otherwise quiet."""
    import sys

    return _RichProgress(total, label) if sys.stderr.isatty() else _NoProgress()


def sweep_summary(rows: list):
    """Per dt x k x method: captures, worst max |err|, and how many exceed the sampled bound."""
    from rich.table import Table

    groups: dict = {}
    for r in rows:
        groups.setdefault((r["dt_s"], r["k"], r["method"]), []).append(r)
    table = Table(title="sweep summary", show_edge=False, header_style="bold")
    for name in ("dt ms", "k", "method", "captures", "worst max |err| %", "median max |err| %",
                 "over sampled bound"):
        table.add_column(name, justify="left" if name == "method" else "right",
                         no_wrap=name == "method", min_width=13 if name == "method" else None)
    for (dt, k, method), group in groups.items():
        errs = sorted(r["max_abs_rel_error"] for r in group if r["max_abs_rel_error"] is not None)
        over = sum(1 for r in group if r["max_abs_rel_error"] is not None
                   and r["bound_sampled_rel_error"] is not None
                   and r["max_abs_rel_error"] > r["bound_sampled_rel_error"] * (1 + 1e-9))
        table.add_row(f"{dt * 1e3:g}", str(k), method, str(len(group)),
                      _fmt(errs[-1] if errs else None, ".4f", 100),
                      _fmt(errs[len(errs) // 2] if errs else None, ".4f", 100), str(over))
    return table


def bounds_text(table: dict, speeds, omega_lim: float, edges, fmt: str, pul: int, k: int,
                dt: float) -> str:
    """The bounds table (paper's and sampled, per method) in ``fmt``."""
    rows = []
    for i, w in enumerate(speeds):
        row = {"speed_rev_s": w}
        for method, b in table.items():
            for kind in ("paper", "sampled"):
                v = float(b[kind][i])
                row[f"{method}.{kind}"] = None if v != v else v
        rows.append(row)
    if fmt == "json":
        return json.dumps({"schema": "encspeed.bounds/1", "pul": pul, "k": k, "dt_s": dt,
                           "omega_lim_rev_s": omega_lim, "segment_edges_rev_s": edges,
                           "rows": rows}, indent=1) + "\n"
    if fmt == "csv":
        return rows_csv(rows)
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(show_edge=False, header_style="bold")
    t.add_column("rev/s", justify="right")
    for method in table:
        t.add_column(f"{method} %\npaper / sampled", justify="right")
    for row in rows:
        t.add_row(f"{row['speed_rev_s']:g}", *[
            f"{_fmt(row[f'{m}.paper'], '.4g', 100)} / {_fmt(row[f'{m}.sampled'], '.4g', 100)}"
            for m in table])
    shown = ", ".join(f"{e:.4g}" for e in edges[:12]) + (" ..." if len(edges) > 12 else "")
    head = Text(f"pul {pul}, k {k}, dt {dt:g} s: omega_lim {omega_lim:.6g} rev/s\n"
                f"segment edges in range (rev/s): {shown or 'none'}")
    return render_text(Group(head, Text(""), t), width=60 + 26 * len(table))


def design_text(rows: list, pul: int, lo: float, hi: float, target: float, fs: float,
                fmt: str) -> str:
    """The answer of ``bounds --target``: per k the smallest dt, and the recommendation."""
    best = min(rows, key=lambda r: (r["dt_s"], r["delay_s"])) if rows else None
    quickest = min(rows, key=lambda r: r["delay_s"]) if rows else None
    if fmt == "json":
        return json.dumps({"schema": "encspeed.design/1", "pul": pul, "speeds_rev_s": [lo, hi],
                           "target": target, "fs_hz": fs, "candidates": rows,
                           "smallest_dt": best, "shortest_delay": quickest}, indent=1) + "\n"
    if fmt == "csv":
        return rows_csv(rows)
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(show_edge=False, header_style="bold")
    for name in ("k", "dt", "samples", "regime", "worst paper %", "worst sampled %",
                 "delay ms"):
        t.add_column(name, justify="right")
    for r in rows:
        t.add_row(str(r["k"]), f"{r['dt_s'] * 1e3:.6g} ms", str(r["D"]), r["regime"],
                  f"{r['paper'] * 100:.4f}", f"{r['sampled'] * 100:.4f}",
                  f"{r['delay_s'] * 1e3:.4g}")
    if best is None:
        answer = (f"no dt keeps sync-harmonic under {target:.4g} on {lo:g}..{hi:g} rev/s at "
                  f"{fs:g} Hz with these k")
    else:
        answer = (f"smallest dt: {best['dt_s'] * 1e3:.6g} ms with k {best['k']} "
                  f"({best['regime']} speed everywhere, worst {max(best['paper'], best['sampled']) * 100:.3f} %, "
                  f"delay up to {best['delay_s'] * 1e3:.4g} ms); shortest delay: k {quickest['k']}, "
                  f"dt {quickest['dt_s'] * 1e3:.6g} ms, {quickest['delay_s'] * 1e3:.4g} ms")
    head = Text(f"sync-harmonic under {target * 100:g} % for {lo:g}..{hi:g} rev/s, pul {pul}, "
                f"fs {fs:g} Hz (both the paper's and the sampled bound)")
    return render_text(Group(head, Text(""), t, Text(""), Text(answer)), width=140)


def quadrature_line(q: dict) -> str:
    """One line of a quadrature decode: events each way, reversals, invalid transitions."""
    line = (f"quadrature {q['mode']} on {' '.join(q['channels'])}: {q['events_forward']} forward, "
            f"{q['events_backward']} backward, {q['reversals']} reversals, "
            f"{q['invalid_transitions']} invalid transitions")
    index = q.get("index")
    if index:
        line += (f"; index: {index['revolutions']} revolutions, {index['bad_revolutions']} not "
                 f"{index['expected_steps']} steps")
    return line


def quality_line(q: dict) -> str:
    """One line of diagnostics: duty, missed and extra pulses, pitch error."""
    parts = [f"duty {q['duty_cycle'] * 100:.1f} %" if q.get("duty_cycle") else "duty —",
             f"missed {q['missed_pulses']}"
             + (f" (put back {q['repaired_pulses']})" if q.get("repaired_pulses") is not None
                else ""),
             f"extra {q['extra_pulses']}"]
    pitch = q.get("pitch_error")
    if pitch:
        parts.append(f"pitch error rms {pitch['rms'] * 100:.2f} % max {pitch['max_abs'] * 100:.2f} % "
                     f"over {pitch['revolutions']} rev")
    return "quality  " + ", ".join(parts)


def info_table(doc: dict):
    """A rich renderable for ``encspeed info``."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    ch = Table(title="channels", show_edge=False, header_style="bold")
    for name in ("channel", "dtype", "gain V", "offset V", "samples"):
        ch.add_column(name)
    for c in doc["channels"]:
        ch.add_row(c["name"] + (" *" if c["name"] == doc["channel"] else ""), c["dtype"],
                   f"{c['gain']:g}", f"{c['offset']:g}", str(c["samples"]))
    c = doc["conditioning"]
    lines = [
        f"capture   {doc['capture']}",
        f"rate      {doc['fs_hz']:g} Hz ({doc['fs_source']}), {doc['duration_s']:g} s",
        f"channel   {doc['channel']} (* above)",
        f"levels    {c['low_v']:.4g} V / {c['high_v']:.4g} V, threshold {c['threshold_v']:.4g} V, "
        f"hysteresis {c['hysteresis_v']:.4g} V",
        f"edges     {doc['edges']} {c['edge']}, glitches rejected {c['glitches_rejected']}",
        f"pulses    {doc['edge_rate_hz']:.6g} per s"
        + (f", about {doc['speed_rev_s']:.6g} rev/s at pul {doc['pul']}" if doc.get("pul") else
           " (give --pul for rev/s)"),
        quality_line(doc["quality"]).replace("quality  ", "quality   "),
    ]
    return Group(ch, Text(""), *[Text(line) for line in lines])


def accel_text(rows: list, answers: dict, pul: int, dt: float, k: int, lo: float, hi: float,
               fmt: str) -> str:
    """The answer of ``bounds --accel`` in ``fmt``."""
    if fmt == "json":
        return json.dumps({"schema": "encspeed.accel/1", "pul": pul, "dt_s": dt, "k": k,
                           "speeds_rev_s": [lo, hi], "rows": rows,
                           "max_accel_rev_s2": answers}, indent=1) + "\n"
    if fmt == "csv":
        return rows_csv(rows)
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(show_edge=False, header_style="bold")
    for name in ("rev/s²", "estimates", "worst err / bound\n(cycle mean)", "beyond bound %",
                 "worst err / bound\n(speed when known)", "beyond bound %"):
        t.add_column(name, justify="right")
    for r in rows:
        t.add_row(f"{r['accel']:g}", str(r["estimates"]), f"{r['worst_ratio']:.3f}",
                  f"{r['out'] * 100:.2f}", f"{r['worst_now_ratio']:.3f}", f"{r['out_now'] * 100:.2f}")
    say = lambda a: "none of those tried" if a is None else f"up to {a:g} rev/s²"  # noqa: E731
    answer = (f"sync-harmonic stays within its bound as a measure of its cycle's mean speed "
              f"{say(answers['measured'])}, and as an estimate of the speed when it is known "
              f"{say(answers['now'])}")
    head = Text(f"pul {pul}, k {k}, dt {dt * 1e3:g} ms, speed swept {lo:g}..{hi:g} rev/s and back "
                f"at each acceleration (simulated, no imperfections)")
    return render_text(Group(head, Text(""), t, Text(""), Text(answer)), width=120)
