"""Rendering for the terminal and for files, by rich: tables and text as plain text, styled
on a terminal, fitted to its width; progress bars."""

from __future__ import annotations

import io
import sys


def fmt_value(value, spec: str, scale: float = 1.0) -> str:
    """``value * scale`` formatted with ``spec``; an em dash for None."""
    return "—" if value is None else format(value * scale, spec)


def render_text(renderable, width: int = 132) -> str:
    """A table, stack or rich renderable as plain text (no colour), for files and pipes."""
    from rich.console import Console

    buffer = io.StringIO()
    console = Console(file=buffer, width=width, color_system=None, force_terminal=False)
    console.print(narrow(renderable, console))
    return buffer.getvalue()


def print_rich(renderable) -> None:
    """Print to stdout: styled on a terminal, plain and wide in a pipe."""
    if sys.stdout.isatty():
        from rich.console import Console

        console = Console()
        console.print(narrow(renderable, console))
    else:
        sys.stdout.write(render_text(renderable))


def narrow(renderable, console):
    """``renderable`` (made a rich one) as it is where its tables fit ``console``'s width; a
    table that does not fit (rich would cut its numbers with an ellipsis) becomes one block
    per row, each cell on a line of its own under its header's name. Nested in a Group too."""
    from rich.console import Group
    from rich.table import Table

    from encspeed_cli.report.plain import to_rich

    renderable = to_rich(renderable)
    if isinstance(renderable, Group):
        return Group(*[narrow(r, console) for r in renderable.renderables])
    if not isinstance(renderable, Table):
        return renderable
    if _whole(renderable, console.width):
        return renderable
    parts = _split(renderable, console.width)
    if parts:
        return Group(*[p for i, t in enumerate(parts) for p in ([""] if i else []) + [t]])
    columns = renderable.columns
    grid = Table.grid(padding=(0, 2))
    grid.add_column(justify="left", style="bold")
    grid.add_column(justify="left")
    cells = [list(c.cells) for c in columns]  # rich's public view of a column's cells
    for i in range(max(map(len, cells), default=0)):
        if i:
            grid.add_row("", "")
        for column, values in zip(columns, cells):
            grid.add_row(str(column.header).replace("\n", " "),
                         values[i] if i < len(values) else "")
    return Group(*([renderable.title] if renderable.title else []), grid)


def _split(table, width: int) -> list | None:
    """The table as several narrower ones, each with the first column (what a row is) and
    as many of the next as fit ``width`` unwrapped, in order; None when one column alone
    does not fit."""
    first, rest = table.columns[0], table.columns[1:]
    groups, current = [], []
    for column in rest:
        if current and _natural(_with(table, [first, *current, column])) > width:
            groups.append(current)
            current = []
        current.append(column)
    groups.append(current)
    parts = [_with(table, [first, *g], title=not i) for i, g in enumerate(groups)]
    return parts if len(parts) > 1 and all(_whole(p, width) for p in parts) else None


def _with(table, columns, title: bool = True):
    """A copy of ``table`` with only ``columns`` (and its title only if ``title``)."""
    import copy

    out = copy.copy(table)
    out.columns = [copy.copy(c) for c in columns]
    out.title = table.title if title else None
    return out


def _natural(table) -> int:
    """The columns ``table`` takes with no cell wrapped."""
    from rich.console import Console

    console = Console(file=io.StringIO(), width=10_000, color_system=None)
    return console.measure(table).maximum


def _whole(table, width: int) -> bool:
    """Whether ``table`` shows every character of its cells at ``width`` columns (rich
    marks a cut cell with an ellipsis, which no cell of encspeed's holds). A table whose
    natural width fits is whole without being drawn (drawing a sweep's summary to look
    for an ellipsis cost as much as printing it)."""
    from rich.console import Console

    if _fits(table, width) or _natural(table) <= width:
        return True
    buffer = io.StringIO()
    Console(file=buffer, width=width, color_system=None, force_terminal=False).print(table)
    return "…" not in buffer.getvalue()


def _fits(table, width: int) -> bool:
    """Whether a bound on the width ``table`` takes unwrapped is within ``width``: every
    cell, header and the title counted as written (markup only shortens them), with the
    padding on both sides of every column and a rule between and around them all."""
    from rich.cells import cell_len

    if not isinstance(table.padding, tuple) or len(table.padding) != 4:
        return False
    pad = table.padding[1] + table.padding[3]
    total = len(table.columns) + 1
    for column in table.columns:
        texts = [column.header, *column.cells]
        if not all(isinstance(t, str) for t in texts):
            return False
        total += pad + max(max(cell_len(line) for text in texts for line in text.split("\n")),
                           column.width or 0, column.min_width or 0)
    title = table.title
    return isinstance(title, (str, type(None))) and cell_len(title or "") <= width and \
        total <= width and (table.min_width or 0) <= width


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
    return _RichProgress(total, label) if sys.stderr.isatty() else _NoProgress()
