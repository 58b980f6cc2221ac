// Reads a run's MCAP with the reference TypeScript readers (@mcap/core, @foxglove/omgidl-parser,
// @foxglove/omgidl-serialization), as Foxglove's 3D panel gets it: decodes every trep/viz/scene
// message (foxglove::SceneUpdate) from the log's own schema, and checks each update's robot
// against the trep/plant/state of the same seq: the cart at x_b, link j's box centred between its
// joints and turned by q1+..+qj about Z, the joints and the tip, the entity's timestamp and the
// message's log time the state's stamp_s. Prints a JSON summary; exits 1 on any mismatch.
// Usage: node read_scene.mjs FILE.mcap L1,L2,L3 (the model's link lengths in m)
import { readFile } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import omgidlParser from "@foxglove/omgidl-parser";
import omgidlSerialization from "@foxglove/omgidl-serialization";

const { parseIDL } = omgidlParser;
const { MessageReader } = omgidlSerialization;

const [path, lengthsText] = process.argv.slice(2);
if (!path || !lengthsText) {
  console.error("usage: node read_scene.mjs FILE.mcap L1,L2,L3");
  process.exit(2);
}
const L = lengthsText.split(",").map(Number);
const kTol = 1e-9;
const bytes = new Uint8Array(await readFile(path));
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
const readers = new Map();
let sceneSchema;
function readerFor(schema) {
  if (!readers.has(schema.id)) readers.set(schema.id, new MessageReader(schema.name, parseIDL(new TextDecoder().decode(schema.data))));
  return readers.get(schema.id);
}

const states = new Map();  // seq -> state
const scenes = [];
let sceneBytes = 0;
for await (const message of indexed.readMessages()) {
  const channel = indexed.channelsById.get(message.channelId);
  const schema = indexed.schemasById.get(channel.schemaId);
  if (channel.topic === "trep/plant/state") {
    const s = readerFor(schema).readMessage(message.data);
    states.set(BigInt(s.seq), s);
  } else if (channel.topic === "trep/viz/scene") {
    sceneSchema = schema;
    scenes.push({ value: readerFor(schema).readMessage(message.data), logTime: message.logTime });
    sceneBytes += message.data.length;
  }
}
const problems = [];
const fail = (text) => { if (problems.length < 20) problems.push(text); };
if (!sceneSchema) fail("no trep/viz/scene messages");
else {
  if (sceneSchema.name !== "foxglove::SceneUpdate") fail(`schema name ${sceneSchema.name}`);
  if (sceneSchema.encoding !== "omgidl") fail(`schema encoding ${sceneSchema.encoding}`);
  if (new TextDecoder().decode(sceneSchema.data).includes("#include")) fail("the schema is not self-contained");
}
const near = (a, b) => Math.abs(a - b) <= kTol;
let checked = 0, maxError = 0, referenceFrom;
const seqs = [];
for (const { value, logTime } of scenes) {
  const robot = value.entities.find((e) => e.id === "robot");
  if (!robot) { fail("an update without the robot"); continue; }
  const meta = Object.fromEntries(robot.metadata.map(({ key, value: v }) => [key, v]));
  const seq = BigInt(meta.seq);
  seqs.push(Number(seq));
  const s = states.get(seq);
  if (!s) { fail(`seq ${seq}: no plant state of that seq in the log`); continue; }
  const stampNs = BigInt(robot.timestamp.sec) * 1000000000n + BigInt(robot.timestamp.nsec);
  if (stampNs !== BigInt(Math.round(s.stamp_s * 1e9))) fail(`seq ${seq}: timestamp ${stampNs} ns, state at ${s.stamp_s} s`);
  if (logTime !== stampNs) fail(`seq ${seq}: log time ${logTime}, timestamp ${stampNs}`);
  // Forward kinematics of the planar arm on its own, from the state.
  const joints = [[s.base_x_m, 0]];
  const yaw = [];
  let theta = 0;
  for (let j = 0; j < 3; ++j) {
    theta += s.q[j];
    yaw.push(theta);
    const [x, y] = joints[j];
    joints.push([x + L[j] * Math.cos(theta), y + L[j] * Math.sin(theta)]);
  }
  const err = (a, b) => { const e = Math.abs(a - b); maxError = Math.max(maxError, e); return e <= kTol; };
  const cart = robot.cubes[0];
  if (!err(cart.pose.position.x, s.base_x_m)) fail(`seq ${seq}: cart at ${cart.pose.position.x}, x_b ${s.base_x_m}`);
  for (let j = 0; j < 3; ++j) {
    const link = robot.cubes[1 + j];
    const cx = (joints[j][0] + joints[j + 1][0]) / 2, cy = (joints[j][1] + joints[j + 1][1]) / 2;
    const o = link.pose.orientation;
    const ok = err(link.pose.position.x, cx) && err(link.pose.position.y, cy) && err(o.z, Math.sin(yaw[j] / 2)) &&
               err(o.w, Math.cos(yaw[j] / 2)) && near(o.x, 0) && near(o.y, 0) && err(link.size.x, L[j]);
    if (!ok) fail(`seq ${seq}: link ${j + 1} pose ${JSON.stringify(link.pose)} vs centre (${cx}, ${cy}), yaw ${yaw[j]}`);
    const joint = robot.spheres[j].pose.position;
    if (!(err(joint.x, joints[j][0]) && err(joint.y, joints[j][1]))) fail(`seq ${seq}: joint ${j + 1} at ${JSON.stringify(joint)}`);
  }
  const tip = robot.spheres[3].pose.position;
  if (!(err(tip.x, joints[3][0]) && err(tip.y, joints[3][1]))) fail(`seq ${seq}: tip at ${JSON.stringify(tip)}`);
  const path = value.entities.find((e) => e.id === "tip_path");
  const last = path?.lines[0]?.points.at(-1);
  if (!last || !(err(last.x, joints[3][0]) && err(last.y, joints[3][1]))) fail(`seq ${seq}: the tip path does not end at the tip`);
  // The reference once the plan is known (it is anchored at the first state), then in every update.
  const reference = value.entities.some((e) => e.id === "reference" && e.lines[0].points.length > 1);
  if (reference) referenceFrom ??= Number(seq);
  else if (referenceFrom !== undefined) fail(`seq ${seq}: the reference line is gone`);
  checked += 1;
}
if (referenceFrom === undefined) fail("no update drew the plan's reference");
const steps = seqs.slice(1).map((v, i) => v - seqs[i]);
console.log(JSON.stringify({
  scenes: scenes.length, checked, states: states.size, max_error: maxError,
  reference_from_seq: referenceFrom ?? null, first_seq: seqs[0] ?? null, last_seq: seqs.at(-1) ?? null, seq_steps: [...new Set(steps)],
  mean_bytes: scenes.length ? sceneBytes / scenes.length : 0, problems,
}));
process.exit(problems.length === 0 ? 0 : 1);
