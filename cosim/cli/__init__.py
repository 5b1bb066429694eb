"""The ``parkcosim`` command line (``main``); subcommands in :mod:`cosim.cli.main` and
:mod:`cosim.cli.batch`."""

from cosim.cli.main import main

__all__ = ["main"]
