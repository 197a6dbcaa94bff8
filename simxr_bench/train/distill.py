"""DAgger distillation of a student from a privileged teacher (SimXR §3.3; its public code).

One epoch:

1. every environment starts an episode at a random frame of a training
   sequence (:class:`~simxr_bench.rollout.sampler.SequenceSampler`: uniform, or hard negatives);
2. for ``horizon`` control steps the **student's** action drives the
   simulation while the **teacher** labels every state the student visits
   (DAgger's mixture: at each step each environment is driven by the teacher
   instead with probability β, which falls linearly from ``teacher_mix`` to 0
   over the first ``teacher_mix_samples`` samples (or ``teacher_mix_epochs``
   epochs); SimXR's code uses β = 0 throughout, the default)
   (:meth:`~simxr_bench.sim.batched.BatchedEnv.step_labelled`); an episode ends
   when the simulated headset is ``termination_distance`` (0.25 m) off the
   recorded one or after ``episode_length`` steps, and the environment starts
   another;
3. the samples join the aggregated data (:class:`~simxr_bench.rollout.replay.ReplayBuffer`,
   ``replay`` samples; 0: this epoch's alone, as SimXR's code); the student's
   running normalisers take in the epoch's inputs, then ``mini_epochs`` x
   (epoch samples / ``minibatch``) Adam steps on minibatches drawn from the
   data minimise the mean L2 norm of (student − teacher) action vectors
   (:mod:`simxr_bench.policies.action_space`), gradient norm clipped at
   ``grad_clip``. With no replay these are SimXR's passes over shuffled
   minibatches; with replay, the same number of steps over the aggregate (DAgger
   proper, far more sample-efficient at CPU scale). GRU students train on the
   epoch's whole environment histories instead.

A run trains for a budget of simulation samples: ``samples`` (rounded up to
whole epochs of ``num_envs`` x ``horizon``), or ``epochs`` epochs where it is 0.
Wall time never decides the result: ``train(max_seconds=...)`` only stops early
with a checkpoint, and such a run is incomplete until it is resumed.

Every ``eval_every`` epochs every training sequence (or, with
``eval_sequences``, a seeded draw of that many, new at each evaluation) is run
from its first frame with SimXR's 0.5 m rule; its failures feed the hard-negative sampler
and the log (Succ, G-MPJPE). Checkpoints are written every
``checkpoint_every`` epochs and after each evaluation.

The student's image latents come from a latent provider (:mod:`.latents`): end
to end through its own backbone (the paper's), or, with a frozen pose-pretrained
encoder, from a per-frame cache beside the run (``RUN/latents.npz``, computed
once, checked on every start), so no backbone runs in training.

Episodes restart at every epoch (SimXR's run them on across epochs): the
state of a run is then only what the checkpoint holds, so a resumed run is
bit-for-bit the uninterrupted one. Every random draw comes from
:func:`simxr_data.randomness.rng_for` keyed by (seed, epoch, ...), and torch
runs on ``threads`` threads, so two runs with the same seed give the same
weights on the same machine.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch

from simxr_data.errors import InputError
from simxr_data.randomness import rng_for

from ..checkpoint import TrainingCheckpoint, checkpoint_file, load_checkpoint
from ..metrics import aggregate, sequence_errors
from ..policies.action_space import decode, encode
from ..policies.encoder.file import PretrainedEncoder
from ..policies.inputs import student_inputs
from ..policies.registry import MethodSpec, method_of
from ..rollout.policy import run_policy
from ..rollout.replay import FIELDS as REPLAY_FIELDS
from ..rollout.replay import ReplayBuffer
from ..rollout.sampler import SequenceSampler
from ..sensors import SensorStream
from ..sim.batched import BatchedEnv
from ..sim.success import Termination
from ..teachers.registry import ImitatorSpec, parse_teacher_name
from .curves import plot_training_curve
from .latents import CachedLatents, EndToEndLatents, latent_provider
from .run import save_run, write_run_config

FREE_ON_RESUME = (
    "epochs",
    "samples",
    "workers",
    "device",
    "ray",
)  # may change when a run is resumed (the results do not depend on them)


@dataclass(frozen=True)
class DistillConfig:
    """The distillation loop (module doc). SimXR's own run: 512 environments x 32 steps,
    6 mini-epochs of 1024, Adam 5e-4, clip 50, about 1e8 samples on a GPU."""

    epochs: int = 100
    num_envs: int = 16
    horizon: int = 32
    mini_epochs: int = 6
    minibatch: int = 1024
    lr: float = 5e-4
    grad_clip: float = 50.0
    episode_length: int = 300
    termination_distance: float = 0.25  # m, headset
    eval_every: int = 10  # epochs (0: never)
    eval_sequences: int = 0  # training sequences run at each evaluation, drawn anew each time (0: all)
    checkpoint_every: int = 5  # epochs
    hard_negatives: bool = True
    teacher_mix: float = 0.0  # β of the first epoch: the chance a step is driven by the teacher
    teacher_mix_epochs: int = 0  # epochs over which β falls linearly to 0 (where teacher_mix_samples is 0)
    replay: int = 0  # samples kept (DAgger's aggregate); 0: the latest epoch only (SimXR)
    teacher: str = "tracking"  # tracking, ppo:PATH or residual:PATH (policies.registry.parse_teacher_name)
    teacher_residual: float = 0.3  # x body weight
    workers: int = 2
    threads: int = 1
    device: str = "cpu"  # torch device of the network ("cuda" on a GPU machine)
    seed: int = 0
    feasible_only: bool = False  # train on the sequences a flat floor allows (SensorStream.feasibility)
    ray: str | None = None  # simulation workers on Ray actors ("local", "auto" or an address; BatchedEnv)
    samples: int = 0  # the sample budget (0: epochs x num_envs x horizon)
    teacher_mix_samples: int = 0  # samples over which β falls linearly to 0 (0: teacher_mix_epochs)

    def __post_init__(self) -> None:
        parse_teacher_name(self.teacher)  # a name the registry builds (no file read here)

    @property
    def samples_per_epoch(self) -> int:
        return self.num_envs * self.horizon

    @property
    def total_epochs(self) -> int:
        """Epochs of the budget: ``samples`` rounded up to whole epochs, else ``epochs``."""
        return -(-self.samples // self.samples_per_epoch) if self.samples > 0 else self.epochs

    @property
    def budget(self) -> int:
        """The sample budget the run trains for."""
        return self.total_epochs * self.samples_per_epoch

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> DistillConfig:
        return cls(**{f.name: data[f.name] for f in fields(cls) if f.name in data})


@dataclass(frozen=True)
class EpochLog:
    epoch: int
    samples: int  # total so far
    loss: float  # mean over the epoch's minibatches
    samples_per_second: float
    mean_episode_length: float  # steps of the episodes that ended this epoch (nan if none)
    seconds: float


def action_loss(pred: torch.Tensor, label: torch.Tensor) -> torch.Tensor:
    """The mean L2 norm of (predicted - label) action vectors over every leading dimension."""
    return torch.linalg.vector_norm(pred - label, dim=-1).mean()


class DistillTrainer:
    """Trains a student on a dataset into a run folder (module doc). The method is the
    registered one that ``student`` configures (:func:`~simxr_bench.policies.registry.method_of`):
    its spec builds the model and the policy and names the checkpoint. ``encoder``: the
    pretrained encoder's file that a student with ``frozen_encoder`` freezes (None: end to
    end)."""

    config_type = DistillConfig  # the loop's configuration (train/student.py fills it from the options)

    curve = ("action loss (mean L2)", "distillation loss")  # curve.png: loss axis, loss panel

    def __init__(
        self,
        stream: SensorStream,
        student,
        config: DistillConfig,
        run_dir: str | Path,
        encoder: PretrainedEncoder | None = None,
    ):
        self.spec: MethodSpec = method_of(student)
        self.method = self.spec.name  # the checkpoint's and the run folder's method name
        self.stream, self.student_config, self.config = stream, student, config
        self.run_dir = Path(run_dir)
        self.check_configs()
        self.train_seqs = stream.require_split("train", config.feasible_only)
        self._index = {name: i for i, name in enumerate(self.train_seqs)}  # image keys: (index, frame)
        torch.manual_seed(config.seed)
        torch.set_num_threads(config.threads)
        self.device = torch.device(config.device)
        self.model = self.make_model().to(self.device)
        self.latents: EndToEndLatents | CachedLatents = latent_provider(
            stream, self.train_seqs, self.model, self.run_dir, encoder, self.device
        )
        self.policy = self.make_policy()
        self.extra = self.extra_modules().to(self.device)
        trained = [p for p in [*self.model.parameters(), *self.extra.parameters()] if p.requires_grad]
        self.opt = torch.optim.Adam(trained, lr=config.lr)
        self.sampler = SequenceSampler(self.train_seqs, config.hard_negatives)
        self.replay = ReplayBuffer(config.replay)
        self.epoch, self.samples, self.history = 0, 0, []
        self.last_terms: dict[str, float] = {}
        self.prepare()
        if checkpoint_file(self.run_dir).exists():
            self._resume(load_checkpoint(self.run_dir, self.method))
        self.env: BatchedEnv | None = None

    # ------------------------------------------------------------ what subclasses change
    def check_configs(self) -> None:
        """Refuse a network configuration that does not fit the training's."""
        student, config = self.student_config, self.config
        if student.residual and student.residual_bound != config.teacher_residual:
            raise ValueError(
                f"the student's residual bound ({student.residual_bound}) must be the teacher's "
                f"({config.teacher_residual})"
            )

    def make_model(self) -> torch.nn.Module:
        return self.spec.build_model(self.student_config)

    def make_policy(self):
        return self.spec.build_policy(self.model)

    def prepare(self) -> None:
        """Anything else built before a checkpoint is resumed (none here)."""

    def epoch_terms(self) -> dict:
        """Extra entries of an epoch's log: the mean of each of the loss's terms (:meth:`batch_loss`)."""
        return {f"loss_{k}": v for k, v in self.last_terms.items()}

    def extra_modules(self) -> torch.nn.ModuleDict:
        """Trained modules beside the student (none for distillation; a critic for RL)."""
        return torch.nn.ModuleDict()

    @property
    def training_objective(self) -> str:
        return "dagger"

    # ------------------------------------------------------------ state
    def _resume(self, ckpt: TrainingCheckpoint) -> None:
        path = checkpoint_file(self.run_dir)
        mine, theirs = self._train_config(), dict(ckpt.train_config)
        for key in (
            "objective",
            "teacher_mix",
            "teacher_mix_epochs",
            "feasible_only",
            "samples",
            "teacher_mix_samples",
            "eval_sequences",
        ):  # runs saved before these fields
            theirs.setdefault(key, mine[key] if key == "objective" else getattr(DistillConfig, key))
        for key in FREE_ON_RESUME:
            mine.pop(key), theirs.pop(key, None)
        try:
            saved = type(self.student_config).from_dict(ckpt.config)  # fields added since: their defaults
        except (TypeError, ValueError):
            saved = None
        if saved != self.student_config or theirs != mine:
            raise InputError(path, "holds a run with other settings; use another --out or the same options")
        if ckpt.dataset.get("config_hash") != self.stream.identity().get("config_hash"):
            raise InputError(path, "was trained on another dataset; use another --out")
        self.model.load_state_dict(ckpt.model)
        self.extra.load_state_dict(ckpt.extra)
        self.model.to(self.device), self.extra.to(self.device)
        self.opt.load_state_dict(ckpt.optimizer)
        self.sampler.load_state_dict(ckpt.sampler)
        self.replay.load_state_dict(ckpt.replay)
        self.epoch, self.samples, self.history = ckpt.epoch, ckpt.samples, list(ckpt.history)

    def _train_config(self) -> dict:
        return {**self.config.to_dict(), "objective": self.training_objective}

    def checkpoint(self) -> TrainingCheckpoint:
        return TrainingCheckpoint(
            method=self.method,
            config=self.student_config.to_dict(),
            model=self.model.state_dict(),
            train_config=self._train_config(),
            optimizer=self.opt.state_dict(),
            rng=torch.get_rng_state(),
            sampler=self.sampler.state_dict(),
            replay=self.replay.state_dict(),
            extra=self.extra.state_dict(),
            dataset=self.stream.identity(),
            rig=self.stream.rig_name,
            epoch=self.epoch,
            samples=self.samples,
            history=self.history,
        )

    def save(self) -> None:
        save_run(self.run_dir, self.checkpoint(), self.history)
        loss_label, loss_title = self.curve
        title = self.spec.hooks.get("title", self.method)
        plot_training_curve(self.history, self.run_dir / "curve.png", title, loss_label, loss_title)

    # ------------------------------------------------------------ loop
    def _open_env(self) -> BatchedEnv:
        cfg = self.config
        teacher = ImitatorSpec.named(cfg.teacher, cfg.teacher_residual)
        env = BatchedEnv(
            cfg.num_envs,
            cfg.workers,
            rig=None,
            teacher=teacher,
            termination=Termination("head", head_distance=cfg.termination_distance),
            ray=cfg.ray,
        )
        env.set_clips({s: self.stream.reference(s) for s in self.train_seqs})
        return env

    def teacher_share(self, epoch: int) -> float:
        """β of ``epoch`` (0-based): the chance that a step is driven by the teacher."""
        cfg = self.config
        if cfg.teacher_mix <= 0:
            return 0.0
        if cfg.teacher_mix_samples > 0:
            return cfg.teacher_mix * max(0.0, 1.0 - epoch * cfg.samples_per_epoch / cfg.teacher_mix_samples)
        if epoch >= cfg.teacher_mix_epochs:
            return 0.0
        return cfg.teacher_mix * (1.0 - epoch / cfg.teacher_mix_epochs)

    def _draw(self, key: tuple) -> tuple[str, int]:
        rng = rng_for(self.config.seed, "dagger", *key)
        name = self.sampler.draw(rng)
        return name, int(rng.integers(0, max(self.stream.frames(name) - 2, 1)))

    def _restart(
        self, env: BatchedEnv, restart: np.ndarray, t: int, names: list[str], length: np.ndarray, ended: list[int]
    ):
        """New episodes for environments ``restart`` after step ``t`` (``names``, ``length`` and
        ``ended`` updated in place); returns the gathered step."""
        ended += length[restart].tolist()
        new = [self._draw((self.epoch, "restart", t, int(i))) for i in restart]
        for i, (name, _) in zip(restart, new):
            names[i] = name
        length[restart] = 0
        return env.reset(restart.tolist(), [d[0] for d in new], [d[1] for d in new])

    def start_episodes(self, env: BatchedEnv) -> tuple[list[str], object]:
        """Every environment's first episode of the epoch (a drawn sequence and frame) and the
        policy's memory cleared: (sequence names, the gathered step)."""
        draws = [self._draw((self.epoch, "start", i)) for i in range(self.config.num_envs)]
        names = [d[0] for d in draws]
        step = env.reset(range(self.config.num_envs), names, [d[1] for d in draws])
        self.policy.reset()
        return names, step

    def collect(self, env: BatchedEnv) -> tuple[dict[str, np.ndarray], list[int]]:
        """One epoch's rollout: student inputs and teacher labels, [horizon x envs]."""
        cfg, n = self.config, self.config.num_envs
        names, step = self.start_episodes(env)
        length = np.zeros(n, dtype=np.int64)
        ended: list[int] = []
        buf: dict[str, list] = {
            k: [] for k in ("proprio", "headset", "label", "first", "image_sequence", "image_frame")
        }
        first = np.ones(n, dtype=bool)
        beta = self.teacher_share(self.epoch)
        mix_rng = rng_for(cfg.seed, "dagger", self.epoch, "teacher-mix")
        for t in range(cfg.horizon):
            sequence, frame = self.image_keys(names, step.frame)
            obs = self.stream.observe(names, step.frame, step.state, self.latents.needs_images)
            inputs = student_inputs(self.student_config, obs, self.latents.rollout(sequence, frame))
            vectors = self.policy.act_vectors(inputs)
            pd, res = decode(vectors, step.state, step.weight, self.student_config.residual_bound)
            by_teacher = mix_rng.random(n) < beta if beta > 0 else None
            nxt = env.step_labelled(pd, res, by_teacher)
            labels = encode(nxt.actions, nxt.residuals, step.state, step.weight, self.student_config.residual)
            buf["proprio"].append(inputs.proprio)
            buf["headset"].append(inputs.headset)
            buf["label"].append(labels.astype(np.float32))
            buf["first"].append(first.copy())
            buf["image_sequence"].append(sequence)
            buf["image_frame"].append(frame)
            length += 1
            restart = np.flatnonzero(nxt.done | (length >= cfg.episode_length))
            first[:] = False
            if restart.size:
                nxt = self._restart(env, restart, t, names, length, ended)
                first[restart] = True
                self.policy.reset(first)
            step = nxt
        data = {k: np.stack(v) for k, v in buf.items() if v}
        return data, ended

    def update(self, data: dict[str, np.ndarray]) -> float:
        """Aggregate, normalisers, then Adam steps on :meth:`batch_loss` (module doc); returns the
        mean loss and keeps the mean of each of its terms in ``self.last_terms``."""
        cfg = self.config
        proprio = torch.from_numpy(data["proprio"]).to(self.device)
        headset = torch.from_numpy(data["headset"]).to(self.device)
        self.model.update_normalizers(proprio, headset if self.student_config.headset else None)
        self.model.train()
        gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + self.epoch)
        terms: list[dict[str, float]] = []
        if getattr(self.student_config, "gru", False):
            losses = self._update_recurrent(data, gen)
        else:
            # explicit sizes: -1 is ambiguous for an empty feature (--no-headset)
            self.replay.add(
                {k: data[k].reshape(data[k].shape[0] * data[k].shape[1], *data[k].shape[2:]) for k in REPLAY_FIELDS}
            )
            new = data["label"].shape[0] * data["label"].shape[1]
            losses = []
            for _ in range(cfg.mini_epochs):
                for idx in self.minibatches(new, gen):
                    batch = self.replay.get(idx.numpy())
                    b = {k: torch.from_numpy(v).to(self.device) for k, v in batch.items() if not k.startswith("image_")}
                    loss, parts = self.batch_loss(batch, b)
                    losses.append(self._step(loss))
                    terms.append(parts)
        self.model.eval()
        self.last_terms = {k: float(np.mean([p[k] for p in terms])) for k in terms[0]} if terms else {}
        return float(np.mean(losses))

    def batch_loss(
        self, batch: dict[str, np.ndarray], b: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """The loss of one minibatch of the aggregate (``batch`` as stored, ``b`` its tensors)
        and its terms' batch means: here the mean L2 norm of (student - teacher) action vectors
        (:mod:`simxr_bench.policies.action_space`), no terms."""
        latent = self._latent(batch)
        pred, _ = self.model(b["proprio"], b["headset"], None, latent=latent)
        return action_loss(pred, b["label"]), {}

    def minibatches(self, new: int, gen: torch.Generator) -> list[torch.Tensor]:
        """One pass's sample indices into the aggregate: with no replay SimXR's shuffled pass
        over the epoch's ``new`` samples, with replay as many minibatches drawn from it all."""
        cfg = self.config
        if cfg.replay <= 0:
            return list(torch.randperm(self.replay.size, generator=gen).split(cfg.minibatch))
        size = min(cfg.minibatch, self.replay.size)
        return [torch.randint(self.replay.size, (size,), generator=gen) for _ in range(-(-new // cfg.minibatch))]

    def image_keys(self, names: list[str], frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(training-sequence index [B], frame [B]) of the images that environments following
        ``names`` at ``frames`` observe: the incoming frame t+1, the last where a sequence ends
        (:meth:`~simxr_bench.sensors.SensorStream.observe`)."""
        sequence = np.array([self._index[nm] for nm in names])
        return sequence, np.minimum(np.asarray(frames) + 1, [self.stream.frames(nm) - 1 for nm in names])

    def _latent(self, batch: dict[str, np.ndarray]) -> torch.Tensor:
        """The image latents [B, V x F] of a minibatch, by its (sequence, frame) keys (the
        latent provider's: through the backbone, or from the cache)."""
        return self.latents.latent(batch["image_sequence"], batch["image_frame"])

    def _update_recurrent(self, data: dict[str, np.ndarray], gen: torch.Generator) -> list[float]:
        """GRU students: minibatches of whole environment histories, the hidden state
        zeroed where an episode starts (truncated back-propagation over the horizon)."""
        cfg = self.config
        steps, n = data["label"].shape[:2]
        per_batch = max(1, cfg.minibatch // steps)
        t = {k: torch.from_numpy(v).to(self.device) for k, v in data.items()}
        frozen = self.latents.frozen  # a frozen encoder's latents never change: look them up once
        keys = {k: data[k].reshape(-1) for k in ("image_sequence", "image_frame")}
        all_latents = self._latent(keys).reshape(steps, n, -1) if frozen else None
        losses = []
        for _ in range(cfg.mini_epochs):
            for envs in torch.randperm(n, generator=gen).split(per_batch):
                if frozen:
                    latent = all_latents[:, envs]
                else:  # the backbone trains: its latents go through it in this step's graph
                    sel = {k: data[k][:, envs.numpy()].reshape(-1) for k in keys}
                    latent = self._latent(sel).reshape(steps, len(envs), -1)
                preds = self.model.forward_sequence(
                    t["proprio"][:, envs], t["headset"][:, envs], latent, t["first"][:, envs]
                )
                losses.append(self._step(action_loss(preds, t["label"][:, envs])))
        return losses

    def _step(self, loss: torch.Tensor) -> float:
        """One Adam step on ``loss``, the gradient norm clipped; the loss's value."""
        self.opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.config.grad_clip)
        self.opt.step()
        return float(loss.detach())

    def evaluation_sequences(self) -> list[str]:
        """The training sequences of this epoch's evaluation: all, or a seeded draw of
        ``eval_sequences`` of them (in training order)."""
        count = self.config.eval_sequences
        if count <= 0 or count >= len(self.train_seqs):
            return self.train_seqs
        chosen = rng_for(self.config.seed, "dagger", self.epoch, "evaluation").choice(
            len(self.train_seqs), count, replace=False
        )
        return [self.train_seqs[i] for i in sorted(chosen)]

    def evaluate(self, env: BatchedEnv) -> dict:
        """The evaluation's training sequences (:meth:`evaluation_sequences`) from frame 0
        (SimXR's 0.5 m rule, stop at the fall)."""
        episodes, _ = run_policy(env, self.stream, self.policy, self.evaluation_sequences(), continue_after_fall=False)
        errors = [
            sequence_errors(e.until_fall(), self.stream.reference(e.name).body_pos[: e.until_fall().shape[0]])
            for e in episodes
        ]
        failed = [e.name for e in episodes if not e.success]
        env.set_termination(Termination("head", head_distance=self.config.termination_distance))
        env.set_clips({s: self.stream.reference(s) for s in self.train_seqs})
        return {"succ": 1.0 - len(failed) / len(episodes), "g_mpjpe": aggregate(errors)["g_mpjpe"], "failed": failed}

    def train(
        self, progress: Callable[[dict], None] | None = None, max_seconds: float | None = None
    ) -> TrainingCheckpoint:
        """Run until the budget (``config.total_epochs``; resuming where the run folder's
        checkpoint ended), or until ``max_seconds`` of wall time have passed (then a checkpoint
        is written and the run is incomplete)."""
        cfg = self.config
        began = time.perf_counter()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        run_config = {
            "method": self.method,
            "objective": self.training_objective,
            "network": self.student_config.to_dict(),
            "train": cfg.to_dict(),
            "dataset": self.stream.identity(),
        }
        write_run_config(self.run_dir, run_config)
        env = self._open_env()
        try:
            while self.epoch < cfg.total_epochs:
                start = time.perf_counter()
                data, ended = self.collect(env)
                loss = self.update(data)
                self.epoch += 1
                n = data["label"].shape[0] * data["label"].shape[1]
                self.samples += n
                seconds = time.perf_counter() - start
                log = asdict(
                    EpochLog(
                        self.epoch,
                        self.samples,
                        loss,
                        n / seconds,
                        float(np.mean(ended)) if ended else float("nan"),
                        seconds,
                    )
                )
                log.update(self.epoch_terms())
                if cfg.eval_every and self.epoch % cfg.eval_every == 0:
                    result = self.evaluate(env)
                    self.sampler.update(result["failed"])
                    log.update(train_succ=result["succ"], train_g_mpjpe=result["g_mpjpe"], failed=len(result["failed"]))
                self.history.append(log)
                if progress:
                    progress(log)
                out_of_time = max_seconds is not None and time.perf_counter() - began > max_seconds
                if (
                    self.epoch % cfg.checkpoint_every == 0
                    or "train_succ" in log
                    or self.epoch == cfg.total_epochs
                    or out_of_time
                ):
                    self.save()
                if out_of_time:
                    break
        finally:
            env.close()
        return self.checkpoint()
