"""``simxr-bench train imitator`` and ``eval imitator``: thin shells over the library."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import click
from click.core import ParameterSource
from tqdm import tqdm

from simxr_data.errors import InputError
from simxr_data.library import MotionLibrary

from ..eval.imitation import dataset_feasibility, evaluate_imitator
from ..eval.warp_imitation import warp_imitation_table
from ..policies.options import option, ray_field
from ..sensors import SensorStream
from ..teachers.ppo.engine import PPOConfig, ppo_trainer
from ..teachers.ppo.policy import Checkpoint
from ..teachers.registry import ImitatorSpec, split_teacher_name, teachers
from ..teachers.residual.checkpoint import ResidualCheckpoint
from ..teachers.residual.config import RESIDUAL_PPO, ResidualConfig, ResidualTraining
from ..teachers.residual.imitator import ResidualImitator
from ..teachers.residual.trainer import ResidualTrainer
from ..teachers.tracking import TrackingGains
from .options import click_options, from_options

SPLITS = ("all", "train", "test")


FEASIBLE_HELP = (
    "Only the sequences a humanoid can follow on a flat floor (simxr-data info LIB --check lists the "
    "others with their reasons; docs/motion_library.md)."
)


def _clips(library: Path, split: str, feasible_only: bool = False) -> tuple[list, dict[str, bool]]:
    """The split's (id, clip) pairs (the feasible ones only with ``feasible_only``) and every
    one's feasibility on a flat floor (from the index; computed for a version-1 index)."""
    lib = MotionLibrary(library)
    clips = list(lib.clips(None if split == "all" else split))
    if not clips:
        raise InputError(library, f"no sequences in split {split!r}")
    feasible = {name: not lib.feasibility(name, clip) for name, clip in clips}
    if feasible_only:
        clips = [(name, clip) for name, clip in clips if feasible[name]]
        if not clips:
            raise InputError(library, f"no feasible sequences in split {split!r}")
    return clips, feasible


def _feasibility_note(feasible: dict[str, bool], feasible_only: bool) -> str:
    n_ok = sum(feasible.values())
    if feasible_only:
        return f"feasible only: {n_ok} of {len(feasible)}"
    return f"{n_ok} of {len(feasible)} feasible on a flat floor"


RESIDUAL_HELP = """Train an imitator on a motion library's sequences (PHC's observation and reward,
early termination when a body is 0.25 m from its reference, seeded).

\b
--kind ppo       a PPO policy alone, no residual force (PD-target offsets from the reference);
--kind residual  learned corrections added to the tracking controller's PD targets (and, with
                 --learn-residual-scale, a learned factor on its residual force bound): at
                 iteration 0 it is the tracking controller exactly; the first --critic-warmup
                 iterations train only the critic; with --eval-every N, every training clip
                 runs from its first frame each N iterations and those that fail draw
                 --hard-share of the episode starts (PHC's hard negatives).

\b
Examples:
  simxr-bench train imitator --kind residual --motions cmu/ --out residual.pt --minutes 60
  simxr-bench train imitator --kind residual --motions cmu/ --out residual.pt --eval-every 10
  simxr-bench eval imitator --motions cmu/ --split test --imitator residual:residual.pt
The checkpoint is a teacher wherever one is named: residual:residual.pt (docs/simulation.md).
"""


def _engine(warp_note: str):
    return option(
        "mujoco",
        f"Physics: MuJoCo C in --workers processes, or MuJoCo Warp{warp_note}.",
        kind="choice",
        choices=("mujoco", "warp"),
    )


def _warp_device():
    return option(None, "The warp engine's device: cuda:0, cpu [a GPU where there is one].")


_LIBRARY_HELP = "Motion library to imitate (simxr-data import; --library is the same option)."


@dataclass(frozen=True)
class TrainImitatorOptions:
    """``train imitator``'s options."""

    library: Path = option(  # noqa: RUF009 (a field: option() is dataclasses.field)
        kind="path", required=True, names=("--motions", "--library"), help=_LIBRARY_HELP
    )
    split: str = option("train", kind="choice", choices=SPLITS)
    """Sequences to train on."""
    out: Path = option(kind="file", required=True)  # noqa: RUF009
    """Checkpoint to write."""
    kind: str = option("ppo", kind="choice", choices=("ppo", "residual"))
    """ppo: a policy alone; residual: corrections over the tracking controller."""
    iterations: int = option(100, kind="int", low=1)
    """PPO iterations."""
    minutes: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Stop after this much wall time (and save), whatever --iterations says."""
    envs: int = option(16, kind="int", low=1)
    """Parallel environments."""
    workers: int = option(2, kind="int", low=0)
    """Simulation processes."""
    ray: str | None = ray_field()
    engine: str = _engine(" (--kind ppo; pip install 'simxr[warp]')")
    device: str | None = _warp_device()
    minibatch: int = option(512, kind="int", low=1)
    """Samples per PPO gradient step."""
    steps: int = option(32, kind="int", low=1)
    """Steps per environment per iteration."""
    residual: float = option(0.1, kind="float", low=0.0)
    """Residual: the tracking controller's residual force bound while training, x body weight."""
    gains: str = option("track", kind="choice", choices=("track", "balance"))
    """Residual: the tracking controller's tuning (see eval imitator --gains)."""
    action_scale: float = option(0.1, kind="float", low=0.0, low_open=True)
    """Residual: rad of PD-target correction per unit of network output."""
    learn_residual_scale: bool = option(kind="flag")
    """Residual: one more output, a factor in [0, 1] on the controller's residual force bound."""
    residual_cost: float = option(0.0, kind="float", low=0.0)
    """Residual: reward minus this x applied residual force / body weight (use with --learn-residual-scale)."""
    init_log_std: float = option(-1.0, kind="float")
    """Residual: exploration at the start, the log standard deviation per unit of network output."""
    critic_warmup: int = option(5, kind="int", low=0)
    """Residual: first iterations that train only the critic."""
    eval_every: int = option(0, kind="int", low=0)
    """Residual: iterations between runs of every training clip from its first frame (SimXR's 0.5 m rule); the
    clips that fail become PHC's hard negatives (0: never, uniform starts).
    """
    hard_share: float = option(0.5, kind="float", low=0.0, high=1.0)
    """Residual, with --eval-every: share of episode starts drawn from the failed clips, in proportion to their
    failures (PHC: 1); the rest stay uniform.
    """
    lr: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Adam step (default: ppo 3e-4, residual 1e-4)."""
    desired_kl: float | None = option(None, kind="float", low=0.0, low_open=True)
    """Adapt the Adam step to keep each minibatch's KL from the collecting policy near this (rsl_rl's schedule,
    e.g. 0.01; --lr is the first step). Default: a fixed step.
    """
    seed: int = option(0, kind="int", low=0)
    """Seed of every random draw."""
    resume: bool = option(kind="flag")
    """Continue from --out if it exists."""
    feasible_only: bool = option(kind="flag", help=FEASIBLE_HELP)
    quiet: bool = option(kind="flag")
    """No progress bar."""


@dataclass(frozen=True)
class EvalImitatorOptions:
    """``eval imitator``'s options."""

    library: Path | None = option(  # noqa: RUF009
        None, _LIBRARY_HELP, kind="path", names=("--motions", "--library")
    )
    dataset: Path | None = option(None, kind="path")  # noqa: RUF009
    """Or a rendered dataset: its sequences' ground truth, as the methods' evaluation follows it."""
    split: str = option("all", kind="choice", choices=SPLITS)
    """Sequences to evaluate."""
    kind: str = option("tracking", names=("--imitator",), metavar="NAME[:CHECKPOINT]")
    """tracking: the inverse-dynamics teacher; ppo or residual: a trained checkpoint (simxr-bench train imitator
    --kind ...), given here as residual:PATH or with --checkpoint; residual:shipped is the one that comes with
    the package (docs/simulation.md).
    """
    checkpoint: Path | None = option(None, kind="file")  # noqa: RUF009
    """Checkpoint of --imitator ppo or residual."""
    residual: float = option(0.1, kind="float", low=0.0)
    """Residual force bound, fraction of body weight (tracking, and the controller under residual)."""
    gains: str = option("track", kind="choice", choices=("track", "balance"))
    """Tracking teacher's tuning: track holds the Pelvis to the reference's place; balance follows its velocity
    more than its place and falls less, at a larger G-MPJPE (docs/simulation.md). A residual checkpoint keeps
    the tuning it was trained with.
    """
    rig: str = option("quest2")
    """Headset whose pose SimXR's success rule uses."""
    workers: int = option(2, kind="int", low=1)
    """Processes."""
    ray: str | None = ray_field("the episodes", "The same table as local processes.")
    engine: str = _engine(
        ", every sequence a world stepped together (--imitator ppo:PATH only; the physics a train imitator "
        "--engine warp checkpoint learnt on)"
    )
    device: str | None = _warp_device()
    out: Path | None = option(None, kind="file")  # noqa: RUF009
    """Write the table and episodes (JSON)."""
    feasible_only: bool = option(kind="flag", help=FEASIBLE_HELP)
    quiet: bool = option(kind="flag")
    """No progress bar."""


def _train_imitator(**values) -> None:
    o = from_options(TrainImitatorOptions, values)
    workers = o.workers
    residual_only = (
        "residual",
        "gains",
        "action_scale",
        "learn_residual_scale",
        "residual_cost",
        "init_log_std",
        "eval_every",
        "hard_share",
    )
    ctx = click.get_current_context()
    given = [n for n in (*residual_only, "critic_warmup") if ctx.get_parameter_source(n) != ParameterSource.DEFAULT]
    if o.kind == "ppo" and given:
        flags = ", ".join("--" + n.replace("_", "-") for n in given)
        raise click.UsageError(f"{flags}: only for --kind residual")
    ppo_only = [n for n in ("engine", "device") if ctx.get_parameter_source(n) != ParameterSource.DEFAULT]
    if o.kind == "residual" and ppo_only:
        raise click.UsageError(", ".join("--" + n for n in ppo_only) + ": only for --kind ppo")
    if o.engine == "warp":
        if o.ray is not None or ctx.get_parameter_source("workers") != ParameterSource.DEFAULT:
            raise click.UsageError("--engine warp steps every environment in one process: no --workers, no --ray")
        workers = 0
    elif o.device is not None:
        raise click.UsageError("--device: only with --engine warp")
    clips = dict(_clips(o.library, o.split, o.feasible_only)[0])
    loop = {"iterations": o.iterations, "num_envs": o.envs, "workers": workers, "steps_per_env": o.steps}
    loop.update(minibatch=o.minibatch, seed=o.seed, ray=o.ray, desired_kl=o.desired_kl)  # both kinds' PPO
    if o.kind == "residual":
        ppo = replace(RESIDUAL_PPO, **loop, lr=o.lr or RESIDUAL_PPO.lr)
        policy = ResidualConfig(
            action_scale=o.action_scale,
            learn_residual_scale=o.learn_residual_scale,
            residual_bound=o.residual,
            gains=o.gains,
            init_log_std=o.init_log_std,
        )
        dataset = {"library": str(o.library), "split": o.split, "feasible_only": o.feasible_only}
        _train_residual(
            clips,
            dataset,
            o.out,
            ResidualTraining(ppo, o.residual_cost, o.critic_warmup, o.eval_every, o.hard_share),
            policy,
            o.resume,
            o.minutes,
            o.quiet,
        )
        return
    ckpt = Checkpoint.load(o.out) if o.resume and o.out.exists() else None
    cfg = PPOConfig(**loop, engine=o.engine, device=o.device)
    if o.lr is not None:
        cfg = replace(cfg, lr=o.lr)
    bar = tqdm(total=o.iterations, desc=f"ppo ({o.engine})", unit="it", disable=o.quiet)

    def show(log) -> None:
        bar.set_postfix(reward=f"{log.mean_reward:.3f}", ep_len=f"{log.mean_episode_length:.1f}")
        bar.update()

    ckpt = ppo_trainer(clips, cfg, checkpoint=ckpt).train(
        o.out, progress=show, max_seconds=None if o.minutes is None else 60.0 * o.minutes
    )
    bar.close()
    first, last = ckpt.history[0], ckpt.history[-1]
    samples, seconds = sum(h["env_steps"] for h in ckpt.history), sum(h["seconds"] for h in ckpt.history)
    click.echo(
        f"{o.out}: {ckpt.iteration} iterations, {samples} samples at {samples / seconds:.0f}/s; reward/step {first['mean_reward']:.3f} -> "
        f"{last['mean_reward']:.3f}, episode length {first['mean_episode_length']:.1f} -> "
        f"{last['mean_episode_length']:.1f} frames"
    )


train_imitator_command = click.Command(
    "imitator", callback=_train_imitator, params=click_options(TrainImitatorOptions), help=RESIDUAL_HELP
)


def _train_residual(
    clips: dict,
    dataset: dict,
    out: Path,
    training: ResidualTraining,
    policy: ResidualConfig,
    resume: bool,
    minutes: float | None,
    quiet: bool,
) -> None:
    """``train imitator --kind residual``: the residual trainer with a progress bar."""
    ckpt = ResidualCheckpoint.load(out) if resume and out.exists() else None
    if ckpt is not None and ckpt.config != policy:
        click.echo(f"resuming {out}: its imitator settings are kept ({ckpt.config})", err=True)
    start = time.perf_counter()
    trainer = ResidualTrainer(clips, training, policy, ckpt, dataset)
    bar = tqdm(total=training.ppo.iterations, desc="residual", unit="it", disable=quiet)
    passes: list[float] = []

    def show(log) -> None:
        if log.train_success is not None:
            passes.append(log.train_success)
        bar.set_postfix(
            reward=f"{log.mean_reward:.3f}",
            ep_len=f"{log.mean_episode_length:.1f}",
            F=f"{log.residual_force:.3f}",
            **({"train_succ": f"{passes[-1]:.1%}"} if passes else {}),
        )
        bar.update()

    ckpt = trainer.train(out, progress=show, max_seconds=None if minutes is None else 60.0 * minutes)
    bar.close()
    first, last = ckpt.history[0], ckpt.history[-1]
    click.echo(
        f"{out}: {ckpt.iteration} iterations, {ckpt.samples} samples, {time.perf_counter() - start:.0f} s; "
        f"reward/step {first['mean_reward']:.3f} -> {last['mean_reward']:.3f}, episode length "
        f"{first['mean_episode_length']:.1f} -> {last['mean_episode_length']:.1f} frames"
        + (f"; training clips passed {passes[0]:.1%} -> {passes[-1]:.1%}" if passes else "")
    )


def _eval_imitator(**values) -> None:
    """Imitation table: Succ, G-MPJPE, MPJPE, PA-MPJPE, acc, vel, residual force; over all
    sequences and, where some cannot be followed on a flat floor, over the feasible ones."""
    o = from_options(EvalImitatorOptions, values)
    kind, checkpoint = o.kind, o.checkpoint
    if (o.library is None) == (o.dataset is None):
        raise click.UsageError("give one of --motions (a motion library) or --dataset")
    kind, named = split_teacher_name(kind)
    names = sorted(teachers())
    if kind not in names:
        raise click.BadParameter(f"{kind!r} is not one of {names}", param_hint="--imitator")
    if named is not None and checkpoint is not None:
        raise click.UsageError(f"give the checkpoint once: --imitator {kind}:PATH or --checkpoint PATH")
    checkpoint = Path(named) if named is not None else checkpoint
    if kind != "tracking" and checkpoint is None:
        raise click.UsageError(f"--imitator {kind} needs a checkpoint: --imitator {kind}:PATH")
    if checkpoint is not None and not checkpoint.exists():
        raise InputError(checkpoint, "checkpoint not found")
    ctx = click.get_current_context()
    if o.engine == "warp":
        if kind != "ppo":
            raise click.UsageError("--engine warp evaluates a PPO imitator: --imitator ppo:PATH")
        if o.ray is not None or ctx.get_parameter_source("workers") != ParameterSource.DEFAULT:
            raise click.UsageError("--engine warp steps every sequence in one process: no --workers, no --ray")
    elif o.device is not None:
        raise click.UsageError("--device: only with --engine warp")
    spec = ImitatorSpec(kind, o.residual, str(checkpoint) if checkpoint else None, TrackingGains.preset(o.gains))
    description = None
    if kind == "residual":  # loaded here too: a bad file is one line before any worker starts
        description = ResidualImitator.load(checkpoint, residual_bound=o.residual).describe()
    elif kind == "ppo":  # likewise
        Checkpoint.load(checkpoint)
    if o.dataset is not None:
        stream = SensorStream(o.dataset)
        names = stream.split(o.split)
        if not names:
            raise InputError(o.dataset, f"no sequences in split {o.split!r}")
        feasible = dataset_feasibility(stream, names)
        if o.feasible_only:
            names = [n for n in names if feasible[n]]
            if not names:
                raise InputError(o.dataset, f"no feasible sequences in split {o.split!r}")
        items = [(n, stream.reference(n)) for n in names]
    else:
        items, feasible = _clips(o.library, o.split, o.feasible_only)
    source = f"{o.library or o.dataset} ({o.split}; {_feasibility_note(feasible, o.feasible_only)})"
    if o.engine == "warp":
        table = warp_imitation_table(items, checkpoint, o.rig, source, feasible, o.device, not o.quiet)
    else:
        table = evaluate_imitator(items, spec, o.workers, o.rig, source, not o.quiet, feasible, o.ray)
    if description is not None:
        table.imitator = description
    if o.dataset is not None:
        table.dataset = {"identity": stream.identity(), "split": o.split, "feasible_only": o.feasible_only}
    click.echo(table.to_markdown())
    click.echo(f"[{table.seconds:.0f} s]")
    if o.out:
        o.out.write_text(json.dumps(table.to_dict(), indent=1))


eval_imitator_command = click.Command(
    "imitator", callback=_eval_imitator, params=click_options(EvalImitatorOptions), help=_eval_imitator.__doc__
)
