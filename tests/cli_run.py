"""Running the command line as a user does: a real subprocess, or click's CliRunner.

A subprocess (:func:`encspeed`) starts Python and imports numpy, scipy, h5py and the
readers again: 0.2-0.7 s of CPU a run, most of the suite's time when every command was one.
:func:`encspeed_here` runs the same command in the test's own process and returns what
:func:`encspeed` does; tests whose point is the process itself (exit codes at the operating
system, signals, start methods, memory, stdin and the file descriptors, environment switches
read once per process, a sweep's worker processes) use :func:`encspeed`.
"""

import os
import subprocess
import sys
import warnings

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


#: A fresh interpreter's warning filters (Python without -W): pytest's own, which show every
#: DeprecationWarning, are not what a user's run has.
FRESH_FILTERS = [("default", DeprecationWarning, "__main__"), ("ignore", DeprecationWarning, ""),
                 ("ignore", PendingDeprecationWarning, ""), ("ignore", ImportWarning, ""),
                 ("ignore", ResourceWarning, "")]


def encspeed_here(*args, cwd=None, env=None, input=None) -> subprocess.CompletedProcess:
    """``encspeed ARGS`` run in this process (click's CliRunner, stdout and stderr apart), in
    ``cwd``, with ``env`` the whole environment as :func:`encspeed` takes it and ``input`` its
    standard input: the exit code, stdout and stderr, as :func:`encspeed` gives them. An
    exception the command does not turn into its error line is raised here (a subprocess
    would print its traceback)."""
    from click.testing import CliRunner

    from encspeed_cli.cli import cli

    changes = None
    if env is not None:
        changes = {k: v for k, v in env.items() if os.environ.get(k) != v}
        changes.update({k: None for k in os.environ if k not in env})
    try:
        runner = CliRunner(mix_stderr=False, env=changes)
    except TypeError:  # click >= 8.2 keeps them apart always
        runner = CliRunner(env=changes)
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with warnings.catch_warnings():
            warnings.resetwarnings()
            for action, category, module in reversed(FRESH_FILTERS):
                warnings.filterwarnings(action, category=category, module=module)
            r = runner.invoke(cli, [str(a) for a in args], input=input, prog_name="encspeed",
                              catch_exceptions=False)
    finally:
        os.chdir(here)
    return subprocess.CompletedProcess(["encspeed", *map(str, args)], r.exit_code, r.stdout,
                                       r.stderr)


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

