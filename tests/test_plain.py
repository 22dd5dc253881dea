"""report/plain.py: whatever the plain drawer draws is what rich prints into a file, character
for character; the tables encspeed prints (estimate, sweep, info, bounds, design, drift) are
drawn without rich; and what it declines, rich still prints."""

import io
import os
import subprocess
import sys

from hypothesis import given, settings, strategies as st
from rich.console import Console

from encspeed_cli.report import console, plain

HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLE = os.path.join(os.path.dirname(HERE), "sample_data")

# Printable ASCII with the characters rich treats apart, a few narrow and wide ones, newlines.
text = st.text(alphabet=st.sampled_from(list("ab  1.-|%[]:/\\()*_—µ²€中\t\n…")),
               max_size=16)


def by_rich(item, width: int) -> str:
    buffer = io.StringIO()
    Console(file=buffer, width=width, color_system=None, force_terminal=False).print(
        plain.to_rich(item))
    return buffer.getvalue()


@st.composite
def tables(draw):
    table = plain.Table(title=draw(st.one_of(st.none(), text)), pad_edge=draw(st.booleans()))
    for header in draw(st.lists(text, min_size=1, max_size=7)):
        table.add_column(header, justify=draw(st.sampled_from(["left", "right", "center"])),
                         no_wrap=draw(st.booleans()),
                         min_width=draw(st.one_of(st.none(), st.integers(0, 15))))
    for _ in range(draw(st.integers(0, 5))):
        table.add_row(*draw(st.lists(text, min_size=len(table.columns),
                                     max_size=len(table.columns))))
    return table


@settings(max_examples=400, deadline=None)
@given(table=tables(), width=st.integers(5, 140))
def test_a_table_drawn_plain_is_what_rich_prints(table, width):
    drawn = plain.draw(table, width)
    if drawn is not None:
        assert drawn == by_rich(table, width)
        assert console.render_text(table, width) == drawn


@settings(max_examples=200, deadline=None)
@given(parts=st.lists(st.one_of(text, tables()), min_size=1, max_size=4),
       width=st.integers(5, 140))
def test_a_stack_drawn_plain_is_what_rich_prints(parts, width):
    stack = plain.Stack(*parts)
    drawn = plain.draw(stack, width)
    if drawn is not None:
        assert drawn == by_rich(stack, width)


def test_plain_tables_of_digits_are_drawn_without_rich():
    """The drawer declines only what rich would change: it draws the ordinary cases."""
    table = plain.Table(title="sweep summary")
    table.add_column("dt ms")
    table.add_column("method", justify="left", no_wrap=True, min_width=13)
    table.add_column("worst err / bound\n(cycle mean)")
    table.add_row("1", "sync-harmonic", "0.5000")
    table.add_row("100", "mt", "—")
    drawn = plain.draw(table, 132)
    assert drawn is not None and drawn == by_rich(table, 132)
    assert plain.draw(table, 20) is None  # too wide: rich wraps it
    table.add_row("[bold]x[/bold]", "mt", "1")
    assert plain.draw(table, 132) is None  # markup: rich's to interpret


def _command(*args) -> tuple[str, str]:
    """stdout of the command line, and the modules it imported that were rich's."""
    code = ("import sys, runpy; sys.argv = ['encspeed', *sys.argv[1:]]\n"
            "try:\n runpy.run_module('encspeed_cli', run_name='__main__')\n"
            "except SystemExit: pass\n"
            "sys.stderr.write(' '.join(m for m in sys.modules if m.startswith('rich')))")
    done = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=SAMPLE)
    return done.stdout, done.stderr.strip().splitlines()[-1] if done.stderr.strip() else ""


def test_every_command_table_in_a_pipe_is_drawn_without_importing_rich():
    """Real runs through the command line into a pipe: the estimate, sweep, info, bounds and
    design tables come out whole, and rich is never imported to draw them."""
    for args, shown in (
            (("estimate", "capture_5V.mat", "--pul", "160", "--dt", "1ms"), "sync-harmonic"),
            (("sweep", ".", "--pul", "160", "--dt", "1ms,10ms", "-k", "1,40", "--jobs", "1"),
             "sweep summary"),
            (("info", "capture_7V.h5", "--pul", "160"), "channels"),
            (("bounds", "--pul", "160", "--dt", "1ms", "--speeds", "2:25"), "paper / sampled"),
            (("bounds", "--pul", "160", "--target", "1%", "--speeds", "2:25"), "worst paper")):
        out, imported = _command(*args)
        assert shown in out, (args, out)
        assert "━" in out and "…" not in out
        assert not imported.startswith("rich") and "rich.table" not in imported, (args,
                                                                                  imported)


def test_the_drawn_tables_equal_rich_s_on_real_reports():
    """The estimate, sweep and info reports of the bundled captures, drawn both ways."""
    from encspeed_cli import analysis, info, sweep as sw
    from encspeed_cli.report import tables

    result = analysis.estimate_capture(
        analysis.open_capture(os.path.join(SAMPLE, "capture_5V.mat")),
        analysis.Settings(pul=160, dt=1e-3))
    swept = sw.sweep(sw.collect([os.path.join(SAMPLE, "capture_5V.mat"),
                                 os.path.join(SAMPLE, "capture_7V.h5")]),
                     sw.plan(160, (1e-3, 1e-2), (1, 40)))
    described = info.describe(os.path.join(SAMPLE, "capture_7V.h5"), pul=160)
    for item in (tables.estimate_table(result), tables.sweep_summary(swept.summary()),
                 tables.info_table(described.json)):
        drawn = plain.draw(item, 132)
        assert drawn is not None
        assert drawn == by_rich(item, 132)
