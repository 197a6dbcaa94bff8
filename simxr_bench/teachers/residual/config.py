"""The residual imitator's configuration and its training's (both saved in its checkpoint).

The policy sees PHC's 934-d observation (:mod:`simxr_bench.sim.features`) and
outputs ``act_dim`` numbers ``a``: 69 corrections added to the tracking
controller's PD targets, ``action_scale`` x a (rad), and, with
``learn_residual_scale``, one more number that scales the controller's residual
force bound by ``clip(1 - a[69], 0, 1)`` (1 at a = 0: the bound unchanged).
:class:`ResidualTraining` holds the PPO settings (:class:`~simxr_bench.teachers.ppo.trainer.PPOConfig`)
and what the residual imitator adds: the reward's residual cost, the critic's warm-up
and PHC's hard-negative mining (every ``eval_every`` iterations each training clip runs
from its first frame, :mod:`.evaluation`; ``hard_share`` of the episode starts then go
to the clips that failed, in proportion to their failure counts, the rest stay uniform).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from ...sim.features import OBS_DIM
from ...sim.hinges import NUM_HINGES
from ..ppo.trainer import PPOConfig
from ..tracking import GAIN_PRESETS


@dataclass(frozen=True)
class ResidualConfig:
    """Network and action settings of a residual imitator."""

    obs_dim: int = OBS_DIM
    hidden: tuple[int, ...] = (512, 256)  # MLP widths (SiLU), actor and critic alike
    action_scale: float = 0.1  # rad of PD-target correction per action unit
    learn_residual_scale: bool = False  # one more output: the residual bound's scale (module doc)
    residual_bound: float = 0.1  # x body weight: the tracking controller's bound while training
    gains: str = "track"  # the tracking controller's gains preset (TrackingGains.preset)
    init_log_std: float = -1.0  # exploration: log standard deviation per action unit at the start

    def __post_init__(self) -> None:
        if self.gains not in GAIN_PRESETS:
            raise ValueError(f"unknown gains preset {self.gains!r}; choose one of {sorted(GAIN_PRESETS)}")
        if self.action_scale <= 0:
            raise ValueError(f"action_scale must be > 0, got {self.action_scale}")
        if self.residual_bound < 0:
            raise ValueError(f"residual_bound must be >= 0, got {self.residual_bound}")

    @property
    def act_dim(self) -> int:
        return NUM_HINGES + int(self.learn_residual_scale)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> ResidualConfig:
        """The config of a checkpoint's dict (unknown keys are an error, lists become tuples)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown residual imitator settings {unknown}")
        values = dict(data)
        if "hidden" in values:
            values["hidden"] = tuple(int(h) for h in values["hidden"])
        return cls(**values)


# PPO settings of the residual imitator: the PPO imitator's (gamma 0.95, lambda 0.95, clip
# 0.2, 4 epochs of 512-sample minibatches), with a smaller step: the start is a working
# controller, not a random policy, and large steps of a noisy gradient move it away.
RESIDUAL_PPO = PPOConfig(lr=1e-4)


@dataclass(frozen=True)
class ResidualTraining:
    """How a residual imitator is trained (:mod:`.trainer`)."""

    ppo: PPOConfig = RESIDUAL_PPO
    residual_cost: float = 0.0  # reward: minus this x applied residual force / body weight
    # first iterations: the critic alone is trained (the policy stays the controller) and the
    # observation normaliser takes its statistics, fixed from then on (0: it stays the identity)
    critic_warmup: int = 5
    eval_every: int = 0  # iterations between passes over the training clips (0: never, uniform starts)
    hard_share: float = 0.5  # of the episode starts, drawn from the failed clips (PHC's rule: 1)

    def __post_init__(self) -> None:
        if self.residual_cost < 0:
            raise ValueError(f"residual_cost must be >= 0, got {self.residual_cost}")
        if self.critic_warmup < 0:
            raise ValueError(f"critic_warmup must be >= 0, got {self.critic_warmup}")
        if self.eval_every < 0:
            raise ValueError(f"eval_every must be >= 0, got {self.eval_every}")
        if not 0.0 <= self.hard_share <= 1.0:
            raise ValueError(f"hard_share must be in [0, 1], got {self.hard_share}")

    def to_dict(self) -> dict:
        return asdict(self)
