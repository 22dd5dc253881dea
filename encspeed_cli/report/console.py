"""Rendering for the terminal and for files: rich renderables as text, progress bars."""

from __future__ import annotations

import io
import sys


def fmt_value(value, spec: str, scale: float = 1.0) -> str:
    """``value * scale`` formatted with ``spec``; an em dash for None."""
    return "—" if value is None else format(value * scale, spec)


def render_text(renderable, width: int = 132) -> str:
    """A rich renderable as plain text (no colour), for files and pipes."""
    from rich.console import Console

    buffer = io.StringIO()
    Console(file=buffer, width=width, color_system=None, force_terminal=False).print(renderable)
    return buffer.getvalue()


def print_rich(renderable) -> None:
    """Print to stdout: styled on a terminal, plain and wide in a pipe."""
    from rich.console import Console

    if sys.stdout.isatty():
        Console().print(renderable)
    else:
        sys.stdout.write(render_text(renderable))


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
