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
from dataclasses import dataclass, field

import mujoco
import numpy as np
from tqdm import tqdm

from simxr_data.motion import MotionClip
from simxr_data.pool import run_jobs
from simxr_data.ray_pool import run_jobs_on_ray

from ..metrics import METRICS, SUCC, MetricSummary, aggregate, error_sums, table_metrics
from ..rollout.imitator import EpisodeResult, rollout, rollout_reset_after_fall, with_phc_scoring
from ..sensors import sequence_feasibility
from ..sim.assistance import summarize
from ..sim.env import HumanoidEnv
from ..sim.humanoid import humanoid_for
from ..sim.reference import ReferenceMotion
from ..teachers.registry import ImitatorSpec

IMITATION_FORMAT = "simxr-imitation"


@dataclass(frozen=True)
class TableRow:
    """One line of the table: success under both rules (fractions), then per metric key
    (:data:`~simxr_bench.metrics.METRICS`, Succ aside) the figure (mm, mm/frame,
    mm/frame^2), the residual wrench / weight, and the ``plan`` metrics against the
    reference as the plan smooths it (nan where not computed: PHC rows).
    ``row.g_mpjpe`` reads ``row.values["g_mpjpe"]``, ``row.acc_plan`` ``row.plan["acc"]``."""

    label: str
    sequences: int
    frames: int
    succ_simxr: float
    succ_phc: float
    values: dict[str, float]
    residual_force: float
    residual_torque: float
    plan: dict[str, float]

    def __getattr__(self, name: str) -> float:
        d = self.__dict__
        if name in d.get("values", {}):
            return d["values"][name]
        if name.endswith("_plan") and name[: -len("_plan")] in d.get("plan", {}):
            return d["plan"][name[: -len("_plan")]]
        raise AttributeError(name)

    def to_dict(self) -> dict:
        """The row as the imitation file holds it."""
        head = {k: getattr(self, k) for k in ("label", "sequences", "frames", "succ_simxr", "succ_phc")}
        residual = {"residual_force": self.residual_force, "residual_torque": self.residual_torque}
        return {**head, **self.values, **residual, **{f"{k}_plan": v for k, v in self.plan.items()}}


def figure(row: dict, key: str) -> float | None:
    """Metric ``key`` of a saved row (:meth:`TableRow.to_dict`); Succ is SimXR's rule."""
    return row.get("succ_simxr" if key == SUCC else key)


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
            "rows": [r.to_dict() for r in self.rows],
            "episodes": self.episodes,
            "assistance": self.assistance,
            "dataset": self.dataset,
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1)

    def to_markdown(self) -> str:
        metrics = [m for m in table_metrics() if m.key != SUCC]
        plan = [m for m in metrics if m.plan]
        head = ["set", "seq", "frames", "Succ SimXR", "Succ PHC", *(m.label for m in metrics)]
        head += [f"{m.label} (plan)" for m in plan] + ["residual F / mg", "residual T / mg m"]
        lines = [f"{self.imitator} on {self.source}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        succ = METRICS[SUCC]
        for r in self.rows:
            cells = [r.label, str(r.sequences), str(r.frames), succ.text(r.succ_simxr), succ.text(r.succ_phc)]
            cells += [m.text(r.values[m.key]) for m in metrics]
            cells += ["-" if np.isnan(r.plan[m.key]) else m.text(r.plan[m.key]) for m in plan]
            cells += [f"{r.residual_force:.3f}", f"{r.residual_torque:.3f}"]
            lines.append("| " + " | ".join(cells) + " |")
        smoothness = ", ".join(m.label for m in plan)
        lines += ["", f"{smoothness}: against the reference; (plan): against the reference as the plan smooths it"]
        if self.failures:
            lines += ["", "failed (SimXR rule): " + ", ".join(self.failures)]
        return "\n".join(lines)


def _row(label: str, results: list[EpisodeResult], all_joints: bool = False, phc: bool = False) -> TableRow:
    metrics = [m for m in table_metrics() if m.key != SUCC]
    nan = float("nan")
    if not results:
        return TableRow(
            label, 0, 0, nan, nan, {m.key: nan for m in metrics}, nan, nan, {m.key: nan for m in metrics if m.plan}
        )
    plan: MetricSummary | None = None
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
        {m.key: summary[m.key] for m in metrics},
        stat("residual_force"),
        stat("residual_torque"),
        {m.key: plan[m.key] if plan else nan for m in metrics if m.plan},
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
    spec: ImitatorSpec = ImitatorSpec(),  # noqa: B008 (frozen, so a shared default is safe)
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
