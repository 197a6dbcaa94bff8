"""Rig files: the shipped rigs (``camera_rigs/*.yaml`` at the top of the project), loading and saving YAML.

The schema and its validation are :mod:`simxr_data.rig.schema`; docs/cameras.md
describes the keys.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from ..atomic import atomic_path
from ..errors import InputError
from .model import Rig, packaged_file, shipped_rig_names
from .schema import rig_from_dict, rig_to_dict

FILE_HEADER = "# SimXR camera rig; schema: camera_rigs/README.md (simxr-rig/1)\n"


def shipped_rig_path(name: str) -> Path:
    """Path of a rig shipped with the package: ``camera_rigs/<name>.yaml``."""
    path = packaged_file(f"{name}.yaml")
    if Path(name).name != name or not path.is_file():
        raise InputError(name, f"no shipped rig of that name; shipped: {', '.join(shipped_rig_names())}")
    return path


def resolve_rig_path(spec: str | Path) -> Path:
    """A rig given as a file path or the file name (without ``.yaml``) of a rig in ``camera_rigs/``."""
    p = Path(spec)
    if p.is_file():
        return p
    if Path(str(spec)).name == str(spec) and packaged_file(f"{spec}.yaml").is_file():
        return packaged_file(f"{spec}.yaml")
    raise InputError(spec, f"no such rig file, and not a shipped rig ({', '.join(shipped_rig_names())})")


def load_rig(spec: str | Path) -> Rig:
    """Load and validate a rig from a YAML path or a shipped rig name."""
    path = resolve_rig_path(spec)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f" (line {mark.line + 1})" if mark is not None else ""
        raise InputError(path, f"not valid YAML{line}: {getattr(err, 'problem', err)}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read: {err}") from None
    return rig_from_dict(data, path)


class _FlowListDumper(yaml.SafeDumper):
    """Writes lists of numbers on one line, everything else in block style."""


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.Node:
    flow = all(isinstance(v, (int, float)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.Node:
    style = "|" if "\n" in data else (">" if len(data) > 80 else None)
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


_FlowListDumper.add_representer(list, _represent_list)
_FlowListDumper.add_representer(str, _represent_str)


def dump_rig(rig: Rig) -> str:
    """The rig file text (YAML, floats written exactly)."""
    body = yaml.dump(rig_to_dict(rig), Dumper=_FlowListDumper, sort_keys=False, width=100)
    return FILE_HEADER + body


def save_rig(rig: Rig, path: str | Path) -> Path:
    """Write the rig to ``path`` atomically; return the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(dump_rig(rig), encoding="utf-8")
    return path
