"""Retarget BVH motion onto the SMPL-24 skeleton.

Two CMU conventions are known (the skeletons of the CMU BVH conversions, mocap.cs.cmu.edu):

* ``cgspeed-MB2010`` — 31 joints (Hips, LHipJoint, LeftUpLeg, ...), offsets in
  CMU ASF units of 0.056444 m.
* ``poser-daz`` — 43 joints (hip, abdomen, chest, lThigh, ...), centimetres.

In both, frame 0 is the exporter's reference pose, not motion (cgspeed: a
synthetic T-pose; poser: the same near-rest frame in every file): it is dropped.

Both are Y up, facing +Z, left = +X. The world is Z up, facing +X, left = +Y,
so points map as (x, y, z)_world = (z, x, y)_bvh (a proper rotation ``P``) and
rotations as P R P^T.

Method, per SMPL-24 joint ``j`` (table :data:`CONVENTIONS`):

1. ``source``: the BVH joint whose global rotation drives ``j``. At rest both
   skeletons have identity global rotations, so by default ``j`` copies that
   rotation: R_j = R_bvh[source].
2. ``aim`` (for the limb, spine and collar bones): an SMPL segment and the
   corresponding BVH segment. A fixed rest correction C_j (the smallest
   rotation taking the SMPL rest direction onto the BVH rest direction) is
   applied, R_j = R_bvh[source] C_j, then per frame the smallest rotation that
   makes the SMPL segment point exactly along the BVH segment. The bone
   directions therefore match the BVH's, the twist comes from the BVH joint.
3. ``reach`` (spine and neck, where the two skeletons pivot at different
   heights): the joint turns (by ``reach_share`` of the needed turn) so that a
   descendant lands where the BVH puts it, measured from a common anchor and
   scaled to SMPL length.
4. Feet: the exporters' rest feet are pitched; a per-convention constant
   (``foot_pitch_deg``) levels them.
5. Local rotations follow from the global ones. The root is placed so that
   the midpoint of the SMPL hip joints follows the BVH hip joints' midpoint,
   scaled by the leg-length ratio (SMPL / BVH) so that steps keep their
   length relative to the legs; after resampling the clip is shifted
   vertically so that its feet touch z = 0 (:func:`ground_clip`).

How well this holds is tested against the BVH's own FK on every CMU clip in
the CMU clips (tests/simxr_data/importers/test_bvh_import.py): per-bone directions scaled to SMPL
lengths agree within 3 cm mean for hips, knees, ankles, shoulders, elbows,
wrists, head and chest.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..motion import CANONICAL_FPS, MotionClip
from ..rotations import make_quats_continuous, rotmat_to_quat, swing_rotation
from ..skeleton import JOINT_INDEX, JOINT_NAMES, NUM_JOINTS, PARENTS, Skeleton
from .bvh import BvhMotion, read_bvh

# (x, y, z)_world = P (x, y, z)_bvh
BVH_TO_WORLD = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class JointRule:
    """How one SMPL-24 joint follows the BVH (see module doc)."""

    source: str  # BVH joint whose global rotation drives the SMPL joint
    aim: tuple[str, str, str, str] | None = None  # (smpl_from, smpl_to, bvh_from, bvh_to)
    # (smpl_anchor, smpl_to, bvh_anchor, bvh_to): turn the joint so that smpl_to
    # lands on smpl_anchor + (bvh_to - bvh_anchor) scaled to SMPL length.
    reach: tuple[str, str, str, str] | None = None
    reach_share: float = 1.0  # fraction of the reaching turn this joint takes


@dataclass(frozen=True)
class Convention:
    name: str
    metres_per_unit: float
    drop_first_frame: bool  # frame 0 is a reference pose, not motion
    rules: dict[str, JointRule]
    # The exporters' rest feet are not flat the way SMPL's are: at stance the
    # heel stayed this much (degrees) above the toe tip. Measured as the median
    # over the stance frames of the CMU clips; undone at the ankles.
    foot_pitch_deg: float
    hips: tuple[str, str]  # BVH (left, right) hip joints, for the root placement
    knees: tuple[str, str]
    ankles: tuple[str, str]

    @property
    def required_joints(self) -> set[str]:
        names = {r.source for r in self.rules.values()}
        for r in self.rules.values():
            for seg in (r.aim, r.reach):
                if seg:
                    names |= {seg[2], seg[3]}
        return names | set(self.hips) | set(self.knees) | set(self.ankles)


def _limb_rules(side: str, names: dict[str, str]) -> dict[str, JointRule]:
    """Leg and arm rules of one side; ``names`` maps roles to BVH joint names."""
    s = side
    return {
        f"{s}_Hip": JointRule(names["hip"], (f"{s}_Hip", f"{s}_Knee", names["hip"], names["knee"])),
        f"{s}_Knee": JointRule(names["knee"], (f"{s}_Knee", f"{s}_Ankle", names["knee"], names["ankle"])),
        f"{s}_Ankle": JointRule(names["ankle"]),
        f"{s}_Toe": JointRule(names["toe"]),
        f"{s}_Thorax": JointRule(names["collar"], (f"{s}_Thorax", f"{s}_Shoulder", names["collar"], names["shoulder"])),
        f"{s}_Shoulder": JointRule(
            names["shoulder"], (f"{s}_Shoulder", f"{s}_Elbow", names["shoulder"], names["elbow"])
        ),
        f"{s}_Elbow": JointRule(names["elbow"], (f"{s}_Elbow", f"{s}_Wrist", names["elbow"], names["wrist"])),
        f"{s}_Wrist": JointRule(names["wrist"]),
        f"{s}_Hand": JointRule(names["hand"]),
    }


def _cgspeed_side(side: str) -> dict[str, str]:
    w = "Left" if side == "L" else "Right"
    return {
        "hip": f"{w}UpLeg",
        "knee": f"{w}Leg",
        "ankle": f"{w}Foot",
        "toe": f"{w}ToeBase",
        "collar": f"{w}Shoulder",
        "shoulder": f"{w}Arm",
        "elbow": f"{w}ForeArm",
        "wrist": f"{w}Hand",
        "hand": f"{w}FingerBase",
    }


def _poser_side(side: str) -> dict[str, str]:
    p = side.lower()
    return {
        "hip": f"{p}Thigh",
        "knee": f"{p}Shin",
        "ankle": f"{p}Foot",
        "toe": f"{p}Foot",
        "collar": f"{p}Collar",
        "shoulder": f"{p}Shldr",
        "elbow": f"{p}ForeArm",
        "wrist": f"{p}Hand",
        "hand": f"{p}Hand",
    }


CGSPEED = Convention(
    name="cgspeed-MB2010",
    metres_per_unit=0.056444,
    drop_first_frame=True,
    rules={
        "Pelvis": JointRule("Hips", ("R_Hip", "L_Hip", "RightUpLeg", "LeftUpLeg")),
        # SMPL's first spine pivot (Torso) sits 0.11 m above the pelvis, CMU's
        # at the hips: torso and spine share the turn that puts the chest where
        # CMU's is, instead of copying bone directions one by one.
        "Torso": JointRule("LowerBack", reach=("Pelvis", "Chest", "Hips", "Spine1"), reach_share=0.65),
        "Spine": JointRule("Spine", reach=("Pelvis", "Chest", "Hips", "Spine1")),
        # CMU's collars and neck all start at Spine1 (zero-length segments), so
        # no chest segment can be aimed. CMU's neck pivots at the top of Spine1,
        # SMPL's 0.2 m higher: chest and neck share the turn that brings the
        # head to where CMU's is (the chest half of it, so the collars stay put).
        "Chest": JointRule("Spine1", reach=("Chest", "Head", "Spine1", "Head"), reach_share=0.5),
        "Neck": JointRule("Neck1", reach=("Chest", "Head", "Spine1", "Head")),
        "Head": JointRule("Head"),
        **_limb_rules("L", _cgspeed_side("L")),
        **_limb_rules("R", _cgspeed_side("R")),
    },
    foot_pitch_deg=5.8,
    hips=("LeftUpLeg", "RightUpLeg"),
    knees=("LeftLeg", "RightLeg"),
    ankles=("LeftFoot", "RightFoot"),
)

POSER = Convention(
    name="poser-daz",
    metres_per_unit=0.01,
    drop_first_frame=True,
    rules={
        "Pelvis": JointRule("hip", ("R_Hip", "L_Hip", "rThigh", "lThigh")),
        "Torso": JointRule("hip", ("Torso", "Spine", "hip", "abdomen")),
        "Spine": JointRule("abdomen", ("Spine", "Chest", "abdomen", "chest")),
        "Chest": JointRule("chest", ("Chest", "Neck", "chest", "neck")),
        # The SMPL head joint sits forward of the neck joint (skull base), the
        # Poser one above it: copying keeps the neck's natural posture.
        "Neck": JointRule("neck"),
        "Head": JointRule("head"),
        **_limb_rules("L", _poser_side("L")),
        **_limb_rules("R", _poser_side("R")),
    },
    foot_pitch_deg=8.4,
    hips=("lThigh", "rThigh"),
    knees=("lShin", "rShin"),
    ankles=("lFoot", "rFoot"),
)

CONVENTIONS: tuple[Convention, ...] = (CGSPEED, POSER)


def detect_convention(motion: BvhMotion) -> Convention:
    """The known convention whose joints the file has, else an error naming the gaps."""
    present = set(motion.skeleton.joint_names)
    best, best_missing = None, None
    for conv in CONVENTIONS:
        missing = conv.required_joints - present
        if not missing:
            return conv
        if best_missing is None or len(missing) < len(best_missing):
            best, best_missing = conv, missing
    unmapped = sorted(
        smpl
        for smpl, rule in best.rules.items()
        if rule.source in best_missing or (rule.aim and {rule.aim[2], rule.aim[3]} & best_missing)
    )
    raise InputError(
        motion.path,
        f"unknown skeleton convention: could not map SMPL-24 joints {', '.join(unmapped)} "
        f"(closest known convention {best.name} needs BVH joints {', '.join(sorted(best_missing))})",
    )


def bvh_world_fk(motion: BvhMotion, conv: Convention) -> tuple[np.ndarray, np.ndarray]:
    """BVH FK converted to the world convention: positions (m) and rotations."""
    pos, rot = motion.forward_kinematics()
    if conv.drop_first_frame:
        pos, rot = pos[1:], rot[1:]
    pos = pos @ BVH_TO_WORLD.T * conv.metres_per_unit
    rot = BVH_TO_WORLD @ rot @ BVH_TO_WORLD.T
    return pos, rot


def retarget(motion: BvhMotion, skeleton: Skeleton | None = None) -> tuple[MotionClip, Convention]:
    """Retarget a parsed BVH onto SMPL-24 (at the file's frame rate)."""
    skeleton = skeleton or Skeleton()
    conv = detect_convention(motion)
    n_frames = motion.frames.shape[0] - (1 if conv.drop_first_frame else 0)
    if n_frames < 1:
        raise InputError(motion.path, "zero-length clip: no frames after the T-pose frame")
    names = motion.skeleton.names
    pos, rot = bvh_world_fk(motion, conv)
    rest_pos = bvh_world_rest_positions(motion, conv)
    smpl_rest = skeleton.rest_positions()

    def bvh(name: str) -> int:
        return names.index(name)

    glob = np.empty((n_frames, NUM_JOINTS, 3, 3))
    smpl_pos = np.zeros((n_frames, NUM_JOINTS, 3))  # pelvis at the origin
    for j, name in enumerate(JOINT_NAMES):
        if j:
            smpl_pos[:, j] = smpl_pos[:, PARENTS[j]] + glob[:, PARENTS[j]] @ skeleton.offsets[j]
        rule = conv.rules[name]
        r = rot[:, bvh(rule.source)]
        if rule.aim:
            sa, sb, ba, bb = rule.aim
            smpl_dir = smpl_rest[JOINT_INDEX[sb]] - smpl_rest[JOINT_INDEX[sa]]
            rest_dir = rest_pos[bvh(bb)] - rest_pos[bvh(ba)]
            r = r @ swing_rotation(smpl_dir, rest_dir)
            current = r @ smpl_dir
            target = pos[:, bvh(bb)] - pos[:, bvh(ba)]
            r = swing_rotation(current, target) @ r
        if rule.reach:
            sa, sb, ba, bb = rule.reach
            child_offset = smpl_rest[JOINT_INDEX[sb]] - smpl_rest[j]
            scale = np.linalg.norm(smpl_rest[JOINT_INDEX[sb]] - smpl_rest[JOINT_INDEX[sa]]) / np.linalg.norm(
                rest_pos[bvh(bb)] - rest_pos[bvh(ba)]
            )
            goal = smpl_pos[:, JOINT_INDEX[sa]] + scale * (pos[:, bvh(bb)] - pos[:, bvh(ba)])
            turn = swing_rotation(r @ child_offset, goal - smpl_pos[:, j])
            if rule.reach_share != 1.0:
                turn = Rotation.from_rotvec(Rotation.from_matrix(turn).as_rotvec() * rule.reach_share).as_matrix()
            r = turn @ r
        if name[2:] in ("Ankle", "Toe"):  # lower the heel: a turn about the foot's lateral axis
            r = r @ Rotation.from_euler("y", -conv.foot_pitch_deg, degrees=True).as_matrix()
        glob[:, j] = r
    local = skeleton.global_to_local(glob)
    quats = make_quats_continuous(rotmat_to_quat(local))

    # Root: SMPL hip midpoint follows the BVH hip midpoint, scaled by leg length.
    scale = _leg_length(
        smpl_rest, [JOINT_INDEX[n] for n in ("L_Hip", "L_Knee", "L_Ankle", "R_Hip", "R_Knee", "R_Ankle")]
    ) / (
        _leg_length(
            rest_pos,
            [
                bvh(n)
                for n in (conv.hips[0], conv.knees[0], conv.ankles[0], conv.hips[1], conv.knees[1], conv.ankles[1])
            ],
        )
    )
    bvh_mid = 0.5 * (pos[:, bvh(conv.hips[0])] + pos[:, bvh(conv.hips[1])])
    smpl_mid_offset = 0.5 * (skeleton.offsets[JOINT_INDEX["L_Hip"]] + skeleton.offsets[JOINT_INDEX["R_Hip"]])
    root = scale * bvh_mid - glob[:, 0] @ smpl_mid_offset
    return MotionClip(fps=motion.fps, root_translation=root, local_quats=quats, skeleton=skeleton), conv


def bvh_world_rest_positions(motion: BvhMotion, conv: Convention) -> np.ndarray:
    """World-convention joint positions (m) of the BVH skeleton with all channels zero."""
    sk = motion.skeleton
    pos = np.zeros((len(sk.names), 3))
    for j, p in enumerate(sk.parents):
        pos[j] = sk.offsets[j] if p < 0 else pos[p] + sk.offsets[j]
    return pos @ BVH_TO_WORLD.T * conv.metres_per_unit


def _leg_length(rest: np.ndarray, idx: list[int]) -> float:
    lh, lk, la, rh, rk, ra = (rest[i] for i in idx)
    left = np.linalg.norm(lk - lh) + np.linalg.norm(la - lk)
    right = np.linalg.norm(rk - rh) + np.linalg.norm(ra - rk)
    return 0.5 * (left + right)


def ground_clip(clip: MotionClip, percentile: float = 0.0) -> MotionClip:
    """Shift the clip vertically so that the feet touch z = 0.

    The per-frame lowest sole point is taken over the clip and its
    ``percentile`` is put at z = 0: robust to a few frames where a toe tip
    dips (pivoting about the toe joint) below the flat-foot level.
    """
    pos, rot = clip.global_transforms()
    lowest = np.percentile(clip.skeleton.sole_positions(pos, rot)[..., 2].min(axis=-1), percentile)
    root = clip.root_translation.copy()
    root[:, 2] -= lowest
    return MotionClip(
        fps=clip.fps,
        root_translation=root,
        local_quats=clip.local_quats,
        skeleton=clip.skeleton,
        metadata=clip.metadata,
    )


def import_bvh_clip(
    path: str | Path, fps: float | None = CANONICAL_FPS, skeleton: Skeleton | None = None
) -> MotionClip:
    """Read, retarget and resample one BVH file (``fps=None`` keeps the file's rate).

    Metadata: source_file, convention, subject and activity; when an
    ``INDEX.tsv`` (columns file, subject_trial, description, license) sits
    beside the file, its description and licence are used.
    """
    path = Path(path)
    clip, conv = retarget(read_bvh(path), skeleton)
    clip = trim_lead_in(clip)
    meta = {
        "source_file": path.name,
        "convention": conv.name,
        "subject": path.stem.split("_")[0],
        "activity": "",
        "licence": "",
        "source_fps": clip.fps,
        **clip.metadata,
    }
    meta.update(_index_entry(path))
    clip = replace(clip, metadata=meta)
    return ground_clip(clip if fps is None else clip.resample(fps))


LEAD_IN_MAX_SPEED = 15.0  # m/s; no joint of a person moves this fast


def trim_lead_in(clip: MotionClip, max_speed: float = LEAD_IN_MAX_SPEED) -> MotionClip:
    """Drop start-up frames in which joints teleport (exporters blend in from the
    reference pose, or jump to the first captured pose).

    Frames up to the last one within the first second whose joints move faster
    than ``max_speed`` are removed.
    """
    pos = clip.joint_positions()
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=-1).max(axis=-1) * clip.fps
    fast = np.flatnonzero(speed[: int(clip.fps)] > max_speed)
    return clip if fast.size == 0 else clip.slice(int(fast[-1]) + 1, clip.num_frames)


def _index_entry(path: Path) -> dict[str, str]:
    index = path.parent / "INDEX.tsv"
    if not index.exists():
        return {}
    try:
        with open(index, newline="", encoding="utf-8") as f:
            for row in csv.DictReader(f, delimiter="\t"):
                if row.get("file") == path.name:
                    return {"activity": row.get("description", "") or "", "licence": row.get("license", "") or ""}
    except (OSError, csv.Error):
        return {}
    return {}
