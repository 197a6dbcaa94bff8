"""Simulation speed: control steps per second (15 physics substeps each at 450 Hz).

    python benchmarks/bench_sim.py [--steps 600] [--repeat 3] [--clip walk]

1. bare humanoid, one core: ``HumanoidEnv.step`` with PD targets on the
   reference (no teacher), and the physics alone (``mj_step`` x 15);
2. with the default teacher (inverse dynamics + residual force), one core, and
   the teacher's own time per step (``act`` alone, the rest being the
   environment's step);
3. the batched environment with the teacher inside each worker
   (``BatchedEnv.step_teacher``), 8 environments over 1 and 2 worker processes:
   aggregate control steps per second and the speed-up;
4. MuJoCo's own per-stage timers (us per substep) over a teacher-driven run, with
   its mean contact count and constraint rows;
5. load-robust rates: each control step of that run replayed from its recorded
   state (``mj_setState``) and the least time of each kept, for the physics
   alone, ``env.step`` and the teacher;
6. the residual teacher (learned corrections over the tracking controller,
   ``simxr_bench.teachers.residual``) beside the tracking controller, one core:
   ``--envs`` environments in this process, each control step one batched network
   forward for all of them, then each environment's controller and step; and the
   forward's own time per step. ``--residual-checkpoint`` times a trained network,
   else an untrained one of the default size (the same arithmetic).

Prints the best of ``--repeat`` runs; the machine should be otherwise idle
(the load average is printed). On shared cores trust 5 over 1-3.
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
from simxr_bench.sim.features import imitation_observation
from simxr_bench.sim.spec import SUBSTEPS
from simxr_bench.sim.state import SimState, read_state_with_positions
from simxr_bench.teachers.residual.checkpoint import ResidualCheckpoint
from simxr_bench.teachers.residual.imitator import ResidualControllers, stack_frames
from simxr_bench.teachers.residual.policy import mean_outputs
from simxr_bench.teachers.tracking import TrackingController
from simxr_data.builtin.generator import generate_clip


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


STAGES = (
    "STEP",
    "POSITION",
    "POS_KINEMATICS",
    "POS_INERTIA",
    "POS_COLLISION",
    "POS_MAKE",
    "POS_PROJECT",
    "VELOCITY",
    "ACTUATION",
    "CONSTRAINT",
    "ADVANCE",
)


def print_timers(env: HumanoidEnv, ref, teacher: TrackingController, n: int) -> None:
    """MuJoCo's own per-stage timers over one teacher-driven run, us per substep, and
    the mean contact count and constraint rows (the run's, not a best of)."""
    d = env.data
    state = env.reset(ref, 0)
    teacher.reset()
    timers = [mujoco.mjtTimer.__members__[f"mjTIMER_{s}"] for s in STAGES]
    for t in timers:
        d.timer[t].duration, d.timer[t].number = 0.0, 0
    ncon = nefc = 0
    for t in range(n):
        act = teacher.act(state, ref.frame(t + 1))
        state = env.step(act.pd_targets, act.residual).state
        ncon, nefc = ncon + d.ncon, nefc + d.nefc
    parts = ", ".join(f"{s.lower()} {1e6 * d.timer[t].duration / (n * SUBSTEPS):.1f}" for s, t in zip(STAGES, timers))
    print(f"MuJoCo timers, us per substep (timer overhead included): {parts}")
    print(
        f"contacts {ncon / n:.1f}, constraint rows {nefc / n:.1f} per step; solver {env.model.opt.solver}, "
        f"{env.model.opt.iterations} iterations, jacobian {env.model.opt.jacobian}"
    )


def per_step_minimum(env: HumanoidEnv, ref, teacher: TrackingController, n: int, repeat: int) -> None:
    """Load-robust rates: the states of one teacher-driven run are recorded, then each
    control step is replayed from its state ``repeat`` times and the least time of each
    step kept (physics alone, env.step, teacher act), summed over the run."""
    m, d = env.model, env.data
    kind = mujoco.mjtState.mjSTATE_INTEGRATION
    states = np.empty((n, mujoco.mj_stateSize(m, kind)))
    state = env.reset(ref, 0)
    teacher.reset()
    for t in range(n):
        mujoco.mj_getState(m, d, states[t], kind)
        act = teacher.act(state, ref.frame(t + 1))
        state = env.step(act.pd_targets, act.residual).state
    best = np.full((3, n), np.inf)
    for _ in range(repeat):
        teacher.reset()
        for t in range(n):
            mujoco.mj_setState(m, d, states[t], kind)
            mujoco.mj_forward(m, d)
            env.frame = t
            state = read_state_with_positions(m, d)
            t0 = time.perf_counter()
            act = teacher.act(state, ref.frame(t + 1))
            t1 = time.perf_counter()
            env.step(act.pd_targets, act.residual)
            t2 = time.perf_counter()
            mujoco.mj_setState(m, d, states[t], kind)
            t3 = time.perf_counter()
            mujoco.mj_step(m, d, SUBSTEPS)
            best[:, t] = np.minimum(best[:, t], (time.perf_counter() - t3, t2 - t1, t1 - t0))
    us = 1e6 * best.mean(axis=1)
    print(
        f"least time per step (replayed x {repeat}), us: physics {us[0]:.0f}, env.step {us[1]:.0f}, "
        f"teacher {us[2]:.0f}; env + teacher {1e6 / (us[1] + us[2]):.0f} control steps/s (1 core)"
    )


def residual_beside_tracking(clip, name: str, envs: int, steps: int, repeat: int, checkpoint: str | None) -> None:
    """Control steps/s of ``envs`` environments in this process (one core), driven by the
    tracking controller and by the residual teacher (one batched network forward per
    control step), best of ``repeat``; and the forward's share."""
    import torch

    torch.set_num_threads(1)
    ckpt = ResidualCheckpoint.load(checkpoint) if checkpoint else ResidualCheckpoint.fresh()
    model = ckpt.model.eval()
    group = [HumanoidEnv() for _ in range(envs)]
    ref = group[0].reference_for(clip, name)
    steps = min(steps, ref.num_frames - envs - 1)
    bound = ckpt.config.residual_bound
    trackers = [TrackingController(e.humanoid, bound) for e in group]
    controllers = ResidualControllers(ckpt.config, envs, group[0].humanoid)
    forward: list[float] = []

    def tracking() -> None:
        states = [e.reset(ref, i) for i, e in enumerate(group)]
        for t in trackers:
            t.reset()
        for _ in range(steps):
            for i, (e, t) in enumerate(zip(group, trackers)):
                act = t.act(states[i], ref.frame(e.frame + 1))
                states[i] = e.step(act.pd_targets, act.residual).state

    def residual() -> None:
        states = [e.reset(ref, i) for i, e in enumerate(group)]
        for i in range(envs):
            controllers.reset(i)
        spent = 0.0
        for _ in range(steps):
            refs = [ref.frame(e.frame + 1) for e in group]
            t0 = time.perf_counter()  # act_batch's steps, the forward's timed apart
            obs = imitation_observation(SimState.stack(states), stack_frames(refs))
            outputs = mean_outputs(model, obs.astype(np.float32))
            spent += time.perf_counter() - t0
            out = controllers.act(states, refs, outputs)
            for i, e in enumerate(group):
                states[i] = e.step(out.pd_targets[i], out.residual[i]).state
        forward.append(spent)

    rate_tracking = envs * steps / best(tracking, repeat)
    rate_residual = envs * steps / best(residual, repeat)
    sizes = "x".join(str(h) for h in ckpt.config.hidden)
    print(f"{'env + tracking controller':32s} {rate_tracking:8.0f} control steps/s ({envs} envs, 1 core)")
    print(
        f"{'env + residual teacher':32s} {rate_residual:8.0f} control steps/s ({envs} envs, 1 core; "
        f"MLP {sizes}, {'trained' if checkpoint else 'untrained'}), x{rate_residual / rate_tracking:.2f}"
    )
    print(
        f"{'residual forward, batched':32s} {1e6 * min(forward) / steps:8.0f} us per control step "
        f"(observations + MLP for {envs} envs; {1e6 * min(forward) / (steps * envs):.0f} us per env)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=600, help="control steps per measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--clip", default="walk", help="built-in activity to imitate")
    ap.add_argument("--envs", type=int, default=8, help="environments of the batched measurements")
    ap.add_argument("--residual-checkpoint", help="residual teacher to time (default: an untrained one)")
    ap.add_argument("--residual-only", action="store_true", help="only measurement 6 (with the tracking controller)")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; mujoco {mujoco.__version__}")
    clip = generate_clip(args.clip, seed=0, duration=args.steps / 30 + 1)
    env = HumanoidEnv()
    ref = env.reference_for(clip, args.clip)
    n = min(args.steps, ref.num_frames - 1)
    if args.residual_only:
        residual_beside_tracking(clip, args.clip, args.envs, min(n, 200), args.repeat, args.residual_checkpoint)
        return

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

    for label, fn in (
        ("physics only (mj_step x 15)", physics),
        ("bare env (PD to reference)", bare),
        ("env + default teacher", with_teacher),
    ):
        print(f"{label:32s} {n / best(fn, args.repeat):8.0f} control steps/s (1 core)")
    print(f"{'teacher act() alone':32s} {1e6 * min(act_seconds) / n:8.0f} us per control step")
    print_timers(env, ref, teacher, n)
    per_step_minimum(env, ref, teacher, n, max(args.repeat, 5))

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
    residual_beside_tracking(clip, args.clip, args.envs, min(n, 200), args.repeat, args.residual_checkpoint)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    assert np.isfinite(list(rates.values())).all()


if __name__ == "__main__":
    main()
