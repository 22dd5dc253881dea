"""Running the command line as a user does: a real subprocess, or click's CliRunner."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "sample_data")


#: multiprocessing's start methods a POSIX system has.
START_METHODS = ("fork", "forkserver", "spawn")


def command(*args, start_method: str | None = None) -> list:
    """The argv of ``python -m encspeed_cli ARGS``; with ``start_method``, the same command
    line run after ``multiprocessing.set_start_method(start_method)`` (as Python 3.14 sets
    forkserver, and macOS and Windows spawn, by default)."""
    if start_method is None:
        return [sys.executable, "-m", "encspeed_cli", *map(str, args)]
    code = (f"import multiprocessing, sys; multiprocessing.set_start_method({start_method!r}); "
            f"sys.argv[0] = 'encspeed'; from encspeed_cli.cli import main; main()")
    return [sys.executable, "-c", code, *map(str, args)]


def encspeed(*args, start_method: str | None = None, **kw):
    """``python -m encspeed_cli ARGS`` in a subprocess (under ``start_method``, see
    :func:`command`): the exit code, stdout and stderr."""
    return subprocess.run(command(*args, start_method=start_method), capture_output=True,
                          text=True, **kw)


def invoke(*args):
    """The command in this process through click's CliRunner (stdout and stderr apart)."""
    from click.testing import CliRunner

    from encspeed_cli.cli import cli

    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps them apart always
        runner = CliRunner()
    return runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)


def default_sigint() -> None:
    """In a child before it runs (``preexec_fn``): Ctrl-C's default, as a shell's foreground
    job has it, whatever the test runner's process does with SIGINT (a pytest-xdist worker
    may ignore it, and a child would inherit that)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)

