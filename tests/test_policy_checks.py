"""The reference-leak check itself: it passes an honest policy and catches policies that read
the reference through any of the places that hold it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from simxr_bench.policies.base import Policy
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.policies.simxr.model import SimXRNet
from simxr_bench.policies.simxr.policy import SimXRPolicy
from simxr_bench.sensors import SensorStream
from simxr_bench.sim.humanoid import HINGE_QPOS
from simxr_bench.teachers.base import Action
from tests.policy_checks import assert_never_reads_the_reference, reads_the_reference


@pytest.fixture(scope="module")
def stream(quest_dir) -> SensorStream:
    return SensorStream(quest_dir)


class Leaky(Policy):
    """Holds the current pose, plus a tiny term read from privileged data (``where``)."""

    uses_images = False

    def __init__(self, stream: SensorStream, where: str):
        self.stream, self.where, self.t = stream, where, 0

    def reset(self, mask=None) -> None:
        self.t = 0

    def act(self, observation) -> Action:
        name = self.stream.split("all")[0]
        self.t += 1
        k = min(self.t, self.stream.frames(name) - 1)
        if self.where == "reference":  # what the simulator follows
            leak = self.stream.reference(name).qpos[k, 7:]
        elif self.where == "ground truth":  # the evaluation's joints
            leak = np.resize(self.stream.sensors(name).joints[k].ravel(), 69)
        elif self.where == "labels":  # visibility labels
            leak = np.resize(self.stream.sensors(name).visible[k].astype(float).ravel(), 69)
        else:  # the headset: what a worn headset gives, not a leak
            leak = np.resize(observation.headset_pose.ravel(), 69)
        pd = observation.state.qpos[..., HINGE_QPOS] + 1e-3 * leak
        return Action(pd.reshape(-1, 69), None)


@pytest.mark.parametrize("where", ["reference", "ground truth", "labels"])
def test_a_policy_reading_privileged_data_fails_the_check(stream, where):
    assert reads_the_reference(stream, Leaky(stream, where), steps=4)
    with pytest.raises(AssertionError, match="reads the reference"):
        assert_never_reads_the_reference(stream, Leaky(stream, where), steps=4)


def test_honest_policies_pass_and_the_stream_is_restored(stream):
    name = stream.split("all")[0]
    before = stream.reference(name).qpos.copy(), stream.sensors(name).joints.copy()
    assert not reads_the_reference(stream, Leaky(stream, "headset"), steps=4)
    torch.manual_seed(0)
    v, h, w = stream.image_shape
    net = SimXRNet(replace(SimXRConfig(backbone="small", mlp=(64, 64)), views=v, image_size=(h, w)))
    assert_never_reads_the_reference(stream, SimXRPolicy(net), steps=4)
    assert np.array_equal(stream.reference(name).qpos, before[0])
    assert np.array_equal(stream.sensors(name).joints, before[1])
