"""The project topics as protobuf: types derived from dataclasses, values that round-trip
exactly through a shard, both producers' /sequence, older JSON shards, the documented .proto."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from simxr_data.randomize import DomainRandomizer, Randomization
from simxr_data.shards.project_messages import (
    BODY_STATE,
    FRAME_SOURCE,
    SEQUENCE,
    VISIBILITY,
    decode_project_message,
    randomization_type,
    sequence_message,
)
from simxr_data.shards.protobuf_schema import derived_type, proto_text, schema_type
from simxr_data.shards.reader import ShardReader
from simxr_data.shards.writer import ShardWriter

DOCS = Path(__file__).resolve().parents[3] / "docs" / "dataset_format.md"


def _plain(value):
    """What JSON made of a payload: tuples and arrays as lists (the values readers always got)."""
    return json.loads(json.dumps(value, default=lambda v: v.tolist() if isinstance(v, np.ndarray) else v.item()))


def _round_trip(tmp_path: Path, write) -> dict[str, list]:
    """Write messages with ``write(writer)``, commit, read every message back decoded, by topic."""
    path = tmp_path / "shard-00000.mcap"
    with ShardWriter(path) as writer:
        write(writer)
        writer.commit([])
    reader = ShardReader(path)
    out: dict[str, list] = {}
    for topic, _, data in reader.messages(0, 2**62):
        out.setdefault(topic, []).append(reader.decode_project(topic, data))
    reader.close()
    return out


def test_drawn_randomizations_round_trip_exactly(tmp_path):
    rz = DomainRandomizer(7, "frame", photos=(Path("a.png"), Path("b.png")))
    draws = [rz.draw("seq", t) for t in range(4)] + [DomainRandomizer(3).draw("other", 0)]

    def write(writer):
        for t, d in enumerate(draws):
            writer.write_randomization(t, d, t)

    got = _round_trip(tmp_path, write)["/randomization"]
    assert got == [{"frame": t, **_plain(d.to_dict())} for t, d in enumerate(draws)]
    # floats exact: the bits of every colour component come back
    assert got[0]["outfit"]["top"]["colour"] == list(draws[0].outfit.top.colour)


@dataclass(frozen=True)
class _Scene:
    """A draw with a field of each supported kind, as a new part of Randomization might be."""

    name: str
    count: int
    scale: float
    lit: bool
    size: tuple[float, float, float]
    weights: tuple[float, ...]
    ids: tuple[int, ...]
    tags: tuple[str, ...]
    flags: tuple[bool, ...]
    note: str | None
    offset: float | None


@dataclass(frozen=True)
class _Prop:
    kind: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class _ExtraDraw:
    scene: _Scene
    props: tuple[_Prop, ...]
    main_prop: _Prop | None


def test_new_dataclass_fields_just_work(tmp_path):
    """A Randomization with a new nested draw (floats, ints, strs, bools, tuples, tuples of
    dataclasses, optional values) is written and read back without any change to storage."""
    Extended = dataclasses.make_dataclass("Randomization", [("extra", _ExtraDraw)], bases=(Randomization,), frozen=True)
    base = DomainRandomizer(0).draw("s", 1)
    scene = _Scene(
        "kitchen", 3, 0.125, True, (1.0, 2.5, -3.0), (0.1, 0.2), (7, -8), ("a", "b"), (True, False), None, 1e-300
    )
    props = (_Prop("chair", (0.5, 0.0, 0.0)), _Prop("table", (1.0, 1.0, 0.75)))
    values = [
        Extended(**{f.name: getattr(base, f.name) for f in dataclasses.fields(base)}, extra=_ExtraDraw(scene, props, p))
        for p in (None, props[0])
    ]
    got = _round_trip(tmp_path, lambda w: [w.write_randomization(i, v, i) for i, v in enumerate(values)])
    assert got["/randomization"] == [{"frame": i, **_plain(dataclasses.asdict(v))} for i, v in enumerate(values)]
    text = proto_text(randomization_type(Extended))
    assert "message _ExtraDraw {" in text and "optional double offset = 11;" in text
    assert "repeated _Prop props = 2;" in text and "optional _Prop main_prop = 3;" in text


@pytest.mark.parametrize(
    ("hint", "problem"),
    [
        (list[float], "not supported"),
        (dict[str, float], "not supported"),
        (np.ndarray, "not supported"),
        (int | str, "unions"),
        (tuple[float, int], "tuples"),
        (tuple[float, ...] | None, "optional tuples"),
        (tuple[tuple[float, ...], ...], "not supported"),
    ],
)
def test_unsupported_field_types_are_refused_by_name(hint, problem):
    cls = dataclasses.make_dataclass("Odd", [("x", float), ("bad", hint)], frozen=True)
    with pytest.raises(TypeError, match=rf"Odd\.bad: .*{problem}"):
        derived_type(cls)


def test_schemas_are_deterministic_and_self_contained():
    mt = randomization_type(Randomization)
    # the embedded FileDescriptorSet rebuilds the same type in a fresh pool (as readers do)
    again = schema_type(mt.name, mt.schema_data)
    assert again.schema_data == mt.schema_data and again.plan == mt.plan
    for t in (SEQUENCE, BODY_STATE, VISIBILITY, FRAME_SOURCE):
        assert t.name.startswith("simxr.") and t.file.package == "simxr"


def _sequence_payload(adt: bool) -> dict:
    cams = {
        label: {
            "model": "fisheye624",
            "params": [120.5, 60.25, 80.0, *np.linspace(-0.1, 0.1, 12).tolist()],
            "image_size": [160, 120],
            "max_ray_angle": None if label == "cam1" else 1.4,
            "valid_radius": None,
            "T_headset_camera": np.eye(4) + 0.01 * k,
        }
        for k, label in enumerate(("cam0", "cam1"))
    }
    payload = {
        "sequence": "builtin_walk_0000",
        "index": 3,
        "motion_id": "builtin_walk",
        "activity": "walk",
        "split": "train",
        "seed": 0,
        "frame_start": 0,
        "frames": 20,
        "fps": 30.0,
        "skeleton_offsets": np.random.default_rng(0).normal(size=(24, 3)),
        "joint_names": [f"j{i}" for i in range(24)],
        "body": {"model": "anny", "shape": {"age": 0.5, "height": 0.42}},
        "root_scale": 1.0,
        "T_head_headset": np.arange(16.0).reshape(4, 4) / 7.0,
        "render_size": [320, 240],
        "output_size": [160, 120],
        "cameras": cams,
    }
    if adt:
        payload.update(
            {
                "body": {"model": "smpl24-fit", "shape": {}},
                "T_head_headset_measured": np.eye(4),
                "mount_spread": {"m": np.float64(0.003), "deg": 0.5},
                "image_quarter_turns": {"cam0": 1, "cam1": 1},
                "source": "adt",
                "adt_sequence": "Apartment_release_clean_seq131",
                "device_serial": "1WM103600M1292",
                "skeleton": "Skeleton_T",
                "vrs_frames": np.array([4, 5, 6]),
                "device_time_ns": np.array([14588929150000, 14588962483000, 14588995816000]),
                "visibility": "in_frame",
                "fit_error_mm": {"mean": 12.5, "max": 30.25},
            }
        )
    return payload


@pytest.mark.parametrize("adt", [False, True], ids=["rendered", "adt"])
def test_sequence_messages_give_back_what_each_producer_wrote(tmp_path, adt):
    payload = _sequence_payload(adt)
    got = _round_trip(tmp_path, lambda w: w.write_project("/sequence", payload, 0))["/sequence"]
    assert got == [_plain(payload)]


def test_a_sequence_key_the_schema_lacks_is_refused():
    with pytest.raises(ValueError, match="no_such_field"):
        sequence_message({**_sequence_payload(False), "no_such_field": 1})


def test_body_state_and_visibility_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    quats = rng.normal(size=(24, 4))
    state = {
        "frame": 5,
        "root_translation": rng.normal(size=3).tolist(),
        "local_quats_xyzw": (quats / np.linalg.norm(quats, axis=1, keepdims=True)).tolist(),
        "joint_positions": rng.normal(size=(24, 3)).tolist(),
    }
    cameras = {
        c: {
            "uv": rng.uniform(-10, 170, size=(24, 2)).astype(np.float32).tolist(),
            "in_frame": (rng.uniform(size=24) < 0.7).tolist(),
            "visible": (rng.uniform(size=24) < 0.4).tolist(),
            "range": rng.uniform(0.1, 2.0, size=24).tolist(),
            "visible_depth": (rng.uniform(size=24) < 0.3).tolist(),
        }
        for c in ("cam2", "cam0")
    }
    vis = {"frame": 5, "cameras": cameras}

    def write(writer):
        writer.write_project("/body/state", state, 1)
        writer.write_project("/visibility", vis, 1)

    got = _round_trip(tmp_path, write)
    assert got["/body/state"] == [state] and got["/visibility"] == [vis]
    assert list(got["/visibility"][0]["cameras"]) == ["cam2", "cam0"]  # rig order kept


def test_json_shards_of_older_versions_still_read(tmp_path):
    """Shards written before the project topics were protobuf: JSON with a jsonschema schema."""
    path = tmp_path / "old.mcap"
    values = {"frame": 0, "cameras": {"cam0": {"uv": [[1.5, 2.0]], "in_frame": [True], "visible": [False]}}}
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("simxr.Visibility", "jsonschema", b'{"type": "object"}')
        cid = w.register_channel("/visibility", "json", sid)
        w.add_message(cid, 0, json.dumps(values).encode(), 0)
        w.finish()
    reader = ShardReader(path)
    ((topic, _, data),) = list(reader.messages(0, 0))
    assert reader.decode_project(topic, data) == values
    assert decode_project_message(reader.schemas[topic], data) == values
    reader.close()


def test_damaged_messages_raise_value_error():
    with pytest.raises(ValueError, match="simxr.BodyState"):
        decode_project_message(_Schema("simxr.BodyState", "protobuf", BODY_STATE.schema_data), b"\xff\xff\xff")


@dataclass(frozen=True)
class _Schema:
    name: str
    encoding: str
    data: bytes


def test_the_docs_show_each_fixed_type_as_the_code_defines_it():
    docs = DOCS.read_text()
    for t in (SEQUENCE, BODY_STATE, VISIBILITY, FRAME_SOURCE):
        assert f"```proto\n{proto_text(t)}```" in docs, f"docs/dataset_format.md: update the .proto of {t.name}"
