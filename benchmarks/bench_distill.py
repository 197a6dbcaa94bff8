"""SimXR's speed: distillation samples per second and inference frames per second.

    python benchmarks/bench_distill.py [--dataset DIR] [--backbones resnet18 small] [--device cpu]
                                       [--envs 16] [--horizon 32] [--epochs 2] [--workers 2] [--out FILE]
                                       [--cached small] [--cached-mlp cpu] [--encoder PATH]

1. **Distillation** (``DistillTrainer`` epochs, SimXR's schedule: ``--mini-epochs``
   6 passes of ``--minibatch`` 1024, no replay): samples per second of the whole
   loop (simulation + teacher labels + student forward in the rollout, then the
   student's forward and backward passes), and the split between rollout and
   update. The first epoch is a warm-up and not counted. Each ``--backbones``
   entry trains end to end (the paper's network); each ``--cached`` entry trains
   over a frozen, pose-pretrained encoder's per-frame latent cache with the
   ``--cached-mlp`` trunk (``--encoder``, or one pretrained here for one epoch:
   the speed does not depend on its weights; the cache's one-off computation is
   timed apart; ``--cached-epochs`` measured epochs, 8 by default, as they are
   fast). Both run in one invocation, so their ratio is on one machine under
   one load.
   The fastest measured epoch's rate is printed beside (on shared cores the
   least disturbed one). Then one more epoch of each runs with the simulation in this process
   (``--workers 0``), timed by part: the share of a step in the **network**
   (the student's forward in the rollout, and the update), the **simulation**
   (MuJoCo steps), the **teacher** (its labels) and the rest (observations,
   features, action coding, episode restarts).
2. **Inference**, one avatar (batch 1, as a headset runs it): control steps per
   second of the student's action (features + network) and the simulation's
   step, with the network's share; and the network alone on a batch of
   ``--envs`` observations (observations per second).

Without ``--dataset`` a small quest2 dataset (built-in motion) is rendered into a
temporary folder first. Targets on one GPU (``--device cuda``): at least 1000
distillation samples/s and 30 inference FPS with ResNet-18. Prints one line per
figure; ``--out`` also writes them as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from simxr_bench.policies.encoder import EncoderConfig, PretrainedEncoder, load_encoder
from simxr_bench.policies.simxr.config import SimXRConfig, parse_mlp
from simxr_bench.policies.simxr.model import SimXRNet, parameter_count
from simxr_bench.policies.simxr.policy import SimXRPolicy, as_tensors, student_inputs
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.teachers.tracking import TrackingController
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_bench.train.encoder import EncoderTrainConfig, train_encoder


def dataset_or_render(path: str | None, tmp: Path) -> Path:
    if path:
        return Path(path)
    from simxr_data.render import RenderConfig, render_dataset

    out = tmp / "bench_quest2"
    print("rendering a small quest2 dataset (built-in motion) ...", flush=True)
    render_dataset(RenderConfig(out=out, sequences=5, frames_per_sequence=60, workers=2, progress=False))
    return out


def distill_config(args, workers: int, epochs: int) -> DistillConfig:
    return DistillConfig(
        epochs=epochs,
        num_envs=args.envs,
        horizon=args.horizon,
        mini_epochs=args.mini_epochs,
        minibatch=args.minibatch,
        eval_every=0,
        checkpoint_every=10**6,
        workers=workers,
        threads=args.threads,
        device=args.device,
    )


def distillation(
    stream: SensorStream,
    student: SimXRConfig,
    args,
    run: Path,
    encoder: PretrainedEncoder | None = None,
    epochs: int | None = None,
) -> dict:
    cfg = distill_config(args, args.workers, (epochs or args.epochs) + 1)
    t0 = time.perf_counter()
    trainer = DistillTrainer(stream, student, cfg, run, encoder)
    setup = time.perf_counter() - t0  # with a frozen encoder: the latent cache's computation, once
    env = trainer._open_env()
    rollout = update = best = 0.0
    samples = 0
    try:
        for epoch in range(cfg.epochs):
            t0 = time.perf_counter()
            data, _ = trainer.collect(env)
            t1 = time.perf_counter()
            trainer.update(data)
            if args.device.startswith("cuda"):
                torch.cuda.synchronize()
            t2 = time.perf_counter()
            trainer.epoch += 1
            if epoch == 0:
                continue  # warm-up
            rollout, update = rollout + t1 - t0, update + t2 - t1
            n = data["label"].shape[0] * data["label"].shape[1]
            samples += n
            best = max(best, n / (t2 - t0))
    finally:
        env.close()
    return {
        "samples_per_second": samples / (rollout + update),
        "best_epoch_samples_per_second": best,  # the least disturbed epoch, on shared cores
        "rollout_share": rollout / (rollout + update),
        "samples": samples,
        "seconds": rollout + update,
        "setup_seconds": setup,
        "shares": step_shares(stream, student, args, run.with_name(run.name + "_profile"), encoder),
    }


class PartTimer:
    """Wall time of the parts of a step: methods wrapped at class or instance level."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._undo: list = []

    def wrap(self, owner, name: str, part: str) -> None:
        original = getattr(owner, name)

        def timed(*a, **k):
            t = time.perf_counter()
            try:
                return original(*a, **k)
            finally:
                self.seconds[part] = self.seconds.get(part, 0.0) + time.perf_counter() - t

        setattr(owner, name, timed)
        self._undo.append((owner, name, original))

    def restore(self) -> None:
        for owner, name, original in reversed(self._undo):
            setattr(owner, name, original)
        self._undo.clear()


def step_shares(stream: SensorStream, student: SimXRConfig, args, run: Path, encoder: PretrainedEncoder | None) -> dict:
    """Shares of one epoch's wall time, simulation in this process (module doc, 1.)."""
    trainer = DistillTrainer(stream, student, distill_config(args, 0, 2), run, encoder)
    env = trainer._open_env()
    timer = PartTimer()
    try:
        trainer.update(trainer.collect(env)[0])  # warm-up
        trainer.epoch += 1
        timer.wrap(HumanoidEnv, "step", "simulation")
        timer.wrap(TrackingController, "act", "teacher")
        timer.wrap(trainer.policy, "act_vectors", "network")
        timer.wrap(trainer, "update", "network")
        t0 = time.perf_counter()
        trainer.update(trainer.collect(env)[0])
        total = time.perf_counter() - t0
    finally:
        timer.restore()
        env.close()
    shares = {k: v / total for k, v in timer.seconds.items()}
    shares["other"] = 1.0 - sum(shares.values())
    return shares


def pretrained_encoder(stream: SensorStream, backbone: str, path: str | None, tmp: Path) -> PretrainedEncoder:
    """``--encoder``, or one pretrained here for one epoch (its weights do not change the speed)."""
    if path:
        return load_encoder(path)
    v, h, w = stream.image_shape
    net = EncoderConfig(views=v, image_size=(h, w), backbone=backbone)
    cfg = EncoderTrainConfig(epochs=1, frame_stride=4, validation=0.2)
    return train_encoder(stream, net, cfg, tmp / f"encoder_{backbone}").encoder


def inference(stream: SensorStream, student: SimXRConfig, args, steps: int = 60) -> dict:
    torch.manual_seed(0)
    policy = SimXRPolicy(SimXRNet(student).to(args.device))
    name = stream.split("all")[0]
    ref = stream.reference(name)
    policy_time = 0.0
    done = 0
    with BatchedEnv(1, 0, rig=None) as env:
        env.set_clips({name: ref})
        step = env.reset([0], [name], [0])
        policy.act(stream.observe([name], step.frame, step.state))  # warm-up
        t_start = time.perf_counter()
        while done < steps:
            t0 = time.perf_counter()
            act = policy.act(stream.observe([name], step.frame, step.state))
            policy_time += time.perf_counter() - t0
            step = env.step(act.pd_targets, act.residual)
            done += 1
            if step.done[0]:
                step = env.reset([0], [name], [0])
        total = time.perf_counter() - t_start
        # the network alone on a batch
        names = [name] * args.envs
        batch = env.reset([0], [name], [0])
    states = type(batch.state)(
        *(
            np.repeat(getattr(batch.state, f), args.envs, axis=0)
            for f in ("qpos", "qvel", "body_pos", "body_rot", "body_linvel", "body_angvel")
        )
    )
    inputs = student_inputs(student, stream.observe(names, np.zeros(args.envs, int), states))
    tensors = as_tensors(inputs, args.device)
    with torch.no_grad():
        policy.model(*tensors)
        t0 = time.perf_counter()
        reps = 5
        for _ in range(reps):
            policy.model(*tensors)
        if args.device.startswith("cuda"):
            torch.cuda.synchronize()
        batch_rate = reps * args.envs / (time.perf_counter() - t0)
    return {"fps": steps / total, "network_share": policy_time / total, "batch_observations_per_second": batch_rate}


def shares_line(shares: dict) -> str:
    order = ("network", "simulation", "teacher", "other")
    parts = ", ".join(f"{k} {100 * shares.get(k, 0.0):.0f} %" for k in order)
    return f"share of an epoch (simulation in-process): {parts}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dataset")
    ap.add_argument("--backbones", nargs="+", default=["small", "resnet18"], choices=["small", "resnet18"])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--envs", type=int, default=16)
    ap.add_argument("--horizon", type=int, default=32)
    ap.add_argument("--epochs", type=int, default=2, help="measured epochs (after one warm-up)")
    ap.add_argument("--mini-epochs", type=int, default=6)
    ap.add_argument("--minibatch", type=int, default=1024)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (CPU)")
    ap.add_argument(
        "--cached",
        nargs="*",
        default=["small"],
        choices=["small", "resnet18"],
        help="backbones of frozen-encoder runs over cached latents (none: skip)",
    )
    ap.add_argument("--cached-epochs", type=int, default=8, help="measured epochs of the cached runs (they are fast)")
    ap.add_argument("--cached-mlp", default="cpu", help="trunk of the cached runs: paper, cpu or W1,W2,...")
    ap.add_argument("--encoder", help="a pretrained encoder (simxr-bench train encoder) for the cached runs")
    ap.add_argument("--out")
    args = ap.parse_args()
    if args.device.startswith("cuda"):
        torch.backends.cudnn.benchmark = True
        torch.set_float32_matmul_precision("high")
    results = {
        "device": args.device,
        "torch": torch.__version__,
        "cpus": os.cpu_count(),
        "args": vars(args),
        "load_average": os.getloadavg()[0],
        "backbones": {},
    }
    if args.device.startswith("cuda"):
        results["gpu"] = torch.cuda.get_device_name()
    with tempfile.TemporaryDirectory() as tmp:
        stream = SensorStream(dataset_or_render(args.dataset, Path(tmp)))
        v, h, w = stream.image_shape
        for name in args.backbones:
            student = SimXRConfig(views=v, image_size=(h, w), backbone=name)
            count, mb = parameter_count(SimXRNet(student))
            dist = distillation(stream, student, args, Path(tmp) / f"run_{name}")
            inf = inference(stream, replace(student), args)
            results["backbones"][name] = {"parameters": count, "size_mb": mb, **dist, **inf}
            print(
                f"{name:9s} {mb:6.1f} MB | distillation {dist['samples_per_second']:8.1f} samples/s "
                f"(best epoch {dist['best_epoch_samples_per_second']:.1f}; rollout {100 * dist['rollout_share']:.0f} %, "
                f"{args.envs} envs x {args.horizon} steps, "
                f"{args.mini_epochs} x minibatch {args.minibatch}) | inference {inf['fps']:6.1f} FPS, one avatar "
                f"(network {100 * inf['network_share']:.0f} %), network alone "
                f"{inf['batch_observations_per_second']:.0f} obs/s at batch {args.envs}",
                flush=True,
            )
            print(f"          end to end, {shares_line(dist['shares'])}", flush=True)
        mlp = parse_mlp(args.cached_mlp)
        results["cached"] = {}
        for name in args.cached:
            encoder = pretrained_encoder(stream, name, args.encoder, Path(tmp))
            student = SimXRConfig(
                views=v,
                image_size=(h, w),
                backbone=encoder.config.backbone,
                norm=encoder.config.norm,
                mlp=mlp,
                frozen_encoder=encoder.sha256,
            )
            count, mb = parameter_count(SimXRNet(student))
            dist = distillation(stream, student, args, Path(tmp) / f"cached_{name}", encoder, args.cached_epochs)
            frames = sum(stream.frames(s) for s in stream.split("train"))
            entry = {"parameters": count, "size_mb": mb, "mlp": list(mlp), "cache_frames": frames, **dist}
            base = results["backbones"].get(name)
            if base:
                entry["speed_up"] = dist["samples_per_second"] / base["samples_per_second"]
            results["cached"][name] = entry
            versus = f", x{entry['speed_up']:.1f} the end-to-end {name}" if base else ""
            print(
                f"{name:9s} cached latents, mlp {args.cached_mlp} ({mb:.1f} MB) | distillation "
                f"{dist['samples_per_second']:8.1f} samples/s{versus} (best epoch "
                f"{dist['best_epoch_samples_per_second']:.0f}; rollout {100 * dist['rollout_share']:.0f} %) "
                f"| cache of {frames} frames computed in {dist['setup_seconds']:.1f} s, once",
                flush=True,
            )
            print(f"          cached, {shares_line(dist['shares'])}", flush=True)
    print(
        f"device {args.device}{' (' + results.get('gpu', '') + ')' if 'gpu' in results else ''}, "
        f"{os.cpu_count()} CPUs, load average {results['load_average']:.1f}"
    )
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
