"""Roll one imitator through one reference motion and score it.

:func:`rollout` stops when the evaluation rule stops the episode and scores the
frames until then; :func:`rollout_reset_after_fall` scores a failed sequence
the way PHC's evaluation does: after each fall (SimXR's rule) the humanoid is
reset to the reference at that frame and goes on, so every frame counts.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..metrics import ALL_JOINTS, SequenceErrors, sequence_errors
from ..sim.assistance import wrench_share
from ..sim.env import HumanoidEnv
from ..sim.reference import ReferenceMotion
from ..sim.success import EVALUATION_TERMINATION, SIMXR_FALL, Termination
from ..teachers.base import Imitator


@dataclass(frozen=True)
class EpisodeResult:
    """One imitated sequence: success under both rules, errors and imitator figures."""

    name: str
    frames: int  # reference frames
    simulated: int  # frames simulated (reset frame included)
    simxr_success: bool
    phc_success: bool
    errors: SequenceErrors  # on the 11 evaluation joints
    errors_all: SequenceErrors  # on all 24 joints
    errors_phc: SequenceErrors | None = None  # every frame, reset after falls (11 joints)
    errors_phc_all: SequenceErrors | None = None  # the same on 24 joints
    # against the reference as the plan smooths it (ReferenceMotion.plan_body_pos): 11, 24 joints
    errors_plan: SequenceErrors | None = None
    errors_plan_all: SequenceErrors | None = None
    stats: dict[str, float] = field(default_factory=dict)  # imitator figures (residual use, ...)
    seconds: float = 0.0  # wall time of the rollout
    #: per simulated step, the residual wrench applied as a share of body weight (:mod:`~simxr_bench.sim.assistance`)
    residual_use: np.ndarray | None = field(default=None, compare=False)

    @property
    def steps_per_second(self) -> float:
        return (self.simulated - 1) / self.seconds if self.seconds > 0 else float("nan")


def rollout(
    env: HumanoidEnv, imitator: Imitator, reference: ReferenceMotion, termination: Termination = EVALUATION_TERMINATION
) -> tuple[np.ndarray, EpisodeResult]:
    """Imitate ``reference`` from its first frame until it ends or ``termination`` stops it.

    Returns the simulated joint positions [n, 24, 3] (world, m) and the result;
    a stopped episode fails the rules that failed and is scored on its frames.
    """
    env.termination = termination
    state = env.reset(reference, 0)
    imitator.reset()
    positions, use = [state.body_pos], []
    start = time.perf_counter()
    while True:
        action = imitator.act(state, reference.frame(env.frame + 1))
        use.append(float(wrench_share(action.residual, env.humanoid.weight)))
        step = env.step(action.pd_targets, action.residual)
        state = step.state
        if env.unstable:
            break
        positions.append(state.body_pos)
        if step.done:
            break
    seconds = time.perf_counter() - start
    sim = np.stack(positions)
    tracker = env.tracker
    result = score_episode(reference, sim, tracker.simxr_success, tracker.phc_success, imitator.stats(), seconds)
    return sim, replace(result, residual_use=np.array(use))


def score_episode(
    reference: ReferenceMotion,
    sim: np.ndarray,
    simxr_held: bool,
    phc_held: bool,
    stats: dict[str, float] | None = None,
    seconds: float = 0.0,
) -> EpisodeResult:
    """The result of an episode that simulated joints ``sim`` [n, 24, 3] (world, m) from the
    reference's first frame, the rules having held (``simxr_held``, ``phc_held``) at every
    frame simulated: a rule succeeds if it held and the episode completed; errors against
    the reference and the plan's bodies on the frames simulated."""
    gt = reference.body_pos[: sim.shape[0]]
    plan = None if reference.plan_body_pos is None else reference.plan_body_pos[: sim.shape[0]]
    completed = sim.shape[0] == reference.num_frames
    return EpisodeResult(
        name=reference.name,
        frames=reference.num_frames,
        simulated=sim.shape[0],
        simxr_success=simxr_held and completed,
        phc_success=phc_held and completed,
        errors=sequence_errors(sim, gt),
        errors_all=sequence_errors(sim, gt, ALL_JOINTS),
        errors_plan=None if plan is None else sequence_errors(sim, plan),
        errors_plan_all=None if plan is None else sequence_errors(sim, plan, ALL_JOINTS),
        stats=stats or {},
        seconds=seconds,
    )


def with_phc_scoring(result: EpisodeResult, reference: ReferenceMotion, every: np.ndarray | None) -> EpisodeResult:
    """``result`` with PHC's scoring: the errors of ``every`` [T, 24, 3], the joints of every
    frame with a reset after each fall (:func:`rollout_reset_after_fall`); None where nothing
    fell, so the episode's own frames are PHC's."""
    if every is None:
        return replace(result, errors_phc=result.errors, errors_phc_all=result.errors_all)
    return replace(
        result,
        errors_phc=sequence_errors(every, reference.body_pos),
        errors_phc_all=sequence_errors(every, reference.body_pos, ALL_JOINTS),
    )


def rollout_reset_after_fall(
    env: HumanoidEnv, imitator: Imitator, reference: ReferenceMotion
) -> tuple[np.ndarray, int]:
    """Simulated joints [T, 24, 3] of every frame, the humanoid reset to the reference
    after each fall (module doc), and the number of resets."""
    env.termination = SIMXR_FALL
    state = env.reset(reference, 0)
    imitator.reset()
    positions = np.zeros((reference.num_frames, *state.body_pos.shape))
    positions[0] = state.body_pos
    resets = 0
    while env.frame < reference.num_frames - 1:
        action = imitator.act(state, reference.frame(env.frame + 1))
        step = env.step(action.pd_targets, action.residual)
        positions[step.frame] = step.state.body_pos
        state = step.state
        if step.terminated and step.frame < reference.num_frames - 1:
            state = env.reset(reference, step.frame)
            imitator.reset()
            resets += 1
    return positions, resets
