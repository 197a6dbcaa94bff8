"""A trained method's checkpoint evaluated on a dataset or a headset trajectory, closed loop
in simulation (``eval simxr``, ``eval kinpoly-v``: the simulated methods' evaluation entry,
:func:`evaluate_closed_loop`).

The protocol follows the dataset's source unless given: renders are evaluated as
synthetic data (the simulator starts from and is reset to the rendered body),
ADT shards with SimXR's real-data protocol (:mod:`simxr_bench.sim.real_protocol`:
the mean body standing under the headset, headset lifted to its standing head
height; the fitted body only scores). The table's ``source`` records it:
``protocol`` ("synthetic" | "real") and, for "real", ``real_protocol`` (body,
standing head height, the height shift of each sequence).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from simxr_data.errors import InputError

from ..checkpoint import checkpoint_file
from ..policies.options import option, ray_field
from ..policies.registry import MethodSpec, load_policy
from ..policies.simxr.model import parameter_count
from ..realdata.headset_eval import evaluate_headset_trajectory
from ..sensors import SensorStream
from ..sim.real_protocol import standing_head_height
from .method import MethodTable, evaluate_method
from .run import EvalOptions, Evaluation, require_same_rig


def sample_budget(train_config: dict) -> int | None:
    """The sample budget of a DAgger or PPO run's training config (``DistillConfig.budget`` of
    the saved dict: ``samples`` rounded up to whole epochs, else epochs x envs x horizon; None:
    not such a run)."""
    t = train_config
    if not all(k in t for k in ("num_envs", "horizon")):
        return None
    per_epoch = int(t["num_envs"]) * int(t["horizon"])
    if t.get("samples"):
        return -(-int(t["samples"]) // per_epoch) * per_epoch
    return int(t["epochs"]) * per_epoch if "epochs" in t else None


def residual_bound(config: dict) -> float:
    """The residual wrench bound (x body weight) a method's network configuration lets it
    apply: KinPoly-v's tracker's (``teacher_residual``), a student's own (``residual_bound``
    where it predicts a residual), else 0."""
    if "teacher_residual" in config:
        return float(config["teacher_residual"])
    return float(config.get("residual_bound", 0.0)) if config.get("residual", False) else 0.0


def evaluate_checkpoint(
    method: str,
    checkpoint: str | Path,
    dataset: str | Path,
    split: str = "test",
    envs: int = 8,
    workers: int = 2,
    threads: int = 1,
    progress: bool = True,
    device: str = "cpu",
    protocol: str = "auto",
    feasible_only: bool = False,
    ray: str | None = None,
) -> MethodTable:
    """Load the ``method`` policy of ``checkpoint`` (a run folder or its file), check that it
    fits ``dataset`` (same rig, same images), run every sequence of ``split`` through
    :func:`~.method.evaluate_method` under ``protocol`` ("synthetic", "real" or "auto":
    by the dataset's source, module doc) and label the table with its sources.

    Raises :class:`~simxr_data.errors.InputError` (one line) for a checkpoint of another
    method or rig, other images, or an empty split.
    """
    torch.set_num_threads(threads)
    policy, ckpt = load_policy(checkpoint, method)
    policy.model.to(device)
    stream = SensorStream(dataset, protocol=protocol)
    where = checkpoint_file(checkpoint)
    require_same_rig(ckpt, stream.rig_name, dataset, where)
    views, h, w = stream.image_shape
    cfg = policy.config
    if cfg.vision and (cfg.views, *cfg.image_size) != (views, h, w):
        hint = (
            f"; write the ADT shards at the training images' size: simxr-data adt-shards --output-size "
            f"{cfg.image_size[1]}x{cfg.image_size[0]}"
            if stream.source == "adt"
            else ""
        )
        raise InputError(
            where,
            f"expects {cfg.views} images of {cfg.image_size[1]}x{cfg.image_size[0]}; "
            f"{dataset} has {views} of {w}x{h}{hint}",
        )
    sequences = stream.require_split(split, feasible_only)
    table = evaluate_method(stream, policy, sequences, envs, workers, progress, ray)
    count, mb = parameter_count(policy.model)
    table.source = {
        "checkpoint": str(where),
        "epoch": ckpt.epoch,
        "samples": ckpt.samples,
        "budget": sample_budget(ckpt.train_config),
        "complete": ckpt.samples >= (sample_budget(ckpt.train_config) or 0),
        "train_seconds": ckpt.train_seconds,
        "split": split,
        "feasible_only": feasible_only,
        "dataset": stream.identity(),
        "trained_on": ckpt.dataset,
        "protocol": stream.protocol,
    }
    if stream.protocol == "real":
        table.source["real_protocol"] = {
            "body": "mean",
            "standing_head_height_m": standing_head_height(),
            "reference": "the mean body's standing pose under the headset; ground truth for scoring only",
            "height_shift_m": {s: stream.sensors(s).height_shift for s in sequences},
        }
    table.assistance = {**table.assistance, "residual_bound": residual_bound(ckpt.config)}
    table.model = {
        "parameters": count,
        "size_mb": mb,
        "physics": True,
        "config": ckpt.config,
        "train_config": ckpt.train_config,
    }
    return table


@dataclass(frozen=True)
class ClosedLoopOptions(EvalOptions):
    """The options of a simulated method's ``eval`` command beside the shared ones."""

    protocol: str = option("auto", kind="choice", choices=("auto", "real", "synthetic"))
    """real: SimXR's real-data protocol (the mean body standing under the headset, headset lifted to its standing
    head height; the ground truth only scores); synthetic: start from the dataset's body; auto: real for ADT
    shards, synthetic for renders.
    """
    envs: int = option(8, kind="int", low=1)
    """Environments run at once."""
    workers: int = option(2, kind="int", low=0)
    """Simulation processes."""
    ray: str | None = ray_field()
    video: Path | None = option(None, kind="file")  # noqa: RUF009
    """With --headset-trajectory: path stem of the avatar's video [beside --out: OUT_STEM_avatar; none without
    --out].
    """


def evaluate_closed_loop(spec: MethodSpec, o: ClosedLoopOptions, own, given: frozenset[str]) -> Evaluation:
    """``eval <method>``: the checkpoint on a dataset or a headset trajectory (exactly one)."""
    if (o.dataset is None) == (o.headset_trajectory is None):
        raise InputError(None, "give exactly one of --dataset and --headset-trajectory")
    if o.headset_trajectory is not None:
        if o.feasible_only:
            raise InputError(
                o.headset_trajectory,
                "--feasible-only picks dataset sequences; a headset trajectory is one recording: drop it",
            )
        if o.protocol == "synthetic":
            raise InputError(
                o.headset_trajectory,
                "a headset trajectory has no body to start from: it is evaluated "
                "with the real-data protocol (drop --protocol synthetic)",
            )
        stem = o.video if o.video is not None else (o.out.with_name(o.out.stem + "_avatar") if o.out else None)
        result = evaluate_headset_trajectory(
            spec.name, o.checkpoint, o.headset_trajectory, o.threads, o.device, stem, not o.quiet
        )
        return Evaluation(result.to_markdown(), result)
    if o.video is not None:
        raise InputError(o.video, "--video needs --headset-trajectory (dataset evaluations write no video)")
    table = evaluate_checkpoint(
        spec.name,
        o.checkpoint,
        o.dataset,
        o.split,
        o.envs,
        o.workers,
        o.threads,
        not o.quiet,
        o.device,
        o.protocol,
        o.feasible_only,
        o.ray,
    )
    text = table.to_markdown()
    if table.source.get("protocol") == "real":
        real = table.source["real_protocol"]
        shifts = [1000 * v for v in real["height_shift_m"].values()]
        lifted = (
            f"{shifts[0]:.0f} mm" if max(shifts) - min(shifts) < 0.5 else f"{min(shifts):.0f} to {max(shifts):.0f} mm"
        )
        text += (
            f"\nprotocol: real data (the mean body standing under the headset; headset lifted {lifted} to its "
            f"standing head height, {real['standing_head_height_m']:.3f} m; the fitted bodies only score)"
        )
    return Evaluation(text, table)


evaluate_closed_loop.options = ClosedLoopOptions
evaluate_closed_loop.help = """Prints Succ, G-MPJPE, MPJPE, PA-MPJPE, acc and vel (failed sequences scored until
the fall and PHC's way), per-joint PA-MPJPE, the in-frame / visible analysis and
the speed.

On ADT shards the real-data protocol applies (the mean body standing under the
headset); --headset-trajectory drives the method from a real headset alone
(Succ, head acc and vel, an avatar video; docs/real_data.md)."""  # the commands' help says it where a spec's has {entry}
