"""Rows, series and tables, written to CSV, JSON or HDF5 and read back (docs/schemas.md).

One writer per kind of output: :func:`rows_csv` for any rows as CSV text, :func:`write_rows`
and :func:`read_rows` for a sweep's rows in every format, :func:`write_series` for every
estimate of every method, and :func:`_write_h5_groups` as the one HDF5 table writer both use.
"""

from __future__ import annotations

import csv
import io
import json
import os

import numpy as np

from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.files import atomic_output, kind_for, write_hdf5
from encspeed_cli.report import ROWS_FORMATS, SERIES_FORMATS

SWEEP_SCHEMA = "encspeed.sweep/1"
SERIES_SCHEMA = "encspeed.series/1"
#: The columns of a sweep row, in order.
SWEEP_FIELDS = ("capture", "voltage_v", "dt_s", "k", "method", "reference_rev_s",
                "reference_method", "count", "mean_rev_s", "min_rev_s", "max_rev_s",
                "max_abs_rel_error", "mean_rel_error", "bound_rel_error",
                "bound_sampled_rel_error", "omega_lim_rev_s", "fs_hz", "channel", "edges",
                "edges_used", "rms_rel_error", "max_abs_rel_error_when_known", "mean_delay_s",
                "segment", "segment_start_s", "segment_end_s")
_INTS = ("k", "count", "edges", "edges_used", "segment")
_STRS = ("capture", "method", "reference_method", "channel", "per")


def per_line(per: str = "rev") -> str:
    """The first line of a CSV file whose rev is another unit: ``# per = mm`` (none for
    rev); the (time, speed) reference reader skips ``#`` lines."""
    return "" if per == "rev" else f"# per = {per}\n"


def sweep_fields(rows: list = (), per: str = "rev") -> tuple:
    """The columns of sweep rows: :data:`SWEEP_FIELDS`, and ``per`` last when the rows (or
    ``per``) count in another unit than rev."""
    other = per != "rev" or any("per" in row for row in rows[:1])
    return SWEEP_FIELDS + ("per",) * other


def rows_csv(rows: list[dict], fields=None, header: bool = True) -> str:
    """Rows of dicts as CSV text (with its ``header`` line); None becomes an empty cell."""
    fields = list(fields or (rows[0].keys() if rows else []))
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    if header:
        writer.writerow(fields)
    writer.writerows([["" if (v := row.get(k)) is None else v for k in fields] for row in rows])
    return buffer.getvalue()


def _write_h5_groups(path: str, schema: str, groups: dict, per: str = "rev") -> None:
    """The one HDF5 table writer: ``groups`` maps a group name to its columns (name ->
    array, or list of str for variable-length strings); a ``per`` attribute beside the
    schema when the rev is another unit. Written atomically."""
    import h5py

    def fill(f):
        f.attrs["schema"] = schema
        if per != "rev":
            f.attrs["per"] = per
        for group, columns in groups.items():
            g = f.create_group(group)
            for name, values in columns.items():
                if isinstance(values, list):
                    values = np.array(values, dtype=h5py.string_dtype())
                g.create_dataset(name, data=values)

    write_hdf5(path, fill)


def rows_text(rows: list, fmt: str, failed=(), skipped=()) -> str:
    """A sweep's rows as the text of a ``.csv`` or ``.json`` rows file (the JSON with its
    failures and skipped files), for a file or standard output."""
    return "".join(_pieces(rows, fmt, failed, skipped, {}))


def _pieces(rows: list, fmt: str, failed, skipped, blocks: dict):
    """The text of a ``.csv`` or ``.json`` rows file in pieces, each capture's CSV lines taken
    from ``blocks`` (capture -> (its rows, their text), :func:`_block_text`) when they are the
    very rows given, in the same order, else encoded here; the JSON by ``json`` at once."""
    if fmt == "csv":
        yield rows_csv([], sweep_fields(rows))
        for _, _, text in _capture_texts(rows, blocks):
            yield text
        return
    yield json.dumps({"schema": SWEEP_SCHEMA, "rows": rows,
                      "failed": [{"capture": c, "error": str(e)} for c, e in failed],
                      "skipped": list(skipped)}, indent=1) + "\n"


def _capture_texts(rows: list, blocks: dict):
    """``(capture, its rows, their text)`` for each run of consecutive rows of one capture:
    the text from ``blocks`` when it holds those very rows (the same objects, in the same
    order), else encoded here."""
    i, n = 0, len(rows)
    while i < n:
        capture, j = rows[i]["capture"], i + 1
        while j < n and rows[j]["capture"] == capture:
            j += 1
        group = rows[i:j]
        kept = blocks.get(capture)
        if kept is not None and len(kept[0]) == len(group) and all(
                a is b for a, b in zip(kept[0], group)):
            yield capture, group, kept[1]
        else:
            yield capture, group, _block_text(group)
        i = j


def _block_text(rows: list) -> str:
    """The rows of one capture as CSV lines, as they stand in a rows file."""
    return rows_csv(rows, sweep_fields(rows), header=False)


def write_rows(path: str, rows: list, failed=(), skipped=(), blocks=None) -> None:
    """A sweep's rows (and, in JSON, its failures and skipped files) in the format of the
    extension, atomically.

    Parameters
    ----------
    path : str
        ``.csv``, ``.json``, ``.h5`` or ``.hdf5``.
    rows : list of dict
        Rows with :data:`SWEEP_FIELDS`.
    failed : iterable of (capture, message)
    skipped : iterable of str
    blocks : dict, optional
        Text already encoded for some captures' rows (:class:`RowsLog`).
    """
    fmt = kind_for(path, ROWS_FORMATS)
    if fmt in ("csv", "json"):
        with atomic_output(path, mode="w") as f:
            for piece in _pieces(rows, fmt, failed, skipped, blocks or {}):
                f.write(piece)
    else:
        fields = sweep_fields(rows)
        table = zip(*[list(map(r.get, fields)) for r in rows]) if rows else [()] * len(fields)
        columns = {}
        for name, values in zip(fields, table):  # None is NaN in a float array
            columns[name] = [str(v) for v in values] if name in _STRS else np.array(
                values, dtype=np.float64)
        _write_h5_groups(path, SWEEP_SCHEMA, {"rows": columns})


class RowsLog:
    """A sweep's output while it runs, at a constant cost per finished capture.

    CSV: the header (and any rows kept by a resume) first, then each capture's rows appended
    in one write, so a killed sweep leaves a CSV of whole captures. JSON and HDF5 cannot be
    appended safely: each capture's rows (or its failure) go, in one write, to a journal
    beside the output (``FILE.journal``, a JSON object per line), which a killed sweep leaves
    behind. :meth:`close` writes the output once, rows in order, and removes the journal;
    ``--resume`` reads the journal when there is one, else the output.

    Each capture's rows are encoded once, when they are added (CSV and JSON): :meth:`close`
    puts the texts together (0.25 s of each format's 19 200 rows of 600 captures, encoded
    again at the end before). Rows added are final: the same row objects, unchanged, or
    other ones, which :meth:`close` encodes again.

    Parameters
    ----------
    path : str
        ``.csv``, ``.json``, ``.h5`` or ``.hdf5``.
    rows : list of dict
        Rows already finished (kept by a resume).
    per : str
        What the rows' rev is (``per`` column when not rev).
    """

    def __init__(self, path: str, rows: list, per: str = "rev"):
        from encspeed_cli.base.files import write_text

        self.path, self.kind = path, kind_for(path, ROWS_FORMATS)
        self.journal = journal_path(path)
        #: capture -> (its rows, their CSV lines): encoded once, here while the sweep runs,
        #: and put together by :meth:`close`.
        self.blocks: dict = {}
        if self.kind == "csv":
            write_text(path, rows_csv([], sweep_fields(rows, per)) + self._keep(rows))
        else:
            write_text(self.journal, json.dumps({"rows": rows}) + "\n" if rows else "")

    def add(self, rows: list, failed=None) -> None:
        """One finished capture: its ``rows`` (in their order in the output), or its failure
        ``(capture, message)``."""
        from encspeed_cli.base.files import append_record

        if self.kind == "csv":
            if rows:
                append_record(self.path, self._keep(rows))
            return
        record = json.dumps({"failed": list(failed)} if failed is not None else
                            {"rows": rows})
        append_record(self.journal, record + "\n")

    def _keep(self, rows: list) -> str:
        """The CSV lines of ``rows``, encoded capture by capture and kept in :attr:`blocks`."""
        texts = []
        for capture, group, text in _capture_texts(rows, {}):
            self.blocks[capture] = (group, text)
            texts.append(text)
        return "".join(texts)

    def close(self, rows: list, failed=(), skipped=()) -> None:
        """The finished output, rows in order, written once; the journal removed."""
        write_rows(self.path, rows, failed, skipped, self.blocks)
        if os.path.exists(self.journal):
            os.remove(self.journal)


def journal_path(path: str) -> str:
    """The journal of a JSON or HDF5 sweep output (:class:`RowsLog`)."""
    return path + ".journal"


def read_journal(path: str) -> list[dict]:
    """The rows in the journal of a sweep output (none when there is no journal); a last line
    cut short by a kill is left out."""
    journal = journal_path(path)
    if not os.path.exists(journal):
        return []
    rows = []
    with open(journal) as f:
        for line in f:
            try:
                rows.extend(json.loads(line).get("rows", []))
            except (ValueError, AttributeError, TypeError):
                break
    return checked_rows(journal, rows)


def read_rows(path: str) -> list[dict]:
    """The rows of a sweep output (for ``resume`` and for plotting a finished sweep)."""
    fmt = kind_for(path, ROWS_FORMATS)
    try:
        if fmt == "json":
            with open(path) as f:
                rows = json.load(f)["rows"]
        elif fmt == "csv":
            with open(path, newline="") as f:
                rows = [_typed(row) for row in csv.DictReader(f)]
        else:
            rows = _read_h5_rows(path)
    except (OSError, KeyError, ValueError, TypeError, IndexError) as exc:
        raise InputError(f"{path}: not a readable sweep output ({type(exc).__name__}: {exc}); "
                         "remove it or use ", Param("force", "True")) from None
    return checked_rows(path, rows)


#: What every row of a sweep output has (and ``resume`` reads).
ROW_KEYS = ("capture", "dt_s", "k", "method")


def checked_rows(path: str, rows) -> list[dict]:
    """``rows`` if they are a list of rows with :data:`ROW_KEYS`, else an InputError that
    says what was expected."""
    if not isinstance(rows, list) or not all(
            isinstance(r, dict) and all(k in r for k in ROW_KEYS) for r in rows):
        raise InputError(f"{path}: not a sweep output: expected rows with "
                         f"{', '.join(ROW_KEYS)}; remove it or use ", Param("force", "True"))
    return rows


def _read_h5_rows(path: str) -> list[dict]:
    import h5py

    with h5py.File(path, "r") as f:
        g = f["rows"]
        columns = {name: g[name][()] for name in g}
    n = len(next(iter(columns.values()))) if columns else 0
    rows = []
    for i in range(n):
        row = {}
        for name, col in columns.items():
            v = col[i]
            v = v.decode() if isinstance(v, bytes) else v
            row[name] = None if isinstance(v, (float, np.floating)) and np.isnan(v) else (
                v.item() if isinstance(v, np.generic) else v)
        rows.append(_typed(row))
    return rows


def _typed(row: dict) -> dict:
    out = {}
    for key, value in row.items():
        if key in _STRS:
            out[key] = value
        elif value in ("", None):
            out[key] = None
        else:
            out[key] = int(float(value)) if key in _INTS else float(value)
    return out


def write_series(path: str, estimates: dict, fs: float, origin_s: float = 0.0,
                 per: str = "rev") -> None:
    """Every estimate of every method: CSV long form (``method,time_s,speed_rev_s``) or HDF5
    (one group per method with ``time_s`` and ``speed_rev_s``), by extension. Where honest
    zero speed added bounds, a ``bound_rev_s`` column (dataset) holds each one (the estimate
    reads 0 at rest beside it), empty (NaN) at measured estimates.

    Parameters
    ----------
    path : str
    estimates : dict of str -> Estimates
    fs : float
        Sample rate, Hz (estimate times are samples).
    origin_s : float
        The time of sample 0 in the file, s (a window's start): added to every time.
    per : str
        What a rev is: when not rev, the CSV's first line ``# per = mm`` (:func:`per_line`),
        the HDF5 file's ``per`` attribute.
    """
    fmt = kind_for(path, SERIES_FORMATS)
    bounded = any(est.bound is not None for est in estimates.values())
    if fmt == "hdf5":
        _write_h5_groups(path, SERIES_SCHEMA, {
            name: {"time_s": origin_s + est.time / fs, "speed_rev_s": est.speed,
                   **({"bound_rev_s": _bounds(est)} if bounded else {})}
            for name, est in estimates.items()}, per)
        return
    with atomic_output(path, mode="w") as f:
        f.write(per_line(per) + "method,time_s,speed_rev_s"
                + (",bound_rev_s\n" if bounded else "\n"))
        for name, est in estimates.items():
            if not len(est):
                continue
            if bounded:
                text = np.char.mod("%.17g", _bounds(est))
                columns = np.column_stack([np.char.mod("%.10g", origin_s + est.time / fs),
                                           np.char.mod("%.17g", est.speed),
                                           np.where(text == "nan", "", text)])
                np.savetxt(f, columns, fmt=f"{name},%s,%s,%s")
            else:
                np.savetxt(f, np.column_stack([origin_s + est.time / fs, est.speed]),
                           fmt=f"{name},%.10g,%.17g")


def _bounds(est) -> np.ndarray:
    """A method's bounds at every estimate (NaN where measured)."""
    return np.full(len(est), np.nan) if est.bound is None else est.bound


def write_position(path: str, ticks: np.ndarray, counts: np.ndarray, fs: float,
                   angle: float, origin_s: float = 0.0, signed: bool = True,
                   per: str = "rev") -> None:
    """A run's position at every dt tick as CSV:
    ``time_s,position_counts,position_rev,signed`` (counts: the run's events, x4/x2/x1
    quadrature events or steps, ``angle`` rev each, a rev one ``per`` unit, said on a first
    line ``# per = mm`` when not rev; ``signed`` false for one channel, whose count only
    grows: the distance travelled, not where the shaft is)."""
    flag = "true" if signed else "false"
    with atomic_output(path, mode="w") as f:
        f.write(per_line(per) + "time_s,position_counts,position_rev,signed\n")
        for t, c in zip((origin_s + ticks / fs).tolist(), counts.tolist()):
            f.write(f"{t:.10g},{c},{c * angle:.12g},{flag}\n")
