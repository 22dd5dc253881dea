"""Output of results: every kind of output the tool writes, and the checks made before work.

* :mod:`~encspeed_cli.report.plain`: what a table holds, drawn as rich draws it, without rich;
* :mod:`~encspeed_cli.report.console`: rich rendering, plain text for pipes, progress bars;
* :mod:`~encspeed_cli.report.tables`: each command's tables and one-line summaries;
* :mod:`~encspeed_cli.report.documents`: each command's report as table, CSV or JSON text;
* :mod:`~encspeed_cli.report.rows`: rows, series and tables written to and read back from
  CSV, JSON and HDF5 (the one HDF5 table writer);
* :mod:`~encspeed_cli.report.figures`: the figures, and
  :mod:`~encspeed_cli.report.speed_figure` the estimate's (steady or moving);
* :mod:`~encspeed_cli.report.outputs`: what each command writes, in one call.

Nothing here computes; every function formats what the library produced. Every file is
written through :func:`encspeed_cli.base.files.atomic_output`. The dictionaries below are the one
list of output kinds by extension; the command line's help and refusals read them.
"""

from __future__ import annotations

import os

from encspeed_cli.errors import InputError, Param
from encspeed_cli.base.files import check_writable, extension, kind_for

#: The report of ``estimate``, ``bounds``: format by extension.
REPORT_FORMATS = {".json": "json", ".csv": "csv", ".txt": "table"}
#: Every estimate of ``estimate --series``.
SERIES_FORMATS = {".csv": "csv", ".h5": "hdf5", ".hdf5": "hdf5"}
#: A signed run's position at every dt tick.
POSITION_FORMATS = {".csv": "csv"}
#: The rows of a sweep.
ROWS_FORMATS = {".csv": "csv", ".json": "json", ".h5": "hdf5", ".hdf5": "hdf5"}
#: Figures (matplotlib writes them).
FIGURE_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}


def check_outputs(report: str | None = None, series: str | None = None,
                  rows: str | None = None, figure: str | None = None, force: bool = False,
                  replace: tuple = (), position: str | None = None,
                  inputs: tuple = (), moves: str | None = None) -> None:
    """Check every output path before any work, so a refusal changes nothing.

    Parameters
    ----------
    report, series, rows, figure, position, moves : str, optional
        Paths of each kind; their extension must name a format of that kind.
    force : bool
        Replace existing files.
    replace : tuple of str
        Paths that may exist whatever ``force`` says (a sweep's rows with ``resume``).
    inputs : tuple of str
        The files being read: no output may be one of them, even with ``force``.
    """
    given = [p for p in (report, series, rows, figure, position, moves) if p]
    seen = {}
    for path in given:
        real = os.path.realpath(path)
        if real in seen:
            raise InputError(f"{path} is given for two outputs ({seen[real]} and {path}): "
                             f"each output needs a file of its own")
        seen[real] = path
    for path in inputs:
        if path and os.path.realpath(path) in seen:
            raise InputError(f"{path} is the capture being read: an output cannot replace it, "
                             "even with ", Param("force", "True"), "; choose another name")
    for path, kinds in ((report, REPORT_FORMATS), (series, SERIES_FORMATS),
                        (rows, ROWS_FORMATS), (position, POSITION_FORMATS),
                        (moves, POSITION_FORMATS)):
        if path:
            kind_for(path, kinds)
    if figure:
        check_figure_path(figure)
    check_writable([p for p in given if p not in replace], force)
    if rows and rows not in replace and not force and os.path.exists(rows + ".journal"):
        raise InputError(f"{rows}.journal holds the rows of a sweep that did not finish: "
                         "resume it (", Param("resume", "True"), "), or start again (",
                         Param("force", "True"), ")")


def check_figure_path(path: str) -> None:
    """Refuse a figure path whose extension matplotlib will not be asked to write."""
    if extension(path) not in FIGURE_FORMATS:
        raise InputError(f"{path}: figures are {', '.join(FIGURE_FORMATS)}")
