"""A real client opens the shards whole: tests/node/decode_shard.mjs reads a freshly rendered
dataset with the MCAP and protobuf libraries Foxglove uses (@mcap/core, @mcap/support,
protobufjs), parses every channel's schema and decodes every message, and its values are
the Python reader's.

Needs Node and ``npm ci`` in tests/node (``scripts/setup.sh --dev`` does both). Without the
``node`` executable the test fails, unless ``SIMXR_SKIP_NODE=1`` says this machine has none.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from click.testing import CliRunner

from simxr_data import Dataset
from simxr_data.cli import main as cli
from simxr_data.render import RenderConfig, render_dataset
from simxr_data.shards.index import read_index, topics
from tests.conftest import SHARED

NODE_DIR = Path(__file__).resolve().parents[2] / "node"
SKIP_ENV = "SIMXR_SKIP_NODE"
SEQUENCES, FRAMES = 2, 3
ADT_SAMPLE = SHARED / "data" / "adt_sample"


@pytest.fixture(scope="module")
def node() -> str:
    """The node executable, with tests/node's packages installed (module doc)."""
    node = shutil.which("node")
    if node is None:
        if os.environ.get(SKIP_ENV) == "1":
            pytest.skip(f"no node executable ({SKIP_ENV}=1)")
        pytest.fail(
            f"node is not installed: run scripts/setup.sh --dev (or set {SKIP_ENV}=1 on a machine without Node)"
        )
    if not (NODE_DIR / "node_modules" / "@mcap" / "core").is_dir():
        pytest.fail("tests/node has no node_modules: run scripts/setup.sh --dev (npm ci in tests/node)")
    return node


def _decode_with_node(node: str, path: Path) -> dict:
    """decode_shard.mjs's summary of the shards at ``path``, asserting it found no error."""
    proc = subprocess.run(
        [node, str(NODE_DIR / "decode_shard.mjs"), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.stdout, proc.stderr
    summary = json.loads(proc.stdout)
    assert proc.returncode == 0 and summary["errors"] == [], summary["errors"] or proc.stderr
    return summary


@pytest.fixture(scope="module")
def rendered(node, tmp_path_factory) -> Path:
    """A fresh dataset: two shards of one sequence of three frames, masks and depth."""
    out = tmp_path_factory.mktemp("client") / "ds"
    render_dataset(
        RenderConfig(
            out=out,
            sequences=SEQUENCES,
            frames_per_sequence=FRAMES,
            sequences_per_shard=1,
            masks=True,
            depth=True,
            render_size=(160, 120),
            progress=False,
        )
    )
    return out


def test_every_schema_parses_and_every_message_decodes(node, rendered):
    summary = _decode_with_node(node, rendered)
    ds = Dataset(rendered)
    rows = read_index(rendered)
    assert summary["shards"] == SEQUENCES
    assert summary["messages"] == sum(r["shard_messages"] for r in rows)
    expected = topics(list(ds.cameras), masks=True, depth=True)
    assert sorted(summary["topics"]) == sorted(expected)
    per_schema: dict[str, int] = {}
    for topic, t in summary["topics"].items():
        assert t["schemaEncoding"] == "protobuf" and t["messageEncoding"] == "protobuf", topic
        assert t["messages"] == (SEQUENCES if topic == "/sequence" else SEQUENCES * FRAMES), topic
        per_schema[t["schema"]] = per_schema.get(t["schema"], 0) + t["messages"]
    assert {t["schema"] for topic, t in summary["topics"].items() if not topic.startswith("/cam")} >= {
        "simxr.Sequence",
        "simxr.BodyState",
        "simxr.Visibility",
        "simxr.Randomization",
    }
    assert summary["passed"] == per_schema  # every message passed its schema's check


def test_the_client_reads_the_python_values(node, rendered):
    """The first message of each project topic, as Node decodes it, holds exactly the
    numbers the Python reader returns (doubles round-trip through both)."""
    first = _decode_with_node(node, rendered / "shard-00000.mcap")["first"]
    ds = Dataset(rendered)
    (seq,) = [r["sequence"] for r in read_index(rendered) if r["shard"] == "shard-00000.mcap"]
    info, frame = ds.info(seq), ds.frame(seq, 0)
    sequence = first["/sequence"]
    assert sequence["sequence"] == seq and sequence["fps"] == info["fps"]
    assert [[p["x"], p["y"], p["z"]] for p in sequence["skeleton_offsets"]] == info["skeleton_offsets"]
    assert sequence["T_head_headset"]["row_major"] == [x for row in info["T_head_headset"] for x in row]
    assert [c["label"] for c in sequence["cameras"]] == list(ds.cameras)
    body = first["/body/state"]
    assert [[p["x"], p["y"], p["z"]] for p in body["joint_positions"]] == frame.joints.tolist()
    assert [[q["x"], q["y"], q["z"], q["w"]] for q in body["local_quats_xyzw"]] == frame.local_quats.tolist()
    cams = {c["camera"]: c for c in first["/visibility"]["cameras"]}
    for v, label in enumerate(ds.cameras):
        assert [[p["x"], p["y"]] for p in cams[label]["uv"]] == frame.uv[v].tolist()
        assert cams[label]["visible"] == frame.visible[v].tolist()
    assert first["/randomization"] == frame.randomization


@pytest.mark.skipif(not ADT_SAMPLE.is_dir(), reason="../shared/data/adt_sample not present")
def test_real_data_shards_decode_too(node, tmp_path):
    """adt-shards' shards: /sequence with the real-data fields, /randomization as simxr.FrameSource."""
    out = tmp_path / "adt"
    result = CliRunner().invoke(cli, ["adt-shards", str(ADT_SAMPLE), "--rig", "aria", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = _decode_with_node(node, out)
    assert summary["topics"]["/randomization"]["schema"] == "simxr.FrameSource"
    assert summary["passed"]["simxr.FrameSource"] == summary["topics"]["/randomization"]["messages"] > 0
    assert sum(summary["passed"].values()) == summary["messages"]
    ds = Dataset(out)
    (seq,) = ds.sequence_ids
    info, first = ds.info(seq), summary["first"]
    assert first["/randomization"] == ds.frame(seq, 0).randomization
    assert first["/sequence"]["source"] == "adt" and first["/sequence"]["vrs_frames"] == info["vrs_frames"]
    assert {t["camera"]: t["turns"] for t in first["/sequence"]["image_quarter_turns"]} == info["image_quarter_turns"]
