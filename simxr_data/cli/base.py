"""Shared CLI plumbing: bad input becomes one line on stderr and exit code 2."""

from __future__ import annotations

import sys

import click

from ..errors import InputError


class SimxrGroup(click.Group):
    """A click group that turns :class:`InputError` into ``error: <line>`` and exit 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except InputError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(2)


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
