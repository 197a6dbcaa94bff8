"""The residual imitator behind the :class:`~simxr_bench.teachers.base.Imitator` interface.

Per control step and environment: the network reads PHC's observation of the state
towards the next reference frame (privileged: the reference is read) and outputs ``a``
(:mod:`.policy`); the environment's own tracking controller, its residual bound scaled
by ``bound_scale(a)``, computes its action (PD targets, residual force on the Pelvis:
world-axes force in N, Pelvis-axes torque in N m); the PD targets get the corrections.
:class:`ResidualControllers` holds one tracking controller per environment (each keeps
per-episode state: its contact-force warm start and residual log) so that one batched
network forward serves many environments (:func:`act_batch`: the trainer and
``benchmarks/bench_sim.py``); :class:`ResidualImitator` is one environment's imitator
(evaluation, and wherever a teacher is named: ``residual:PATH``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from simxr_data.skeleton import Skeleton

from ...sim.batched import RefBatch
from ...sim.features import imitation_observation
from ...sim.humanoid import Humanoid, humanoid_for
from ...sim.reference import TargetFrame
from ...sim.state import SimState
from ..base import Action, Imitator
from ..ppo.policy import ActorCritic
from ..tracking import TORQUE_ARM, TrackingController, TrackingGains
from .checkpoint import ResidualCheckpoint
from .config import ResidualConfig
from .policy import bound_scale, corrected_targets, mean_outputs

_REF_FIELDS = tuple(f.name for f in fields(RefBatch))


@dataclass(frozen=True)
class ResidualActions:
    """One control step's commands for N environments."""

    pd_targets: np.ndarray  # [N, 69] rad
    residual: np.ndarray  # [N, 6] (world force N, Pelvis torque N m); zeros where the controller applies none
    residual_force: np.ndarray  # [N] applied |force| / body weight
    controller: list[Action]  # the controllers' own actions (before the corrections)


class ResidualControllers:
    """One tracking controller per environment (module doc); ``residual_bound`` (x body
    weight) overrides the config's bound, the one the network was trained with."""

    def __init__(
        self, config: ResidualConfig, count: int, humanoid: Humanoid | None = None, residual_bound: float | None = None
    ):
        self.config = config
        self.residual_bound = config.residual_bound if residual_bound is None else float(residual_bound)
        self.gains = TrackingGains.preset(config.gains)
        self.controllers = [self._build(humanoid or humanoid_for()) for _ in range(count)]

    def _build(self, humanoid: Humanoid) -> TrackingController:
        return TrackingController(humanoid, self.residual_bound, self.gains)

    def __len__(self) -> int:
        return len(self.controllers)

    def reset(self, i: int, skeleton: Skeleton | None = None) -> None:
        """Controller ``i`` starts an episode (rebuilt for ``skeleton`` where it differs)."""
        ctrl = self.controllers[i]
        if skeleton is not None and not np.allclose(ctrl.humanoid.skeleton.offsets, skeleton.offsets, atol=1e-9):
            self.controllers[i] = self._build(humanoid_for(skeleton))
        else:
            ctrl.reset()

    def act(
        self,
        states: list[SimState],
        refs_next: list[TargetFrame],
        outputs: np.ndarray,
        ids: Sequence[int] | None = None,
    ) -> ResidualActions:
        """The commands of network outputs [N, act_dim] for each environment's state and next
        reference frame (module doc); ``ids`` names the environments when they are not all
        of them, in order. Outputs of zero give the controllers' actions exactly."""
        scale = bound_scale(self.config, outputs)
        learned = self.config.learn_residual_scale
        controllers = self.controllers if ids is None else [self.controllers[i] for i in ids]
        base: list[Action] = []
        residual = np.zeros((len(states), 6))
        force = np.zeros(len(states))
        for i, (ctrl, state, ref) in enumerate(zip(controllers, states, refs_next, strict=True)):
            if learned:  # the bounds the controller plans with (its own, x the factor)
                weight = ctrl.humanoid.weight
                ctrl.max_force = ctrl.residual_bound * weight * scale[i]
                ctrl.max_torque = ctrl.residual_bound * weight * TORQUE_ARM * scale[i]
            action = ctrl.act(state, ref)
            base.append(action)
            if action.residual is not None:
                residual[i] = action.residual
                force[i] = float(np.linalg.norm(action.residual[:3])) / ctrl.humanoid.weight
        targets = corrected_targets(self.config, np.stack([a.pd_targets for a in base]), outputs)
        return ResidualActions(targets, residual, force, base)

    def stats(self) -> dict[str, float]:
        """The residual use of controller 0's episode (:meth:`TrackingController.stats`)."""
        return self.controllers[0].stats()


def stack_frames(frames: list[TargetFrame]) -> RefBatch:
    """Reference frames stacked along a new leading axis."""
    return RefBatch(**{f: np.stack([getattr(fr, f) for fr in frames]) for f in _REF_FIELDS})


def act_batch(
    model: ActorCritic,
    controllers: ResidualControllers,
    states: list[SimState],
    refs_next: list[TargetFrame],
    ids: Sequence[int] | None = None,
) -> ResidualActions:
    """The mean (deterministic) commands for N environments (``ids`` of ``controllers``,
    or all of them): one network forward for all."""
    if len(states) == 1:
        obs = imitation_observation(states[0], refs_next[0])[None]
    else:
        obs = imitation_observation(SimState.stack(states), stack_frames(refs_next))
    return controllers.act(states, refs_next, mean_outputs(model, obs.astype(np.float32)), ids)


class ResidualImitator(Imitator):
    """A trained residual imitator for one environment (module doc)."""

    name = "residual"

    def __init__(
        self, checkpoint: ResidualCheckpoint, humanoid: Humanoid | None = None, residual_bound: float | None = None
    ):
        self.checkpoint = checkpoint
        self.model = checkpoint.model.eval()
        self.controllers = ResidualControllers(checkpoint.config, 1, humanoid, residual_bound)
        self.humanoid = self.controllers.controllers[0].humanoid

    @classmethod
    def load(
        cls, path: str | Path, humanoid: Humanoid | None = None, residual_bound: float | None = None
    ) -> ResidualImitator:
        """From a checkpoint file or run folder (a bad one is a one-line InputError)."""
        return cls(ResidualCheckpoint.load(path), humanoid, residual_bound)

    @property
    def residual_bound(self) -> float:
        return self.controllers.residual_bound

    def reset(self) -> None:
        self.controllers.reset(0)

    def act(self, state: SimState, reference_next: TargetFrame) -> Action:
        out = act_batch(self.model, self.controllers, [state], [reference_next])
        return Action(out.pd_targets[0], out.controller[0].residual)

    def stats(self) -> dict[str, float]:
        return self.controllers.stats()

    def describe(self) -> str:
        """One line for tables: the checkpoint and the bound it runs at."""
        return (
            f"residual over tracking, residual bound {self.residual_bound:g} x body weight "
            f"({self.checkpoint.describe()})"
        )
