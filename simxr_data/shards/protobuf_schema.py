"""Protobuf message types derived from dataclasses, and plain Python values in and out of them.

:func:`derived_type` turns a dataclass into a proto3 message type built at run time (no
generated code, no build step): one file ``simxr/<Name>.proto`` of package ``simxr``
holding the message ``simxr.<Name>``, with every dataclass it refers to as a nested
message type (``simxr.<Name>.<Other>``). Field numbers follow the dataclass's field order
(1, 2, ...); a shard embeds the file (a FileDescriptorSet, as Foxglove's own schemas are
written), so readers decode with the schema the shard was written with
(:func:`schema_type`).

Supported field types (the resolved type hints, :func:`typing.get_type_hints`):

=================================  =====================================================
Python                             protobuf
=================================  =====================================================
``str`` / ``int`` / ``float``      ``string`` / ``int64`` / ``double``
``bool``                           ``bool``
a dataclass                        a nested message
``tuple[T, ...]``                  ``repeated T`` (T one of the above)
``tuple[T, T, T]`` (one T)         ``repeated T``
``T | None`` (``Optional[T]``)     ``optional T`` (T scalar or dataclass); None when unset
=================================  =====================================================

Anything else (lists, dicts, numpy arrays, unions of two types, tuples of tuples or of
mixed types, optional tuples, recursive dataclasses, two dataclasses of one name) raises
TypeError naming the field, when the type is first derived.

Values: :func:`to_python` gives a message's fields as a dict (nested messages as dicts,
repeated fields as lists, unset optional fields as None): the dataclass's
``dataclasses.asdict`` with lists for tuples. Floats are doubles, so they come back exact.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import types
import typing
from dataclasses import dataclass
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

PACKAGE = "simxr"

_F = descriptor_pb2.FieldDescriptorProto
_SCALARS = {str: _F.TYPE_STRING, int: _F.TYPE_INT64, float: _F.TYPE_DOUBLE, bool: _F.TYPE_BOOL}
_PROTO_NAMES = {_F.TYPE_STRING: "string", _F.TYPE_INT64: "int64", _F.TYPE_DOUBLE: "double", _F.TYPE_BOOL: "bool"}


@dataclass(frozen=True)
class FieldPlan:
    """How one field turns into a Python value: ``nested`` lists a message field's own
    fields (None for scalars); ``optional`` fields read as None when unset."""

    name: str
    repeated: bool
    optional: bool
    nested: tuple[FieldPlan, ...] | None


@dataclass(frozen=True, eq=False)
class MessageType:
    """A message type: its name, the file that defines it, the generated class, the
    FileDescriptorSet bytes a shard embeds as its schema, the plan of :func:`to_python` and,
    if derived, the dataclass of each message (by message name; for :func:`proto_text`)."""

    name: str
    file: descriptor_pb2.FileDescriptorProto
    message_class: type
    schema_data: bytes
    plan: tuple[FieldPlan, ...]
    classes: dict[str, type] = dataclasses.field(default_factory=dict)


# ------------------------------------------------------------------ deriving
def _unwrap_optional(hint: Any) -> tuple[Any, bool]:
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(hint)) == 2:
            return args[0], True
        raise TypeError(f"unions other than T | None are not supported: {hint}")
    return hint, False


def _element(hint: Any) -> tuple[Any, bool]:
    """(element type, repeated) of a field's type hint (Optional removed)."""
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return args[0], True
        if args and all(a == args[0] for a in args):
            return args[0], True
        raise TypeError(f"tuples must be tuple[T, ...] or of one type T: {hint}")
    return hint, False


class _Builder:
    """Collects the nested message types of one top-level message."""

    def __init__(self, top: str):
        self.top = top
        self.nested: dict[str, tuple[type, descriptor_pb2.DescriptorProto | None]] = {}

    def message(
        self, cls: type, name: str, leading: tuple[tuple[str, type], ...] = ()
    ) -> descriptor_pb2.DescriptorProto:
        hints = typing.get_type_hints(cls)
        fields = [*leading, *((f.name, hints[f.name]) for f in dataclasses.fields(cls))]
        names = [n for n, _ in fields]
        if len(set(names)) != len(names):
            raise TypeError(f"{cls.__qualname__}: field names repeat: {names}")
        msg = descriptor_pb2.DescriptorProto(name=name)
        for number, (field_name, hint) in enumerate(fields, start=1):
            try:
                self._field(msg, field_name, number, hint)
            except TypeError as exc:
                raise TypeError(f"{cls.__qualname__}.{field_name}: {exc}") from None
        return msg

    def _field(self, msg: descriptor_pb2.DescriptorProto, name: str, number: int, hint: Any) -> None:
        hint, optional = _unwrap_optional(hint)
        element, repeated = _element(hint)
        if repeated and optional:
            raise TypeError(f"optional tuples are not supported: {hint} | None")
        field = msg.field.add(name=name, number=number, label=_F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL)
        if element in _SCALARS:
            field.type = _SCALARS[element]
        elif dataclasses.is_dataclass(element) and isinstance(element, type):
            field.type = _F.TYPE_MESSAGE
            field.type_name = f".{PACKAGE}.{self.top}.{self._nested(element)}"
        else:
            raise TypeError(f"type {element!r} is not supported (see simxr_data.shards.protobuf_schema)")
        if optional:
            field.proto3_optional = True
            field.oneof_index = len(msg.oneof_decl)
            msg.oneof_decl.add(name=f"_{name}")

    def _nested(self, cls: type) -> str:
        name = cls.__name__
        if name == self.top:
            raise TypeError(f"a nested dataclass may not be named as the top message ({name}; recursive?)")
        if name in self.nested:
            known, proto = self.nested[name]
            if known is not cls:
                raise TypeError(f"two dataclasses named {name}: {known} and {cls}")
            if proto is None:
                raise TypeError(f"recursive dataclass {name} is not supported")
            return name
        self.nested[name] = (cls, None)  # being built
        self.nested[name] = (cls, self.message(cls, name))
        return name


def derived_file(
    cls: type, leading: tuple[tuple[str, type], ...] = ()
) -> tuple[descriptor_pb2.FileDescriptorProto, dict[str, type]]:
    """The file ``simxr/<cls.__name__>.proto`` defining ``simxr.<cls.__name__>`` from the
    dataclass ``cls`` (``leading`` fields, name and type, come first; see module doc), and
    the dataclass of each of its messages, by message name."""
    if not (dataclasses.is_dataclass(cls) and isinstance(cls, type)):
        raise TypeError(f"{cls!r} is not a dataclass")
    builder = _Builder(cls.__name__)
    top = builder.message(cls, cls.__name__, leading)
    for _, nested in sorted(builder.nested.values(), key=lambda item: item[1].name):
        top.nested_type.append(nested)
    out = descriptor_pb2.FileDescriptorProto(name=f"{PACKAGE}/{cls.__name__}.proto", package=PACKAGE, syntax="proto3")
    out.message_type.append(top)
    return out, {cls.__name__: cls, **{name: c for name, (c, _) in builder.nested.items()}}


@functools.lru_cache(maxsize=64)
def derived_type(cls: type, leading: tuple[tuple[str, type], ...] = ()) -> MessageType:
    """The message type derived from the dataclass ``cls`` (built once per class)."""
    file, classes = derived_file(cls, leading)
    return _message_type(f"{PACKAGE}.{cls.__name__}", [file], classes)


@functools.lru_cache(maxsize=64)
def schema_type(name: str, schema_data: bytes) -> MessageType:
    """The message type ``name`` of a shard's protobuf schema (a serialised FileDescriptorSet)."""
    files = descriptor_pb2.FileDescriptorSet.FromString(schema_data).file
    return _message_type(name, list(files))


def _message_type(
    name: str, files: list[descriptor_pb2.FileDescriptorProto], classes: dict[str, type] | None = None
) -> MessageType:
    protos = _messages_by_name(files)
    if name not in protos:
        raise KeyError(f"the schema defines no message {name}")
    pool = descriptor_pool.DescriptorPool()
    for f in files:  # dependencies first, as a FileDescriptorSet lists them
        pool.Add(f)
    message_class = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    fds = descriptor_pb2.FileDescriptorSet(file=files)
    owner = next(f for f in files if any(name == n or name.startswith(n + ".") for n in _top_names(f)))
    schema_data = fds.SerializeToString(deterministic=True)
    return MessageType(name, owner, message_class, schema_data, _plan(name, protos), dict(classes or {}))


def _top_names(f: descriptor_pb2.FileDescriptorProto) -> list[str]:
    prefix = f"{f.package}." if f.package else ""
    return [prefix + m.name for m in f.message_type]


def _messages_by_name(files: list[descriptor_pb2.FileDescriptorProto]) -> dict[str, descriptor_pb2.DescriptorProto]:
    out: dict[str, descriptor_pb2.DescriptorProto] = {}

    def add(prefix: str, msg: descriptor_pb2.DescriptorProto) -> None:
        out[prefix + msg.name] = msg
        for nested in msg.nested_type:
            add(f"{prefix}{msg.name}.", nested)

    for f in files:
        for msg in f.message_type:
            add(f"{f.package}." if f.package else "", msg)
    return out


def _plan(name: str, protos: dict[str, descriptor_pb2.DescriptorProto], depth: int = 0) -> tuple[FieldPlan, ...]:
    if depth > 32:
        raise TypeError(f"message {name} nests too deep (recursive?)")
    return tuple(
        FieldPlan(
            f.name,
            f.label == _F.LABEL_REPEATED,
            f.proto3_optional,
            _plan(f.type_name.lstrip("."), protos, depth + 1) if f.type == _F.TYPE_MESSAGE else None,
        )
        for f in protos[name].field
    )


# ------------------------------------------------------------------ values
def to_python(message: Any, plan: tuple[FieldPlan, ...]) -> dict[str, Any]:
    """A message's fields as plain values (see module doc)."""
    out: dict[str, Any] = {}
    for f in plan:
        value = getattr(message, f.name)
        if f.optional and not message.HasField(f.name):
            out[f.name] = None
        elif f.nested is None:
            out[f.name] = list(value) if f.repeated else value
        elif f.repeated:
            out[f.name] = [to_python(m, f.nested) for m in value]
        else:
            out[f.name] = to_python(value, f.nested)
    return out


# ------------------------------------------------------------------ .proto text
def _field_docs(cls: type) -> dict[str, str]:
    """Field descriptions from the Google-style ``Attributes:`` section of ``cls``'s docstring
    (``name: text`` or ``a, b: text`` lines, continued on deeper-indented lines)."""
    lines = inspect.cleandoc(cls.__doc__ or "").splitlines()
    if "Attributes:" not in lines:
        return {}
    docs: dict[str, str] = {}
    current: list[str] = []
    for line in lines[lines.index("Attributes:") + 1 :]:
        if line.strip() and not line.startswith(" "):
            break  # the next section
        head, sep, rest = line.strip().partition(":")
        names = [n.strip() for n in head.split(",")]
        if sep and not line.startswith("     ") and all(n.isidentifier() for n in names):
            current = names
            docs.update(dict.fromkeys(names, rest.strip()))
        elif line.strip():
            for n in current:
                docs[n] = f"{docs[n]} {line.strip()}".strip()
    return docs


def _summary(cls: type | None) -> str:
    """The first paragraph of ``cls``'s docstring, on one line."""
    if cls is None or not cls.__doc__:
        return ""
    return " ".join(inspect.cleandoc(cls.__doc__).split("\n\n")[0].split())


def proto_text(message_type: MessageType) -> str:
    """The ``.proto`` source of a message type's file (as protoc reads it); comments come
    from the dataclasses' docstrings (first paragraph, ``Attributes:`` section)."""
    f = message_type.file
    out = ['syntax = "proto3";', "", f"package {f.package};", ""]
    for msg in f.message_type:
        out += _message_text(msg, message_type.classes, "")
    return "\n".join(out) + "\n"


def _message_text(msg: descriptor_pb2.DescriptorProto, classes: dict[str, type], pad: str) -> list[str]:
    cls = classes.get(msg.name)
    docs = _field_docs(cls) if cls is not None else {}
    summary = _summary(cls).replace("``", "`")
    out = [f"{pad}// {summary}"] if summary else []
    out.append(f"{pad}message {msg.name} {{")
    for nested in msg.nested_type:
        out += _message_text(nested, classes, pad + "  ")
    for field in msg.field:
        kind = field.type_name.rsplit(".", 1)[-1] if field.type == _F.TYPE_MESSAGE else _PROTO_NAMES[field.type]
        label = "repeated " if field.label == _F.LABEL_REPEATED else ("optional " if field.proto3_optional else "")
        line = f"{pad}  {label}{kind} {field.name} = {field.number};"
        if docs.get(field.name):
            line += "  // " + docs[field.name].replace("``", "`")
        out.append(line)
    out.append(f"{pad}}}")
    return out
