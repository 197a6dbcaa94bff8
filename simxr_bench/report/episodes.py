"""The methods' saved trajectories for the report's per-sequence plots and video.

Each ``simxr-eval`` file may name a trajectories sidecar
(:mod:`simxr_bench.eval.sidecar`); this module reads them (a mismatched or
missing sidecar named by its file is a one-line
:class:`~simxr_data.errors.InputError`), picks the sequence the plots show
and gives one :class:`MethodTrack` per method that has it. Evaluation files
written before sidecars existed have none: they are left out of these plots,
with a note.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from simxr_data.errors import InputError

from ..eval.sidecar import read_episodes
from ..rollout.policy import PolicyEpisode
from .tables import Result

#: one colour per method (RGB 0-255; matplotlib's tab10 without its green), ground truth green
METHOD_COLOURS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
)
TRUTH_COLOUR: tuple[int, int, int] = (44, 220, 44)


@dataclass(frozen=True, eq=False)
class MethodTrack:
    """One method's episode of the chosen sequence (world frame, m)."""

    result: Result
    label: str  # legend text: method (variant), run
    colour: tuple[int, int, int]  # RGB 0-255
    episode: PolicyEpisode  # positions [n, 24, 3]; qpos [n, 76] for physics methods

    @property
    def physics(self) -> bool:
        return self.episode.qpos is not None


@dataclass(frozen=True, eq=False)
class Trajectories:
    """The sidecars of a report's evaluations."""

    by_result: list[tuple[Result, list[PolicyEpisode]]]  # evaluations with a sidecar, in input order
    notes: list[str]  # one line per evaluation without a sidecar


def load_trajectories(results: list[Result]) -> Trajectories:
    """Read the sidecar of every method evaluation that names one (module doc)."""
    found, notes = [], []
    for r in results:
        if r.kind != "method":
            continue
        record = r.data.get("episodes_file")
        if record is None:
            notes.append(
                f"{r.path}: no trajectories sidecar (written before they were saved): no error-over-time, "
                f"contact sheet or video of it; evaluate again with --out for them"
            )
            continue
        if not isinstance(record, dict):
            raise InputError(r.path, f"episodes_file must be an object, not {type(record).__name__}")
        found.append((r, read_episodes(r.path, record)))
    return Trajectories(found, notes)


def choose_sequence(trajectories: Trajectories, requested: str | None) -> str | None:
    """``requested``, checked to be in every sidecar; by default the first sequence (in
    evaluation order) present in every sidecar; None when there are no sidecars or no
    sequence is common to all. Raises :class:`InputError` for an unknown ``requested``."""
    sets = [(r, [e.name for e in eps]) for r, eps in trajectories.by_result]
    if requested is not None:
        if not sets:
            raise InputError(None, f"--sequence {requested}: no evaluation given has a trajectories sidecar")
        for r, names in sets:
            if requested not in names:
                shown = ", ".join(names[:5]) + (", ..." if len(names) > 5 else "")
                raise InputError(r.path, f"--sequence {requested}: not among its evaluated sequences ({shown})")
        return requested
    if not sets:
        return None
    common = set.intersection(*(set(names) for _, names in sets))
    return next((n for n in sets[0][1] if n in common), None)


def tracks(trajectories: Trajectories, sequence: str) -> list[MethodTrack]:
    """One track per evaluation with ``sequence`` in its sidecar, coloured in order."""
    out = []
    for r, eps in trajectories.by_result:
        episode = next((e for e in eps if e.name == sequence), None)
        if episode is None:
            continue
        label = f"{r.data['method']} ({r.variant}), {r.run}"
        out.append(MethodTrack(r, label, METHOD_COLOURS[len(out) % len(METHOD_COLOURS)], episode))
    return out


def frame_errors_mm(positions: np.ndarray, joints: np.ndarray, which: tuple[int, ...]) -> np.ndarray:
    """[n] mean distance (mm) over joints ``which`` between ``positions`` [n, 24, 3] and the
    ground truth ``joints`` [>= n, 24, 3] (world, m): the per-frame G-MPJPE."""
    n = positions.shape[0]
    d = np.linalg.norm(positions[:, list(which)] - joints[:n, list(which)], axis=-1)
    return 1000.0 * d.mean(axis=1)
