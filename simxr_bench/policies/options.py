"""Command-line options as dataclass fields: what a method, a trainer or an evaluator
takes, stated once as plain data.

:func:`option` is a :func:`dataclasses.field` whose metadata says how the field reads
from the command line (its type and range, a flag, other names); its help is the
field's docstring, the string right below it (:func:`field_docs`), or the ``help``
given to :func:`option`. The commands turn every field of such a dataclass into a
click option (:mod:`simxr_bench.commands.options`) and the dataclass stays free of
click. A field's option is ``--`` and its name with dashes unless ``names`` says
otherwise (``--no-vision`` for ``no_vision``, ``("--motions", "--library")``).
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from collections.abc import Callable
from dataclasses import MISSING, Field, field, fields
from itertools import pairwise
from typing import Any

#: value kinds: int, float, str, path (file or folder), file, dir, choice, flag
KINDS = ("int", "float", "str", "path", "file", "dir", "choice", "flag")


def option(
    default: Any = MISSING,
    help: str = "",
    *,
    kind: str = "str",
    choices: tuple[str, ...] = (),
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    names: tuple[str, ...] = (),
    metavar: str | None = None,
    parse: Callable[[Any], Any] | None = None,
    show_default: bool | None = None,
    required: bool = False,
    multiple: bool = False,
    flag_value: Any = None,
) -> Any:
    """A dataclass field read from the command line (module doc). ``kind``: one of
    :data:`KINDS`; ``low``/``high`` (with ``*_open``) bound an int or float; ``parse``
    turns the given value into the field's (a ValueError is a usage error; an
    :class:`~simxr_data.errors.InputError` stays one); ``flag_value``: an option that
    may be given alone, meaning this value (``--ray``). ``show_default`` defaults to
    True where the default is a value worth showing (not None, not a flag)."""
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r}: one of {KINDS}")
    if kind == "flag" and default is MISSING:
        default = False
    if show_default is None:
        show_default = kind != "flag" and default not in (None, MISSING) and not multiple
    meta = {
        "help": help,
        "kind": kind,
        "choices": tuple(choices),
        "low": low,
        "high": high,
        "low_open": low_open,
        "high_open": high_open,
        "names": tuple(names),
        "metavar": metavar,
        "parse": parse,
        "show_default": show_default,
        "required": required,
        "multiple": multiple,
        "flag_value": flag_value,
    }
    if multiple:
        return field(default_factory=tuple, metadata={"option": meta})
    return field(default=None if default is MISSING else default, metadata={"option": meta})


def ray_field(what: str = "the simulation workers", same: str = "The same results as local processes.") -> Any:
    """``--ray [ADDRESS]``: ``what`` on Ray actors (:mod:`simxr_data.ray_pool`), giving
    ``same`` as local processes do."""
    return option(
        None,
        f"Run {what} on Ray actors (pip install 'simxr[ray]'): --ray alone starts Ray on this machine for the "
        f"run; --ray auto joins the cluster this machine belongs to; or a cluster address (docs/scale.md). {same}",
        metavar="[ADDRESS]",
        flag_value="local",
    )


def option_fields(cls: type) -> list[Field]:
    """The fields of ``cls`` made with :func:`option`, in order."""
    return [f for f in fields(cls) if "option" in f.metadata]


def field_docs(cls: type) -> dict[str, str]:
    """Each field's docstring (the string statement right below it in the class body, a
    subclass's over its base's), white space folded; fields without one are left out."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__[:-1]):
        try:
            body = ast.parse(textwrap.dedent(inspect.getsource(klass))).body[0].body
        except (OSError, TypeError, IndexError, AttributeError):  # no source (built in, or made at run time)
            continue
        for stmt, after in pairwise(body):
            if (
                isinstance(stmt, ast.AnnAssign)
                and isinstance(stmt.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[stmt.target.id] = " ".join(after.value.value.split())
    return docs


def option_name(f: Field) -> str:
    """The command-line name of a field: its first name, or ``--`` and its name with dashes."""
    names = f.metadata["option"]["names"]
    return names[0] if names else "--" + f.name.replace("_", "-")


class OptionConflict(ValueError):
    """Options that do not go together (the commands show it as a usage error, exit 2)."""
