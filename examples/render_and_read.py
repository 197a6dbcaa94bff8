"""Render a small dataset and read it back: random access and a PyTorch DataLoader.

    python examples/render_and_read.py [--out DIR] [--tiny]

Renders what a worn Quest 2's four SLAM cameras see of the built-in motions
(same as `simxr-data render --rig quest2 --out DIR --sequences 4`), then reads
one frame with `simxr_data.Dataset` and batches of whole sequences with a
torch DataLoader: images, 3-D joints, and per camera whether each joint is in
the image and whether it is visible (not hidden by the body).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from simxr_data import Dataset
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.skeleton import JOINT_NAMES


def main(out: Path, tiny: bool) -> None:
    # 1. Render. Every random draw (clothes, light, room, sensor noise) is seeded: the same
    #    arguments give the same bytes. Re-running resumes; the folder holds MCAP shards,
    #    index.parquet and dataset.json (docs/dataset_format.md).
    small = {"render_size": (160, 120), "output_size": (80, 60)} if tiny else {}  # default: 640x480 -> 160x120
    sequences, frames = (2, 4) if tiny else (4, 30)
    render_dataset(RenderConfig(out=out, rig="quest2", sequences=sequences, frames_per_sequence=frames, **small))

    # 2. Random access: one frame reads only the MCAP chunks that hold it.
    ds = Dataset(out)
    seq = ds.sequence_ids[0]
    frame = ds.frame(seq, 0)
    print(f"{len(ds)} sequences, cameras {ds.cameras}; train split: {ds.split('train')}")
    print(f"{seq} frame 0: images {frame.images.shape} uint8 (cameras, height, width)")
    head = frame.joints[JOINT_NAMES.index("Head")]
    print(f"  Head joint at {head.round(3)} m (world, Z up); headset at {frame.headset_pose[:3, 3].round(3)} m")
    for v, camera in enumerate(ds.cameras):
        seen = [JOINT_NAMES[j] for j in range(len(JOINT_NAMES)) if frame.visible[v, j]]
        print(f"  {camera}: {int(frame.in_frame[v].sum())} joints in the image, visible: {', '.join(seen) or '-'}")

    # 3. PyTorch: whole sequences, zero-padded to the longest of the batch (`length` holds T).
    loader = ds.dataloader(batch_size=2, shuffle=False, num_workers=0)
    for batch in loader:
        # images [B, T, V, 1, h, w] uint8; joints [B, T, 24, 3] float32 (m); visible [B, T, V, 24] bool
        images, joints, visible = batch["images"], batch["joints"], batch["visible"]
        share = visible.float().mean(dim=(0, 1, 3))  # per camera: the share of joint labels visible
        print(
            f"batch {batch['sequence']}: images {tuple(images.shape)}, joints {tuple(joints.shape)}, "
            f"visible per camera {[round(float(s), 2) for s in share]}"
        )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="dataset folder [a new temporary folder]")
    parser.add_argument("--tiny", action="store_true", help="2 sequences x 4 frames at 80x60 (a few seconds)")
    args = parser.parse_args()
    main(args.out or Path(tempfile.mkdtemp()) / "dataset", args.tiny)
