"""Roll a method (a :class:`~simxr_bench.policies.base.Policy`) through dataset sequences.

Every sequence starts at its first frame, in a batch of environments (a
:class:`~simxr_bench.sim.batched.BatchedEnv`; sequences are handed out to the
environments as they free up). At each step the policy sees only the
observation (:meth:`~simxr_bench.sensors.SensorStream.observe`); the
evaluator holds the reference. SimXR's rule decides a fall: the simulated
headset more than 0.5 m from the recorded one. After a fall, with
``continue_after_fall``, the humanoid is reset to the reference at that frame
and the episode goes on (PHC's way of scoring every frame of a failed
sequence); otherwise the episode ends there.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..policies.base import Policy
from ..sensors import SensorStream
from ..sim.assistance import wrench_share
from ..sim.batched import BatchedEnv
from ..sim.success import SIMXR_FALL


@dataclass(frozen=True)
class PolicyEpisode:
    """One sequence run by a policy (world frame, m)."""

    name: str
    frames: int
    positions: np.ndarray  # [n, 24, 3] simulated joints; n = frames (continued) or up to the fall
    fall_frame: int | None  # first frame SimXR's rule failed; None: success
    resets: int  # resets to the reference after falls
    qpos: np.ndarray | None = None  # [n, 76] simulated MuJoCo qpos per frame (None: no simulation)
    #: per simulated step, the residual wrench applied as a share of body weight
    #: (:func:`~simxr_bench.sim.assistance.wrench_share`; None: no simulation)
    residual_use: np.ndarray | None = None

    @property
    def success(self) -> bool:
        return self.fall_frame is None

    def until_fall(self) -> np.ndarray:
        """Simulated joints up to and including the fall frame (all if none)."""
        return self.positions if self.fall_frame is None else self.positions[: self.fall_frame + 1]


@dataclass(frozen=True)
class RolloutTiming:
    steps: int  # environment steps
    seconds: float  # wall time
    policy_seconds: float  # of which the policy (features + network)
    envs: int

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.seconds if self.seconds > 0 else float("nan")


def run_policy(
    env: BatchedEnv,
    stream: SensorStream,
    policy: Policy,
    sequences: list[str],
    continue_after_fall: bool = True,
    progress: Callable[[int], None] | None = None,
) -> tuple[list[PolicyEpisode], RolloutTiming]:
    """Run every sequence from its first frame (module doc); episodes in ``sequences`` order."""
    n = env.num_envs
    refs = {s: stream.reference(s) for s in sequences}
    env.set_clips(refs)
    env.set_termination(SIMXR_FALL)
    queue = list(range(len(sequences)))
    slot_seq: list[int | None] = [None] * n
    buffers: dict[int, np.ndarray] = {}
    qpos: dict[int, np.ndarray] = {}
    falls: dict[int, int | None] = {}
    resets: dict[int, int] = {}
    use: dict[int, list[float]] = {}
    policy.reset()
    start, policy_time, steps = time.perf_counter(), 0.0, 0
    step = None
    # the first wave
    first = [(i, queue.pop(0)) for i in range(min(n, len(queue)))]
    step = _start(env, first, sequences, refs, slot_seq, buffers, qpos, falls, resets)
    while any(s is not None for s in slot_seq):
        names = [sequences[s] if s is not None else sequences[0] for s in slot_seq]
        t0 = time.perf_counter()
        obs = stream.observe(names, step.frame, step.state, with_images=policy.uses_images)
        action = policy.act(obs)
        policy_time += time.perf_counter() - t0
        idle = np.array([s is None for s in slot_seq])
        pd = np.where(idle[:, None], step.state.qpos[:, 7:], action.pd_targets)
        res = None if action.residual is None else np.where(idle[:, None], 0.0, action.residual)
        shares = wrench_share(res, step.weight)
        step = env.step(pd, res)
        steps += int((~idle).sum())
        restart, finished = [], []
        for i, s in enumerate(slot_seq):
            if s is None:
                continue
            f = int(step.frame[i])
            buffers[s][f] = step.state.body_pos[i]
            qpos[s][f] = step.state.qpos[i]
            use.setdefault(s, []).append(float(shares[i]))
            if step.terminated[i] and falls[s] is None:
                falls[s] = f
            last = f >= refs[sequences[s]].num_frames - 1
            if step.terminated[i] and not last and continue_after_fall:
                restart.append((i, s, f))
            elif step.done[i] or (step.terminated[i] and not continue_after_fall):
                finished.append(i)
        for i in finished:
            if progress:
                progress(1)
            slot_seq[i] = None
        fresh = [(i, queue.pop(0)) for i in finished if queue]
        if restart or fresh:
            policy.reset(np.isin(np.arange(n), [r[0] for r in restart] + [f[0] for f in fresh]))
            for i, s, f in restart:
                resets[s] += 1
            step = (
                _start(
                    env,
                    fresh,
                    sequences,
                    refs,
                    slot_seq,
                    buffers,
                    qpos,
                    falls,
                    resets,
                    restarts=[(i, sequences[s], f) for i, s, f in restart],
                )
                or step
            )
    seconds = time.perf_counter() - start
    episodes = []
    for s, name in enumerate(sequences):
        T = refs[name].num_frames
        fall = falls[s]
        n_kept = T if continue_after_fall or fall is None else fall + 1
        episodes.append(
            PolicyEpisode(name, T, buffers[s][:n_kept], fall, resets[s], qpos[s][:n_kept], np.array(use.get(s, [])))
        )
    return episodes, RolloutTiming(steps, seconds, policy_time, n)


def _start(env, fresh, sequences, refs, slot_seq, buffers, qpos, falls, resets, restarts=()):
    """Reset environments: ``fresh`` (slot, sequence index) pairs at frame 0 and
    ``restarts`` (slot, name, frame) after falls; returns the gathered step (None if none)."""
    ids, names, frames = [], [], []
    for i, s in fresh:
        name = sequences[s]
        slot_seq[i] = s
        buffers[s] = np.zeros((refs[name].num_frames, 24, 3))
        buffers[s][0] = refs[name].body_pos[0]
        qpos[s] = np.zeros((refs[name].num_frames, refs[name].qpos.shape[1]))
        qpos[s][0] = refs[name].qpos[0]
        falls[s], resets[s] = None, 0
        ids.append(i), names.append(name), frames.append(0)
    for i, name, f in restarts:
        ids.append(i), names.append(name), frames.append(f)
    if not ids:
        return None
    return env.reset(ids, names, frames)
