"""The evaluation table of a method on a rendered dataset (the paper's Tables 2, 4, A.1).

``evaluate_method(stream, policy, sequences)`` runs every sequence from its
first frame (:func:`~simxr_bench.rollout.policy.run_policy`, SimXR's success rule: the
simulated headset within 0.5 m of the recorded one throughout) and scores the
simulated joints against the shard's ground truth:

* **rows**: every metric of :data:`simxr_bench.metrics.METRICS` (Succ, G-MPJPE,
  device-relative MPJPE, PA-MPJPE, acc, vel), on SimXR's 11 joints and on all 24, over all
  sequences and over the successful ones. A failed sequence is scored two
  ways, both labelled: ``until fall`` (its frames up to the fall, as the
  imitation table does) and ``PHC`` (every frame, the humanoid reset to the
  reference after each fall, as PHC's evaluation does); where some sequences
  cannot be followed on a flat floor (:mod:`simxr_data.feasibility` of their
  ground truth), also over the ``feasible`` ones and the ``feasible,
  successful`` ones;
* **per joint**: PA-MPJPE of each of the 11 joints (Table 4);
* **in frame / visible** (Table A.1): per joint, the share of frames in which
  it is in frame (projects into at least one camera: the paper's
  approximation) and visible (in frame and not occluded, this project's true
  visibility), and PA-MPJPE over the frames where it is / is not;
* **speed**: control steps per second, network and simulation together.

The episodes' trajectories (simulated joints and qpos per frame) stay on the
table in memory (``trajectories``); :meth:`MethodTable.save` writes them into a
sidecar beside the JSON (:mod:`.sidecar`), which ``simxr-bench report`` reads
for its per-sequence plots and video.

Per-joint and in-frame figures use the ``until fall`` frames.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from simxr_data.atomic import atomic_write_bytes
from simxr_data.skeleton import EVAL_JOINTS, JOINT_NAMES

from ..metrics import (
    ALL_JOINTS,
    METRICS,
    SUCC,
    aggregate,
    error_sums,
    per_joint_pa_mpjpe,
    sequence_errors,
    table_metrics,
)
from ..policies.base import Policy
from ..rollout.policy import PolicyEpisode, run_policy
from ..sensors import SensorStream
from ..sim.assistance import summarize
from ..sim.batched import BatchedEnv
from .imitation import dataset_feasibility
from .sidecar import write_episodes

EVAL_FORMAT = "simxr-eval"
EVAL_VERSION = 1


@dataclass(frozen=True, init=False)
class MethodRow:
    """One line of the table: its set, scoring and joints, and per metric key
    (:data:`~simxr_bench.metrics.METRICS`, in its order) the figure (mm, mm/frame,
    mm/frame^2; succ a fraction; None where the method has none). ``MethodRow(label,
    scoring, joints, sequences, frames, succ=..., g_mpjpe=...)``; ``row.g_mpjpe`` reads
    ``row.values["g_mpjpe"]``."""

    label: str
    scoring: str  # "until fall" | "PHC"
    joints: int  # 11 | 24
    sequences: int
    frames: int
    values: dict[str, float | None]

    def __init__(
        self,
        label: str,
        scoring: str,
        joints: int,
        sequences: int,
        frames: int,
        values: dict[str, float | None] | None = None,
        **figures: float | None,
    ) -> None:
        for name, value in (
            ("label", label),
            ("scoring", scoring),
            ("joints", joints),
            ("sequences", sequences),
            ("frames", frames),
            ("values", {**(values or {}), **figures}),
        ):
            object.__setattr__(self, name, value)

    def __getattr__(self, name: str) -> float | None:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None

    def to_dict(self) -> dict:
        """The row as the evaluation file holds it (the metrics by key after ``frames``)."""
        head = {k: getattr(self, k) for k in ("label", "scoring", "joints", "sequences", "frames")}
        return {**head, **self.values}

    def without_physics(self) -> MethodRow:
        """The row with None for the metrics that need a simulated body (a pose estimator's)."""
        return MethodRow(
            self.label,
            self.scoring,
            self.joints,
            self.sequences,
            self.frames,
            {k: None if k in METRICS and METRICS[k].needs_physics else v for k, v in self.values.items()},
        )


@dataclass
class MethodTable:
    """A method's evaluation (module doc); ``to_dict`` is the saved file's content."""

    method: str
    source: dict  # checkpoint, dataset identity, split
    rows: list[MethodRow]
    per_joint: dict[str, float]
    in_frame: list[dict]
    speed: dict[str, float]
    #: per episode: name, frames, success, fall, resets, and its scores (:func:`episode_scores`)
    episodes: list[dict] = field(default_factory=list)
    model: dict = field(default_factory=dict)  # size, physics, config
    #: the residual wrench used (:func:`simxr_bench.sim.assistance.summarize`; bound set by the caller)
    assistance: dict = field(default_factory=dict)
    #: the episodes' trajectories (in memory only; :meth:`save` writes them to the sidecar)
    trajectories: list[PolicyEpisode] = field(default_factory=list, repr=False, compare=False)
    episodes_file: dict | None = None  # the sidecar's record, once saved (:mod:`.sidecar`)

    def to_dict(self) -> dict:
        out = {
            "format": EVAL_FORMAT,
            "version": EVAL_VERSION,
            "method": self.method,
            "source": self.source,
            "model": self.model,
            "rows": [r.to_dict() for r in self.rows],
            "per_joint_pa_mpjpe": self.per_joint,
            "in_frame": self.in_frame,
            "speed": self.speed,
            "episodes": self.episodes,
            "assistance": self.assistance,
        }
        if self.episodes_file is not None:
            out["episodes_file"] = self.episodes_file
        return out

    def save(self, path: str | Path) -> None:
        """Write ``path`` (JSON) and, when the table holds trajectories, the sidecar
        ``<stem>.episodes.npz`` beside it (first; the JSON records its name and SHA-256).
        Both writes are atomic."""
        path = Path(path)
        if self.trajectories:
            self.episodes_file = write_episodes(path, self.trajectories).to_dict()
        atomic_write_bytes(path, json.dumps(self.to_dict(), indent=1).encode())

    def to_markdown(self, row_columns: tuple[str, ...] = ("set", "scoring", "joints")) -> str:
        """The table for the console: the rows (their ``row_columns`` of set, scoring and
        joints, then the counts and every metric), per-joint PA-MPJPE, the in-frame analysis
        and the speed (control steps, or a pose estimator's frames, per second)."""
        src, metrics = self.source, table_metrics()
        cells = {"set": "label", "scoring": "scoring", "joints": "joints"}
        columns = [*row_columns, "seq", "frames", *(m.label for m in metrics)]
        lines = [
            f"{self.method} on {src.get('dataset', {}).get('root', '?')} ({src.get('split')})",
            "",
            "| " + " | ".join(columns) + " |",
            "|" + "---|" * len(columns),
        ]
        for r in self.rows:
            parts = [*(str(getattr(r, cells[c])) for c in row_columns), str(r.sequences), str(r.frames)]
            lines.append("| " + " | ".join(parts + [m.text(r.values.get(m.key)) for m in metrics]) + " |")
        lines += [
            "",
            "PA-MPJPE per joint (mm): " + ", ".join(f"{k} {_f(v)}" for k, v in self.per_joint.items()),
            "",
            "| joint | in frame | PA in / out | visible | PA visible / occluded |",
            "|---|---|---|---|---|",
        ]
        for r in self.in_frame:
            lines.append(
                f"| {r['joint']} | {100 * r['in_frame']:.1f} % | {_f(r['pa_in_frame'])} / "
                f"{_f(r['pa_out_of_frame'])} | {100 * r['visible']:.1f} % | {_f(r['pa_visible'])} / "
                f"{_f(r['pa_occluded'])} |"
            )
        sp = self.speed
        if "steps_per_second" in sp:
            speed = (
                f"speed: {sp['steps_per_second']:.1f} control steps/s over {sp['envs']} environments "
                f"(network {100 * sp['policy_share']:.0f} % of the time)"
            )
        else:
            speed = f"speed: {sp['frames_per_second']:.1f} frames/s (network only, batches of {sp['batch']})"
        return "\n".join([*lines, "", speed])


def _f(v: float | None) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{v:.1f}"


def _row(
    label: str, scoring: str, joints: tuple[int, ...], eps: list[PolicyEpisode], gt: dict[str, np.ndarray]
) -> MethodRow:
    if not eps:
        return MethodRow(label, scoring, len(joints), 0, 0, {m.key: float("nan") for m in table_metrics()})
    errors = []
    for e in eps:
        pos = e.until_fall() if scoring == "until fall" else e.positions
        errors.append(sequence_errors(pos, gt[e.name][: pos.shape[0]], joints))
    s = aggregate(errors)
    succ = float(np.mean([e.success for e in eps]))
    values = {m.key: succ if m.key == SUCC else s[m.key] for m in table_metrics()}
    return MethodRow(label, scoring, len(joints), len(eps), s.frames, values)


def score_episodes(episodes: list[PolicyEpisode], stream: SensorStream) -> tuple[list[MethodRow], dict, list[dict]]:
    """Rows, per-joint PA-MPJPE and the in-frame analysis of ``episodes`` (module doc)."""
    gt = {e.name: stream.sensors(e.name).joints for e in episodes}
    ok = [e for e in episodes if e.success]
    rows = [
        _row("all", "until fall", EVAL_JOINTS, episodes, gt),
        _row("all", "PHC", EVAL_JOINTS, episodes, gt),
        _row("successful", "until fall", EVAL_JOINTS, ok, gt),
        _row("all", "until fall", ALL_JOINTS, episodes, gt),
        _row("all", "PHC", ALL_JOINTS, episodes, gt),
    ]
    feasible = dataset_feasibility(stream, list(gt))  # rows over the sequences a flat floor allows, if not all
    if not all(feasible.values()):
        fine = [e for e in episodes if feasible[e.name]]
        rows[3:3] = [
            _row("feasible", "until fall", EVAL_JOINTS, fine, gt),
            _row("feasible, successful", "until fall", EVAL_JOINTS, [e for e in fine if e.success], gt),
        ]
    pa, in_frame, visible = [], [], []
    for e in episodes:
        pos = e.until_fall()
        if pos.shape[0] < 2:
            continue
        pa.append(per_joint_pa_mpjpe(pos, gt[e.name][: pos.shape[0]]))
        sens = stream.sensors(e.name)
        in_frame.append(sens.in_frame[1 : pos.shape[0]].any(axis=1)[:, list(EVAL_JOINTS)])
        visible.append(sens.visible[1 : pos.shape[0]].any(axis=1)[:, list(EVAL_JOINTS)])
    names = [JOINT_NAMES[j] for j in EVAL_JOINTS]
    if not pa:
        return rows, {n: float("nan") for n in names}, []
    pa_all, inf, vis = np.concatenate(pa), np.concatenate(in_frame), np.concatenate(visible)

    def mean(values: np.ndarray) -> float | None:
        return float(values.mean()) if values.size else None

    per_joint = {n: float(pa_all[:, k].mean()) for k, n in enumerate(names)}
    analysis = [
        {
            "joint": n,
            "in_frame": float(inf[:, k].mean()),
            "visible": float(vis[:, k].mean()),
            "pa_in_frame": mean(pa_all[inf[:, k], k]),
            "pa_out_of_frame": mean(pa_all[~inf[:, k], k]),
            "pa_visible": mean(pa_all[vis[:, k], k]),
            "pa_occluded": mean(pa_all[~vis[:, k], k]),
        }
        for k, n in enumerate(names)
    ]
    return rows, per_joint, analysis


def episode_scores(episodes: list[PolicyEpisode], stream: SensorStream) -> dict[str, dict]:
    """Per episode name, the pieces of its ``all, until fall, 11 joints`` scores that a
    bootstrap over sequences re-pools (:mod:`simxr_bench.report.intervals`): per metric
    ``[sum, count]`` of its per-frame values (``errors``), the same per joint for PA-MPJPE
    (``per_joint_pa``), and its success."""
    names = [JOINT_NAMES[j] for j in EVAL_JOINTS]
    out = {}
    for e in episodes:
        pos = e.until_fall()
        gt = stream.sensors(e.name).joints[: pos.shape[0]]
        entry = {"errors": error_sums(sequence_errors(pos, gt))}
        if pos.shape[0] >= 2:
            pa = per_joint_pa_mpjpe(pos, gt)
            entry["per_joint_pa"] = {n: [float(pa[:, k].sum()), int(pa.shape[0])] for k, n in enumerate(names)}
        out[e.name] = entry
    return out


def evaluate_method(
    stream: SensorStream,
    policy: Policy,
    sequences: list[str],
    envs: int = 8,
    workers: int = 2,
    progress: bool = True,
    ray: str | None = None,
) -> MethodTable:
    """Run and score ``sequences`` (module doc); ``source`` and ``model`` are left for the caller.
    ``ray``: the simulation workers on Ray actors (:class:`~simxr_bench.sim.batched.BatchedEnv`)."""
    bar = tqdm(total=len(sequences), desc="evaluating", unit="seq", disable=not progress)
    with BatchedEnv(min(envs, len(sequences)), workers, rig=None, ray=ray) as env:
        episodes, timing = run_policy(env, stream, policy, sequences, continue_after_fall=True, progress=bar.update)
    bar.close()
    rows, per_joint, analysis = score_episodes(episodes, stream)
    scores = episode_scores(episodes, stream)
    eps = [
        {
            "name": e.name,
            "frames": e.frames,
            "success": e.success,
            "fall_frame": e.fall_frame,
            "resets": e.resets,
            **scores[e.name],
        }
        for e in episodes
    ]
    speed = {
        "steps_per_second": timing.steps_per_second,
        "envs": timing.envs,
        "steps": timing.steps,
        "seconds": timing.seconds,
        "policy_share": timing.policy_seconds / max(timing.seconds, 1e-9),
    }
    assistance = summarize([e.residual_use for e in episodes], bound=float("nan"))
    return MethodTable(
        policy.name, {}, rows, per_joint, analysis, speed, eps, assistance=assistance, trajectories=episodes
    )
