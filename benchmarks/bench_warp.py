"""Control steps/s of the humanoid on MuJoCo Warp against MuJoCo C, the same model (Newton, sparse).

    python benchmarks/bench_warp.py                           # Warp's preferred device, 1-64 worlds
    python benchmarks/bench_warp.py --device cpu --worlds 1 8 64
    python benchmarks/bench_warp.py --device cuda:0 --worlds 1024 4096 8192   # on a GPU
    python benchmarks/bench_warp.py --device cpu --worlds 64 --train 16 64    # + PPO training samples/s

A control step is 15 physics steps (1/30 s) with the PD targets held; every
world gets the same targets (a standing pose), so the figure is the stepping
cost alone. MuJoCo C is one thread stepping one humanoid with the same
:func:`~simxr_bench.sim.warp_physics.warp_spec` model (the CPU default is
PGS: ``benchmarks/bench_sim.py`` has that). The first Warp step of a model
compiles its kernels (timed apart, cached afterwards).

``--train N ...``: PPO imitator training samples/s (collection with PHC's
observation and reward, and the update: ``simxr-bench train imitator``'s loop)
with N environments on MuJoCo Warp (``--engine warp``), and on MuJoCo C with
``--cpu-workers`` processes (the default engine) for comparison; built-in
walks and jogs, 32 steps per environment per iteration, the first iteration
(start-up) left out.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from simxr_bench.sim.spec import SUBSTEPS
from simxr_bench.sim.warp_physics import WarpHumanoids


def mujoco_c_rate(model, seconds: float = 3.0) -> float:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.ctrl[:] = data.qpos[7:]
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        mujoco.mj_step(model, data, SUBSTEPS)
        steps += 1
    return steps / (time.perf_counter() - t0)


def warp_rate(worlds: int, device: str | None, seconds: float = 3.0) -> tuple[float, float]:
    t0 = time.perf_counter()
    sim = WarpHumanoids(worlds, device=device)
    rest = np.repeat(sim.humanoid.model.qpos0[None, 7:], worlds, axis=0)
    sim.control_step(rest)  # the first: loads (or compiles) the kernels
    sim.control_step(rest)  # on a GPU: captures the CUDA graph
    sim.synchronize()
    first = time.perf_counter() - t0
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        sim.control_step()
        steps += 1
    sim.synchronize()
    return steps * worlds / (time.perf_counter() - t0), first


def training_rate(engine: str, envs: int, device: str | None, workers: int, iterations: int = 3) -> float:
    """Samples/s of PPO iterations 2.. (collection and update) on ``engine``."""
    from simxr_bench.teachers.ppo.engine import PPOConfig, ppo_trainer
    from simxr_data.builtin.generator import generate_clip

    clips = {f"{a}{k}": generate_clip(a, seed=k, duration=6.0) for a in ("walk", "jog") for k in range(2)}
    cfg = PPOConfig(
        iterations=iterations,
        num_envs=envs,
        workers=0 if engine == "warp" else workers,
        steps_per_env=32,
        minibatch=max(512, envs * 32 // 4),
        engine=engine,
        device=device if engine == "warp" else None,
    )
    logs = []
    ppo_trainer(clips, cfg).train(progress=logs.append)
    later = logs[1:]
    return sum(log.env_steps for log in later) / sum(log.seconds for log in later)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default=None, help="Warp device (cuda:0, cpu) [Warp's preferred]")
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 8, 64])
    ap.add_argument("--train", type=int, nargs="*", default=[], help="PPO samples/s with these many environments")
    ap.add_argument("--cpu-workers", type=int, default=2, help="MuJoCo C processes of --train's comparison")
    args = ap.parse_args()
    import warp as wp

    device = wp.get_device(args.device)
    c = mujoco_c_rate(WarpHumanoids(1, device="cpu").humanoid.model)
    print(f"MuJoCo C, 1 thread, Newton sparse: {c:.0f} control steps/s")
    print(f"\n| worlds | MuJoCo Warp on {device} (control steps/s, all worlds) | first steps (s) |")
    print("|---:|---:|---:|")
    for n in args.worlds:
        rate, first = warp_rate(n, args.device)
        print(f"| {n} | {rate:.0f} | {first:.1f} |", flush=True)
    if args.train:
        print(f"\n| environments | PPO samples/s, MuJoCo Warp on {device} | MuJoCo C, {args.cpu_workers} processes |")
        print("|---:|---:|---:|")
    for n in args.train:
        warp = training_rate("warp", n, args.device, 0)
        cpu = training_rate("mujoco", n, None, args.cpu_workers) if n <= 256 else float("nan")
        print(f"| {n} | {warp:.0f} | {cpu:.0f} |", flush=True)


if __name__ == "__main__":
    main()
