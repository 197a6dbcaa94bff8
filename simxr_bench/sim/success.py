"""Success and termination bookkeeping for an imitation episode.

Two success rules (ZhengyiLuo/PHC and ZhengyiLuo/SimXR):

* SimXR: at every step the simulated headset (the simulated Head through the
  rig mount) is within ``head_threshold`` (0.5 m) of the reference headset;
* PHC: at every step the mean distance over the 20 evaluation bodies (all but
  toes and hands) between simulation and reference is within ``body_threshold``
  (0.5 m).

Training terminates earlier, on PHC's rule: any body but ankles and toes more
than 0.25 m from its reference (:data:`TRAINING_TERMINATION`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simxr_data.skeleton import JOINT_INDEX, JOINT_NAMES

PHC_SUCCESS_BODIES: tuple[int, ...] = tuple(i for i, n in enumerate(JOINT_NAMES) if not n.endswith(("_Toe", "_Hand")))
TERMINATION_BODIES: tuple[int, ...] = tuple(i for i, n in enumerate(JOINT_NAMES) if not n.endswith(("_Toe", "_Ankle")))
HEAD = JOINT_INDEX["Head"]
SIMXR_HEAD_THRESHOLD = 0.5  # m, SimXR's success rule
PHC_BODY_THRESHOLD = 0.5  # m, PHC's success rule
_PHC_INDEX = np.array(PHC_SUCCESS_BODIES)
_TERMINATION_INDEX = np.array(TERMINATION_BODIES)


@dataclass(frozen=True)
class Termination:
    """When an episode stops before its reference ends.

    ``rule``: "none" (run to the end), "simxr" or "phc" (stop at the first
    failure of that success rule), "both" (stop once both rules have failed:
    evaluation, so each rule is judged on the whole episode), "body" (stop when
    any body of :data:`TERMINATION_BODIES` is more than ``body_distance`` from
    its reference: training), "head" (stop when the simulated headset is more than
    ``head_distance`` from the reference headset: SimXR's training rule).
    """

    rule: str = "none"
    body_distance: float = 0.25  # m, for rule "body"
    head_distance: float = 0.25  # m, for rule "head"

    def __post_init__(self) -> None:
        if self.rule not in ("none", "simxr", "phc", "both", "body", "head"):
            raise ValueError(f"unknown termination rule {self.rule!r}")


TRAINING_TERMINATION = Termination("body", 0.25)
HEAD_TRAINING_TERMINATION = Termination("head", head_distance=0.25)
NO_TERMINATION = Termination("none")
EVALUATION_TERMINATION = Termination("both")
SIMXR_FALL = Termination("simxr")  # stop at the first failure of SimXR's rule


@dataclass(frozen=True)
class StepCheck:
    """Distances of one step (m) and whether each rule holds."""

    head_distance: float
    mean_body_distance: float
    max_body_distance: float  # over TERMINATION_BODIES
    simxr_ok: bool
    phc_ok: bool


class SuccessTracker:
    """Accumulates :class:`StepCheck` over an episode."""

    def __init__(self, head_threshold: float = SIMXR_HEAD_THRESHOLD, body_threshold: float = PHC_BODY_THRESHOLD):
        self.head_threshold = head_threshold
        self.body_threshold = body_threshold
        self.reset()

    def reset(self) -> None:
        self.steps = 0
        self.simxr_failed_at: int | None = None
        self.phc_failed_at: int | None = None
        self.max_head_distance = 0.0
        self.max_mean_body_distance = 0.0

    def check(
        self, sim_pos: np.ndarray, ref_pos: np.ndarray, sim_headset: np.ndarray, ref_headset: np.ndarray
    ) -> StepCheck:
        """Distances for body positions [24, 3] and headset positions [3] (world, m)."""
        diff = sim_pos - ref_pos
        dist = np.sqrt((diff * diff).sum(axis=-1))
        dh = sim_headset - ref_headset
        head = math.sqrt(float(dh @ dh))
        mean_body = float(dist[_PHC_INDEX].sum()) / _PHC_INDEX.size  # .mean() without its wrapper
        return StepCheck(
            head,
            mean_body,
            float(dist[_TERMINATION_INDEX].max()),
            head <= self.head_threshold,
            mean_body <= self.body_threshold,
        )

    def update(self, frame: int, check: StepCheck) -> None:
        self.steps += 1
        self.max_head_distance = max(self.max_head_distance, check.head_distance)
        self.max_mean_body_distance = max(self.max_mean_body_distance, check.mean_body_distance)
        if not check.simxr_ok and self.simxr_failed_at is None:
            self.simxr_failed_at = frame
        if not check.phc_ok and self.phc_failed_at is None:
            self.phc_failed_at = frame

    @property
    def simxr_success(self) -> bool:
        return self.simxr_failed_at is None

    @property
    def phc_success(self) -> bool:
        return self.phc_failed_at is None


def should_stop(termination: Termination, check: StepCheck, tracker: SuccessTracker | None = None) -> bool:
    """Whether ``termination`` ends the episode after a step with ``check`` (``tracker``,
    already updated with it, is needed by rule "both")."""
    if termination.rule == "both":
        return tracker is not None and not tracker.simxr_success and not tracker.phc_success
    if termination.rule == "simxr":
        return not check.simxr_ok
    if termination.rule == "phc":
        return not check.phc_ok
    if termination.rule == "body":
        return check.max_body_distance > termination.body_distance
    if termination.rule == "head":
        return check.head_distance > termination.head_distance
    return False
