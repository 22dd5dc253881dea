"""What encspeed's tables hold: a :class:`Table` (a title, columns with a header and a
justification, rows of strings) and a :class:`Stack` (lines of text and tables, one under
the other) describe each command's report; :func:`to_rich` makes them rich's, which draws
them (:mod:`~encspeed_cli.report.console`)."""

from __future__ import annotations

import functools


class Column:
    """A column: its header (lines split at "\\n"), how its cells are justified ("left",
    "right", "center"), whether rich may wrap them, and its least width (characters)."""

    def __init__(self, header: str, justify: str = "right", no_wrap: bool = False,
                 min_width: int | None = None):
        self.header, self.justify, self.no_wrap, self.min_width = header, justify, no_wrap, \
            min_width
        self.cells: list = []


class Table:
    """A table with no outer edge and a bold header, as every table of encspeed is; with
    ``pad_edge`` False its first column has no space on the left and its last none on the
    right."""

    def __init__(self, title: str | None = None, pad_edge: bool = True):
        self.title, self.pad_edge = title, pad_edge
        self.columns: list[Column] = []

    def add_column(self, header: str, justify: str = "right", no_wrap: bool = False,
                   min_width: int | None = None) -> None:
        self.columns.append(Column(header, justify, no_wrap, min_width))

    def add_row(self, *cells: str) -> None:
        for column, cell in zip(self.columns, cells):
            column.cells.append(cell)

    @property
    def rows(self) -> int:
        return max((len(c.cells) for c in self.columns), default=0)


class Stack:
    """Lines of text and tables, one under the other."""

    def __init__(self, *parts):
        self.parts = parts


def to_rich(item):
    """The rich renderable of a :class:`Table` or :class:`Stack` (anything else as it is)."""
    if isinstance(item, Stack):
        from rich.console import Group
        from rich.text import Text

        return Group(*[Text(p) if isinstance(p, str) else to_rich(p) for p in item.parts])
    if not isinstance(item, Table):
        return item
    from rich.table import Table as RichTable

    table = RichTable(title=item.title, show_edge=False, header_style="bold",
                      pad_edge=item.pad_edge)
    last = len(item.columns) - 1
    for i, c in enumerate(item.columns):
        least = c.min_width
        if least is not None and not item.pad_edge:  # as rich 14.3 and later take it
            least = max(0, least - _edge_counted() * ((i == 0) + (i == last)))
        table.add_column(c.header, justify=c.justify, no_wrap=c.no_wrap, min_width=least)
    for i in range(item.rows):
        table.add_row(*[c.cells[i] if i < len(c.cells) else "" for c in item.columns])
    return table


@functools.cache
def _edge_counted() -> int:
    """The columns this rich adds to the least width of an edge column of a table whose edges
    are not padded: 1 before rich 14.3, which counted the padding left off at the edge
    (Textualize/rich issue 3892; the first column of every estimate table was one wider),
    0 since. Measured once, on two small tables, by rich's public API."""
    import io

    from rich.console import Console
    from rich.table import Table as RichTable

    def width(least, cell):
        table = RichTable(show_edge=False, pad_edge=False)
        table.add_column("a", min_width=least)
        table.add_column("b")
        table.add_row(cell, "b")
        return Console(file=io.StringIO(), width=80).measure(table).maximum

    return width(3, "x") - width(None, "xxx")
