"""The residual imitator's checkpoint: the project's one format (:mod:`simxr_bench.checkpoint`,
method ``residual``).

Fields used: ``config`` (:class:`~.config.ResidualConfig` as a dict), ``model`` (the
network's state dict, observation normaliser included), ``train_config`` (the PPO
settings), ``optimizer`` (Adam's state, for resuming), ``rng`` (torch's CPU generator),
``sampler`` (``{"starts": episode starts drawn so far, "failures": {clip: times a
pass over the training clips failed it}}``, the hard negatives), ``dataset`` (what it was
trained on: library, split, sequences, frames), ``epoch`` (PPO iterations done),
``samples`` (control steps simulated), ``extra`` (``{"seconds": training wall time}``),
``history`` (one dict per iteration).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from simxr_data.errors import InputError

from ...checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint, save_checkpoint
from ..ppo.policy import ActorCritic
from .config import ResidualConfig
from .policy import residual_network

METHOD = "residual"


@dataclass
class ResidualCheckpoint:
    """A residual imitator and where its training stands."""

    config: ResidualConfig
    model: ActorCritic
    iteration: int = 0
    samples: int = 0  # control steps simulated in training
    seconds: float = 0.0  # training wall time (s)
    starts: int = 0  # episode starts drawn (EpisodeStarts.drawn)
    failures: dict[str, int] = field(default_factory=dict)  # hard negatives: failed passes per clip
    train_config: dict = field(default_factory=dict)
    dataset: dict = field(default_factory=dict)
    optimizer: dict | None = None
    rng: Any = None
    history: list[dict] = field(default_factory=list)

    @classmethod
    def fresh(cls, config: ResidualConfig | None = None) -> ResidualCheckpoint:
        """An untrained imitator (its actions are the tracking controller's)."""
        config = config or ResidualConfig()
        return cls(config, residual_network(config))

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (a file, or a run folder's checkpoint.pt)."""
        return save_checkpoint(
            path,
            TrainingCheckpoint(
                method=METHOD,
                config=self.config.to_dict(),
                model=self.model.state_dict(),
                train_config=self.train_config,
                optimizer=self.optimizer,
                rng=self.rng,
                sampler={"starts": self.starts, "failures": self.failures},
                dataset=self.dataset,
                extra={"seconds": self.seconds},
                epoch=self.iteration,
                samples=self.samples,
                history=self.history,
            ),
        )

    @classmethod
    def load(cls, path: str | Path) -> ResidualCheckpoint:
        """Read a checkpoint; anything that is not a residual imitator's is a one-line InputError."""
        ckpt = load_checkpoint(path, METHOD)
        try:
            config = ResidualConfig.from_dict(ckpt.config)
            model = residual_network(config)
            model.load_state_dict(ckpt.model)
        except (RuntimeError, TypeError, ValueError) as exc:  # weights or settings of another version
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(checkpoint_file(path), f"does not fit this toolkit's residual imitator: {first}") from None
        model.eval()
        return cls(
            config,
            model,
            ckpt.epoch,
            ckpt.samples,
            float(ckpt.extra.get("seconds", 0.0)),
            int(ckpt.sampler.get("starts", 0)),
            {str(k): int(v) for k, v in ckpt.sampler.get("failures", {}).items()},
            dict(ckpt.train_config),
            dict(ckpt.dataset),
            ckpt.optimizer,
            ckpt.rng,
            list(ckpt.history),
        )

    def describe(self) -> str:
        """One line: what was trained on what, for how long."""
        data = self.dataset
        on = f" on {data['library']} ({data.get('split', '?')}, {data.get('sequences', '?')} sequences)" if data else ""
        cfg = self.config
        scale = ", learned residual scale" if cfg.learn_residual_scale else ""
        return (
            f"{self.iteration} PPO iterations, {self.samples} samples, {self.seconds / 60:.1f} min{on}; "
            f"trained at residual bound {cfg.residual_bound:g}, gains {cfg.gains}{scale}"
        )
