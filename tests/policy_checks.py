"""Checks every method's tests share: a method never reads the reference motion.

:func:`assert_never_reads_the_reference` runs a policy twice on a sequence: once
as recorded, once with everything privileged perturbed after the first frame,
wherever it is held:

* the environment's reference (what the simulator follows),
* the sensor stream's reference cache (``stream.reference``), its
  ground-truth joints and evaluation labels (``stream.sensors(...).joints``,
  ``in_frame``, ``visible``) and its ground-truth motion (root translation and
  local rotations).

What a worn headset gives (images, headset pose and velocity, the mount) and
the body's own simulated state stay as they are. A policy that reads nothing
privileged acts the same to the bit; one that reads any of the above, even
through a reference to the stream it holds, does not.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.reference import ReferenceMotion

PERTURBED_FIELDS = ("qpos", "qvel", "qacc", "plan_qpos", "body_pos", "body_linvel", "body_angvel")


def _noisy(array: np.ndarray, rng: np.random.Generator, scale: float = 0.3) -> np.ndarray:
    out = np.array(array, dtype=np.float64, copy=True)
    out[1:] += rng.normal(0, scale, out[1:].shape)
    return out.astype(np.asarray(array).dtype)


def perturbed_reference(ref: ReferenceMotion, seed: int = 0) -> ReferenceMotion:
    """``ref`` with every frame but the first moved by noise."""
    rng = np.random.default_rng(seed)
    return replace(ref, **{f: _noisy(getattr(ref, f), rng) for f in PERTURBED_FIELDS})


@contextmanager
def privileged_data_perturbed(stream: SensorStream, name: str) -> Iterator[ReferenceMotion]:
    """Inside: the stream's reference, ground truth and labels of ``name`` perturbed in place
    (module doc); yields the perturbed reference for the environment. Restored after."""
    rng = np.random.default_rng(1)
    sensors, ref = stream.sensors(name), stream.reference(name)
    motion = stream._motion[name]
    bad_ref = perturbed_reference(ref)
    bad_sensors = replace(
        sensors,
        joints=_noisy(sensors.joints, rng),
        in_frame=~np.asarray(sensors.in_frame),
        visible=~np.asarray(sensors.visible),
    )
    bad_motion = {k: _noisy(v, rng) for k, v in motion.items()}
    stream._refs[name], stream._sensors[name], stream._motion[name] = bad_ref, bad_sensors, bad_motion
    try:
        yield bad_ref
    finally:
        stream._refs[name], stream._sensors[name], stream._motion[name] = ref, sensors, motion


def _actions(stream: SensorStream, policy, name: str, reference: ReferenceMotion, steps: int) -> np.ndarray:
    out = []
    with BatchedEnv(1, 0, rig=None) as env:
        env.set_clips({name: reference})
        step = env.reset([0], [name], [0])
        policy.reset()
        for _ in range(steps):
            act = policy.act(stream.observe([name], step.frame, step.state))
            residual = np.zeros((1, 6)) if act.residual is None else act.residual
            out.append(np.concatenate([act.pd_targets, residual], axis=-1))
            step = env.step(act.pd_targets, act.residual)
    return np.stack(out)


def reads_the_reference(stream: SensorStream, policy, steps: int = 8) -> bool:
    """Whether ``policy``'s actions on the stream's first sequence change when everything
    privileged is perturbed (module doc)."""
    name = stream.split("all")[0]
    clean = _actions(stream, policy, name, stream.reference(name), steps)
    with privileged_data_perturbed(stream, name) as bad_ref:
        perturbed = _actions(stream, policy, name, bad_ref, steps)
    return not np.array_equal(clean, perturbed)


def assert_never_reads_the_reference(stream: SensorStream, policy, steps: int = 8) -> None:
    assert not reads_the_reference(stream, policy, steps), f"{type(policy).__name__} reads the reference motion"
