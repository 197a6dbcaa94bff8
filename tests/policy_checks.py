"""Checks every method's tests share."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from simxr_bench.sensors import SensorStream
from simxr_bench.sim.batched import BatchedEnv
from simxr_bench.sim.reference import ReferenceMotion

PERTURBED_FIELDS = ("qpos", "qvel", "qacc", "plan_qpos", "body_pos", "body_linvel", "body_angvel")


def assert_never_reads_the_reference(stream: SensorStream, policy, steps: int = 8) -> None:
    """Run ``policy`` on the stream's first sequence against its reference and against the
    reference with every frame but the first perturbed: the actions (PD targets and
    residual) must be the same to the bit."""
    name = stream.split("all")[0]
    ref = stream.reference(name)
    rng = np.random.default_rng(0)
    fields = {f: getattr(ref, f).copy() for f in PERTURBED_FIELDS}
    for arr in fields.values():
        arr[1:] += rng.normal(0, 0.3, arr[1:].shape)
    perturbed = replace(ref, **fields)

    def actions(reference: ReferenceMotion) -> np.ndarray:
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

    assert np.array_equal(actions(ref), actions(perturbed))
