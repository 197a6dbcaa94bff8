"""Can a humanoid follow this motion on a flat floor? Kinematic feasibility flags.

Motion capture often contains contact with things the simulator does not have:
a performer sits on a bench, climbs a frame, walks over blocks, leans on a
wall. A simulated humanoid on a flat, empty floor cannot follow such phases,
however good its controller; PHC and SimXR drop these clips. This module flags
them from the joint positions alone, with three rules (thresholds are the named
constants below; docs/motion_library.md explains them):

``supported``
    No body point within :data:`NEAR_FLOOR` of the floor for longer than
    :data:`MAX_FLIGHT` while the body is *not* in free fall. A real jump's
    flight is shorter than about 0.5 s (0.3 m of rise) and its centre of mass
    follows a ballistic arc; a parabola fitted to the centre of mass's height
    over the phase then has a curvature near -g. When it does not
    (:data:`BALLISTIC_TOLERANCE`), something held the body up: the performer
    sat, stood or hung on an object.
``stance_height``
    The lower foot is still (:data:`STANCE_SPEED`) for at least
    :data:`MIN_STANCE` while it rests more than :data:`STANCE_ABOVE` above the
    floor (standing on a step, a block, a bar) or more than
    :data:`STANCE_BELOW` below it (a floor the levelling did not find).
``object_contact``
    Quasi-static (the centre of mass moves slower than :data:`STATIC_SPEED`)
    for at least :data:`MIN_UNBALANCED` while the centre of mass's ground
    projection lies more than :data:`UNBALANCED_MARGIN` outside the support
    polygon of the points touching the floor: nothing on the floor can hold
    such a pose, so an unsimulated object (a wall, a rail, a chair) does.
    This is an approximation: contact with an object that leaves the pose
    balanced over the feet (a hand on a table) is not seen, and neither is
    an object that is only carried.

Input: joint positions ``[T, 24, 3]`` (SMPL-24 order, world frame, z up,
metres) at ``fps`` frames per second (30 in a library), and optionally the
four sole points ``[T, 4, 3]`` (:meth:`~simxr_data.skeleton.Skeleton.sole_positions`);
without them the soles are estimated from the ankle and toe joints. Frames in
flags are 0-based indices into the given sequence, first and last inclusive.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .errors import InputError
from .motion import MotionClip
from .skeleton import ANKLE_HEIGHT, JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PARENTS, PHC_MEAN_OFFSETS

GRAVITY = 9.81  # m/s^2

# --- supported phases
NEAR_FLOOR = 0.15  # m: a body point this low may be touching the floor
MAX_FLIGHT = 0.5  # s: longer than a real jump's flight (0.31 m of rise at g)
BALLISTIC_TOLERANCE = 0.5  # fraction of g: a fitted COM curvature within it of -g is free fall
STANDING_COM_HEIGHT = 0.75  # m: COM this far above the lowest point: standing, not sitting (a hint only)
MERGE_GAP = 0.5  # s: flags of one rule closer than this are reported as one
# --- stance feet
STANCE_SPEED = 0.3  # m/s: a sole point slower than this is still
MIN_STANCE = 0.2  # s: shortest still phase that counts as a stance
STANCE_ABOVE = 0.15  # m: a supporting foot this high stands on something (a stair's rise)
STANCE_BELOW = 0.05  # m: a supporting foot this far below the floor
# --- unbalanced quasi-static poses (object contact)
CONTACT_HEIGHT = 0.08  # m: a sole point this close to the lowest one touches the floor too (support polygon)
STATIC_SPEED = 0.2  # m/s: horizontal COM speed of a quasi-static pose
MIN_UNBALANCED = 1.0  # s: shortest unbalanced still phase flagged
UNBALANCED_MARGIN = 0.15  # m: COM projection this far outside the support polygon

#: What each rule's code means (one line each; a flag's ``reason`` adds what was measured).
REASONS = {
    "supported": "held up off the floor (sitting, standing or hanging on an object)",
    "stance_height": "a supporting foot rests off the floor level (steps, blocks, uneven ground)",
    "object_contact": "an unbalanced still pose (leaning on or held by an object)",
}

# Segment mass fractions (de Leva 1996, adjusted), each at the midpoint of its
# parent joint and child joint; the trunk's share is spread along the spine.
_SEGMENTS = {
    "L_Knee": 0.1416,
    "R_Knee": 0.1416,
    "L_Ankle": 0.0433,
    "R_Ankle": 0.0433,
    "L_Toe": 0.0137,
    "R_Toe": 0.0137,
    "L_Elbow": 0.0271,
    "R_Elbow": 0.0271,
    "L_Wrist": 0.0162,
    "R_Wrist": 0.0162,
    "L_Hand": 0.0061,
    "R_Hand": 0.0061,
    "Head": 0.0694,
    "Torso": 0.1,
    "Spine": 0.1,
    "Chest": 0.1,
    "Neck": 0.1346,
}
# Joints that may rest on the floor (the feet are represented by their sole points).
_BODY_JOINTS = [j for j, n in enumerate(JOINT_NAMES) if not n.endswith(("_Ankle", "_Toe"))]
# Standing height of the toe joint above the soles (m), for soles estimated from joints.
_TOE_HEIGHT = ANKLE_HEIGHT + float(PHC_MEAN_OFFSETS[JOINT_INDEX["L_Toe"], 2])


@dataclass(frozen=True)
class FeasibilityFlag:
    """One phase a humanoid on a flat floor cannot follow.

    ``code``: ``supported``, ``stance_height`` or ``object_contact`` (module
    doc); ``reason``: one line for people, with the measured quantity;
    ``first``/``last``: frame indices, inclusive; ``seconds``: its duration.
    """

    code: str
    reason: str
    first: int
    last: int
    seconds: float

    def describe(self) -> str:
        return f"{self.code} frames {self.first}-{self.last} ({self.seconds:.1f} s): {self.reason}"


def flags_to_json(flags: list[FeasibilityFlag]) -> str:
    """The index's ``feasibility`` column: a JSON list of the flags' fields."""
    return json.dumps([asdict(f) for f in flags], separators=(",", ":"))


def flags_from_json(text: str) -> list[FeasibilityFlag]:
    """Inverse of :func:`flags_to_json`; raises :class:`InputError` on malformed text."""
    try:
        return [FeasibilityFlag(**item) for item in json.loads(text)]
    except (TypeError, ValueError) as exc:
        raise InputError(None, f"malformed feasibility flags {text[:60]!r}: {exc}") from None


def centre_of_mass(joints: np.ndarray) -> np.ndarray:
    """Approximate centre of mass [T, 3] (m) from joint positions [T, 24, 3]."""
    com = np.zeros(joints.shape[:-2] + (3,))
    for name, share in _SEGMENTS.items():
        j = JOINT_INDEX[name]
        com += share * 0.5 * (joints[..., j, :] + joints[..., PARENTS[j], :])
    return com / sum(_SEGMENTS.values())


def estimated_soles(joints: np.ndarray) -> np.ndarray:
    """Sole points [T, 4, 3] from joints only: the ankles and toes lowered by their standing heights."""
    out = []
    for side in ("L", "R"):
        out.append(joints[:, JOINT_INDEX[f"{side}_Ankle"]] - [0.0, 0.0, ANKLE_HEIGHT])
        out.append(joints[:, JOINT_INDEX[f"{side}_Toe"]] - [0.0, 0.0, _TOE_HEIGHT])
    return np.stack(out, axis=1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (first, last) index pairs of the True runs of a 1-D mask."""
    padded = np.concatenate([[False], mask.astype(bool), [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def check_feasibility(joints: np.ndarray, fps: float = 30.0, soles: np.ndarray | None = None) -> list[FeasibilityFlag]:
    """Flags of the phases a humanoid on a flat floor cannot follow (module doc), in frame order.

    ``joints`` [T, 24, 3] (m, z up, floor z = 0); ``soles`` [T, 4, 3] (m; L heel,
    L toe tip, R heel, R toe tip) or None to estimate them. An empty list means
    feasible.
    """
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or not np.all(np.isfinite(joints)):
        raise InputError(None, f"joint positions must be finite, shape (T, 24, 3); got {joints.shape}")
    soles = estimated_soles(joints) if soles is None else np.asarray(soles, dtype=np.float64)
    if len(joints) < 3:
        return []
    flags = _supported(joints, soles, fps) + _stance(soles, fps) + _unbalanced(joints, soles, fps)
    return sorted(flags, key=lambda f: (f.first, f.code))


def clip_feasibility(clip: MotionClip) -> list[FeasibilityFlag]:
    """:func:`check_feasibility` of a clip, with its exact sole points."""
    pos, rot = clip.global_transforms()
    return check_feasibility(pos, clip.fps, clip.skeleton.sole_positions(pos, rot))


def _flag(code: str, detail: str, first: int, last: int, fps: float) -> FeasibilityFlag:
    return FeasibilityFlag(code, detail, first, last, round((last - first + 1) / fps, 2))


def _supported(joints: np.ndarray, soles: np.ndarray, fps: float) -> list[FeasibilityFlag]:
    lowest = np.minimum(joints[..., 2].min(axis=1), soles[..., 2].min(axis=1))
    com_z = centre_of_mass(joints)[:, 2]
    out = []
    for first, last in _runs(lowest > NEAR_FLOOR):
        n = last - first + 1
        if n / fps <= MAX_FLIGHT:
            continue
        t = np.arange(n) / fps
        curvature = 2.0 * np.polyfit(t, com_z[first : last + 1], 2)[0]  # m/s^2
        if abs(curvature + GRAVITY) <= BALLISTIC_TOLERANCE * GRAVITY:
            continue  # free fall: a (long) jump
        detail = (
            f"{_posture(joints[first : last + 1], lowest[first : last + 1], com_z[first : last + 1])}; "
            f"no body point within {NEAR_FLOOR:.2f} m of the floor for {n / fps:.1f} s (lowest "
            f"{lowest[first : last + 1].min():.2f} m), centre of mass accelerating {curvature:+.1f} m/s^2 "
            f"vertically, not in free fall"
        )
        out.append(_flag("supported", detail, first, last, fps))
    return out


def _posture(joints: np.ndarray, lowest: np.ndarray, com_z: np.ndarray) -> str:
    """A hint at what held the body up during a supported phase (joints [n, 24, 3])."""
    head = joints[:, JOINT_INDEX["Head"], 2]
    hands = joints[:, [JOINT_INDEX["L_Hand"], JOINT_INDEX["R_Hand"]], 2].min(axis=1)
    if np.median(hands - head) > 0.0:
        return "held up off the floor, likely hanging from something (both hands above the head)"
    if np.median(com_z - lowest) > STANDING_COM_HEIGHT:
        return "held up off the floor, likely standing on something (legs under the body)"
    return "held up off the floor, likely sitting or lying on something"


def _join(runs: list[tuple[int, int]], fps: float, gap: float = MERGE_GAP) -> list[tuple[int, int]]:
    """Join runs (sorted, inclusive) less than ``gap`` seconds apart."""
    out: list[tuple[int, int]] = []
    for first, last in runs:
        if out and (first - out[-1][1] - 1) / fps < gap:
            first = out.pop()[0]
        out.append((first, last))
    return out


def _stance(soles: np.ndarray, fps: float) -> list[FeasibilityFlag]:
    speed = np.linalg.norm(np.gradient(soles, 1.0 / fps, axis=0), axis=-1)  # [T, 4]
    foot_h = np.stack([soles[:, :2, 2].min(axis=1), soles[:, 2:, 2].min(axis=1)], axis=1)  # [T, 2]
    foot_v = np.stack([speed[:, :2].max(axis=1), speed[:, 2:].max(axis=1)], axis=1)
    lower = foot_h.argmin(axis=1)
    rows = np.arange(len(soles))
    h, still = foot_h[rows, lower], foot_v[rows, lower] < STANCE_SPEED
    out = []
    for mask, word in ((still & (h > STANCE_ABOVE), "above"), (still & (h < -STANCE_BELOW), "below")):
        runs = [(a, b) for a, b in _runs(mask) if (b - a + 1) / fps >= MIN_STANCE]
        for first, last in _join(runs, fps):
            height = float(np.median(h[first : last + 1][mask[first : last + 1]]))
            what = "a foot rests on something" if word == "above" else "a foot rests below the floor level"
            detail = f"{what}: the lower foot is still {abs(height):.2f} m {word} the floor"
            out.append(_flag("stance_height", detail, first, last, fps))
    return out


def _outside_distance(point: np.ndarray, support: np.ndarray) -> float:
    """Distance (m) of a 2-D point outside the convex hull of ``support`` [K, 2] (0 inside)."""
    if len(support) == 0:
        return np.inf
    if len(support) < 3:
        return _segment_distance(point, support)
    try:
        hull = ConvexHull(support)
    except QhullError:  # collinear points
        return _segment_distance(point, support)
    eq = hull.equations  # a x + b y + c <= 0 inside
    if np.all(eq[:, :2] @ point + eq[:, 2] <= 0.0):
        return 0.0
    pts = support[hull.vertices]
    return min(_point_segment(point, pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts)))


def _segment_distance(point: np.ndarray, support: np.ndarray) -> float:
    if len(support) == 1:
        return float(np.linalg.norm(point - support[0]))
    # collinear points: distance to the segment between the two most distant ones
    d = np.linalg.norm(support[:, None] - support[None], axis=-1)
    i, j = np.unravel_index(d.argmax(), d.shape)
    return _point_segment(point, support[i], support[j])


def _point_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    s = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * ab)))


def _unbalanced(joints: np.ndarray, soles: np.ndarray, fps: float) -> list[FeasibilityFlag]:
    com = centre_of_mass(joints)
    speed = np.linalg.norm(np.gradient(com[:, :2], 1.0 / fps, axis=0), axis=-1)
    body = joints[:, _BODY_JOINTS]
    ground = np.minimum(body[..., 2].min(axis=1), soles[..., 2].min(axis=1))  # [T] the frame's floor contact level
    outside = np.zeros(len(joints))
    for t in np.flatnonzero((speed < STATIC_SPEED) & (ground < NEAR_FLOOR)):
        sole_down = soles[t, :, 2] < ground[t] + CONTACT_HEIGHT
        foot_down = np.repeat(sole_down.reshape(2, 2).any(axis=1), 2)  # a foot down bears along its length
        touching = np.concatenate([soles[t, foot_down, :2], body[t, body[t, :, 2] < ground[t] + NEAR_FLOOR, :2]])
        outside[t] = _outside_distance(com[t, :2], touching)
    out = []
    for first, last in _runs(outside > UNBALANCED_MARGIN):
        if (last - first + 1) / fps < MIN_UNBALANCED:
            continue
        worst = float(outside[first : last + 1].max())
        detail = (
            f"leaning on or held by something: still for {(last - first + 1) / fps:.1f} s with the centre "
            f"of mass up to {worst:.2f} m outside the support of the body points on the floor"
        )
        out.append(_flag("object_contact", detail, first, last, fps))
    return out
