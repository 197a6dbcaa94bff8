"""``simxr-data import`` and ``simxr-data info``: build and inspect motion libraries (and
summarise rendered datasets)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import click

from ..builtin.generator import ACTIVITY_NAMES, DEFAULT_DURATION
from ..feasibility import clip_feasibility, flags_to_json
from ..importers.import_motions import SOURCES, BuiltinSpec, import_motions
from ..library import MotionLibrary
from ..motion import CANONICAL_FPS, MAX_SEQUENCE_FRAMES, MIN_SEQUENCE_FRAMES
from ..quality import check_clip
from ..shards.index import DATASET_NAME, read_dataset_json
from .base import option


def _activities(value: str) -> tuple[str, ...]:
    names = tuple(a.strip() for a in value.split(",") if a.strip()) if value != "all" else ACTIVITY_NAMES
    unknown = [a for a in names if a not in ACTIVITY_NAMES]
    if unknown:
        raise click.BadParameter(f"unknown activities {', '.join(unknown)}; choose from {', '.join(ACTIVITY_NAMES)}")
    return names


@click.command("import", short_help="Import BVH, AMASS or built-in motion into a motion library.")
@click.argument("inputs", nargs=-1, type=click.Path(path_type=Path))
@option(
    "--source",
    "builtin",
    click.Choice(SOURCES),
    "builtin: the procedural generator (no inputs); bvh: CMU BVH files or folders; "
    "amass: AMASS-style npz files or folders.",
)
@option(
    "--out",
    None,
    click.Path(path_type=Path),
    "Motion library folder (created; an existing library is extended).",
    required=True,
)
@option("--activities", "all", None, f"builtin: comma-separated activities ({', '.join(ACTIVITY_NAMES)}) or 'all'.")
@option(
    "--clips-per-activity", 2, click.IntRange(1), "builtin: clips generated per activity (seeds SEED, SEED+1, ...)."
)
@option("--duration", DEFAULT_DURATION, click.FloatRange(2.0), "builtin: seconds per generated clip.")
@option("--seed", 0, click.IntRange(0), "builtin: first generator seed.")
@option("--fps", CANONICAL_FPS, click.FloatRange(1.0), "Frame rate of the library (clips are resampled with slerp).")
@option(
    "--max-frames",
    MAX_SEQUENCE_FRAMES,
    click.IntRange(2),
    "Clips are split into sequences of at most this many frames.",
)
@option("--min-frames", MIN_SEQUENCE_FRAMES, click.IntRange(1), "Clips shorter than this are dropped.")
@option("--split-seed", 0, click.IntRange(0), "Seed of the 8:2 train/test split by sequence (new libraries).")
@click.option("--quiet", is_flag=True, help="No progress bar.")
def import_command(
    inputs, source, out, activities, clips_per_activity, duration, seed, fps, max_frames, min_frames, split_seed, quiet
):
    """Import motion into a motion library (SMPL-24 sequences at 30 fps + index.parquet).

    \b
    Examples:
      simxr-data import --out motions/                       # built-in generator
      simxr-data import --source bvh cmu/ --out motions/     # CMU BVH (both conventions)
      simxr-data import --source amass AMASS/CMU --out motions/
    """
    if source == "builtin" and inputs:
        raise click.UsageError("--source builtin takes no inputs (did you mean --source bvh?)")
    if source != "builtin" and not inputs:
        raise click.UsageError(f"--source {source} needs input files or folders")
    spec = BuiltinSpec(_activities(activities), clips_per_activity, seed, duration) if source == "builtin" else None
    report = import_motions(
        source,
        out,
        inputs,
        builtin=spec,
        fps=fps,
        max_frames=max_frames,
        min_frames=min_frames,
        split_seed=split_seed,
        progress=not quiet,
    )
    click.echo(
        f"{report.clips} clips -> {report.sequences} sequences ({report.frames} frames, "
        f"{report.frames / fps / 60:.1f} min): {report.added} added, {report.skipped} already in {out} "
        f"[{report.seconds:.1f} s]"
    )
    for item in report.dropped:
        click.echo(f"warning: dropped {item}", err=True)


def visibility_table(shares: dict) -> list[str]:
    """dataset.json's ``joint_visibility`` as text lines: per joint the % of frames it is in
    frame / visible / visible by the depth test over the rig (in at least one camera),
    then in frame / visible per camera."""
    cams = list(shares["cameras"])
    rig = shares["rig"]
    head = f"{'joint':<12}{'in frame':>9}{'visible':>9}{'depth':>7}" + "".join(f"{c + ' in/vis':>16}" for c in cams)
    lines = [head]
    for j, name in enumerate(shares["joints"]):
        per_cam = "".join(
            f"{100 * shares['cameras'][c]['in_frame'][j]:>10.1f}{100 * shares['cameras'][c]['visible'][j]:>6.1f}"
            for c in cams
        )
        lines.append(
            f"{name:<12}{100 * rig['in_frame'][j]:>9.1f}{100 * rig['visible'][j]:>9.1f}"
            f"{100 * rig['visible_depth'][j]:>7.1f}{per_cam}"
        )
    return lines


def dataset_info(folder: Path) -> None:
    """Print a rendered dataset's summary and its joints' in-frame and visible shares."""
    meta = read_dataset_json(folder)
    w, h = meta["output_size"]
    state = "" if meta.get("complete") else " (incomplete: re-run its render command to finish it)"
    click.echo(
        f"{folder}: rendered dataset, {meta['rig']['name']} ({len(meta['cameras'])} cameras, {w}x{h}), "
        f"{meta['sequences']} sequences, {meta['frames']} frames, {meta['shards']} shards{state}"
    )
    shares = meta.get("joint_visibility")
    if not shares:
        click.echo("  joint visibility: not recorded (written by an older version)")
        return
    click.echo(
        f"  joints, % of {shares['frames']} frames: in frame / visible / visible by the depth test in at least "
        "one camera, then in frame / visible per camera (docs/rendering.md)"
    )
    for line in visibility_table(shares):
        click.echo("  " + line)


@click.command(
    "info", short_help="Summarise a motion library (--check its kinematics and feasibility) or a rendered dataset."
)
@click.argument("library", type=click.Path(path_type=Path))
@click.option(
    "--check",
    is_flag=True,
    help="Also check every sequence's kinematics (ground, sliding, ranges) and recompute its feasibility "
    "on a flat floor (each flag with its reason and frames).",
)
def info_command(library, check):
    """Summarise a motion library: sequences, frames, splits, sources, activities, feasibility.

    A sequence is infeasible when a humanoid on a flat floor cannot follow it:
    a supported phase (held up off the floor by an object), a stance foot off
    the floor level, or an unbalanced still pose (docs/motion_library.md).

    Given a rendered dataset (simxr-data render; without --check), it shows the
    dataset and the share of frames in which each joint is in frame and
    visible, per camera and over the rig."""
    if not check and (library / DATASET_NAME).is_file():  # --check: motion libraries only (refused below)
        dataset_info(library)
        return
    lib = MotionLibrary(library)
    rows = list(lib.rows())
    frames = sum(r["frames"] for r in rows)
    click.echo(f"{library}: {len(rows)} sequences, {frames} frames ({sum(r['duration'] for r in rows) / 60:.1f} min)")
    for title, key in (("split", "split"), ("source", "source")):
        counts = Counter(r[key] for r in rows)
        click.echo(f"  {title}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    acts = Counter(r["activity"].split(":")[0] for r in rows)
    click.echo("  activities: " + ", ".join(f"{k or '?'} {v}" for k, v in acts.most_common(12)))
    if not check:
        if lib.has_feasibility:
            flagged = [r["id"] for r in rows if r["feasible"] is False]
            listed = f" (flagged: {', '.join(flagged[:8])}{', ...' if len(flagged) > 8 else ''})" if flagged else ""
            click.echo(f"  feasible on a flat floor: {len(rows) - len(flagged)} of {len(rows)}{listed}")
        else:
            click.echo("  feasible on a flat floor: unknown (an index of version 1; --check computes it)")
        return

    bad, infeasible, stale = 0, 0, []
    stored = {r["id"]: r.get("feasibility") for r in rows}
    for clip_id, clip in lib.clips():
        problems = check_clip(clip).problems()
        if problems:
            bad += 1
            click.echo(f"  {clip_id}: " + "; ".join(problems))
        flags = clip_feasibility(clip)
        if stored[clip_id] is not None and stored[clip_id] != flags_to_json(flags):
            stale.append(clip_id)
        if flags:
            infeasible += 1
            click.echo(f"  {clip_id}: infeasible on a flat floor")
            for flag in flags:
                click.echo(f"    {flag.describe()}")
    click.echo(f"  kinematic check: {len(rows) - bad} clean, {bad} with problems")
    click.echo(f"  feasibility: {len(rows) - infeasible} feasible, {infeasible} flagged")
    if stale:
        click.echo(
            f"  note: the index's feasibility differs for {', '.join(stale)} (computed by another "
            "version; re-import or resplit to update it)"
        )
