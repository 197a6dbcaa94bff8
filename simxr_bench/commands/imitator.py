"""``simxr-bench humanoid``, ``train imitator`` and ``eval imitator``: thin shells over the library."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import click
from click.core import ParameterSource

from simxr_data.cli.base import ray_option
from simxr_data.errors import InputError
from simxr_data.library import MotionLibrary

if TYPE_CHECKING:
    from ..teachers.residual.config import ResidualConfig, ResidualTraining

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


def engine_options(warp_note: str):
    """``--engine`` (mujoco | warp) and ``--device`` (the warp engine's), ``warp_note`` saying
    what the warp engine does in that command."""

    def decorate(command):
        command = click.option("--device", help="The warp engine's device: cuda:0, cpu [a GPU where there is one].")(
            command
        )
        return click.option(
            "--engine",
            type=click.Choice(["mujoco", "warp"]),
            default="mujoco",
            show_default=True,
            help=f"Physics: MuJoCo C in --workers processes, or MuJoCo Warp{warp_note}.",
        )(command)

    return decorate


@click.command("humanoid")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="MJCF file to write.")
@click.option("--no-self-collision", is_flag=True, help="Bodies collide only with the floor.")
def humanoid_command(out: Path, no_self_collision: bool) -> None:
    """Write the MuJoCo humanoid as an MJCF file."""
    from dataclasses import replace

    from ..sim.humanoid import Humanoid
    from ..sim.mjcf import write_humanoid
    from ..sim.spec import DEFAULT_SPEC

    spec = replace(DEFAULT_SPEC, self_collision=not no_self_collision)
    write_humanoid(out, spec=spec)
    hum = Humanoid.build(spec=spec)
    m = hum.model
    click.echo(
        f"{out}: {m.nbody - 1} bodies, {m.nu} actuated hinges, {m.nv} dofs, {hum.mass:.1f} kg, "
        f"physics {1 / spec.timestep:.0f} Hz (view: python -m mujoco.viewer --mjcf {out})"
    )


@click.group("train")
def train_group() -> None:
    """Train imitators and methods."""


from .encoder import train_encoder_command
from .kinpoly_v import eval_kinpoly_v_command, train_kinpoly_v_command
from .simxr import train_simxr_command
from .unrealego import eval_unrealego_command, train_unrealego_command

train_group.add_command(train_simxr_command)
train_group.add_command(train_kinpoly_v_command)
train_group.add_command(train_unrealego_command)
train_group.add_command(train_encoder_command)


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


@train_group.command("imitator", help=RESIDUAL_HELP)
@click.option(
    "--motions",
    "--library",
    "library",
    required=True,
    type=click.Path(path_type=Path),
    help="Motion library to imitate (simxr-data import; --library is the same option).",
)
@click.option("--split", type=click.Choice(SPLITS), default="train", show_default=True, help="Sequences to train on.")
@click.option("--out", required=True, type=click.Path(dir_okay=False, path_type=Path), help="Checkpoint to write.")
@click.option(
    "--kind",
    type=click.Choice(["ppo", "residual"]),
    default="ppo",
    show_default=True,
    help="ppo: a policy alone; residual: corrections over the tracking controller.",
)
@click.option("--iterations", default=100, show_default=True, type=click.IntRange(1), help="PPO iterations.")
@click.option(
    "--minutes",
    type=click.FloatRange(0.0, min_open=True),
    help="Stop after this much wall time (and save), whatever --iterations says.",
)
@click.option("--envs", default=16, show_default=True, type=click.IntRange(1), help="Parallel environments.")
@click.option("--workers", default=2, show_default=True, type=click.IntRange(0), help="Simulation processes.")
@ray_option("the simulation workers", "The same results as local processes.")
@engine_options(" (--kind ppo; pip install 'simxr[warp]')")
@click.option(
    "--minibatch",
    default=512,
    show_default=True,
    type=click.IntRange(1),
    help="Samples per PPO gradient step.",
)
@click.option(
    "--steps", default=32, show_default=True, type=click.IntRange(1), help="Steps per environment per iteration."
)
@click.option(
    "--residual",
    default=0.1,
    show_default=True,
    type=click.FloatRange(0.0),
    help="Residual: the tracking controller's residual force bound while training, x body weight.",
)
@click.option(
    "--gains",
    type=click.Choice(["track", "balance"]),
    default="track",
    show_default=True,
    help="Residual: the tracking controller's tuning (see eval imitator --gains).",
)
@click.option(
    "--action-scale",
    default=0.1,
    show_default=True,
    type=click.FloatRange(0.0, min_open=True),
    help="Residual: rad of PD-target correction per unit of network output.",
)
@click.option(
    "--learn-residual-scale",
    is_flag=True,
    help="Residual: one more output, a factor in [0, 1] on the controller's residual force bound.",
)
@click.option(
    "--residual-cost",
    default=0.0,
    show_default=True,
    type=click.FloatRange(0.0),
    help="Residual: reward minus this x applied residual force / body weight (use with --learn-residual-scale).",
)
@click.option(
    "--init-log-std",
    default=-1.0,
    show_default=True,
    type=float,
    help="Residual: exploration at the start, the log standard deviation per unit of network output.",
)
@click.option(
    "--critic-warmup",
    default=5,
    show_default=True,
    type=click.IntRange(0),
    help="Residual: first iterations that train only the critic.",
)
@click.option(
    "--eval-every",
    default=0,
    show_default=True,
    type=click.IntRange(0),
    help="Residual: iterations between runs of every training clip from its first frame (SimXR's "
    "0.5 m rule); the clips that fail become PHC's hard negatives (0: never, uniform starts).",
)
@click.option(
    "--hard-share",
    default=0.5,
    show_default=True,
    type=click.FloatRange(0.0, 1.0),
    help="Residual, with --eval-every: share of episode starts drawn from the failed clips, in "
    "proportion to their failures (PHC: 1); the rest stay uniform.",
)
@click.option("--lr", type=click.FloatRange(0.0, min_open=True), help="Adam step (default: ppo 3e-4, residual 1e-4).")
@click.option(
    "--desired-kl",
    type=click.FloatRange(0.0, min_open=True),
    help="Adapt the Adam step to keep each minibatch's KL from the collecting policy near this "
    "(rsl_rl's schedule, e.g. 0.01; --lr is the first step). Default: a fixed step.",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(0), help="Seed of every random draw.")
@click.option("--resume", is_flag=True, help="Continue from --out if it exists.")
@click.option("--feasible-only", is_flag=True, help=FEASIBLE_HELP)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def train_imitator_command(
    library,
    split,
    out,
    kind,
    iterations,
    minutes,
    envs,
    workers,
    ray,
    engine,
    device,
    minibatch,
    steps,
    residual,
    gains,
    action_scale,
    learn_residual_scale,
    residual_cost,
    init_log_std,
    critic_warmup,
    eval_every,
    hard_share,
    lr,
    desired_kl,
    seed,
    resume,
    feasible_only,
    quiet,
) -> None:
    from dataclasses import replace

    from tqdm import tqdm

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
    if kind == "ppo" and given:
        flags = ", ".join("--" + n.replace("_", "-") for n in given)
        raise click.UsageError(f"{flags}: only for --kind residual")
    ppo_only = [n for n in ("engine", "device") if ctx.get_parameter_source(n) != ParameterSource.DEFAULT]
    if kind == "residual" and ppo_only:
        raise click.UsageError(", ".join("--" + n for n in ppo_only) + ": only for --kind ppo")
    if engine == "warp":
        if ray is not None or ctx.get_parameter_source("workers") != ParameterSource.DEFAULT:
            raise click.UsageError("--engine warp steps every environment in one process: no --workers, no --ray")
        workers = 0
    elif device is not None:
        raise click.UsageError("--device: only with --engine warp")
    clips = dict(_clips(library, split, feasible_only)[0])
    if kind == "residual":
        from ..teachers.residual.config import RESIDUAL_PPO, ResidualConfig, ResidualTraining

        ppo = replace(
            RESIDUAL_PPO,
            iterations=iterations,
            num_envs=envs,
            workers=workers,
            steps_per_env=steps,
            seed=seed,
            ray=ray,
            lr=lr or RESIDUAL_PPO.lr,
            desired_kl=desired_kl,
            minibatch=minibatch,
        )
        policy = ResidualConfig(
            action_scale=action_scale,
            learn_residual_scale=learn_residual_scale,
            residual_bound=residual,
            gains=gains,
            init_log_std=init_log_std,
        )
        dataset = {"library": str(library), "split": split, "feasible_only": feasible_only}
        _train_residual(
            clips,
            dataset,
            out,
            ResidualTraining(ppo, residual_cost, critic_warmup, eval_every, hard_share),
            policy,
            resume,
            minutes,
            quiet,
        )
        return
    from ..teachers.ppo.policy import Checkpoint
    from ..teachers.ppo.trainer import PPOConfig, ppo_trainer

    ckpt = Checkpoint.load(out) if resume and out.exists() else None
    cfg = PPOConfig(
        iterations=iterations,
        num_envs=envs,
        workers=workers,
        steps_per_env=steps,
        minibatch=minibatch,
        seed=seed,
        ray=ray,
        engine=engine,
        device=device,
        desired_kl=desired_kl,
    )
    if lr is not None:
        cfg = replace(cfg, lr=lr)
    bar = tqdm(total=iterations, desc=f"ppo ({engine})", unit="it", disable=quiet)

    def show(log) -> None:
        bar.set_postfix(reward=f"{log.mean_reward:.3f}", ep_len=f"{log.mean_episode_length:.1f}")
        bar.update()

    ckpt = ppo_trainer(clips, cfg, checkpoint=ckpt).train(
        out, progress=show, max_seconds=None if minutes is None else 60.0 * minutes
    )
    bar.close()
    first, last = ckpt.history[0], ckpt.history[-1]
    samples, seconds = sum(h["env_steps"] for h in ckpt.history), sum(h["seconds"] for h in ckpt.history)
    click.echo(
        f"{out}: {ckpt.iteration} iterations, {samples} samples at {samples / seconds:.0f}/s; reward/step {first['mean_reward']:.3f} -> "
        f"{last['mean_reward']:.3f}, episode length {first['mean_episode_length']:.1f} -> "
        f"{last['mean_episode_length']:.1f} frames"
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
    import time

    from tqdm import tqdm

    from ..teachers.residual.checkpoint import ResidualCheckpoint
    from ..teachers.residual.trainer import ResidualTrainer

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


@click.group("eval")
def eval_group() -> None:
    """Evaluate imitators and methods."""


from .simxr import eval_simxr_command

eval_group.add_command(eval_simxr_command)
eval_group.add_command(eval_kinpoly_v_command)
eval_group.add_command(eval_unrealego_command)


@eval_group.command("imitator")
@click.option(
    "--motions",
    "--library",
    "library",
    type=click.Path(path_type=Path),
    help="Motion library to imitate (simxr-data import; --library is the same option).",
)
@click.option(
    "--dataset",
    type=click.Path(path_type=Path),
    help="Or a rendered dataset: its sequences' ground truth, as the methods' evaluation follows it.",
)
@click.option("--split", type=click.Choice(SPLITS), default="all", show_default=True, help="Sequences to evaluate.")
@click.option(
    "--imitator",
    "kind",
    default="tracking",
    show_default=True,
    metavar="NAME[:CHECKPOINT]",
    help="tracking: the inverse-dynamics teacher; ppo or residual: a trained checkpoint "
    "(simxr-bench train imitator --kind ...), given here as residual:PATH or with --checkpoint; "
    "residual:shipped is the one that comes with the package (docs/simulation.md).",
)
@click.option(
    "--checkpoint",
    type=click.Path(dir_okay=False, path_type=Path),
    help="Checkpoint of --imitator ppo or residual.",
)
@click.option(
    "--residual",
    default=0.1,
    show_default=True,
    type=click.FloatRange(0.0),
    help="Residual force bound, fraction of body weight (tracking, and the controller under residual).",
)
@click.option(
    "--gains",
    type=click.Choice(["track", "balance"]),
    default="track",
    show_default=True,
    help="Tracking teacher's tuning: track holds the Pelvis to the reference's place; balance follows "
    "its velocity more than its place and falls less, at a larger G-MPJPE (docs/simulation.md). "
    "A residual checkpoint keeps the tuning it was trained with.",
)
@click.option("--rig", default="quest2", show_default=True, help="Headset whose pose SimXR's success rule uses.")
@click.option("--workers", default=2, show_default=True, type=click.IntRange(1), help="Processes.")
@ray_option("the episodes", "The same table as local processes.")
@engine_options(
    ", every sequence a world stepped together (--imitator ppo:PATH only; the physics a "
    "train imitator --engine warp checkpoint learnt on)"
)
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), help="Write the table and episodes (JSON).")
@click.option("--feasible-only", is_flag=True, help=FEASIBLE_HELP)
@click.option("--quiet", is_flag=True, help="No progress bar.")
def eval_imitator_command(
    library,
    dataset,
    split,
    kind,
    checkpoint,
    residual,
    gains,
    rig,
    workers,
    ray,
    engine,
    device,
    out,
    feasible_only,
    quiet,
) -> None:
    """Imitation table: Succ, G-MPJPE, MPJPE, PA-MPJPE, acc, vel, residual force; over all
    sequences and, where some cannot be followed on a flat floor, over the feasible ones."""
    from ..eval.imitation import ImitatorSpec, dataset_feasibility, evaluate_imitator

    if (library is None) == (dataset is None):
        raise click.UsageError("give one of --motions (a motion library) or --dataset")
    from ..policies.registry import REGISTRY, split_teacher_name

    kind, named = split_teacher_name(kind)
    teachers = sorted(n for n, e in REGISTRY.items() if e.kind == "teacher")
    if kind not in teachers:
        raise click.BadParameter(f"{kind!r} is not one of {teachers}", param_hint="--imitator")
    if named is not None and checkpoint is not None:
        raise click.UsageError(f"give the checkpoint once: --imitator {kind}:PATH or --checkpoint PATH")
    checkpoint = Path(named) if named is not None else checkpoint
    if kind != "tracking" and checkpoint is None:
        raise click.UsageError(f"--imitator {kind} needs a checkpoint: --imitator {kind}:PATH")
    if checkpoint is not None and not checkpoint.exists():
        raise InputError(checkpoint, "checkpoint not found")
    ctx = click.get_current_context()
    if engine == "warp":
        if kind != "ppo":
            raise click.UsageError("--engine warp evaluates a PPO imitator: --imitator ppo:PATH")
        if ray is not None or ctx.get_parameter_source("workers") != ParameterSource.DEFAULT:
            raise click.UsageError("--engine warp steps every sequence in one process: no --workers, no --ray")
    elif device is not None:
        raise click.UsageError("--device: only with --engine warp")
    from ..teachers.tracking import TrackingGains

    spec = ImitatorSpec(kind, residual, str(checkpoint) if checkpoint else None, TrackingGains.preset(gains))
    description = None
    if kind == "residual":  # loaded here too: a bad file is one line before any worker starts
        from ..teachers.residual.imitator import ResidualImitator

        description = ResidualImitator.load(checkpoint, residual_bound=residual).describe()
    elif kind == "ppo":  # likewise
        from ..teachers.ppo.policy import Checkpoint

        Checkpoint.load(checkpoint)
    if dataset is not None:
        from ..sensors import SensorStream

        stream = SensorStream(dataset)
        names = stream.split(split)
        if not names:
            raise InputError(dataset, f"no sequences in split {split!r}")
        feasible = dataset_feasibility(stream, names)
        if feasible_only:
            names = [n for n in names if feasible[n]]
            if not names:
                raise InputError(dataset, f"no feasible sequences in split {split!r}")
        items = [(n, stream.reference(n)) for n in names]
    else:
        items, feasible = _clips(library, split, feasible_only)
    source = f"{library or dataset} ({split}; {_feasibility_note(feasible, feasible_only)})"
    if engine == "warp":
        from ..eval.warp_imitation import warp_imitation_table

        table = warp_imitation_table(items, checkpoint, rig, source, feasible, device, not quiet)
    else:
        table = evaluate_imitator(items, spec, workers, rig, source, not quiet, feasible, ray)
    if description is not None:
        table.imitator = description
    if dataset is not None:
        table.dataset = {"identity": stream.identity(), "split": split, "feasible_only": feasible_only}
    click.echo(table.to_markdown())
    click.echo(f"[{table.seconds:.0f} s]")
    if out:
        out.write_text(json.dumps(table.to_dict(), indent=1))
