"""The imitation table: an imitator over a set of motions, scored like the paper's tables.

``evaluate_imitator(clips, spec)`` rolls every clip (a 30 fps MotionClip) from
its first frame, in ``workers`` processes, and returns an
:class:`ImitationTable`: success rates under SimXR's and PHC's rules,
G-MPJPE, device-relative MPJPE, PA-MPJPE, acc and vel errors (against the
reference, and against the reference as the plan smooths it: the clips' own
30 fps jitter sets a floor under the first) over all sequences and over the
successful ones (SimXR rule), on the 11 evaluation
joints and on all 24, and the mean residual force as a fraction of body weight.
Failed sequences are scored two ways, both labelled: until they stop (the
first rows), and PHC's way (every frame, the humanoid reset to the reference
after each fall).

Where the sequences' feasibility on a flat floor is known
(:mod:`simxr_data.feasibility`; ``feasible``, a name -> bool map) and some are
infeasible, the rows ``feasible`` and ``feasible, successful`` follow
``successful``: the same scores over the sequences a humanoid on a flat floor
can follow at all, as PHC and SimXR report them after dropping the others.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np
from tqdm import tqdm

from simxr_data.motion import MotionClip
from simxr_data.pool import run_jobs

from ..metrics import aggregate, error_sums
from ..sim.assistance import summarize
from ..sim.env import HumanoidEnv
from ..sim.humanoid import humanoid_for
from ..sim.reference import ReferenceMotion
from ..teachers.base import Imitator
from ..teachers.tracking import GAIN_PRESETS, TrackingGains
from .rollout import EpisodeResult, rollout, rollout_reset_after_fall, with_phc_scoring


@dataclass(frozen=True)
class ImitatorSpec:
    """A picklable recipe for an imitator (workers build their own).

    ``kind``: a teacher of the registry (:mod:`simxr_bench.policies.registry`):
    "tracking" (the default teacher, ``residual_bound`` x body weight), or "ppo" or
    "residual" with ``checkpoint`` (written by ``simxr-bench train imitator --kind ppo``
    / ``--kind residual``; the residual imitator's controller runs at ``residual_bound``).
    :meth:`named` reads a teacher's name with its checkpoint, ``residual:PATH``.
    """

    kind: str = "tracking"
    residual_bound: float = 0.1
    checkpoint: str | None = None
    gains: TrackingGains = field(default_factory=TrackingGains)

    def build(self, humanoid=None) -> Imitator:
        from ..policies.registry import make_teacher

        return make_teacher(
            self.kind,
            humanoid or humanoid_for(),
            residual_bound=self.residual_bound,
            gains=self.gains,
            checkpoint=self.checkpoint,
        )

    @classmethod
    def named(cls, name: str, residual_bound: float = 0.1) -> ImitatorSpec:
        """The spec of a teacher's name, ``tracking``, ``ppo:PATH`` or ``residual:PATH``
        (:func:`~simxr_bench.policies.registry.parse_teacher_name`; a bad name is a ValueError)."""
        from ..policies.registry import parse_teacher_name

        kind, checkpoint = parse_teacher_name(name)
        return cls(kind, residual_bound, checkpoint)

    def describe(self) -> str:
        """One line for tables: the tracking teacher's bound and gains, or for a trained
        imitator the kind its checkpoint holds (the checkpoint's ``method``, read from the
        file), the file and the residual force it applies."""
        if self.kind == "tracking":
            preset = next((n for n, kw in GAIN_PRESETS.items() if TrackingGains(**kw) == self.gains), None)
            return (
                f"tracking (inverse dynamics), residual bound {self.residual_bound:g} x body weight, "
                f"gains {preset or self.gains}"
            )
        from ..checkpoint import load_checkpoint
        from ..policies.registry import split_teacher_name

        kind, named = split_teacher_name(self.kind)
        path = self.checkpoint or named
        method = load_checkpoint(path).method if path else kind
        if method == "residual":
            return f"residual over tracking, residual bound {self.residual_bound:g} x body weight ({path})"
        if method == "ppo":
            return f"ppo ({path}), no residual force"
        return f"{method} ({path})"


IMITATION_FORMAT = "simxr-imitation"


@dataclass(frozen=True)
class TableRow:
    """One line of the table (errors in mm, mm/frame, mm/frame^2; residual / weight)."""

    label: str
    sequences: int
    frames: int
    succ_simxr: float  # fraction
    succ_phc: float
    g_mpjpe: float
    mpjpe: float
    pa_mpjpe: float
    acc: float
    vel: float
    residual_force: float
    residual_torque: float
    # acc and vel against the reference as the plan smooths it (nan where not computed: PHC rows)
    acc_plan: float = float("nan")
    vel_plan: float = float("nan")


@dataclass
class ImitationTable:
    imitator: str
    source: str
    rows: list[TableRow]
    episodes: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    rig: str = ""
    #: the residual wrench used (:func:`simxr_bench.sim.assistance.summarize`)
    assistance: dict = field(default_factory=dict)
    #: where the motions come from: a dataset's identity and split (None: a motion library or files)
    dataset: dict | None = None

    @property
    def failures(self) -> list[str]:
        return [e["name"] for e in self.episodes if not e["simxr_success"]]

    def to_dict(self) -> dict:
        return {
            "format": IMITATION_FORMAT,
            "version": 1,
            "imitator": self.imitator,
            "source": self.source,
            "rig": self.rig,
            "seconds": self.seconds,
            "rows": [asdict(r) for r in self.rows],
            "episodes": self.episodes,
            "assistance": self.assistance,
            "dataset": self.dataset,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def to_markdown(self) -> str:
        head = (
            "| set | seq | frames | Succ SimXR | Succ PHC | G-MPJPE | MPJPE | PA-MPJPE | acc | vel "
            "| acc (plan) | vel (plan) | residual F / mg | residual T / mg m |"
        )
        lines = [f"{self.imitator} on {self.source}", "", head, "|" + "---|" * 14]
        for r in self.rows:
            plan = "| - | - " if np.isnan(r.acc_plan) else f"| {r.acc_plan:.2f} | {r.vel_plan:.2f} "
            lines.append(
                f"| {r.label} | {r.sequences} | {r.frames} | {100 * r.succ_simxr:.1f} % | {100 * r.succ_phc:.1f} % "
                f"| {r.g_mpjpe:.1f} | {r.mpjpe:.1f} | {r.pa_mpjpe:.1f} | {r.acc:.2f} | {r.vel:.2f} "
                f"{plan}| {r.residual_force:.3f} | {r.residual_torque:.3f} |"
            )
        lines += ["", "acc, vel: against the reference; (plan): against the reference as the plan smooths it"]
        if self.failures:
            lines += ["", "failed (SimXR rule): " + ", ".join(self.failures)]
        return "\n".join(lines)


def _row(label: str, results: list[EpisodeResult], all_joints: bool = False, phc: bool = False) -> TableRow:
    if not results:
        nan = float("nan")
        return TableRow(label, 0, 0, nan, nan, nan, nan, nan, nan, nan, nan, nan)
    plan = None
    if phc:
        summary = aggregate([r.errors_phc_all if all_joints else r.errors_phc for r in results])
    else:
        summary = aggregate([r.errors_all if all_joints else r.errors for r in results])
        smoothed = [r.errors_plan_all if all_joints else r.errors_plan for r in results]
        plan = aggregate(smoothed) if all(e is not None for e in smoothed) else None
    steps = np.array([max(r.simulated - 1, 1) for r in results], dtype=np.float64)

    def stat(key: str) -> float:
        return float(np.sum([r.stats.get(key, 0.0) * n for r, n in zip(results, steps)]) / steps.sum())

    return TableRow(
        label,
        len(results),
        summary.frames,
        float(np.mean([r.simxr_success for r in results])),
        float(np.mean([r.phc_success for r in results])),
        summary["g_mpjpe"],
        summary["mpjpe"],
        summary["pa_mpjpe"],
        summary["acc"],
        summary["vel"],
        stat("residual_force"),
        stat("residual_torque"),
        plan["acc"] if plan else float("nan"),
        plan["vel"] if plan else float("nan"),
    )


def build_table(
    results: list[EpisodeResult],
    imitator: str,
    source: str,
    seconds: float = 0.0,
    feasible: dict[str, bool] | None = None,
) -> ImitationTable:
    """Rows: all sequences, the successful ones (SimXR rule), the feasible ones and the
    feasible successful ones (where ``feasible`` is given and some sequence is not), and all
    sequences on 24 joints, failed sequences scored until they stop; then all sequences scored
    PHC's way (every frame, reset to the reference after each fall) on 11 and 24 joints,
    where computed."""
    ok = [r for r in results if r.simxr_success]
    rows = [_row("all", results), _row("successful", ok)]
    feasible = feasible or {}
    if any(feasible.get(r.name) is False for r in results):
        fine = [r for r in results if feasible.get(r.name)]
        rows += [_row("feasible", fine), _row("feasible, successful", [r for r in fine if r.simxr_success])]
    rows.append(_row("all, 24 joints", results, all_joints=True))
    if results and all(r.errors_phc is not None for r in results):
        rows += [
            _row("all, PHC scoring (reset after falls)", results, phc=True),
            _row("all, PHC scoring, 24 joints", results, all_joints=True, phc=True),
        ]
    episodes = [
        {
            "name": r.name,
            "frames": r.frames,
            "simulated": r.simulated,
            "simxr_success": r.simxr_success,
            "phc_success": r.phc_success,
            "g_mpjpe": float(np.mean(r.errors.g_mpjpe)) if r.errors.frames else None,
            "steps_per_second": r.steps_per_second,
            "feasible": feasible.get(r.name),
            "errors": error_sums(r.errors),
            **{k: float(v) for k, v in r.stats.items()},
        }
        for r in results
    ]
    return ImitationTable(imitator, source, rows, episodes, seconds)


def dataset_feasibility(stream, names: list[str]) -> dict[str, bool]:
    """Whether each of a dataset's sequences (a :class:`~simxr_bench.sensors.SensorStream`'s)
    can be followed on a flat floor (:func:`simxr_data.feasibility.check_feasibility` of its
    ground-truth joints, the motion the humanoid follows; soles estimated from the feet's joints)."""
    from ..sensors import sequence_feasibility

    return sequence_feasibility(stream, names)


# ------------------------------------------------------------------ workers
_WORKER: dict = {}


def _init_worker(spec: ImitatorSpec, rig: str | None) -> None:
    # A diverging episode is detected (HumanoidEnv.unstable) and scored as a failure;
    # MuJoCo's own "simulation is unstable" lines would only clutter the table.
    mujoco.set_mju_user_warning(lambda message: None)
    humanoid = humanoid_for()
    _WORKER["env"] = HumanoidEnv(humanoid, rig)
    _WORKER["imitator"] = spec.build(humanoid)
    _WORKER["spec"] = spec


def _run_one(item: tuple[str, MotionClip]) -> EpisodeResult:
    name, clip = item
    env: HumanoidEnv = _WORKER["env"]
    if isinstance(clip, ReferenceMotion):  # prepared already (a rendered dataset's ground truth)
        if env.humanoid.skeleton.offsets.tobytes() != clip.skeleton.offsets.tobytes():
            env = HumanoidEnv(humanoid_for(clip.skeleton), env.rig)
            _WORKER["imitator"] = _WORKER["spec"].build(env.humanoid)
        reference = clip
    else:
        reference = env.reference_for(clip, name)
    result = rollout(env, _WORKER["imitator"], reference)[1]
    if result.simxr_success:  # nothing fell: PHC's scoring is the same frames
        return with_phc_scoring(result, reference, None)
    positions, _ = rollout_reset_after_fall(env, _WORKER["imitator"], reference)
    return with_phc_scoring(result, reference, positions)


def evaluate_imitator(
    clips: Iterable[tuple[str, MotionClip]],
    spec: ImitatorSpec = ImitatorSpec(),
    workers: int = 1,
    rig: str | None = "quest2",
    source: str = "",
    progress: bool = True,
    feasible: dict[str, bool] | None = None,
    ray: str | None = None,
) -> ImitationTable:
    """Roll every (name, clip) and tabulate (module doc). Clips must be at 30 fps; a
    :class:`~simxr_bench.sim.reference.ReferenceMotion` is used as it is. ``feasible``
    (name -> bool, :mod:`simxr_data.feasibility`) adds the rows over the feasible sequences.
    ``ray`` ("local", "auto" or an address) runs the episodes on Ray actors
    (:func:`simxr_data.ray_pool.run_jobs_on_ray`) instead of local processes."""
    items = sorted(clips, key=lambda it: -it[1].num_frames)  # longest first: better load balance
    start = time.perf_counter()
    bar = tqdm(total=len(items), desc="imitating", unit="seq", disable=not progress)
    results: list[EpisodeResult] = []
    how = {"setup": _init_worker, "setup_args": (spec, rig), "describe": lambda item: f"imitating {item[0]}"}
    if ray is None:
        jobs = run_jobs(_run_one, items, workers, **how)
    else:
        from simxr_data.ray_pool import run_jobs_on_ray

        jobs = run_jobs_on_ray(_run_one, items, workers, ray, **how)
    for _, res in jobs:
        results.append(res)
        bar.update()
    bar.close()
    results.sort(key=lambda r: r.name)
    described = spec.describe()
    table = build_table(results, described, source, time.perf_counter() - start, feasible)
    table.rig = rig or ""
    bound = 0.0 if described.startswith("ppo") else spec.residual_bound
    table.assistance = summarize([r.residual_use for r in results], bound)
    return table
