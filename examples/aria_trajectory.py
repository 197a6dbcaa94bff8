"""Drive the simulated avatar from an Aria headset trajectory (the MPS format) and write its video.

    python examples/aria_trajectory.py --checkpoint RUN [--trajectory closed_loop_trajectory.csv] [--out DIR] [--tiny]

RUN is a trained SimXR or KinPoly-v run folder (examples/train_evaluate_report.py
writes RUNS/simxr). --trajectory takes the `closed_loop_trajectory.csv` of
Project Aria's Machine Perception Services (MPS) for a real recording, or a
folder holding it. Without one, the script writes a trajectory in that format
from a built-in walk, so you can see the columns it reads. The same on the
command line:

    simxr-bench eval simxr --checkpoint RUN --headset-trajectory closed_loop_trajectory.csv --out head.json

A trajectory has the headset's pose only: a method that reads images gets none
(its image input is zeroed, as the no-vision ablation). docs/real_data.md has
the frames and the protocol.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from simxr_bench.realdata.headset_eval import evaluate_headset_trajectory
from simxr_data.builtin.generator import generate_clip
from simxr_data.rig import load_rig
from simxr_data.skeleton import JOINT_INDEX

#: the header MPS writes (the reader uses graph_uid, the timestamp, the world_device pose and gravity)
MPS_HEADER = (
    "graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,tz_world_device,"
    "qx_world_device,qy_world_device,qz_world_device,qw_world_device,device_linear_velocity_x_device,"
    "device_linear_velocity_y_device,device_linear_velocity_z_device,angular_velocity_x_device,"
    "angular_velocity_y_device,angular_velocity_z_device,gravity_x_world,gravity_y_world,gravity_z_world,"
    "quality_score,geo_available,tx_ecef_device,ty_ecef_device,tz_ecef_device,qx_ecef_device,"
    "qy_ecef_device,qz_ecef_device,qw_ecef_device"
)


def write_mps_trajectory(path: Path, seconds: float) -> Path:
    """A closed-loop trajectory of Aria glasses worn on a built-in walk's head.

    MPS's device frame is the frame of Aria's camera-slam-left; its world is z up (gravity
    (0, 0, -9.81)). So T_world_device = T_world_head @ T_head_cpf @ T_cpf_slamleft, with the
    mount T_head_cpf and the camera's pose T_cpf_slamleft from the shipped aria rig."""
    clip = generate_clip("walk", seed=0, duration=seconds)
    positions, rotations = clip.global_transforms()  # [T, 24, 3] m, [T, 24, 3, 3]
    aria = load_rig("aria")
    T_head_device = aria.T_head_headset @ aria.camera("camera-slam-left").T_headset_camera
    rows = []
    for k in range(clip.num_frames):
        T_world_head = np.eye(4)
        T_world_head[:3, :3] = rotations[k, JOINT_INDEX["Head"]]
        T_world_head[:3, 3] = positions[k, JOINT_INDEX["Head"]]
        T = T_world_head @ T_head_device
        q = Rotation.from_matrix(T[:3, :3]).as_quat()  # x, y, z, w
        t_us = round(1e6 * k / clip.fps)
        pose = ",".join(f"{v:.9f}" for v in (*T[:3, 3], *q))
        rows.append(f"example,{t_us},0,{pose},0,0,0,0,0,0,0,0,-9.81,1.0,0,0,0,0,0,0,0,1")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join([MPS_HEADER, *rows]) + "\n")
    return path


def main(checkpoint: Path, trajectory: Path | None, out: Path, tiny: bool) -> None:
    if trajectory is None:
        trajectory = write_mps_trajectory(out / "closed_loop_trajectory.csv", 2.0 if tiny else 8.0)
        print(f"wrote {trajectory} (a built-in walk as Aria MPS would record it)")
    method = json.loads((checkpoint / "config.json").read_text())["method"]  # simxr or kinpoly_v
    # The avatar starts standing under the first headset pose and follows the headset closed loop;
    # after a fall it is reset under the headset and goes on. The video: MP4 and GIF, 320x240.
    result = evaluate_headset_trajectory(method, checkpoint, trajectory, video=out / "avatar", progress=not tiny)
    print(result.to_markdown())
    result.save(out / "headset.json")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", type=Path, required=True, help="a SimXR or KinPoly-v run folder")
    parser.add_argument("--trajectory", type=Path, default=None, help="an MPS closed_loop_trajectory.csv")
    parser.add_argument("--out", type=Path, default=None, help="output folder [a new temporary folder]")
    parser.add_argument("--tiny", action="store_true", help="a 2 s trajectory")
    args = parser.parse_args()
    main(args.checkpoint, args.trajectory, args.out or Path(tempfile.mkdtemp()), args.tiny)
