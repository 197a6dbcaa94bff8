"""What the images add to the headset: linear probes of the headset-frame joints on the validation frames.

    python benchmarks/probe_latent.py --dataset DIR --encoder ENC [--latent features|joints] [--stride 2] [--ridge 1e-2]

A frozen, pose-pretrained encoder (``simxr-bench train encoder``) holds pose in its
latent; a student also has the headset. This measures, on the validation part of the
training split that the encoder held out (its own seeded split; the test split is not
read), how well a linear map (ridge regression, fitted on the encoder's fitting
sequences) predicts the 24 joints in the headset frame (m) from:

* nothing (the fitting frames' mean pose);
* the headset alone: what a worn headset measures of itself over the last second
  (its height; gravity in its frame; its displacement over the last 1, 5, 10 and 30
  frames and its rotation over the last 5 and 30 (axis-angle), both in its heading
  frame);
* the image latent alone (the encoder's; its own linear head is such a probe);
* both.

It prints each probe's MPJPE and the wrists' error (mm), and the wrists' PA-MPJPE as the
report scores a student (root subtracted, a similarity Procrustes fit per frame over the 11
evaluated joints), which sets the probes beside the students' wrists. With ``--latent joints``
the latent is the encoder's own joint estimates (what ``--encoder-latent joints`` gives a
student), so "the latent alone" probe is a linear map of them. Where "both" is not closer
than "the headset alone" at the wrists, the images carry no pose that a linear
readout of the headset lacks, and a student cannot be expected to use them. The
probes are linear on both sides; a student's MLP may get more from either.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from simxr_bench.metrics import per_joint_pa_mpjpe
from simxr_bench.policies.encoder import PoseEncoderNet, load_encoder
from simxr_bench.policies.unrealego.data import load_frames
from simxr_bench.sensors import SensorStream
from simxr_bench.train.encoder import split_validation
from simxr_data.skeleton import EVAL_JOINTS, JOINT_INDEX

LAGS = (1, 5, 10, 30)  # frames back for the displacement
TURN_LAGS = (5, 30)  # frames back for the rotation


def headset_features(poses: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """[N, D] features of the headset poses [F, 4, 4] (world, m) at ``frames`` [N] of one
    sequence: height, gravity in the headset frame, displacements and turns over the lags
    in the current heading frame (lags before the first frame clamp to it)."""
    R, t = poses[:, :3, :3], poses[:, :3, 3]
    out = []
    for f in frames:
        Rf, tf = R[f], t[f]
        yaw = np.arctan2(Rf[1, 0], Rf[0, 0])
        c, s = np.cos(yaw), np.sin(yaw)
        heading = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> heading frame
        parts = [[tf[2]], Rf.T @ np.array([0.0, 0.0, -1.0])]
        parts += [heading @ (tf - t[max(f - k, 0)]) for k in LAGS]
        parts += [Rotation.from_matrix(R[max(f - k, 0)].T @ Rf).as_rotvec() for k in TURN_LAGS]
        out.append(np.concatenate(parts))
    return np.asarray(out)


def ridge(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mean, std, weights) of a ridge regression on standardised inputs, with an intercept."""
    mu, sd = x.mean(0), x.std(0) + 1e-6
    z = np.hstack([(x - mu) / sd, np.ones((len(x), 1))])
    reg = lam * len(x) * np.eye(z.shape[1])
    reg[-1, -1] = 0.0
    return mu, sd, np.linalg.solve(z.T @ z + reg, z.T @ y)


def predict(model, x: np.ndarray) -> np.ndarray:
    mu, sd, w = model
    return np.hstack([(x - mu) / sd, np.ones((len(x), 1))]) @ w


WRISTS = (JOINT_INDEX["L_Wrist"], JOINT_INDEX["R_Wrist"])


def errors_mm(pred: np.ndarray, joints: np.ndarray) -> tuple[float, ...]:
    """(MPJPE, left wrist, right wrist, left wrist PA, right wrist PA) in mm of predictions
    [N, 72] against joints [N, 24, 3]; PA as the report's (module doc)."""
    pred = pred.reshape(joints.shape)
    e = np.linalg.norm(pred - joints, axis=-1) * 1000
    pa = per_joint_pa_mpjpe(pred, joints, EVAL_JOINTS, drop_first=False)  # frames are independent here
    pa_wrists = [float(pa[:, EVAL_JOINTS.index(j)].mean()) for j in WRISTS]
    return (float(e.mean()), *(float(e[:, j].mean()) for j in WRISTS), *pa_wrists)


@torch.no_grad()
def latents(net: PoseEncoderNet, images: np.ndarray, kind: str, batch: int = 128) -> np.ndarray:
    """The encoder's latents of ``images``: its pooled features or its joint estimates (``kind``)."""
    run = net.encoder if kind == "features" else lambda x: net(x).flatten(1)
    return np.concatenate([run(torch.from_numpy(images[i : i + batch])).numpy() for i in range(0, len(images), batch)])


def side(stream: SensorStream, names: list[str], stride: int, net: PoseEncoderNet, kind: str) -> dict[str, np.ndarray]:
    frames = load_frames(stream, names, stride)
    head = np.concatenate(
        [
            headset_features(stream.dataset.sequence(n)["headset_pose"], frames.frame[frames.sequence == i])
            for i, n in enumerate(names)
        ]
    )
    return {"joints": frames.joints, "headset": head, "latent": latents(net, frames.images, kind)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True)
    ap.add_argument("--encoder", required=True, help="an encoder's run folder or checkpoint (train encoder --out)")
    ap.add_argument("--stride", type=int, default=2, help="every k-th frame")
    ap.add_argument("--ridge", type=float, default=1e-2, help="ridge strength (per sample, on standardised inputs)")
    ap.add_argument("--latent", choices=("features", "joints"), default="features", help="what the latent is")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    began = time.perf_counter()
    enc = load_encoder(args.encoder)
    net = PoseEncoderNet(enc.config)
    net.load_state_dict(enc.state)
    net.eval()
    stream = SensorStream(args.dataset)
    cfg = enc.train_config
    fit_names, val_names = split_validation(stream.require_split("train"), cfg["validation"], cfg["seed"])
    fit = side(stream, fit_names, args.stride, net, args.latent)
    val = side(stream, val_names, args.stride, net, args.latent)
    y = fit["joints"].reshape(len(fit["joints"]), -1)
    rows = [("mean pose", errors_mm(np.broadcast_to(y.mean(0), (len(val["joints"]), y.shape[1])), val["joints"]))]
    for name, keys in (("headset alone", ("headset",)), ("latent alone", ("latent",)), ("both", ("headset", "latent"))):
        model = ridge(np.hstack([fit[k] for k in keys]), y, args.ridge)
        rows.append((name, errors_mm(predict(model, np.hstack([val[k] for k in keys])), val["joints"])))
    print(
        f"{args.dataset}: {len(fit_names)} fitting / {len(val_names)} validation sequences, "
        f"{len(y)} / {len(val['joints'])} frames; headset {fit['headset'].shape[1]} features, "
        f"latent ({args.latent}) {fit['latent'].shape[1]}; ridge {args.ridge:g}"
    )
    print("| probe (linear) | MPJPE (mm) | L_Wrist (mm) | R_Wrist (mm) | L_Wrist PA (mm) | R_Wrist PA (mm) |")
    print("|---|---:|---:|---:|---:|---:|")
    for name, figures in rows:
        print(f"| {name} | " + " | ".join(f"{x:.1f}" for x in figures) + " |")
    print(f"[{time.perf_counter() - began:.0f} s]")


if __name__ == "__main__":
    main()
