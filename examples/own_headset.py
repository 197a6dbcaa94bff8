"""Bring your own headset: a rig file (or an Aria calibration), a render with it, a preview.

    python examples/own_headset.py [--aria-calibration calibration.json] [--out DIR] [--tiny]

The rig here is a made-up two-camera headset: Quest 2's two lower cameras,
worn 1 cm higher. The same steps on the command line:

    simxr-data rig check my_headset.yaml
    simxr-data rig show my_headset.yaml --png my_headset.png
    simxr-data rig import-aria calibration.json --out my_aria.yaml      # Aria glasses
    simxr-data render --rig my_headset.yaml --out my_ds --sequences 2
    simxr-data preview my_ds

The file schema and the frames: camera_rigs/README.md.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import replace
from pathlib import Path

from simxr_data.render import RenderConfig, render_dataset
from simxr_data.render.preview import contact_sheet
from simxr_data.rig import load_rig, rig_from_aria_calibration, save_rig
from simxr_data.rig.diagram import draw_rig, rig_summary


def make_rig_file(path: Path) -> Path:
    """Write a two-camera rig YAML. By hand you would copy camera_rigs/quest2.yaml and edit it;
    here the edit is done on the loaded rig and written back with save_rig."""
    quest2 = load_rig("quest2")  # a name: camera_rigs/quest2.yaml
    mount = quest2.T_head_headset.copy()
    mount[2, 3] += 0.01  # T_head_headset: the headset's pose in the Head joint's frame (z up), metres
    rig = replace(
        quest2,
        name="my-headset",
        description="Two downward tracking cameras (Quest 2's lower pair), worn 1 cm higher.",
        source="examples/own_headset.py",
        cameras=(quest2.camera("cam1"), quest2.camera("cam2")),
        T_head_headset=mount,
    )
    return save_rig(rig, path)


def main(out: Path, aria_calibration: Path | None, tiny: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rig_file = make_rig_file(out / "my_headset.yaml")
    print(rig_file.read_text().splitlines()[0], f"-> {rig_file}")

    if aria_calibration is not None:
        # An Aria factory calibration JSON (or MPS online_calibration.jsonl): the exact cameras of
        # your glasses, in Aria's CPF headset frame (`simxr-data rig import-aria`).
        aria = rig_from_aria_calibration(aria_calibration, name="my-aria")
        print(f"imported {aria.name}: {', '.join(aria.labels)} -> {save_rig(aria, out / 'my_aria.yaml')}")

    # Validate (what `rig check` does: one line naming the file and key if anything is wrong),
    # then print the fields of view and draw the frusta on the head (`rig show`).
    rig = load_rig(rig_file)
    print(rig_summary(rig).splitlines()[0])
    print(f"diagram: {draw_rig(rig, out / 'my_headset.png')}")

    # Render with the rig file (any path works for --rig) and write a contact sheet.
    small = {"render_size": (160, 120), "output_size": (80, 60)} if tiny else {}
    dataset = out / "my_ds"
    sequences, frames = (1, 3) if tiny else (2, 30)
    render_dataset(
        RenderConfig(out=dataset, rig=str(rig_file), sequences=sequences, frames_per_sequence=frames, **small)
    )
    print(f"preview: {contact_sheet(dataset, dataset / 'preview.png', rows=3)}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="output folder [a new temporary folder]")
    parser.add_argument("--aria-calibration", type=Path, default=None, help="an Aria calibration JSON to import")
    parser.add_argument("--tiny", action="store_true", help="1 sequence x 3 frames at 80x60")
    args = parser.parse_args()
    main(args.out or Path(tempfile.mkdtemp()), args.aria_calibration, args.tiny)
