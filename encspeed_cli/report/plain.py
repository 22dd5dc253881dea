"""What encspeed's tables hold, and the plain text rich makes of them, drawn without rich.

A :class:`Table` (a title, columns with a header and a justification, rows of strings) and a
:class:`Stack` (lines of text and tables, one under the other) describe each command's
report. :func:`draw` writes them as rich writes them into a file or a pipe (no colour, the
heavy-headed box without its outer edge), character for character, whenever that needs no
more than measuring and padding: every cell fits its column unwrapped, the table fits the
width, and no text holds what rich would interpret (markup, emoji codes, tabs, characters
wider than one column). Anything else it leaves to rich (:func:`to_rich`), which wraps,
splits and styles. Drawing a sweep's summary of 200 rows this way takes milliseconds; rich
took 0.14-0.22 s, and its import 0.05 s more, in the sweep's parent, where nothing else runs.
"""

from __future__ import annotations

#: Characters beside printable ASCII that take one column and mean nothing to rich.
NARROW = frozenset("—–µ±°²³×·ωΩ")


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


def draw(item, width: int) -> str | None:
    """``item`` (a :class:`Table`, a :class:`Stack` or a str) as rich prints it at ``width``
    columns into a file, or None where only rich can say (see the module's note)."""
    if isinstance(item, Stack):
        out = [draw(p, width) for p in item.parts]
        return None if None in out else "".join(out)
    if isinstance(item, str):
        lines = item.split("\n")
        if len(lines) > 1 and not all(lines):
            return None  # empty lines among several: rich's to count
        return "\n".join(lines) + "\n" if all(_plain(line, width) for line in lines) else None
    if isinstance(item, Table):
        return _table(item, width)
    return None


def _plain(text: str, width: int) -> bool:
    """Whether a line of text is printed by rich as it is: one column per character, no
    wrap at ``width``."""
    return len(text) <= width and all(" " <= ch <= "~" or ch in NARROW for ch in text)


def _literal(text: str) -> bool:
    """Whether rich's markup and emoji codes leave ``text`` alone (it has no "[" and no
    two colons), no line starts or ends with a space (which rich's justification strips),
    and a text of several lines has no empty one (rich drops a last one, not a first)."""
    lines = text.split("\n")
    return "[" not in text and text.count(":") < 2 and \
        all(line == line.strip(" ") for line in lines) and (len(lines) == 1 or all(lines))


def _table(table: Table, width: int) -> str | None:
    columns = table.columns
    if not columns:
        return None
    n = table.rows
    grid = [[c.header, *c.cells, *[""] * (n - len(c.cells))] for c in columns]
    widths, pads = [], []
    for i, (column, cells) in enumerate(zip(columns, grid)):
        if not all(isinstance(t, str) and _literal(t) for t in cells):
            return None
        lines = [line for t in cells for line in t.split("\n")]
        if not all(_plain(line, width) for line in lines):
            return None
        left = 0 if i == 0 and not table.pad_edge else 1
        right = 0 if i == len(columns) - 1 and not table.pad_edge else 1
        widths.append(max(max(len(line) for line in lines), column.min_width or 0) + left +
                      right or 1)
        pads.append((left, right))
    total = sum(widths) + len(columns) - 1
    title = table.title
    if total > width or title is not None and not (
            isinstance(title, str) and _literal(title) and "\n" not in title and
            _plain(title, total)):
        return None
    out = []
    if title:
        left = (total - len(title)) // 2
        out.append(" " * left + title + " " * (total - len(title) - left))
    blank = [" " * w for w in widths]
    for r in range(n + 1):
        cells = [_cell(grid[i][r], columns[i].justify, widths[i], pads[i]) for i in
                 range(len(columns))]
        height = max(len(c) for c in cells)
        cells = [([blank[i]] * (height - len(c)) + c) if r == 0 else  # headers: bottom
                 (c + [blank[i]] * (height - len(c))) for i, c in enumerate(cells)]
        divider = "┃" if r == 0 else "│"
        out += [divider.join(c[h] for c in cells) for h in range(height)]
        if r == 0:
            out.append("╇".join("━" * w for w in widths))
    return "\n".join(out) + "\n"


def _cell(text: str, justify: str, width: int, pad: tuple) -> list[str]:
    inner = width - pad[0] - pad[1]
    out = []
    for line in text.split("\n"):
        room = inner - len(line)
        if justify == "right":
            line = " " * room + line
        elif justify == "center":
            line = " " * (room // 2) + line + " " * (room - room // 2)
        else:
            line = line + " " * room
        out.append(" " * pad[0] + line + " " * pad[1])
    return out
