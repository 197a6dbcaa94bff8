"""The imitation table of a PPO imitator on MuJoCo Warp: every sequence a world, stepped together.

:func:`evaluate_ppo_on_warp` gives the :class:`~simxr_bench.rollout.imitator.EpisodeResult` of each
sequence that :func:`~simxr_bench.rollout.imitator.rollout` and
:func:`~simxr_bench.rollout.imitator.rollout_reset_after_fall` give on MuJoCo C, with the same
rules (:mod:`simxr_bench.sim.success`):

* first pass: every sequence from its first frame, the policy's mean action at
  each step; SimXR's rule (the simulated headset within 0.5 m of the
  reference's) and PHC's (the mean distance of the 20 evaluation bodies within
  0.5 m) checked at each frame; an episode stops once both have failed, or when
  the state is no longer finite (both fail there), and is scored on the frames
  until then;
* second pass, for the sequences that failed SimXR's rule: PHC's scoring,
  every frame, the humanoid reset to the reference after each fall.

The physics is MuJoCo Warp's (Newton, float32: :mod:`simxr_bench.sim.warp_env`),
so a table made here differs from the MuJoCo C one (PGS, float64) of the same
checkpoint by what the two simulators differ by; it is the physics a
``--engine warp`` checkpoint was trained on.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from simxr_data.motion import MotionClip
from simxr_data.rig import load_rig

from ..rollout.imitator import EpisodeResult, score_episode, with_phc_scoring
from ..sim.reference import ReferenceMotion
from ..sim.success import PHC_BODY_THRESHOLD, PHC_SUCCESS_BODIES, SIMXR_HEAD_THRESHOLD
from ..sim.warp_env import WarpImitationEnv, WarpStep
from ..teachers.ppo.policy import Checkpoint, pd_targets
from ..teachers.ppo.warp_trainer import warp_observation
from .imitation import ImitationTable, build_table


class _Episodes:
    """The worlds of one :class:`WarpImitationEnv`, one per sequence, driven by a policy."""

    def __init__(self, references: dict[str, ReferenceMotion], checkpoint: Checkpoint, device: str | None):
        self.env = WarpImitationEnv(len(references), references, device, body_distance=None)
        self.model = checkpoint.model.to(self.env.device).eval()
        self.config = checkpoint.config
        self.lengths = self.env.bank.length
        self.phc_index = torch.as_tensor(PHC_SUCCESS_BODIES, device=self.env.device)

    def start(self) -> WarpStep:
        n = self.env.num_envs
        zeros = torch.zeros(n, dtype=torch.long)
        return self.env.reset(torch.arange(n), torch.arange(n), zeros)

    def advance(self, step: WarpStep) -> tuple[WarpStep, torch.Tensor, torch.Tensor, torch.Tensor]:
        """One step of every world with the policy's mean action: the step, and per world
        whether SimXR's and PHC's rules hold at the frame reached and whether the state is
        finite."""
        action = self.model.act_tensor(warp_observation(step), deterministic=True)[0]
        step = self.env.step(pd_targets(self.config, action, step.ref_next_plan_qpos))
        head = (self.env.headset_position(step.state) - self.env.bank.headset_pos[self._rows(step)]).norm(dim=-1)
        body = (step.state.body_pos - step.ref.body_pos)[:, self.phc_index].norm(dim=-1).mean(-1)
        finite = torch.isfinite(step.state.body_pos).flatten(1).all(-1)
        return step, finite & (head <= SIMXR_HEAD_THRESHOLD), finite & (body <= PHC_BODY_THRESHOLD), finite

    def _rows(self, step: WarpStep) -> torch.Tensor:
        return self.env.bank.rows(self.env.clip, step.frame)


def _until_stopped(episodes: _Episodes, bar: tqdm) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, float]:
    """First pass (module doc): each world's positions [n_i, 24, 3] until it stopped, and
    whether each rule held at every frame simulated."""
    step = episodes.start()
    n = episodes.env.num_envs
    frames = [step.state.body_pos.cpu().numpy()]
    simulated = np.ones(n, dtype=np.int64)
    simxr_ok, phc_ok = np.ones(n, dtype=bool), np.ones(n, dtype=bool)
    running = np.ones(n, dtype=bool)
    last = episodes.lengths.cpu().numpy() - 1
    began = time.perf_counter()
    while running.any():
        step, head_ok, body_ok, finite = episodes.advance(step)
        head_ok, body_ok, finite = head_ok.cpu().numpy(), body_ok.cpu().numpy(), finite.cpu().numpy()
        simxr_ok &= ~running | head_ok
        phc_ok &= ~running | body_ok
        recorded = running & finite
        simulated += recorded
        frames.append(step.state.body_pos.cpu().numpy())
        ended = step.frame.cpu().numpy() >= last
        running &= finite & ~ended & (simxr_ok | phc_ok)
        bar.update()
    positions = np.stack(frames, axis=1)  # [N, steps + 1, 24, 3]
    return [positions[i, : simulated[i]] for i in range(n)], simxr_ok, phc_ok, time.perf_counter() - began


def _reset_after_falls(episodes: _Episodes, lengths: np.ndarray, bar: tqdm) -> np.ndarray:
    """Second pass (module doc): every world's positions [N, T_max, 24, 3] at every frame,
    each world reset to its reference after each fall (SimXR's rule)."""
    step = episodes.start()
    n = episodes.env.num_envs
    positions = np.zeros((n, int(lengths.max()), 24, 3))
    positions[:, 0] = step.state.body_pos.cpu().numpy()
    worlds = np.arange(n)
    while True:
        running = step.frame.cpu().numpy() < lengths - 1
        if not running.any():
            break
        step, head_ok, _, _ = episodes.advance(step)
        bar.update()
        frame = step.frame.cpu().numpy()
        positions[worlds[running], frame[running]] = step.state.body_pos.cpu().numpy()[running]
        fell = running & ~head_ok.cpu().numpy() & (frame < lengths - 1)
        if fell.any():
            ids = torch.as_tensor(np.flatnonzero(fell))
            step = episodes.env.reset(ids, ids, torch.as_tensor(frame[fell]))
    return positions


def evaluate_ppo_on_warp(
    references: dict[str, ReferenceMotion],
    checkpoint: Checkpoint,
    device: str | None = None,
    progress: bool = False,
) -> list[EpisodeResult]:
    """Every sequence's result (module doc), in the order of ``references``. The references
    need headset poses with one mount (``WarpImitationEnv.references_for(clips, T_head_headset=...)``).
    ``progress``: a bar of the control steps of each pass."""
    names = list(references)
    episodes = _Episodes(references, checkpoint, device)
    lengths = episodes.lengths.cpu().numpy()
    with tqdm(desc="imitating (warp)", unit="step", disable=not progress) as bar:
        sims, simxr_ok, phc_ok, seconds = _until_stopped(episodes, bar)
    failed = [i for i in range(len(names)) if not (simxr_ok[i] and sims[i].shape[0] == lengths[i])]
    reset_positions = None
    if failed:
        with tqdm(desc="PHC scoring (warp)", unit="step", disable=not progress) as bar:
            reset_positions = _reset_after_falls(episodes, lengths, bar)
    results = []
    for i, name in enumerate(names):
        ref = references[name]
        result = score_episode(ref, sims[i], bool(simxr_ok[i]), bool(phc_ok[i]), seconds=seconds)  # one pass's time
        every = reset_positions[i, : ref.num_frames] if i in failed else None
        results.append(with_phc_scoring(result, ref, every))
    return results


def warp_imitation_table(
    clips: Iterable[tuple[str, MotionClip | ReferenceMotion]],
    checkpoint: str | Path,
    rig: str | None = "quest2",
    source: str = "",
    feasible: dict[str, bool] | None = None,
    device: str | None = None,
    progress: bool = True,
) -> ImitationTable:
    """:func:`~.imitation.evaluate_imitator`'s table for a PPO checkpoint on MuJoCo Warp: the
    (name, clip) pairs as references with ``rig``'s headset mount (None: the Head joint)."""
    mount = None if rig is None else load_rig(rig).T_head_headset
    start = time.perf_counter()
    refs = WarpImitationEnv.references_for(dict(clips), T_head_headset=mount)
    results = evaluate_ppo_on_warp(refs, Checkpoint.load(checkpoint), device, progress)
    results.sort(key=lambda r: r.name)
    describe = f"ppo ({checkpoint}), no residual force, on MuJoCo Warp"
    table = build_table(results, describe, source, time.perf_counter() - start, feasible)
    table.rig = rig or ""
    return table


__all__ = ["evaluate_ppo_on_warp", "warp_imitation_table"]
