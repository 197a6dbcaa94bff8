"""N humanoid environments stepped together with one call, over worker processes.

:class:`BatchedEnv` holds ``num_envs`` :class:`~simxr_bench.sim.env.HumanoidEnv`
split over ``workers`` processes (0: all in this process). Reference clips are
sent once (:meth:`BatchedEnv.set_clips`) and prepared by each worker; resets
name a clip and a frame; :meth:`step` sends one action per environment and
returns the stacked results (:class:`BatchStep`), :meth:`step_teacher` lets
each worker's own teacher imitator act for its environments (no actions cross
the process boundary), which is how a teacher is benchmarked or queried in
bulk. Environments that are done stay done until reset.

Each call that changes the environments returns their new states in the same
round trip (:meth:`_Worker.then_collect`): one message each way per worker and
step.

The worker processes are :class:`simxr_data.pool.Actors`: one thread each, they
die with the parent, and a worker that dies raises
:class:`~simxr_data.pool.WorkerDied` in the caller within a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_data.pool import Actors
from simxr_data.ray_pool import RayActors

from .env import HumanoidEnv
from .humanoid import humanoid_for
from .reference import ReferenceMotion
from .state import SimState
from .success import NO_TERMINATION, Termination

_REF_FIELDS = ("body_pos", "body_rot", "body_linvel", "body_angvel", "plan_qpos", "qvel", "qacc")


@dataclass(frozen=True)
class RefBatch:
    """Reference frames of a batch (fields of TargetFrame stacked over environments)."""

    body_pos: np.ndarray
    body_rot: np.ndarray
    body_linvel: np.ndarray
    body_angvel: np.ndarray
    plan_qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray


@dataclass(frozen=True)
class BatchStep:
    """Stacked results of one step (or reset) of every environment (leading axis N)."""

    state: SimState
    frame: np.ndarray  # [N] int, reference frame the state belongs to
    done: np.ndarray  # [N] bool
    terminated: np.ndarray  # [N] bool
    ref: RefBatch  # reference at ``frame``
    ref_next: RefBatch  # reference at ``frame + 1`` (= ``ref`` where the clip ends)
    power: np.ndarray  # [N] W, actuators' mechanical power sum |tau q_dot| at the last substep
    actions: np.ndarray | None = None  # [N, 69] teacher actions (step_teacher, step_labelled)
    weight: np.ndarray | None = None  # [N] N, body weight m g of each environment's humanoid
    residuals: np.ndarray | None = None  # [N, 6] teacher residuals (step_labelled)


class _Worker:
    """The environments of one process (also used in-process)."""

    def __init__(self, count: int, rig, termination: Termination, teacher):
        self.rig, self.termination, self.teacher_spec = rig, termination, teacher
        self.envs = [HumanoidEnv(rig=rig, termination=termination) for _ in range(count)]
        self.refs: dict[str, ReferenceMotion] = {}
        self.done = np.ones(count, dtype=bool)
        self.terminated = np.zeros(count, dtype=bool)
        self.teachers = [teacher.build(self.envs[0].humanoid) for _ in range(count)] if teacher else None

    def _fit(self, i: int, ref: ReferenceMotion) -> None:
        """Environment ``i`` (and its teacher) rebuilt on ``ref``'s skeleton where it differs."""
        env = self.envs[i]
        if np.allclose(env.humanoid.skeleton.offsets, ref.skeleton.offsets, atol=1e-9):
            return
        humanoid = humanoid_for(ref.skeleton)
        self.envs[i] = HumanoidEnv(humanoid, rig=self.rig, termination=self.termination)
        if self.teachers:
            self.teachers[i] = self.teacher_spec.build(humanoid)

    def set_clips(self, clips: dict) -> None:
        env = self.envs[0]
        for name, clip in clips.items():
            self.refs[name] = clip if isinstance(clip, ReferenceMotion) else env.reference_for(clip, name)

    def reset(self, ids: list[int], names: list[str], frames: list[int]) -> None:
        for i, name, frame in zip(ids, names, frames):
            self._fit(i, self.refs[name])
            self.envs[i].reset(self.refs[name], int(frame))
            self.done[i] = False
            self.terminated[i] = False
            if self.teachers:
                self.teachers[i].reset()

    def step(self, actions: np.ndarray, residuals: np.ndarray | None) -> None:
        for i, env in enumerate(self.envs):
            if self.done[i]:
                continue
            res = env.step(actions[i], None if residuals is None else residuals[i])
            self.done[i], self.terminated[i] = res.done, res.terminated

    def step_teacher(self) -> np.ndarray:
        actions = np.zeros((len(self.envs), 69))
        for i, env in enumerate(self.envs):
            if self.done[i]:
                continue
            act = self.teachers[i].act(env.state, env.reference.frame(env.frame + 1))
            actions[i] = act.pd_targets
            res = env.step(act.pd_targets, act.residual)
            self.done[i], self.terminated[i] = res.done, res.terminated
        return actions

    def step_labelled(
        self, actions: np.ndarray, residuals: np.ndarray | None, by_teacher: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The teachers label the current states (PD targets [n, 69], residuals [n, 6]),
        then the environments step with ``actions``, not with the labels (DAgger), except
        where ``by_teacher`` [n] is true: those step with their label."""
        labels, label_res = np.zeros((len(self.envs), 69)), np.zeros((len(self.envs), 6))
        for i, env in enumerate(self.envs):
            if self.done[i]:
                continue
            act = self.teachers[i].act(env.state, env.reference.frame(env.frame + 1))
            labels[i] = act.pd_targets
            if act.residual is not None:
                label_res[i] = act.residual
            if by_teacher is not None and by_teacher[i]:
                res = env.step(act.pd_targets, act.residual)
            else:
                res = env.step(actions[i], None if residuals is None else residuals[i])
            self.done[i], self.terminated[i] = res.done, res.terminated
        return labels, label_res

    def set_termination(self, termination: Termination) -> None:
        self.termination = termination
        for env in self.envs:
            env.termination = termination

    def weights(self) -> np.ndarray:
        return np.array([e.humanoid.weight for e in self.envs])

    def then_collect(self, method: str, args: tuple, light: bool) -> tuple:
        """``method(*args)`` then :meth:`collect`: a step and its result in one round trip."""
        return getattr(self, method)(*args), self.collect(light)

    def collect(self, light: bool) -> dict:
        out = {
            "done": self.done.copy(),
            "terminated": self.terminated.copy(),
            "frame": np.array([e.frame for e in self.envs]),
        }
        if light:
            return out
        states = [e.state for e in self.envs]
        out["state"] = SimState.stack(states)
        out["weight"] = self.weights()
        out["power"] = np.array([float(np.abs(e.data.actuator_force * e.data.qvel[6:]).sum()) for e in self.envs])
        for key, offset in (("ref", 0), ("ref_next", 1)):
            frames = [e.reference.frame(min(e.frame + offset, e.reference.num_frames - 1)) for e in self.envs]
            out[key] = {f: np.stack([getattr(fr, f) for fr in frames]) for f in _REF_FIELDS}
        return out


class BatchedEnv:
    """``num_envs`` environments over ``workers`` processes (module doc).

    ``teacher`` (an :class:`~simxr_bench.eval.imitation.ImitatorSpec`) gives each
    environment a teacher for :meth:`step_teacher`. ``ray`` ("local", "auto" or a
    cluster address; :mod:`simxr_data.ray_pool`) puts the ``workers`` on Ray actors
    instead of local processes: the same environments, the same results.
    """

    def __init__(
        self,
        num_envs: int,
        workers: int = 0,
        rig: str | None = "quest2",
        termination: Termination = NO_TERMINATION,
        teacher=None,
        ray: str | None = None,
    ):
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        self.num_envs = num_envs
        self.workers = min(max(workers, 0), num_envs)
        counts = np.diff(np.linspace(0, num_envs, max(self.workers, 1) + 1).round().astype(int))
        self._slices = np.split(np.arange(num_envs), np.cumsum(counts)[:-1])
        self._local, self._actors = None, None
        args = [(int(c), rig, termination, teacher) for c in counts]
        if ray is not None:
            self.workers = max(self.workers, 1)
            self._actors = RayActors(_Worker, args, ray, name="env-worker")
        elif self.workers == 0:
            self._local = _Worker(num_envs, rig, termination, teacher)
        else:
            self._actors = Actors(_Worker, args, name="env-worker")

    # ------------------------------------------------------------ plumbing
    def _call(self, cmd: str, per_worker_args: list[tuple]) -> list:
        if self._local is not None:
            return [getattr(self._local, cmd)(*per_worker_args[0])]
        return self._actors.call(cmd, per_worker_args)

    @property
    def _parts(self) -> int:
        return 1 if self._actors is None else len(self._actors)

    def _run(self, cmd: str, per_worker_args: list[tuple], light: bool) -> tuple[list, list[dict]]:
        """Each worker's ``cmd(*args)`` and its environments' states after it, in one round trip."""
        replies = self._call("then_collect", [(cmd, args, light) for args in per_worker_args])
        return [r[0] for r in replies], [r[1] for r in replies]

    def _gather(
        self,
        light: bool,
        actions: np.ndarray | None = None,
        residuals: np.ndarray | None = None,
        parts: list[dict] | None = None,
    ) -> BatchStep | dict:
        if parts is None:
            parts = self._call("collect", [(light,)] * self._parts)
        flat = {k: np.concatenate([p[k] for p in parts]) for k in ("done", "terminated", "frame")}
        if light:
            return flat
        state = SimState(
            *(
                np.concatenate([getattr(p["state"], f) for p in parts])
                for f in ("qpos", "qvel", "body_pos", "body_rot", "body_linvel", "body_angvel")
            )
        )
        refs = {
            k: RefBatch(**{f: np.concatenate([p[k][f] for p in parts]) for f in _REF_FIELDS})
            for k in ("ref", "ref_next")
        }
        power = np.concatenate([p["power"] for p in parts])
        weight = np.concatenate([p["weight"] for p in parts])
        return BatchStep(
            state,
            flat["frame"],
            flat["done"],
            flat["terminated"],
            refs["ref"],
            refs["ref_next"],
            power,
            actions,
            weight,
            residuals,
        )

    # ------------------------------------------------------------ API
    def set_clips(self, clips: dict) -> None:
        """Make ``{name: MotionClip or ReferenceMotion}`` available to every environment."""
        self._call("set_clips", [(clips,)] * self._parts)

    def reset(self, env_ids, names, frames) -> BatchStep:
        """Reset environments ``env_ids`` to ``frames`` of the clips ``names``; returns all states."""
        env_ids, names, frames = list(env_ids), list(names), list(frames)
        args = []
        for sl in self._slices:
            pick = [k for k, i in enumerate(env_ids) if i in set(sl.tolist())]
            args.append(([env_ids[k] - int(sl[0]) for k in pick], [names[k] for k in pick], [frames[k] for k in pick]))
        _, parts = self._run("reset", args, False)
        return self._gather(False, parts=parts)

    def step(self, actions: np.ndarray, residuals: np.ndarray | None = None, light: bool = False):
        """Step every running environment with ``actions`` [N, 69] (and residuals [N, 6])."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, 69):
            raise ValueError(f"actions must be [{self.num_envs}, 69], got {actions.shape}")
        args = [(actions[sl], None if residuals is None else np.asarray(residuals)[sl]) for sl in self._slices]
        _, parts = self._run("step", args, light)
        return self._gather(light, parts=parts)

    def step_teacher(self, light: bool = False):
        """Each environment's teacher acts and its environment steps (module doc)."""
        results, parts = self._run("step_teacher", [()] * self._parts, light)
        acts = np.concatenate(results)
        return (
            self._gather(light, acts, parts=parts)
            if not light
            else {**self._gather(True, parts=parts), "actions": acts}
        )

    def set_termination(self, termination: Termination) -> None:
        """The rule that ends episodes from now on, in every environment."""
        self._call("set_termination", [(termination,)] * self._parts)

    def step_labelled(
        self, actions: np.ndarray, residuals: np.ndarray | None = None, by_teacher: np.ndarray | None = None
    ) -> BatchStep:
        """Each environment's teacher labels its current state, then every running
        environment steps with ``actions`` [N, 69] (and ``residuals`` [N, 6]), or with its
        teacher's label where ``by_teacher`` [N] (bool) is true; the labels come back in
        ``BatchStep.actions`` / ``.residuals`` (zeros where done)."""
        actions = np.asarray(actions, dtype=np.float64)
        if actions.shape != (self.num_envs, 69):
            raise ValueError(f"actions must be [{self.num_envs}, 69], got {actions.shape}")
        mask = None if by_teacher is None else np.asarray(by_teacher, dtype=bool)
        args = [
            (actions[sl], None if residuals is None else np.asarray(residuals)[sl], None if mask is None else mask[sl])
            for sl in self._slices
        ]
        results, parts = self._run("step_labelled", args, False)
        labels = np.concatenate([r[0] for r in results])
        label_res = np.concatenate([r[1] for r in results])
        return self._gather(False, labels, label_res, parts)

    def close(self) -> None:
        """Stop the worker processes (also on leaving a ``with`` block)."""
        if self._actors is not None:
            self._actors.close()
            self._actors = None

    def __enter__(self) -> BatchedEnv:  # noqa: PYI034 - Python 3.10 has no typing.Self
        return self

    def __exit__(self, *exc) -> None:
        self.close()
