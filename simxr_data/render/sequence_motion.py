"""The motion of a planned sequence, re-made from the plan alone: the built-in generator's clip
from its seed, or the library's clip file, cut to the planned frames. The worker poses it; the
scene plan places its wearer from it."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..builtin.generator import generate_clip
from ..motion import MotionClip

if TYPE_CHECKING:
    from .dataset_plan import SequenceJob


def sequence_clip(seq: SequenceJob) -> MotionClip:
    """The motion of a planned sequence (frames ``frame_start`` .. + ``frames``)."""
    if seq.source == "builtin":
        clip = generate_clip(seq.activity, seed=seq.motion_seed, duration=(seq.frames + 1) / seq.fps, fps=seq.fps)
    else:
        clip = MotionClip.load(seq.clip_file)
    if clip.num_frames < seq.frame_start + seq.frames:
        raise ValueError(f"motion {seq.motion_id} has {clip.num_frames} frames, fewer than planned")
    return clip.slice(seq.frame_start, seq.frame_start + seq.frames)
