"""Network configurations as plain dicts (what checkpoints and run folders store)."""

from __future__ import annotations

from dataclasses import asdict, fields
from typing import ClassVar


class DictConfig:
    """``to_dict`` / ``from_dict`` for a frozen configuration dataclass: JSON and
    checkpoints give lists back, which ``from_dict`` turns into the tuples of
    ``tuple_fields``; unknown keys are refused (a checkpoint of another version)."""

    tuple_fields: ClassVar[tuple[str, ...]] = ()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict):
        unknown = sorted(set(data) - {f.name for f in fields(cls)})
        if unknown:
            raise ValueError(f"unknown {cls.__name__} keys {unknown}")
        return cls(**{k: tuple(v) if k in cls.tuple_fields and v is not None else v for k, v in data.items()})
