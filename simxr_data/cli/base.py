"""Shared CLI plumbing: bad input becomes one line on stderr and exit code 2, a dead worker
process one line and exit code 1, Ctrl-C one line and exit code 130, SIGTERM (a scheduler,
``timeout``, ``kill``) the same clean-up as Ctrl-C, one line and exit code 143
(:mod:`simxr_data.signals`)."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Mapping
from typing import Any

import click

from ..errors import InputError
from ..pool import WorkerDied
from ..signals import EXIT_CODE as TERMINATED_EXIT
from ..signals import sigterm_raises, was_terminated


class SimxrGroup(click.Group):
    """A click group that turns :class:`InputError` into ``error: <line>`` and exit 2,
    :class:`~simxr_data.pool.WorkerDied` into that line and exit 1, Ctrl-C into exit 130,
    SIGTERM into exit 143 (both after the run's clean-up)."""

    def invoke(self, ctx: click.Context):
        try:
            with sigterm_raises():
                return super().invoke(ctx)
        except InputError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(2)
        except WorkerDied as err:  # a worker process was killed: one line, exit 1
            click.echo(f"error: {err}", err=True)
            sys.exit(1)
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM: workers stopped, temporary files removed
            if was_terminated(exc):
                click.echo("error: terminated (SIGTERM); re-run the same command to resume", err=True)
                sys.exit(TERMINATED_EXIT)
            click.echo("error: interrupted; re-run the same command to resume", err=True)
            sys.exit(130)


class LazyGroup(SimxrGroup):
    """A :class:`SimxrGroup` that imports a subcommand's module only when that command runs or
    shows its help, so that the group's ``--help`` (and each command) starts without importing
    every other command's libraries (torch, pyrender, ...).

    ``lazy_commands`` maps a command's name to ``("package.module:attribute", one line of help)``;
    the line is what the group's ``--help`` lists (``tests/simxr_data/cli/test_lazy_group.py`` checks
    that it is the command's own ``short_help``)."""

    def __init__(self, *args, lazy_commands: Mapping[str, tuple[str, str]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy_commands = dict(lazy_commands or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.lazy_commands})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in self.commands and cmd_name in self.lazy_commands:
            module, _, attribute = self.lazy_commands[cmd_name][0].partition(":")
            self.add_command(getattr(importlib.import_module(module), attribute), cmd_name)
        return super().get_command(ctx, cmd_name)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """click's list of commands; a command not imported yet shows its line from ``lazy_commands``."""
        names = [n for n in self.list_commands(ctx) if n not in self.commands or not self.commands[n].hidden]
        if not names:
            return
        limit = formatter.width - 6 - max(len(n) for n in names)
        rows = [
            (n, self.commands[n].get_short_help_str(limit) if n in self.commands else self.lazy_commands[n][1])
            for n in names
        ]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def option(name: str, default: Any = None, kind: Any = None, help: str | None = None, **more: Any):
    """``click.option(name, default=default, type=kind, help=help, **more)`` with the default shown in
    ``--help`` (click shows none for None or a flag that is off): the toolkit's one spelling of an option."""
    return click.option(name, default=default, type=kind, help=help, show_default=True, **more)


def size_option(ctx, param, value):
    """click callback: ``WIDTHxHEIGHT`` -> (width, height), None stays None."""
    if value is None:
        return None
    try:
        w, h = (int(v) for v in value.lower().split("x"))
    except ValueError:
        raise click.BadParameter(f"expected WIDTHxHEIGHT, e.g. 640x480; got {value!r}") from None
    if w <= 0 or h <= 0:
        raise click.BadParameter("width and height must be positive")
    return (w, h)


def ray_option(what: str, same: str):
    """``--ray [ADDRESS]`` for a command whose workers can be Ray actors (:mod:`simxr_data.ray_pool`):
    ``what`` runs there, giving ``same`` as local processes do."""
    return click.option(
        "--ray",
        is_flag=False,
        flag_value="local",
        default=None,
        metavar="[ADDRESS]",
        help=f"Run {what} on Ray actors (pip install 'simxr[ray]'): --ray alone starts Ray on this machine for the "
        f"run; --ray auto joins the cluster this machine belongs to; or a cluster address (docs/scale.md). {same}",
    )
