"""Running the command line as a user does: a real subprocess, or click's CliRunner."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLE = os.path.join(ROOT, "sample_data")


def encspeed(*args, **kw):
    """``python -m encspeed_cli ARGS`` in a subprocess: the exit code, stdout and stderr."""
    return subprocess.run([sys.executable, "-m", "encspeed_cli", *map(str, args)],
                          capture_output=True, text=True, **kw)


def invoke(*args):
    """The command in this process through click's CliRunner (stdout and stderr apart)."""
    from click.testing import CliRunner

    from encspeed_cli.cli import cli

    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:  # click >= 8.2 keeps them apart always
        runner = CliRunner()
    return runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)
