// Decode every message of simxr shards as Foxglove does: the MCAP reader of @mcap/core, the
// decompressors of @mcap/support, each channel's schema (a protobuf FileDescriptorSet) parsed
// by protobufjs (Root.fromDescriptor, as @mcap/support's protobufFromBinaryDescriptor) and
// every message decoded with it, then checked for sense (see CHECKS).
//
//   node decode_shard.mjs SHARD_OR_DATASET_DIR ...
//
// Prints one JSON summary on stdout: shards, messages, per topic its schema name and
// encodings and message count, per schema how many messages passed its check, the first
// message of each project topic (/sequence, /body/state, /visibility, /randomization) as
// decoded, and errors (at most 50). Exit status 1 if any error.

import { readdir, open, stat } from "node:fs/promises";
import { join } from "node:path";

import { McapIndexedReader } from "@mcap/core";
import { FileHandleReadable } from "@mcap/nodejs";
import { loadDecompressHandlers, protobufFromBinaryDescriptor } from "@mcap/support";

const PNG_MAGIC = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
const JOINTS = 24;
const PROJECT_TOPICS = ["/sequence", "/body/state", "/visibility", "/randomization"];
const errors = [];
const passed = {};
const first = {};

function fail(where, problem) {
  if (errors.length < 50) errors.push(`${where}: ${problem}`);
}

function expect(where, ok, problem) {
  if (!ok) fail(where, problem);
  return ok;
}

function unitQuaternion(q) {
  const n = Math.hypot(q.x, q.y, q.z, q.w);
  return Math.abs(n - 1) < 1e-6;
}

function pngSize(bytes) {
  // the IHDR chunk follows the signature: width and height, big-endian, at bytes 16..23
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  return [view.getUint32(16), view.getUint32(20)];
}

function isPng(bytes) {
  return bytes.length > 24 && PNG_MAGIC.every((b, i) => bytes[i] === b);
}

function matrix4(m) {
  return m && m.row_major.length === 16 && Math.abs(m.row_major[15] - 1) < 1e-12;
}

// Per schema: a check of one decoded message (a plain object from protobufjs's toObject with
// defaults; field names as in the schema, since Root.fromDescriptor keeps them).
const CHECKS = {
  "foxglove.CompressedImage": (m) => m.format === "png" && isPng(m.data) && pngSize(m.data).every((s) => s > 0),
  "foxglove.CameraCalibration": (m) => m.K.length === 9 && m.P.length === 12 && m.width > 0 && m.height > 0,
  "foxglove.RawImage": (m) => m.encoding === "16UC1" && m.data.length === m.step * m.height && m.step === 2 * m.width,
  "foxglove.ImageAnnotations": (m) => m.points.every((p) => p.points.length > 0 && p.points.length <= JOINTS),
  "foxglove.PoseInFrame": (m) => m.frame_id === "world" && unitQuaternion(m.pose.orientation),
  "foxglove.FrameTransforms": (m) => m.transforms.length > 1 && m.transforms.every((t) => unitQuaternion(t.rotation)),
  "foxglove.PosesInFrame": (m) => m.poses.length === JOINTS && m.poses.every((p) => unitQuaternion(p.orientation)),
  "foxglove.SceneUpdate": (m) =>
    m.entities.length === 1 &&
    m.entities[0].frame_id === "world" &&
    m.entities[0].lines.length === 1 &&
    m.entities[0].lines[0].points.length === 2 * (JOINTS - 1) &&
    m.entities[0].spheres.length === JOINTS,
  "simxr.BodyState": (m) =>
    m.local_quats_xyzw.length === JOINTS &&
    m.local_quats_xyzw.every(unitQuaternion) &&
    m.joint_positions.length === JOINTS &&
    Number.isFinite(m.root_translation.z),
  "simxr.Visibility": (m) =>
    m.cameras.length > 0 &&
    m.cameras.every(
      (c) =>
        c.camera.length > 0 &&
        [c.uv, c.in_frame, c.visible, c.visible_depth, c.range].every((a) => a.length === JOINTS) &&
        c.visible.every((v, j) => !v || c.in_frame[j]),
    ),
  "simxr.Randomization": (m) => "drawn_for" in m && m.outfit && m.lighting && m.sensor && m.background,
  "simxr.FrameSource": (m) => m.source.length > 0 && m.vrs_frame !== undefined,
  "simxr.Sequence": (m) =>
    m.joint_names.length === JOINTS &&
    m.skeleton_offsets.length === JOINTS &&
    m.fps > 0 &&
    m.frames > 0 &&
    matrix4(m.T_head_headset) &&
    m.cameras.length > 0 &&
    m.cameras.every((c) => c.params.length > 0 && c.image_size.length === 2 && matrix4(c.T_headset_camera)),
};

async function shardsOf(path) {
  if ((await stat(path)).isDirectory()) {
    const names = (await readdir(path)).filter((n) => /^shard-\d+\.mcap$/.test(n)).sort();
    return names.map((n) => join(path, n));
  }
  return [path];
}

async function decodeShard(path, decompressHandlers, summary) {
  const handle = await open(path, "r");
  try {
    const reader = await McapIndexedReader.Initialize({ readable: new FileHandleReadable(handle), decompressHandlers });
    const types = new Map();
    for (const [id, channel] of reader.channelsById) {
      const schema = reader.schemasById.get(channel.schemaId);
      const where = `${path} ${channel.topic}`;
      const topic = (summary.topics[channel.topic] ??= {
        schema: schema?.name,
        schemaEncoding: schema?.encoding,
        messageEncoding: channel.messageEncoding,
        messages: 0,
      });
      if (topic.schema !== schema?.name) fail(where, `schema ${schema?.name}, another shard has ${topic.schema}`);
      if (!expect(where, schema?.encoding === "protobuf", `schema encoding ${schema?.encoding}`)) continue;
      expect(where, channel.messageEncoding === "protobuf", `message encoding ${channel.messageEncoding}`);
      try {
        const root = protobufFromBinaryDescriptor(schema.data);
        root.resolveAll();
        types.set(id, root.lookupType(schema.name));
      } catch (err) {
        fail(where, `schema ${schema.name} does not parse: ${err}`);
      }
    }
    for await (const message of reader.readMessages()) {
      summary.messages += 1;
      const channel = reader.channelsById.get(message.channelId);
      summary.topics[channel.topic].messages += 1;
      const type = types.get(message.channelId);
      if (type === undefined) continue;
      const where = `${path} ${channel.topic} @${message.logTime}`;
      let decoded;
      try {
        decoded = type.toObject(type.decode(message.data), { defaults: true, longs: Number, bytes: Uint8Array });
      } catch (err) {
        fail(where, `does not decode: ${err}`);
        continue;
      }
      if (PROJECT_TOPICS.includes(channel.topic) && !(channel.topic in first)) first[channel.topic] = decoded;
      const name = type.fullName.replace(/^\./, "");
      let ok = false;
      try {
        ok = CHECKS[name] !== undefined && Boolean(CHECKS[name](decoded));
      } catch (err) {
        fail(where, `${name}: check raised ${err}`);
        continue;
      }
      if (expect(where, ok, CHECKS[name] ? `${name} fails its check` : `no check for ${name}`)) {
        passed[name] = (passed[name] ?? 0) + 1;
      }
    }
  } finally {
    await handle.close();
  }
}

async function main(paths) {
  if (paths.length === 0) {
    console.error("usage: node decode_shard.mjs SHARD_OR_DATASET_DIR ...");
    process.exit(2);
  }
  const decompressHandlers = await loadDecompressHandlers();
  const summary = { shards: 0, messages: 0, topics: {}, passed, first, errors };
  for (const path of paths) {
    for (const shard of await shardsOf(path)) {
      summary.shards += 1;
      try {
        await decodeShard(shard, decompressHandlers, summary);
      } catch (err) {
        fail(shard, `cannot read: ${err}`);
      }
    }
  }
  console.log(JSON.stringify(summary, null, 1));
  process.exit(errors.length ? 1 : 0);
}

await main(process.argv.slice(2));
