"""The ``vsrc`` command line (click): each subcommand a thin wrapper over the library.

:mod:`vsrc.cli.main` holds the group and the law and simulator commands,
:mod:`vsrc.cli.study` the ``vsrc study`` group, :mod:`vsrc.cli.app` the app's commands
(``vsrc fly``, ``vsrc study run``), :mod:`vsrc.cli.options` the option types and groups
they share. Nothing below this package imports click.
"""

from vsrc.cli.main import main

__all__ = ["main"]
