"""Humanoids imitating reference motions on MuJoCo Warp, with state, references and checks on the device.

:class:`WarpImitationEnv` is the ``--engine warp`` counterpart of
:class:`~simxr_bench.sim.batched.BatchedEnv` for training an imitator: the
same humanoid, control step (1/30 s, 15 substeps of held PD targets), reset
(a reference frame's joint positions and velocities) and training termination
(a body but ankles and toes more than 0.25 m from its reference, or a state
that is not finite), but ``num_envs`` worlds in one MuJoCo Warp model
(:mod:`.warp_physics`) and every per-step quantity a torch tensor on the
simulation's device: the bodies read out of Warp's memory, the reference
frames gathered from a :class:`ReferenceBank` of all clips, the done flags and
the actuators' power. Nothing crosses to the host during a step but the
reset indices, so features and rewards (:mod:`.torch_features`) and the
policy run where the physics does.

With ``body_distance=None`` nothing but a state that is not finite
terminates an episode: the evaluation (:mod:`simxr_bench.eval.warp_imitation`)
applies its own rules, with the headset (:meth:`WarpImitationEnv.headset_position`,
the Head through the references' mount).

Differences from the CPU path, by design: one body for all worlds (the
clips must share a skeleton), Newton instead of PGS
(:func:`~.warp_physics.warp_spec`), float32, no residual force. Environments
that are done keep stepping until reset (their results are to be ignored),
since every world of a Warp model steps together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import roma
import torch

from simxr_data.errors import InputError

from .humanoid import humanoid_for
from .reference import ReferenceMotion
from .state import HEAD
from .success import TERMINATION_BODIES
from .warp_physics import IMITATION_NCONMAX, IMITATION_NJMAX, WarpHumanoids

_BODY_FIELDS = ("body_pos", "body_rot", "body_linvel", "body_angvel")


@dataclass(frozen=True)
class Bodies:
    """The 24 bodies (= joints) of a batch, world frame: positions [N, 24, 3] (m), rotations
    [N, 24, 3, 3], linear velocities at the body origins [N, 24, 3] (m/s), angular
    velocities [N, 24, 3] (rad/s); torch tensors on one device."""

    body_pos: torch.Tensor
    body_rot: torch.Tensor
    body_linvel: torch.Tensor
    body_angvel: torch.Tensor

    def tensors(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.body_pos, self.body_rot, self.body_linvel, self.body_angvel


@dataclass(frozen=True)
class WarpStep:
    """What a reset or a step of :class:`WarpImitationEnv` gives, every tensor [N, ...] on
    the device: the state reached, the reference at its frame and at the next (``ref_next``,
    the goal of the next action; the last frame again where the clip ends), the next
    frame's plan pose (``ref_next_plan_qpos`` [N, 76], what PD targets are offset from), the
    actuators' mechanical power sum |tau q_dot| (W) at the last substep, and the flags."""

    state: Bodies
    ref: Bodies
    ref_next: Bodies
    ref_next_plan_qpos: torch.Tensor
    power: torch.Tensor  # [N] W
    done: torch.Tensor  # [N] bool: the clip ended or the episode terminated
    terminated: torch.Tensor  # [N] bool: stopped by the termination rule
    frame: torch.Tensor  # [N] int64, the reference frame the state belongs to


class ReferenceBank:
    """Every clip's frames, packed along one axis on a device: clip ``c`` has rows
    ``start[c] .. start[c] + length[c] - 1``. ``names`` gives clip ids (their order)."""

    def __init__(self, references: dict[str, ReferenceMotion], device: torch.device, dtype=torch.float32):
        if not references:
            raise ValueError("no reference motions")
        self.names = tuple(references)
        refs = [references[n] for n in self.names]
        lengths = np.array([r.num_frames for r in refs])
        self.length = torch.as_tensor(lengths, device=device)
        self.start = torch.as_tensor(np.concatenate([[0], np.cumsum(lengths)[:-1]]), device=device)

        def packed(field: str) -> torch.Tensor:
            return torch.as_tensor(np.concatenate([getattr(r, field) for r in refs]), dtype=dtype, device=device)

        self.qpos, self.qvel, self.plan_qpos = packed("qpos"), packed("qvel"), packed("plan_qpos")
        self.bodies = {f: packed(f) for f in _BODY_FIELDS}
        self.headset_pos = None  # [F, 3] m, where every reference has headset poses
        if all(r.headset is not None for r in refs):
            pos = np.concatenate([r.headset[:, :3, 3] for r in refs])
            self.headset_pos = torch.as_tensor(pos, dtype=dtype, device=device)

    def clip_ids(self, names: list[str]) -> torch.Tensor:
        index = {n: i for i, n in enumerate(self.names)}
        return torch.as_tensor([index[n] for n in names], device=self.start.device)

    def rows(self, clip: torch.Tensor, frame: torch.Tensor) -> torch.Tensor:
        """Rows of (clip, frame) pairs, the frame held at the clip's last."""
        return self.start[clip] + torch.minimum(frame, self.length[clip] - 1)

    def at(self, rows: torch.Tensor) -> Bodies:
        return Bodies(*(self.bodies[f][rows] for f in _BODY_FIELDS))


class WarpImitationEnv:
    """``num_envs`` humanoids on MuJoCo Warp imitating ``references`` (module doc).

    ``device``: a Warp device ("cuda:0", "cpu"; default Warp's preferred). ``body_distance``:
    the training termination's bound (m; None: no such termination).
    """

    def __init__(
        self,
        num_envs: int,
        references: dict[str, ReferenceMotion],
        device: str | None = None,
        body_distance: float | None = 0.25,
    ):
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        if not references:
            raise ValueError("no reference motions")
        skeleton = next(iter(references.values())).skeleton
        for name, ref in references.items():
            if not np.allclose(ref.skeleton.offsets, skeleton.offsets, atol=1e-9):
                raise InputError(
                    None,
                    f"clip {name!r} has another skeleton than the first clip's: the warp engine simulates one "
                    "body for all environments (train on clips of one skeleton, or use --engine mujoco)",
                )
        self.num_envs = num_envs
        self.body_distance = body_distance
        self.physics = WarpHumanoids(
            num_envs, skeleton, device=device, nconmax=IMITATION_NCONMAX, njmax=IMITATION_NJMAX
        )
        self.humanoid = self.physics.humanoid
        self._views = self.physics.torch_views(
            ("qpos", "qvel", "ctrl", "xpos", "xquat", "cvel", "subtree_com", "actuator_force")
        )
        self.device = self._views["qpos"].device
        self.bank = ReferenceBank(references, self.device)
        self.clip = torch.zeros(num_envs, dtype=torch.long, device=self.device)
        self.frame = torch.zeros(num_envs, dtype=torch.long, device=self.device)
        self.done = torch.ones(num_envs, dtype=torch.bool, device=self.device)
        self.terminated = torch.zeros(num_envs, dtype=torch.bool, device=self.device)
        self._termination_index = torch.as_tensor(TERMINATION_BODIES, device=self.device)
        mounts = {None if r.T_head_headset is None else r.T_head_headset.tobytes() for r in references.values()}
        mount = next(iter(references.values())).T_head_headset
        self._mount = None  # T_head_headset's translation [3] (m, Head axes), where all clips share one
        if len(mounts) == 1 and mount is not None:
            self._mount = torch.as_tensor(mount[:3, 3], dtype=torch.float32, device=self.device)

    @staticmethod
    def references_for(
        clips: dict, humanoid=None, T_head_headset: np.ndarray | None = None
    ) -> dict[str, ReferenceMotion]:
        """Reference motions of ``{name: MotionClip}`` (a ReferenceMotion is kept as it is) for
        the humanoid of their skeleton, with a rig's headset mount ``T_head_headset`` [4, 4]
        (default: the Head joint itself; the imitation task uses none, and a CPU environment
        with ``rig=None`` takes the same references)."""
        mount = np.eye(4) if T_head_headset is None else np.asarray(T_head_headset, dtype=np.float64)
        out = {}
        for name, clip in clips.items():
            if isinstance(clip, ReferenceMotion):
                out[name] = clip
                continue
            body = humanoid or humanoid_for(clip.skeleton)
            out[name] = ReferenceMotion.from_clip(clip, name, mount, body)
        return out

    # ------------------------------------------------------------ episodes
    def reset(self, env_ids: torch.Tensor, clips: torch.Tensor, frames: torch.Tensor) -> WarpStep:
        """Put environments ``env_ids`` [K] at frames ``frames`` [K] of clips ``clips`` [K] (ids
        of :attr:`bank`; a frame at least one before the clip's last); returns all states."""
        ids = torch.as_tensor(env_ids, device=self.device, dtype=torch.long)
        clips = torch.as_tensor(clips, device=self.device, dtype=torch.long)
        frames = torch.as_tensor(frames, device=self.device, dtype=torch.long)
        if ids.numel():
            if bool((frames < 0).any()) or bool((frames >= self.bank.length[clips] - 1).any()):
                raise ValueError("a reset frame is outside 0 .. (the clip's frames - 2)")
            rows = self.bank.start[clips] + frames
            v = self._views
            mask = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
            mask[ids] = True
            self._sync_torch()
            self.physics.reset_worlds(mask)  # as the CPU environment's mj_resetData
            v["qpos"][ids] = self.bank.qpos[rows]
            v["qvel"][ids] = self.bank.qvel[rows]
            v["ctrl"][ids] = self.bank.qpos[rows, 7:]
            self._sync_torch()
            self.physics.forward()
            self.physics.synchronize()
            self.clip[ids], self.frame[ids] = clips, frames
            self.done[ids] = False
            self.terminated[ids] = False
        return self._result()

    def step(self, pd_targets: torch.Tensor) -> WarpStep:
        """One control step of every world with PD targets [N, 69] (rad, on the device)."""
        if pd_targets.shape != (self.num_envs, 69):
            raise ValueError(f"pd_targets must be [{self.num_envs}, 69], got {tuple(pd_targets.shape)}")
        self._views["ctrl"].copy_(pd_targets)
        self._sync_torch()
        self.physics.control_step()
        self.physics.synchronize()
        running = ~self.done
        self.frame += running.long()
        state = self.bodies()
        ref = self.bank.at(self.bank.rows(self.clip, self.frame))
        stop = ~torch.isfinite(self._views["qpos"]).all(-1)
        if self.body_distance is not None:
            far = (state.body_pos - ref.body_pos)[:, self._termination_index].norm(dim=-1).amax(-1)
            stop |= far > self.body_distance
        self.terminated |= running & stop
        self.done |= self.terminated | (self.frame >= self.bank.length[self.clip] - 1)
        return self._result(state, ref)

    # ------------------------------------------------------------ readout
    def bodies(self) -> Bodies:
        """The bodies of every world's current state (module doc of :mod:`.state`: the
        linear velocity at a body origin is v_com + w x (x_body - c), c the tree's centre of mass)."""
        v = self._views
        pos = v["xpos"][:, 1:]
        quat = v["xquat"][:, 1:]  # w x y z
        rot = roma.unitquat_to_rotmat(torch.cat([quat[..., 1:], quat[..., :1]], dim=-1))
        omega = v["cvel"][:, 1:, :3]
        linvel = v["cvel"][:, 1:, 3:] + torch.cross(omega, pos - v["subtree_com"][:, 1:2], dim=-1)
        return Bodies(pos.clone(), rot, linvel, omega.clone())

    def headset_position(self, state: Bodies) -> torch.Tensor:
        """[N, 3] world position (m) of the simulated headset: the Head joint through the
        references' mount (``T_head_headset``, which they must share)."""
        if self._mount is None:
            raise ValueError("the references have no common headset mount: build them with one rig")
        return state.body_pos[:, HEAD] + state.body_rot[:, HEAD] @ self._mount

    def power(self) -> torch.Tensor:
        """[N] W: sum |tau q_dot| of the actuators at the last substep."""
        return (self._views["actuator_force"] * self._views["qvel"][:, 6:]).abs().sum(-1)

    def _result(self, state: Bodies | None = None, ref: Bodies | None = None) -> WarpStep:
        state = state or self.bodies()
        ref = ref or self.bank.at(self.bank.rows(self.clip, self.frame))
        nxt = self.bank.rows(self.clip, self.frame + 1)
        return WarpStep(
            state,
            ref,
            self.bank.at(nxt),
            self.bank.plan_qpos[nxt],
            self.power(),
            self.done.clone(),
            self.terminated.clone(),
            self.frame.clone(),
        )

    def close(self) -> None:
        """Nothing to stop (one process); here so trainers close either engine alike."""

    def _sync_torch(self) -> None:
        """Torch's queued writes to Warp's memory done before Warp reads it (GPU streams)."""
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)


__all__ = ["Bodies", "ReferenceBank", "WarpImitationEnv", "WarpStep"]
