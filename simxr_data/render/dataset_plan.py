"""What a render run will produce, decided before anything is drawn (plain data).

:func:`make_plan` turns a :class:`RenderConfig` into sequences (which motion,
which frames, which split) grouped into shards. The plan depends only on the
arguments, so re-running a command re-makes the same plan and resumes it, and
its hash (:attr:`DatasetPlan.config_hash`) tells a resumable folder from one
rendered with other arguments.

Motions: ``--motions builtin`` (the default) generates clip ``i`` with the
built-in generator, activity ``ACTIVITY_NAMES[i % n]`` and seed ``seed + i``,
in memory; ``--motions LIB`` renders the sequences of a motion library (index
order), keeping its train/test split.
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..builtin.generator import ACTIVITY_NAMES
from ..errors import InputError
from ..library import MotionLibrary, assign_split
from ..motion import CANONICAL_FPS, MAX_SEQUENCE_FRAMES
from ..randomize.background import list_photos
from ..randomize.room import list_textures
from ..randomize.sampler import RANDOMIZE_MODES, SCENES
from ..randomize.sensor import AT_SENSOR_SIZE, SENSOR_MODELS
from ..rig import Rig, load_rig, rig_to_dict
from ..shards.dataset_writer import config_hash
from .scene_plan import ScenePlan, plan_scenes

FORMAT_VERSION = 1
#: the procedural room's look (its textures, how finely it is ray cast): part of a room dataset's
#: hash, so that a render resumed with another revision is refused instead of mixed
ROOM_REVISION = 2
ROOM_BLOCKS = (1, 2)
DEFAULT_SEQUENCES = 8  # builtin motions
DEFAULT_BUILTIN_FRAMES = 90  # 3 s per builtin sequence


@dataclass(frozen=True)
class RenderConfig:
    """The arguments of a render run (see ``simxr-data render --help``)."""

    out: Path
    rig: str = "quest2"
    motions: str = "builtin"
    sequences: int | None = None
    frames_per_sequence: int | None = None
    workers: int = 1
    seed: int = 0
    randomize: str = "frame"
    backgrounds: Path | None = None
    scene: str = "room"
    textures: Path | None = None
    render_size: tuple[int, int] | None = None
    output_size: tuple[int, int] | None = None
    body: str = "anny"
    body_model: Path | None = None
    randomize_shape: bool = False
    masks: bool = False
    depth: bool = False
    sequences_per_shard: int = 2
    progress: bool = True
    command: tuple[str, ...] = ()
    ray: str | None = None  # None: local processes; else "local", "auto" or a cluster address (simxr_data.ray_pool)
    collect: bool = False  # with ray: each worker sends its finished shards here, where they are written
    scene_mesh: Path | None = None  # a scene file or a folder of them, instead of the room (render/scene_plan.py)
    scene_units: str | None = None  # the scene files' units and up axis (None: as the files say)
    scene_up: str | None = None
    scene_floor: float | None = None  # the floor's height in the files' coordinates (None: found)
    scene_max_triangles: int = 40_000  # a scene above it is drawn simplified to it (scene_mesh/simplify.py); 0: all
    sensor_model: str = "generic"  # simxr_data.randomize.sensor.SENSOR_MODELS
    room_block: int = 1  # the room ray cast once per room_block x room_block output pixels (render/room.py)


@dataclass(frozen=True)
class SequenceJob:
    """One sequence to render: its dataset index (timeline slot), ids, source and frames."""

    index: int
    sequence_id: str
    motion_id: str
    source: str  # "builtin" | "library"
    activity: str
    split: str
    frame_start: int
    frames: int
    fps: float
    motion_seed: int = 0  # builtin
    clip_file: str = ""  # library: clip path


@dataclass(frozen=True)
class ShardJob:
    """One shard: its file name and whole sequences."""

    index: int
    file: str
    sequences: tuple[SequenceJob, ...]


@dataclass(frozen=True)
class DatasetPlan:
    """Everything a run will write (see module doc)."""

    config: RenderConfig
    rig: Rig
    render_size: tuple[int, int]
    output_size: tuple[int, int]
    shards: tuple[ShardJob, ...]
    config_hash: str
    background_files: tuple[Path, ...] = field(default=())
    texture_files: tuple[Path, ...] = field(default=())
    scenes: ScenePlan | None = None  # --scene-mesh: the scenes and every sequence's place in one

    @property
    def sequences(self) -> list[SequenceJob]:
        return [s for shard in self.shards for s in shard.sequences]

    @property
    def frames(self) -> int:
        return sum(s.frames for s in self.sequences)


def shard_name(index: int) -> str:
    return f"shard-{index:05d}.mcap"


def _rig_geometry(rig: Rig) -> dict:
    """What of a rig decides the pictures: its file form without the prose (description,
    source), and its measured vignetting profile's values (the file names it only)."""
    out = {k: v for k, v in rig_to_dict(rig).items() if k not in ("description", "source")}
    if rig.vignetting_profile is not None:
        out["vignetting_profile"] = [rig.vignetting_profile.radius, rig.vignetting_profile.gain]
    return out


def sensor_scale(model: str, rig: Rig, output_size: tuple[int, int]) -> int:
    """Sensor pixels per stored pixel each way where ``model`` draws its noise: 1 for models
    drawn at the stored size; for those drawn at the sensor size
    (:data:`~simxr_data.randomize.sensor.AT_SENSOR_SIZE`), the rig's image size (its sensor)
    over ``output_size``, which must be a whole factor (:class:`InputError` otherwise)."""
    if model not in AT_SENSOR_SIZE:
        return 1
    sensor = rig.cameras[0].camera.size
    k = sensor[0] // output_size[0]
    if k < 1 or (output_size[0] * k, output_size[1] * k) != tuple(sensor):
        raise InputError(
            None,
            f"--sensor-model {model} draws noise at the sensor size: the rig's {sensor[0]}x{sensor[1]} must be a "
            f"whole multiple of the output size {output_size[0]}x{output_size[1]}",
        )
    return k


def _check_size(size: tuple[int, int] | None, base: tuple[int, int], what: str) -> tuple[int, int]:
    if size is None:
        return base
    w, h = size
    if w <= 0 or h <= 0 or w * base[1] != h * base[0]:
        raise InputError(None, f"{what} {w}x{h} is not a uniform scale of the rig's {base[0]}x{base[1]}")
    return (int(w), int(h))


def _builtin_sequences(cfg: RenderConfig) -> list[SequenceJob]:
    n = cfg.sequences if cfg.sequences is not None else DEFAULT_SEQUENCES
    frames = cfg.frames_per_sequence or DEFAULT_BUILTIN_FRAMES
    acts = [a for a in ACTIVITY_NAMES]
    jobs = []
    for i in range(n):
        activity, mseed = acts[i % len(acts)], cfg.seed + i
        mid = f"builtin_{activity}_{mseed:04d}"
        jobs.append(SequenceJob(i, mid, mid, "builtin", activity, "", 0, frames, CANONICAL_FPS, mseed))
    split = assign_split([j.sequence_id for j in jobs])
    return [SequenceJob(**{**asdict(j), "split": split[j.sequence_id]}) for j in jobs]


def _library_sequences(cfg: RenderConfig) -> tuple[list[SequenceJob], list[str]]:
    lib = MotionLibrary(cfg.motions)
    rows = list(lib.rows())
    if cfg.sequences is not None:
        rows = rows[: cfg.sequences]
    if not rows:
        raise InputError(cfg.motions, "the motion library has no sequences")
    jobs, sums = [], []
    for i, r in enumerate(rows):
        frames = min(int(r["frames"]), cfg.frames_per_sequence or MAX_SEQUENCE_FRAMES)
        jobs.append(
            SequenceJob(
                i,
                r["id"],
                r["id"],
                "library",
                r["activity"],
                r["split"],
                0,
                frames,
                float(r["fps"]),
                0,
                str(Path(cfg.motions) / r["file"]),
            )
        )
        sums.append(r["checksum"])
    return jobs, sums


def make_plan(cfg: RenderConfig) -> DatasetPlan:
    """The plan of a run; bad arguments raise :class:`InputError` (nothing is written)."""
    if cfg.randomize not in RANDOMIZE_MODES:
        raise InputError(None, f"--randomize must be one of {', '.join(RANDOMIZE_MODES)}")
    if cfg.scene not in SCENES:
        raise InputError(None, f"--scene must be one of {', '.join(SCENES)}")
    if cfg.scene_mesh is not None and cfg.textures is not None:
        raise InputError(cfg.textures, "--textures dresses the procedural room's floor and walls, not a --scene-mesh")
    if cfg.scene_mesh is None and (cfg.scene_units, cfg.scene_up, cfg.scene_floor) != (None, None, None):
        raise InputError(None, "--scene-units, --scene-up and --scene-floor describe a --scene-mesh: give one")
    if cfg.textures is not None and cfg.scene != "room":
        raise InputError(cfg.textures, "--textures dresses the room's floor and walls: it needs --scene room")
    if cfg.sequences is not None and cfg.sequences < 1:
        raise InputError(None, "--sequences must be at least 1")
    if cfg.frames_per_sequence is not None and cfg.frames_per_sequence < 1:
        raise InputError(None, "--frames-per-sequence must be at least 1")
    if cfg.room_block not in ROOM_BLOCKS:
        raise InputError(None, f"--room-block must be one of {', '.join(map(str, ROOM_BLOCKS))}")
    if cfg.sensor_model not in SENSOR_MODELS:
        raise InputError(None, f"--sensor-model must be one of {', '.join(SENSOR_MODELS)}")
    if cfg.body != "anny" and cfg.body_model is None:
        raise InputError(None, f"--body {cfg.body} needs --body-model pointing at your own model files")
    rig = load_rig(cfg.rig)
    if not rig.render.monochrome:
        raise InputError(
            cfg.rig, "render.monochrome: false (colour output) is not supported; the renderer stores monochrome images"
        )
    render_size = _check_size(cfg.render_size, rig.render.size, "--render-size")
    output_size = _check_size(cfg.output_size, rig.render.output_size, "--output-size")
    if output_size[0] > render_size[0] or output_size[1] > render_size[1]:
        given = "--render-size" if cfg.render_size is not None else f"the rig's render size ({cfg.rig})"
        raise InputError(
            None,
            f"--output-size {output_size[0]}x{output_size[1]} is larger than {given} "
            f"{render_size[0]}x{render_size[1]}: the stored images would be upscaled renders; "
            "give an output size at most the render size",
        )
    sensor_scale(cfg.sensor_model, rig, output_size)  # a model drawn at the sensor size needs a whole factor
    photos = list_photos(cfg.backgrounds) if cfg.backgrounds is not None else ()
    textures = list_textures(cfg.textures) if cfg.textures is not None else ()
    if cfg.motions == "builtin":
        jobs, motion_sums = _builtin_sequences(cfg), ["builtin-generator-v1"]
    else:
        jobs, motion_sums = _library_sequences(cfg)
    scenes = None
    if cfg.scene_mesh is not None:
        scenes = plan_scenes(cfg, jobs)
        jobs = [j for j in jobs if j.sequence_id in scenes.placements]
    k = max(1, cfg.sequences_per_shard)
    shards = tuple(ShardJob(i, shard_name(i), tuple(jobs[j : j + k])) for i, j in enumerate(range(0, len(jobs), k)))
    hashed = {
        "format_version": FORMAT_VERSION,
        "rig": _rig_geometry(rig),
        "motions": motion_sums,
        "sequences": [{**asdict(s), "clip_file": ""} for s in jobs],
        "seed": cfg.seed,
        "randomize": cfg.randomize,
        "backgrounds": [(p.name, hashlib.sha256(p.read_bytes()).hexdigest()) for p in photos],
        "scene": cfg.scene,
        "textures": [(p.name, hashlib.sha256(p.read_bytes()).hexdigest()) for p in textures],
        "render_size": render_size,
        "output_size": output_size,
        "body": cfg.body,
        "body_model": str(cfg.body_model or ""),
        "randomize_shape": cfg.randomize_shape,
        "masks": cfg.masks,
        "depth": cfg.depth,
        "sequences_per_shard": k,
    }
    if cfg.sensor_model != "generic":  # the generic model's hash stays what it was before models were named
        # with its ranges: a recalibrated model is another dataset (a resumed render is refused, not mixed)
        hashed["sensor_model"] = {"name": cfg.sensor_model, "ranges": asdict(SENSOR_MODELS[cfg.sensor_model])}
    if scenes is not None:  # only then: the hashes of other runs stay what they were
        hashed.update(scenes.hashed)
        hashed["scene"] = "mesh"
    elif cfg.scene == "room":
        hashed["room"] = {"revision": ROOM_REVISION, "block": cfg.room_block}
    return DatasetPlan(
        cfg, rig, render_size, output_size, shards, config_hash(hashed), tuple(photos), tuple(textures), scenes
    )
