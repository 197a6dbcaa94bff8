"""A click group that lists its commands without importing them: each is a name ->
``("module:attribute", its help's first paragraph)``, imported when it runs or shows its
own help (:func:`simxr_bench.discovery.resolve`)."""

from __future__ import annotations

import click
from click.utils import make_default_short_help

from ..discovery import resolve


class LazyCommands:
    """A mixin of :class:`click.Group`: ``lazy`` (name -> (target, first paragraph)) beside
    what :meth:`more_commands` adds (name -> a command or a function that makes it, with its help)."""

    lazy: dict[str, tuple[str, str]]

    def more_commands(self) -> dict[str, tuple[object, str]]:
        return {}

    def _all(self) -> dict[str, tuple[object, str]]:
        return {**self.more_commands(), **self.lazy}

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(self._all())

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        found = self._all().get(name)
        if found is None:
            return None
        target = found[0]
        return resolve(target) if isinstance(target, str) else target()

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        listed = self._all()
        names = self.list_commands(ctx)
        if not names:
            return
        limit = formatter.width - 6 - max(len(n) for n in names)  # as click.Group lays it out
        with formatter.section("Commands"):
            formatter.write_dl([(n, make_default_short_help(listed[n][1], limit)) for n in names])
