"""A trained method's checkpoint evaluated on a dataset (``eval simxr``, ``eval kinpoly-v``).

The protocol follows the dataset's source unless given: renders are evaluated as
synthetic data (the simulator starts from and is reset to the rendered body),
ADT shards with SimXR's real-data protocol (:mod:`simxr_bench.realdata.protocol`:
the mean body standing under the headset, headset lifted to its standing head
height; the fitted body only scores). The table's ``source`` records it:
``protocol`` ("synthetic" | "real") and, for "real", ``real_protocol`` (body,
standing head height, the height shift of each sequence).
"""

from __future__ import annotations

from pathlib import Path

from simxr_data.errors import InputError

from .method import MethodTable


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
    import torch

    from ..checkpoint import checkpoint_file
    from ..policies.registry import load_policy
    from ..policies.simxr.model import parameter_count
    from ..realdata.protocol import standing_head_height
    from ..sensors import SensorStream
    from .method import evaluate_method

    torch.set_num_threads(threads)
    policy, ckpt = load_policy(checkpoint, method)
    policy.model.to(device)
    stream = SensorStream(dataset, protocol=protocol)
    where = checkpoint_file(checkpoint)
    if ckpt.rig != stream.rig_name:
        raise InputError(
            where,
            f"was trained on the {ckpt.rig!r} rig; {dataset} is {stream.rig_name!r}: "
            "evaluate on a dataset of the same rig",
        )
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
