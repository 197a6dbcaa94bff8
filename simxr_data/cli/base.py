"""Shared CLI plumbing: bad input becomes one line on stderr and exit code 2, a dead worker
process one line and exit code 1, Ctrl-C one line and exit code 130, SIGTERM (a scheduler,
``timeout``, ``kill``) the same clean-up as Ctrl-C, one line and exit code 143
(:mod:`simxr_data.signals`)."""

from __future__ import annotations

import sys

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
