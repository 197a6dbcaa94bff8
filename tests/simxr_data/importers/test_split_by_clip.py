"""The library's split is by source clip: no test sequence shares a clip with a training sequence."""

from __future__ import annotations

from simxr_data.importers.import_motions import import_motions
from simxr_data.library import MotionLibrary, assign_split


def test_grouped_split_keeps_each_group_on_one_side_and_is_unchanged_without_groups():
    ids = [f"clip{c:02d}_part{p}" for c in range(20) for p in range(3)]
    groups = {i: i.split("_")[0] for i in ids}
    split = assign_split(ids, seed=0, groups=groups)
    for c in range(20):
        assert len({split[f"clip{c:02d}_part{p}"] for p in range(3)}) == 1
    assert sum(v == "test" for v in split.values()) == 12  # whole clips until a fifth: 4 clips of 3
    assert assign_split(ids, seed=0) == assign_split(ids, seed=0, groups={i: i for i in ids})


def test_cmu_clips_cut_into_pieces_keep_their_pieces_together(tmp_path, cmu_dir):
    lib_dir = tmp_path / "lib"
    files = sorted(cmu_dir.glob("*.bvh"))[:12]
    import_motions("bvh", lib_dir, files, max_frames=60, progress=False)
    rows = list(MotionLibrary(lib_dir).rows())
    by_clip: dict[str, set[str]] = {}
    for r in rows:
        by_clip.setdefault(r["source_file"], set()).add(r["split"])
    assert len(rows) > 2 * len(by_clip)  # every clip cut into several sequences
    assert all(len(sides) == 1 for sides in by_clip.values())
    assert {"train", "test"} <= {r["split"] for r in rows}
