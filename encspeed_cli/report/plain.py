"""What encspeed's tables hold: a :class:`Table` (a title, columns with a header and a
justification, rows of strings) and a :class:`Stack` (lines of text and tables, one under
the other) describe each command's report; :func:`to_rich` makes them rich's, which draws
them (:mod:`~encspeed_cli.report.console`)."""

from __future__ import annotations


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
    for c in item.columns:
        table.add_column(c.header, justify=c.justify, no_wrap=c.no_wrap, min_width=c.min_width)
    for i in range(item.rows):
        table.add_row(*[c.cells[i] if i < len(c.cells) else "" for c in item.columns])
    return table
