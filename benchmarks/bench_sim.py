"""Simulation speed: control steps per second (15 physics substeps each at 450 Hz).

    python benchmarks/bench_sim.py [--steps 600] [--repeat 3] [--clip walk]

1. bare humanoid, one core: ``HumanoidEnv.step`` with PD targets on the
   reference (no teacher), and the physics alone (``mj_step`` x 15);
2. with the default teacher (inverse dynamics + residual force), one core, and
   the teacher's own time per step (``act`` alone, the rest being the
   environment's step);
3. the batched environment with the teacher inside each worker
   (``BatchedEnv.step_teacher``), 8 environments over 1 and 2 worker processes:
   aggregate control steps per second and the speed-up.

Prints the best of ``--repeat`` runs; the machine should be otherwise idle
(the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

from simxr_bench.eval.imitation import ImitatorSpec
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.sim.spec import SUBSTEPS
from simxr_bench.teachers.tracking import TrackingController
from simxr_data.builtin.generator import generate_clip


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="control steps per measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--clip", default="walk", help="built-in activity to imitate")
    ap.add_argument("--envs", type=int, default=8, help="environments of the batched measurement")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; mujoco {mujoco.__version__}")
    clip = generate_clip(args.clip, seed=0, duration=args.steps / 30 + 1)
    env = HumanoidEnv()
    ref = env.reference_for(clip, args.clip)
    n = min(args.steps, ref.num_frames - 1)

    def physics() -> None:
        m, d = env.model, env.data
        env.reset(ref, 0)
        for t in range(n):
            d.ctrl[:] = ref.qpos[t + 1, 7:]
            mujoco.mj_step(m, d, SUBSTEPS)

    def bare() -> None:
        env.reset(ref, 0)
        for t in range(n):
            env.step(ref.qpos[t + 1, 7:])

    teacher = TrackingController(env.humanoid)
    act_seconds: list[float] = []

    def with_teacher() -> None:
        state = env.reset(ref, 0)
        teacher.reset()
        spent = 0.0
        for t in range(n):
            t0 = time.perf_counter()
            act = teacher.act(state, ref.frame(t + 1))
            spent += time.perf_counter() - t0
            state = env.step(act.pd_targets, act.residual).state
        act_seconds.append(spent)

    for label, fn in (("physics only (mj_step x 15)", physics), ("bare env (PD to reference)", bare),
                      ("env + default teacher", with_teacher)):  # fmt: skip
        print(f"{label:32s} {n / best(fn, args.repeat):8.0f} control steps/s (1 core)")
    print(f"{'teacher act() alone':32s} {1e6 * min(act_seconds) / n:8.0f} us per control step")

    rates = {}
    for workers in (1, 2):
        with BatchedEnv(args.envs, workers=workers, teacher=ImitatorSpec()) as benv:
            benv.set_clips({args.clip: clip})
            steps = min(n, 200)

            def batched(benv=benv, steps=steps) -> None:
                benv.reset(range(args.envs), [args.clip] * args.envs, list(range(args.envs)))
                for _ in range(steps):
                    benv.step_teacher(light=True)

            rates[workers] = args.envs * steps / best(batched, args.repeat)
        print(f"batched env + teacher, {args.envs} envs, {workers} worker(s): {rates[workers]:8.0f} control steps/s")
    print(f"speed-up 1 -> 2 workers: {rates[2] / rates[1]:.2f}x")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    assert np.isfinite(list(rates.values())).all()


if __name__ == "__main__":
    main()
