"""Open a rendered shard in Foxglove: which topics show what, and a layout that opens with it.

    python examples/foxglove.py DATASET [--layout OUT.json]

Lists the topics of the dataset's first shard (schema, messages, what Foxglove
shows of them) and writes a Foxglove layout for the dataset's cameras: every
camera's image with its joints drawn on it, and a 3-D panel with the body's
joints, the headset and the camera frusta. examples/foxglove_layout.json is the
layout this writes for a quest2 dataset.

In Foxglove (the desktop app or app.foxglove.dev): Open local file ->
DATASET/shard-00000.mcap; then Layouts -> Import from file -> the layout.
Use the playback bar to step through the frames (each sequence starts at
k x 1000 s; docs/dataset_format.md).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mcap.reader import make_reader

from simxr_data import Dataset

#: what each kind of topic shows in Foxglove (``<camera>`` stands for a camera label)
SHOWS = {
    "/<camera>/image": "Image panel: the camera's monochrome image (PNG)",
    "/<camera>/calibration": "Image panel: the lens (for drawing); 3D panel: the camera's frustum",
    "/<camera>/joints": "Image panel overlay: in-frame joints, green visible, orange hidden by the body",
    "/<camera>/mask": "Image panel: the body mask (render --masks)",
    "/<camera>/depth": "Image panel: range along each ray in mm (render --depth)",
    "/tf": "3D panel: the frames world -> headset -> each camera",
    "/headset/pose": "3D panel: the headset's pose in the world",
    "/body/joints": "3D panel: the 24 joints' poses (the body) in the world",
    "/body/state": "Raw Messages / Plot: root translation, joint rotations and positions",
    "/visibility": "Raw Messages / Plot: per camera, each joint's pixel, in-frame and visible flags",
    "/randomization": "Raw Messages: every value drawn for the frame (clothes, light, room, sensor)",
    "/sequence": "Raw Messages: the sequence (motion, body, cameras' exact models), once at its start",
}


def foxglove_layout(cameras: tuple[str, ...]) -> dict:
    """A Foxglove layout: one Image panel per camera (image, calibration, joints) in a column
    beside a 3D panel following the headset (body joints, headset pose, camera frusta)."""
    config: dict[str, dict] = {}
    for camera in cameras:
        config[f"Image!{camera}"] = {
            "foxglovePanelTitle": camera,
            "imageMode": {
                "imageTopic": f"/{camera}/image",
                "calibrationTopic": f"/{camera}/calibration",
                "annotations": {f"/{camera}/joints": {"visible": True}},
            },
        }
    config["3D!scene"] = {
        "foxglovePanelTitle": "body, headset and camera frusta",
        "followTf": "headset",
        "followMode": "follow-position",
        "topics": {
            "/body/joints": {"visible": True},
            "/headset/pose": {"visible": True},
            **{f"/{camera}/calibration": {"visible": True, "distance": 0.2} for camera in cameras},
        },
        "layers": {"grid": {"layerId": "foxglove.Grid", "instanceId": "grid", "visible": True, "size": 10}},
    }
    images: str | dict = f"Image!{cameras[-1]}"
    for camera in reversed(cameras[:-1]):  # a column of the camera images, top to bottom
        images = {"direction": "column", "first": f"Image!{camera}", "second": images}
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {"direction": "row", "first": images, "second": "3D!scene", "splitPercentage": 40},
    }


def main(dataset: Path, layout_out: Path | None) -> None:
    ds = Dataset(dataset)
    shard = min(dataset.glob("*.mcap"))
    with open(shard, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = summary.statistics.channel_message_counts
    print(f"{shard}: {len(summary.channels)} topics")
    for channel_id, channel in sorted(summary.channels.items(), key=lambda item: item[1].topic):
        kind = channel.topic
        for camera in ds.cameras:
            kind = kind.replace(f"/{camera}/", "/<camera>/")
        schema = summary.schemas[channel.schema_id].name
        print(f"  {channel.topic:24s} {schema:28s} {counts.get(channel_id, 0):4d} messages  {SHOWS.get(kind, '')}")
    layout_out = layout_out or dataset / "foxglove_layout.json"
    layout_out.write_text(json.dumps(foxglove_layout(ds.cameras), indent=2) + "\n")
    print(f"layout: {layout_out} (Foxglove: Layouts -> Import from file)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a rendered dataset folder")
    parser.add_argument("--layout", type=Path, default=None, help="layout to write [DATASET/foxglove_layout.json]")
    args = parser.parse_args()
    main(args.dataset, args.layout)
