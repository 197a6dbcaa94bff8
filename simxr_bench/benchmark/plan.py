"""The steps of ``simxr-bench run``: which commands, in which order, writing what.

Every step is one command of this toolkit's own CLI (``simxr-data render``,
``simxr-bench train ...``, ``eval ...``, ``report``), so a user can read the
plan as the commands it runs (``BENCH/commands.sh``) and re-run any one by
hand. A :class:`Step` holds the command's arguments that decide its result
(``args``; recorded, and checked when a run resumes) apart from those that
only decide its speed (``speed_args``: processes and threads, chosen by the
runner from ``--jobs``).

Layout of the benchmark folder ``BENCH/``::

    data/              the rendered dataset (train and test splits)
    encoder/, encoder_bn/   the frozen, pose-pretrained encoders (scales with one; BN: the BN ablation's)
    teacher_train.json teacher_test.json   the teacher's imitation tables (Table A.3)
    runs/<name>/       one training run each (seed 0; runs/<name>_seed<k>/ for seed k), with its test.json
    report/            simxr-bench report of all evaluations
    logs/<step>.log    each step's output
    benchmark.json     the scale and rig, and the finished steps
    commands.sh        every step's command
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .scales import Scale


@dataclass(frozen=True)
class Step:
    name: str
    program: str  # "simxr-data" | "simxr-bench"
    args: tuple[str, ...]
    after: tuple[str, ...] = ()  # steps that must finish first
    speed_args: tuple[str, ...] = field(default=(), compare=False)
    kind: str = "other"  # "render" | "train" | "eval" | "report": how the runner gives it cores

    def command(self, threads: int = 1, device: str = "cpu") -> list[str]:
        """The command line (program name first), with the speed options for ``threads``
        cores and the torch ``device`` of the networks."""
        speed = [a.replace("{threads}", str(threads)).replace("{device}", device) for a in self.speed_args]
        return [self.program, *self.args, *speed]


@dataclass(frozen=True)
class MethodRun:
    """One training run of the benchmark: ``runs/<name>``."""

    name: str
    method: str  # "simxr" | "kinpoly-v" | "unrealego"
    options: tuple[str, ...]  # what the run changes (its variant)
    seed: int = 0

    @property
    def folder(self) -> str:
        """``<name>`` for the benchmark's first seed, ``<name>_seed<k>`` for seed k."""
        return self.name if self.seed == 0 else f"{self.name}_seed{self.seed}"


def method_runs(scale: Scale, seeds: int | None = None, seed: int = 0) -> list[MethodRun]:
    """The paper's methods and SimXR's ablations (Tables 2, 5, A.4), each with ``seeds``
    training seeds (the scale's by default) from ``seed`` on. In the order the runner starts
    them: every seed of a run together, the runs that the report's orderings compare first
    (SimXR and its no-vision ablation, KinPoly-v, PPO, BatchNorm), so that a benchmark cut
    short has its claims' rows complete."""
    variants = [
        ("simxr", "simxr", ()),
        ("simxr_no_vision", "simxr", ("--no-vision",)),
        ("kinpoly_v", "kinpoly-v", ()),
        ("simxr_ppo", "simxr", ("--no-distill",)),
        ("simxr_bn", "simxr", ("--norm", "batch")),
        ("simxr_no_headset", "simxr", ("--no-headset",)),
    ]
    if scale.gru:
        variants.append(("simxr_gru", "simxr", ("--gru",)))
    variants.append(("unrealego", "unrealego", ()))
    count = scale.seeds if seeds is None else seeds
    return [MethodRun(n, m, o, seed + k) for n, m, o in variants for k in range(count)]


# DAgger options that a PPO run (--no-distill) has no use for
DAGGER_ONLY = ("--teacher-mix", "--teacher-mix-epochs", "--teacher-mix-samples", "--replay")


def _distill_options(scale: Scale, run: MethodRun) -> list[str]:
    out, args = [], list(scale.distill)
    i = 0
    while i < len(args):
        name = args[i]
        takes_value = i + 1 < len(args) and not args[i + 1].startswith("--")
        if not ("--no-distill" in run.options and name in DAGGER_ONLY):
            out += args[i : i + 1 + takes_value]
        i += 1 + takes_value
    return out


def plan(
    scale: Scale, rig: str, out: Path, seed: int = 0, motions: str | None = None, seeds: int | None = None
) -> list[Step]:
    """The steps of one benchmark (module doc), in an order that respects ``after``: one
    dataset (rendered with ``seed``), the encoders that most runs wait for, the teacher on the
    test split, every run with ``seeds`` training seeds (the scale's by default: ``seed``,
    ``seed + 1``, ...), then the teacher on the training split, which only the report reads."""
    data = str(out / "data")
    source = ["--motions", motions] if motions else []
    steps = [
        Step(
            "render",
            "simxr-data",
            (
                "render",
                "--rig",
                rig,
                "--out",
                data,
                *source,
                "--sequences",
                str(scale.sequences),
                "--frames-per-sequence",
                str(scale.frames),
                "--seed",
                str(seed),
                "--quiet",
            ),
            speed_args=("--workers", "{threads}"),
            kind="render",
        )
    ]
    encoders = {}
    if scale.encoder is not None:
        for norm, name in (("group", "encoder"), ("batch", "encoder_bn")):
            encoders[norm] = str(out / name)
            enc = ("train", "encoder", "--dataset", data, "--out", encoders[norm], "--backbone", scale.backbone)
            enc += ("--norm", norm, *scale.encoder, "--seed", str(seed), "--quiet")
            steps.append(Step(f"train_{name}", "simxr-bench", enc, ("render",), ("--threads", "{threads}"), "train"))
    steps.append(_teacher_step(data, rig, out, "test"))  # cheap, and its Succ heads the tables
    evals = []
    for run in method_runs(scale, seeds, seed):
        folder = str(out / "runs" / run.folder)
        inputs = ("--dataset", data, "--out", folder)
        scored = ("--checkpoint", folder, "--dataset", data, "--split", "test")
        done = ("--out", f"{folder}/test.json", "--quiet")
        if run.method == "unrealego":
            train = ("train", "unrealego", *inputs, "--backbone", scale.unrealego_backbone, *scale.unrealego)
            train += ("--seed", str(run.seed), "--quiet")
            speed = ("--threads", "{threads}", "--device", "{device}")
            ev = ("eval", "unrealego", *scored, *done)
            ev_speed = ("--threads", "{threads}", "--device", "{device}")
        else:
            norm = "batch" if "batch" in run.options else "group"
            vision = () if "--no-vision" in run.options or not encoders else ("--encoder", encoders[norm])
            vision += (
                ("--encoder-latent", scale.encoder_latent) if vision and scale.encoder_latent != "features" else ()
            )
            needs = ("render", f"train_{Path(encoders[norm]).name}") if vision else ("render",)
            train = ("train", run.method, *inputs, "--backbone", scale.backbone, *vision, *scale.student)
            train += (*_distill_options(scale, run), *run.options)
            train += ("--samples", str(scale.budget), "--seed", str(run.seed), "--quiet")
            speed = ("--workers", "1", "--threads", "{threads}", "--device", "{device}")
            ev = ("eval", run.method, *scored, "--envs", str(scale.eval_envs), *done)
            ev_speed = ("--workers", "{threads}", "--device", "{device}")
        needs = ("render",) if run.method == "unrealego" else needs
        steps.append(Step(f"train_{run.folder}", "simxr-bench", train, needs, speed, "train"))
        steps.append(Step(f"eval_{run.folder}", "simxr-bench", ev, (f"train_{run.folder}",), ev_speed, "eval"))
        evals.append(f"{folder}/test.json")
    steps.append(_teacher_step(data, rig, out, "train"))
    teacher = [str(out / f"teacher_{s}.json") for s in ("train", "test")]
    after = tuple(s.name for s in steps if s.kind == "eval")
    steps.append(
        Step("report", "simxr-bench", ("report", *evals, *teacher, "--out", str(out / "report")), after, kind="report")
    )
    return steps


def _teacher_step(data: str, rig: str, out: Path, split: str) -> Step:
    """The teacher's imitation table on one split (Table A.3): ``BENCH/teacher_<split>.json``."""
    args = ("eval", "imitator", "--dataset", data, "--split", split, "--residual", "0.3", "--rig", rig)
    args += ("--out", str(out / f"teacher_{split}.json"), "--quiet")
    return Step(f"teacher_{split}", "simxr-bench", args, ("render",), ("--workers", "{threads}"), "eval")
