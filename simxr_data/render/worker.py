"""A render worker: one process, one renderer; renders whole shards.

Everything a sequence needs is re-made from the plan alone (motion clip,
body shape, random draws), so any worker can render any shard and the result
does not depend on which one did or on how many there are. Posing is batched
per sequence; per frame: random draw -> resolved (materials, scene, sensor
inputs) -> rendered luminance -> sensor images -> messages.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import cv2
import torch

from ..body import RiggedBody, Skinner, load_body, pose_body, sample_phenotypes
from ..motion import MotionClip
from ..randomize.clothing import body_surface
from ..randomize.sampler import MESH_SCENE, DomainRandomizer
from ..randomness import rng_for
from ..scene_mesh.loading import load_scene_mesh
from ..scene_mesh.model import SceneMesh
from ..scene_mesh.simplify import simplify_scene
from ..shards.calibration import calibration_fields
from ..shards.frames import BodyFrame, write_frame_messages
from ..shards.index import VISIBILITY_KEY
from ..shards.messages import frame_time_ns, sequence_cameras
from ..shards.writer import ShardInfo, ShardWriter
from ..timing import StageTimer
from .camera_sensors import CameraSensors
from .dataset_plan import DatasetPlan, SequenceJob, ShardJob, sensor_scale
from .frame_inputs import resolve_frame
from .frame_renderer import FrameRenderer, head_poses, headset_mount
from .labels import VisibilityCounts
from .sequence_motion import sequence_clip
from .tiles import TilePlan

Progress = Callable[[int], None]


class Worker:
    """Renders shards of one plan (construct once per process)."""

    def __init__(
        self, plan: DatasetPlan, tile_plans: list[TilePlan] | None = None, default_body: RiggedBody | None = None
    ):
        """``tile_plans`` and ``default_body`` (the body at the default shape): as the parent
        made them, else made here (seconds each: Anny's import and build, the Newton solves)."""
        torch.set_num_threads(1)
        cv2.setNumThreads(1)
        cfg = plan.config
        self.plan, self.out = plan, Path(cfg.out)
        self.timer = StageTimer()
        if default_body is None:
            default_body = load_body(cfg.body, None, cfg.body_model)
        self.default_body = default_body
        self.renderer = FrameRenderer(
            plan.rig,
            self.default_body,
            plan.render_size,
            plan.output_size,
            self.timer,
            tile_plans,
            scene_meshes=plan.scenes is not None,
            room_block=cfg.room_block,
        )
        self.sensors = CameraSensors(self.renderer.rig_out, sensor_scale(cfg.sensor_model, plan.rig, plan.output_size))
        scenes = plan.scenes
        self.randomizer = DomainRandomizer(
            cfg.seed,
            cfg.randomize,
            plan.background_files,
            cfg.scene if scenes is None else MESH_SCENE,
            plan.texture_files,
            None if scenes is None else scenes.placements,
            cfg.sensor_model,
        )
        self._scene_meshes: dict[str, SceneMesh] = {}
        self.calibrations = {c.label: calibration_fields(c.camera) for c in self.renderer.rig_out.cameras}
        self._skinners: dict[int, Skinner] = {}

    def close(self) -> None:
        self.renderer.close()

    def body_for(self, seq: SequenceJob) -> RiggedBody:
        cfg = self.plan.config
        if not cfg.randomize_shape:
            return self.default_body
        if cfg.body == "anny":
            shape = sample_phenotypes(rng_for(cfg.seed, "body-shape", seq.sequence_id))
        else:
            shape = {
                f"beta{i}": float(b)
                for i, b in enumerate(rng_for(cfg.seed, "body-shape", seq.sequence_id).normal(0, 1, 10))
            }
        return load_body(cfg.body, shape, cfg.body_model)

    def scene_mesh(self, name: str) -> SceneMesh:
        """A planned scene, read from its file once per worker (the parent checked it)."""
        if name not in self._scene_meshes:
            cfg = self.plan.config
            path = self.plan.scenes.files[name]
            scene = load_scene_mesh(path, cfg.scene_units, cfg.scene_up, cfg.scene_floor)
            self._scene_meshes[name] = simplify_scene(scene, cfg.scene_max_triangles)
        return self._scene_meshes[name]

    def _skinner(self, body: RiggedBody) -> Skinner:
        key = id(body)
        if key not in self._skinners:
            if len(self._skinners) > 4:
                self._skinners.clear()
            self._skinners[key] = Skinner(body)
        return self._skinners[key]

    # ------------------------------------------------------------ rendering
    def render_shard(self, shard: ShardJob, progress: Progress = lambda n: None) -> ShardInfo:
        """Render ``shard`` into its file (temporary name until complete)."""
        with ShardWriter(self.out / shard.file) as writer:
            rows = [self.render_sequence(seq, writer, progress) for seq in shard.sequences]
            return writer.commit(rows)

    def render_sequence(self, seq: SequenceJob, writer: ShardWriter, progress: Progress) -> dict:
        """Write one sequence; returns its index row (without the shard columns)."""
        cfg, tm, rz = self.plan.config, self.timer, self.randomizer
        body = self.body_for(seq)
        if self.plan.scenes is not None:
            self.renderer.set_scene(self.scene_mesh(self.plan.scenes.placements[seq.sequence_id].scene))
        with tm.stage("posing"):
            posed = pose_body(body, sequence_clip(seq), self._skinner(body))
            T_heads = head_poses(posed) @ headset_mount(self.plan.rig, body)
        with tm.stage("labels"):
            projections = self.renderer.project_sequence(posed.joints, T_heads)
        first = writer.messages
        t0 = frame_time_ns(seq.index, 0, seq.fps)
        writer.write_project("/sequence", self._sequence_info(seq, body, posed.clip), t0)
        T_headset_cams = {c.label: c.T_headset_camera for c in self.plan.rig.cameras}
        surface_of: tuple | None = None
        counts = VisibilityCounts(self.renderer.labels)
        for t in range(posed.num_frames):
            t_ns = frame_time_ns(seq.index, t, seq.fps)
            with tm.stage("randomising"):
                draw = rz.draw(seq.sequence_id, t)
                if surface_of is None or surface_of[0] != draw.outfit:
                    surface_of = (draw.outfit, body_surface(body, draw.outfit))
                cams = self.renderer.camera_poses(T_heads[t])
                inputs = resolve_frame(posed, t, surface_of[1], draw, rz, T_heads[t], cams, seq.sequence_id)
            renders = self.renderer.render(
                inputs.scene, posed.joints[t], body, cfg.depth, {k: p.frame(t) for k, p in projections.items()}
            )
            with tm.stage("randomising"):
                frames = self.sensors.expose(renders, inputs.sensor, inputs.noise_seeds)
            body_frame = BodyFrame.of(posed, t)
            write_frame_messages(
                writer,
                t_ns,
                t,
                frames,
                T_heads[t],
                T_headset_cams,
                body_frame,
                draw,
                self.calibrations,
                cfg.masks,
                cfg.depth,
                tm,
            )
            counts.add({c: f.labels for c, f in frames.items()})
            progress(1)
        return {
            "sequence": seq.sequence_id,
            "frame_start": seq.frame_start,
            "frames": seq.frames,
            "split": seq.split,
            "motion_id": seq.motion_id,
            "activity": seq.activity,
            "seed": cfg.seed,
            "rig": self.plan.rig.name,
            "start_time_ns": t0,
            "end_time_ns": frame_time_ns(seq.index, seq.frames - 1, seq.fps),
            "messages": writer.messages - first,
            "body_shape": json.dumps(body.shape, sort_keys=True),
            VISIBILITY_KEY: counts.as_dict(),  # per-joint counts, summed into dataset.json
        }

    def _sequence_info(self, seq: SequenceJob, body: RiggedBody, clip: MotionClip) -> dict:
        rig = self.plan.rig
        return {
            "sequence": seq.sequence_id,
            "index": seq.index,
            "motion_id": seq.motion_id,
            "activity": seq.activity,
            "split": seq.split,
            "seed": self.plan.config.seed,
            "frame_start": seq.frame_start,
            "frames": seq.frames,
            "fps": seq.fps,
            "skeleton_offsets": body.skeleton.offsets,
            "joint_names": list(body.skeleton.names),
            "body": {"model": body.name, "shape": body.shape},
            "root_scale": clip.metadata.get("root_scale", 1.0),
            "T_head_headset": headset_mount(rig, body),
            "render_size": list(self.plan.render_size),
            "output_size": list(self.plan.output_size),
            "cameras": sequence_cameras(self.renderer.rig_out),
        }
