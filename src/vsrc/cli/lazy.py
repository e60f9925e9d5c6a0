"""A click group whose subcommands are imported only when they run.

``vsrc --help`` lists every subcommand from a table (name, where it lives, its
one-line help) without importing any of them, so it starts in a fraction of a second;
``vsrc NAME …`` imports only ``NAME``'s module (click's documented pattern for lazily
loaded subcommands). ``tests/test_cli.py`` checks that each table entry's help is the
command's own.
"""

from __future__ import annotations

import importlib

import click

__all__ = ["LazyGroup"]


class LazyGroup(click.Group):
    """A :class:`click.Group` with subcommands imported on first use.

    Parameters
    ----------
    lazy : dict of str to (str, str)
        Subcommand name -> (``"package.module:attribute"`` of the click command, its
        one-line help for the group's listing).
    """

    def __init__(self, *args, lazy: dict[str, tuple[str, str]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy = dict(lazy or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in self.lazy and cmd_name not in self.commands:
            path, _help = self.lazy[cmd_name]
            module, _, attribute = path.partition(":")
            command = getattr(importlib.import_module(module), attribute)
            self.add_command(command, cmd_name)
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The listing from the table's help, importing nothing."""
        rows = []
        width = formatter.width - 6 - max(len(name) for name in self.list_commands(ctx))
        for name in self.list_commands(ctx):
            if name in self.commands:
                help_text = self.commands[name].get_short_help_str(width)
            else:
                help_text = click.Command(name, help=self.lazy[name][1]).get_short_help_str(width)
            rows.append((name, help_text))
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)
