"""report/console.py: a table is judged whole (every cell shown, none cut with an ellipsis)
by the quick bound exactly when drawing it would say so, and never wrongly."""

import io

from hypothesis import given, settings, strategies as st
from rich.console import Console
from rich.table import Table

from encspeed_cli.report import console

cells = st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("C",)), max_size=14)


def drawn_whole(table, width):
    buffer = io.StringIO()
    Console(file=buffer, width=width, color_system=None, force_terminal=False).print(table)
    return "…" not in buffer.getvalue()


@settings(max_examples=150, deadline=None)
@given(headers=st.lists(cells, min_size=1, max_size=8), rows=st.integers(0, 6),
       data=st.data(), width=st.integers(10, 140), title=st.one_of(st.none(), cells),
       edge=st.booleans())
def test_the_quick_bound_never_calls_a_cut_table_whole(headers, rows, data, width, title,
                                                       edge):
    table = Table(title=title, show_edge=edge, header_style="bold")
    for h in headers:
        table.add_column(h.replace("…", "."), justify="right")
    for _ in range(rows):
        table.add_row(*[c.replace("…", ".") for c in data.draw(st.lists(
            cells, min_size=len(headers), max_size=len(headers)))])
    if console._fits(table, width):
        assert drawn_whole(table, width)
    assert console._whole(table, width) == drawn_whole(table, width)


def test_a_sweep_summary_passes_the_quick_bound_at_132_columns():
    """The table a sweep prints is judged whole without being drawn twice."""
    from encspeed_cli.report.plain import to_rich
    from encspeed_cli.report.tables import sweep_summary

    summary = [{"dt_s": dt, "k": k, "method": m, "captures": 20, "worst": 0.051234,
                "median": 0.023456, "over_sampled_bound": 3}
               for dt in (1e-3, 1e-1) for k in (1, 40) for m in ("fixed-time", "sync-harmonic")]
    table = to_rich(sweep_summary(summary))
    assert console._fits(table, 132) and drawn_whole(table, 132)
    assert not console._fits(table, 60) and not drawn_whole(table, 60)


def test_an_unpadded_edge_column_is_as_wide_as_its_least_width_on_every_rich():
    """A table whose edges are not padded (the estimate's) gives its first column its least
    width and one space on its right, and its last column its least width and one space on
    its left, on every rich pyproject.toml admits (before 14.3 rich made both one wider)."""
    from encspeed_cli.report.console import render_text
    from encspeed_cli.report.plain import Table as PlainTable

    table = PlainTable(pad_edge=False)
    table.add_column("m", justify="left", min_width=6)
    table.add_column("n")
    table.add_column("o", min_width=5)
    table.add_row("mt", "1", "2")
    lines = render_text(table).splitlines()
    assert lines[0] == "m      ┃ n ┃     o"
    assert lines[2] == "mt     │ 1 │     2"
