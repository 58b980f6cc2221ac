// Reads an MCAP file with the reference TypeScript libraries and decodes every message through
// its recorded omgidl schema, as Foxglove does when it opens the file. Prints a JSON summary;
// exits non-zero on any error. Usage: node read_mcap.mjs FILE.mcap
import { readFile } from "node:fs/promises";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import omgidlParser from "@foxglove/omgidl-parser";
import omgidlSerialization from "@foxglove/omgidl-serialization";

const { parseIDL } = omgidlParser;  // CommonJS packages: named exports through the default one
const { MessageReader } = omgidlSerialization;

const path = process.argv[2];
if (!path) {
  console.error("usage: node read_mcap.mjs FILE.mcap");
  process.exit(2);
}
const bytes = new Uint8Array(await readFile(path));
const decompressHandlers = await loadDecompressHandlers();

const readers = new Map();  // schema id -> MessageReader
function readerFor(schema) {
  if (!readers.has(schema.id)) {
    if (schema.encoding !== "omgidl") throw new Error(`schema ${schema.name}: encoding ${schema.encoding}`);
    const definitions = parseIDL(new TextDecoder().decode(schema.data));
    readers.set(schema.id, new MessageReader(schema.name, definitions));
  }
  return readers.get(schema.id);
}

// 1. The indexed reader: summary, chunk indexes and message indexes.
const readable = {
  size: async () => BigInt(bytes.length),
  read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
};
const indexed = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const counts = {};
let decoded = 0;
const firstSample = {};
for await (const message of indexed.readMessages()) {
  const channel = indexed.channelsById.get(message.channelId);
  const schema = indexed.schemasById.get(channel.schemaId);
  if (channel.messageEncoding !== "cdr") throw new Error(`channel ${channel.topic}: encoding ${channel.messageEncoding}`);
  const value = readerFor(schema).readMessage(message.data);
  if (value === undefined || value === null) throw new Error(`${channel.topic}: message decoded to nothing`);
  counts[channel.topic] = (counts[channel.topic] ?? 0) + 1;
  firstSample[channel.topic] ??= value;
  decoded += 1;
}
const statistics = indexed.statistics;
for (const [channelId, count] of statistics.channelMessageCounts) {
  const topic = indexed.channelsById.get(channelId).topic;
  if (BigInt(counts[topic] ?? 0) !== count) throw new Error(`${topic}: statistics say ${count}, read ${counts[topic]}`);
}

// 2. The streaming reader over the same bytes (what a reader of a growing file does).
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
let streamed = 0;
for (let record; (record = stream.nextRecord()); ) if (record.type === "Message") streamed += 1;
if (!stream.done()) throw new Error("stream reader did not reach the footer");
if (streamed !== decoded) throw new Error(`stream reader read ${streamed} messages, indexed reader ${decoded}`);

const state = firstSample["trep/plant/state"];
console.log(JSON.stringify({
  decoded,
  counts,
  chunk_indexes: indexed.chunkIndexes.length,
  first_state_seq: state ? Number(state.seq) : null,
  first_state_q: state ? Array.from(state.q) : null,
}));
