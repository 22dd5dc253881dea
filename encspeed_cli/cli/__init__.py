"""The ``encspeed`` command line: each command parses options, calls the library, formats.

The group is here; its commands are in :mod:`~encspeed_cli.cli.one` (``estimate``, ``info``),
:mod:`~encspeed_cli.cli.batch` (``sweep``, ``regress``), :mod:`~encspeed_cli.cli.theory`
(``bounds``) and :mod:`~encspeed_cli.cli.simulate`; the shared options, parameter types and the
error boundary are in :mod:`~encspeed_cli.cli.options`. Heavy modules are imported inside the
commands so that ``encspeed --help`` stays quick.
"""

from __future__ import annotations

import click

from encspeed_cli import __version__
from encspeed_cli.cli.batch import regress, sweep
from encspeed_cli.cli.one import estimate, info
from encspeed_cli.cli.options import Cli
from encspeed_cli.cli.simulate import simulate
from encspeed_cli.cli.theory import bounds
from encspeed_cli.estimators import METHODS
from encspeed_cli.io import names as format_names


@click.group(cls=Cli, context_settings={"help_option_names": ["-h", "--help"]},
             help=f"""Speed estimation from sampled incremental-encoder captures.

    Reads a capture ({format_names()}), finds its pulses and runs the {", ".join(METHODS)}
    estimators, with their errors against a long-dt reference run and the theoretical
    bounds.""")
@click.version_option(__version__, prog_name="encspeed")
def cli():
    pass


for _command in (estimate, simulate, regress, sweep, bounds, info):
    cli.add_command(_command)


def main():
    """Console-script entry point."""
    cli(prog_name="encspeed")


if __name__ == "__main__":
    main()
