"""Click options made from option dataclasses (:mod:`simxr_bench.policies.options`):
every field an option with its help, type, range and default, read back into an
instance of the dataclass."""

from __future__ import annotations

from dataclasses import MISSING, Field
from pathlib import Path
from typing import Any

import click

from simxr_data.errors import InputError

from ..policies.options import field_docs, option_fields, option_name


def _type(meta: dict) -> Any:
    kind, low, high = meta["kind"], meta["low"], meta["high"]
    if kind == "int":
        return click.IntRange(low, high) if (low, high) != (None, None) else int
    if kind == "float":
        if (low, high) == (None, None):
            return float
        return click.FloatRange(low, high, min_open=meta["low_open"], max_open=meta["high_open"])
    if kind == "choice":
        return click.Choice(list(meta["choices"]))
    if kind == "path":
        return click.Path(path_type=Path)
    if kind == "file":
        return click.Path(dir_okay=False, path_type=Path)
    if kind == "dir":
        return click.Path(file_okay=False, path_type=Path)
    return None


def _callback(parse):
    def callback(ctx: click.Context, param: click.Parameter, value):
        try:
            return parse(value)
        except InputError:
            raise
        except ValueError as exc:
            raise click.BadParameter(str(exc)) from None

    return callback


def click_option(f: Field, command: str = "", doc: str = "") -> click.Option:
    """The click option of one field, its help ``doc`` where :func:`option` was given none
    (``{command}`` in it: the command's name)."""
    meta = f.metadata["option"]
    names = list(meta["names"]) or [option_name(f)]
    kw: dict[str, Any] = {"help": (meta["help"] or doc).replace("{command}", command)}
    if meta["kind"] == "flag":
        kw["is_flag"] = True
    else:
        kw["type"] = _type(meta)
        if meta["required"]:
            kw["required"] = True
        elif meta["multiple"]:
            kw["multiple"] = True
        else:
            kw["default"] = None if f.default is MISSING else f.default
            kw["show_default"] = meta["show_default"]
        if meta["flag_value"] is not None:
            kw.update(is_flag=False, flag_value=meta["flag_value"])
    if meta["metavar"]:
        kw["metavar"] = meta["metavar"]
    if meta["parse"] is not None:
        kw["callback"] = _callback(meta["parse"])
    return click.Option([*names, f.name], **kw)


def click_options(cls: type | None, command: str = "") -> list[click.Option]:
    """The click options of every option field of ``cls`` (none for None)."""
    if cls is None:
        return []
    docs = field_docs(cls)
    return [click_option(f, command, docs.get(f.name, "")) for f in option_fields(cls)]


def from_options(cls: type | None, values: dict[str, Any]) -> Any:
    """An instance of ``cls`` of the parsed options ``values`` (None for None)."""
    if cls is None:
        return None
    return cls(**{f.name: values[f.name] for f in option_fields(cls)})
