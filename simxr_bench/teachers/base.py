"""The imitator interface shared by every teacher and by the methods that use one.

An imitator maps the simulated state and the next reference frame to an
:class:`Action`: PD targets for the 69 hinges (rad, held for one control
step) and, for controllers that use one, a residual generalized force on the
Pelvis free joint (world-axes force in N, Pelvis-axes torque in N m).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from ..sim.reference import TargetFrame
from ..sim.state import SimState


@dataclass(frozen=True)
class Action:
    """One control step's command."""

    pd_targets: np.ndarray  # [69] rad
    residual: np.ndarray | None = None  # [6] or None (no residual force)


class Imitator(abc.ABC):
    """``act(state, reference_next) -> Action``; ``reset()`` between episodes."""

    name: str = "imitator"

    def reset(self) -> None:
        """Forget per-episode memory (default: none)."""

    @abc.abstractmethod
    def act(self, state: SimState, reference_next: TargetFrame) -> Action:
        """The command that should bring ``state`` to ``reference_next`` in one step."""

    def stats(self) -> dict[str, float]:
        """Per-episode figures worth reporting (default: none)."""
        return {}
