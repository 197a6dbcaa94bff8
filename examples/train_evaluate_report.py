"""Train, evaluate and report a tiny SimXR run and a baseline (KinPoly-v) through the Python API.

    python examples/train_evaluate_report.py --dataset DIR [--out RUNS] [--tiny]

DIR is a rendered dataset (examples/render_and_read.py, or `simxr-data render
--out DIR`). The same through the command line: examples/train_evaluate_report.sh.
A few epochs teach the students little: the numbers show the chain works, not what
SimXR reaches (docs/methods.md has measured runs, docs/benchmark.md the whole benchmark).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from simxr_bench.eval.trained import evaluate_checkpoint
from simxr_bench.policies.kinpoly_v.config import KinPolyVConfig
from simxr_bench.policies.simxr.config import SimXRConfig
from simxr_bench.report.media import MediaOptions
from simxr_bench.report.tables import load_results
from simxr_bench.report.write import write_report
from simxr_bench.sensors import SensorStream
from simxr_bench.train.distill import DistillConfig, DistillTrainer
from simxr_bench.train.kinpoly_v import KinPolyTrainConfig, KinPolyVTrainer
from simxr_data import Dataset


def main(dataset: Path, out: Path, tiny: bool) -> None:
    # The sensor stream: what a method may see (the headset's images and pose), and, for the
    # teacher and the scores only, the motion the images were rendered from.
    stream = SensorStream(dataset)
    views, h, w = stream.image_shape

    # The loop: DAgger with the student driving the simulated humanoid, the tracking teacher
    # labelling each state. workers=0 simulates in this process (2+: worker processes).
    epochs, envs, horizon, passes, minibatch, replay = (2, 2, 8, 2, 16, 256) if tiny else (6, 4, 30, 4, 64, 5000)
    loop = {"epochs": epochs, "num_envs": envs, "horizon": horizon, "mini_epochs": passes, "minibatch": minibatch}
    loop |= {"replay": replay, "eval_every": 0, "workers": 0}

    # SimXR: a small CPU CNN per view (backbone "resnet18" is the paper's), an MLP to PD targets
    # and a pelvis "residual" wrench bounded at 0.3 x body weight, as its teacher's.
    simxr = SimXRConfig(views=views, image_size=(h, w), backbone="small", residual=True, residual_bound=0.3)
    DistillTrainer(stream, simxr, DistillConfig(**loop), out / "simxr").train()

    # The baseline: KinPoly-v predicts the next kinematic pose; the teacher tracks it.
    kinpoly = KinPolyVConfig(views=views, image_size=(h, w), backbone="small")
    KinPolyVTrainer(stream, kinpoly, KinPolyTrainConfig(**loop), out / "kinpoly_v").train()

    # Evaluate each on the test split (every sequence where the dataset has no test split):
    # Succ, G-MPJPE, MPJPE, PA-MPJPE, acc, vel as in the paper's tables.
    split = "test" if Dataset(dataset).split("test") else "all"
    for method, run in (("simxr", out / "simxr"), ("kinpoly_v", out / "kinpoly_v")):
        table = evaluate_checkpoint(method, run, dataset, split=split, workers=0, progress=not tiny)
        table.save(run / "test.json")  # what `simxr-bench report` reads
        print(table.to_markdown())

    # The report: the paper's tables beside the measured ones, plots, a contact sheet, a video.
    written = write_report(
        load_results([out / "simxr", out / "kinpoly_v"]), out / "report", MediaOptions(video=not tiny)
    )
    print(f"report: {written.html}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, required=True, help="a rendered dataset folder")
    parser.add_argument("--out", type=Path, default=None, help="runs folder [a new temporary folder]")
    parser.add_argument("--tiny", action="store_true", help="2 epochs of 2 x 8 steps each, no video")
    args = parser.parse_args()
    main(args.dataset, args.out or Path(tempfile.mkdtemp()), args.tiny)
