// Connects to trep_live_view with Foxglove's reference client (@foxglove/ws-protocol over the
// `ws` package), subscribes to the named topics (or every channel), decodes each sample through
// its advertised omgidl schema (@foxglove/omgidl-serialization), as Foxglove's app does, and
// when the server closes the connection prints a JSON summary (or writes it to --out).
// Usage: node live_view_client.mjs --url ws://127.0.0.1:8765 [--topics T,...|--all]
//        [--keep T,...] [--out FILE] [--connect-timeout S] [--duration S]
// Exits 1 on any error: no connection within the timeout, a sample that does not decode.
import { writeFileSync } from "node:fs";
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
import omgidlParser from "@foxglove/omgidl-parser";
import omgidlSerialization from "@foxglove/omgidl-serialization";

// CommonJS packages: named exports through the default one.
const { FoxgloveClient } = wsProtocol;
const { parseIDL } = omgidlParser;
const { MessageReader } = omgidlSerialization;

function parseArgs(argv) {
  const args = { url: "", topics: [], all: false, keep: [], out: "", connectTimeoutS: 30, durationS: 0 };
  for (let i = 0; i < argv.length; ++i) {
    const next = () => {
      if (i + 1 >= argv.length) throw new Error(`${argv[i]} needs a value`);
      return argv[++i];
    };
    switch (argv[i]) {
      case "--url": args.url = next(); break;
      case "--topics": args.topics = next().split(","); break;
      case "--all": args.all = true; break;
      case "--keep": args.keep = next().split(","); break;
      case "--out": args.out = next(); break;
      case "--connect-timeout": args.connectTimeoutS = Number(next()); break;
      case "--duration": args.durationS = Number(next()); break;
      default: throw new Error(`unknown argument ${argv[i]}`);
    }
  }
  if (!args.url) throw new Error("--url is required");
  if (!args.all && args.topics.length === 0) throw new Error("--topics or --all is required");
  return args;
}

// Plain JSON of a decoded sample: 64-bit integers and typed arrays as numbers and arrays.
function plain(value) {
  if (typeof value === "bigint") return Number(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value !== null && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) out[k] = plain(v);
    return out;
  }
  return value;
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const summary = { serverInfo: null, subprotocol: "", channels: [], counts: {}, first_timestamp_ns: {},
                    last_timestamp_ns: {}, statuses: [], samples: {} };
  const bySubscription = new Map();  // subscription id -> { topic, reader }
  let failure = null;
  let client = null;
  const fail = (error) => {
    failure ??= error;
    client.close();
  };
  // The server may not listen yet (the launcher is starting it): try again until the timeout. The
  // handlers are on before the connection opens: the server speaks first.
  const deadline = Date.now() + args.connectTimeoutS * 1000;
  let ws = null;
  for (;;) {
    ws = new WebSocket(args.url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
    client = new FoxgloveClient({ ws });
    const opened = new Promise((resolve) => {
      client.on("open", () => resolve(true));
      client.on("close", () => resolve(false));
    });
    attach(client);
    if (await opened) break;
    if (Date.now() > deadline) throw new Error(`no connection to ${args.url} within ${args.connectTimeoutS} s`);
    await sleep(50);
  }
  summary.subprotocol = ws.protocol;

  function attach(client) {
    client.on("serverInfo", (info) => { summary.serverInfo = info; });
    client.on("status", (status) => { summary.statuses.push(status); });
    client.on("error", (error) => { if (summary.subprotocol) fail(error); });
    client.on("advertise", (channels) => {
      for (const channel of channels) {
        summary.channels.push({ id: channel.id, topic: channel.topic, encoding: channel.encoding, schemaName: channel.schemaName,
                                schemaEncoding: channel.schemaEncoding, schemaBytes: channel.schema.length });
        if (!args.all && !args.topics.includes(channel.topic)) continue;
        try {
          if (channel.encoding !== "cdr" || channel.schemaEncoding !== "omgidl")
            throw new Error(`${channel.topic}: encoding ${channel.encoding}, schema encoding ${channel.schemaEncoding}`);
          // Subscribed first: parsing the IDL takes tens of ms, and the graph may start meanwhile.
          const sub = { topic: channel.topic, reader: null };
          bySubscription.set(client.subscribe(channel.id), sub);
          sub.reader = new MessageReader(channel.schemaName, parseIDL(channel.schema));
        } catch (error) {
          fail(error);
        }
      }
    });
    client.on("message", ({ subscriptionId, timestamp, data }) => {
      const sub = bySubscription.get(subscriptionId);
      if (!sub) return fail(new Error(`a message for unknown subscription ${subscriptionId}`));
      let value;
      try {
        value = sub.reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
      } catch (error) {
        return fail(new Error(`${sub.topic}: ${error.message}`));
      }
      const t = sub.topic;
      summary.counts[t] = (summary.counts[t] ?? 0) + 1;
      summary.first_timestamp_ns[t] ??= timestamp.toString();
      summary.last_timestamp_ns[t] = timestamp.toString();
      if (args.keep.includes(t)) (summary.samples[t] ??= []).push(plain(value));
    });
  }

  const closed = new Promise((resolve) => client.on("close", resolve));
  if (args.durationS > 0) setTimeout(() => client.close(), args.durationS * 1000);
  await closed;
  if (failure) throw failure;
  for (const topic of args.topics)
    if (!summary.channels.some((c) => c.topic === topic)) throw new Error(`no channel ${topic} was advertised`);
  const text = JSON.stringify(summary);
  if (args.out) writeFileSync(args.out, text);
  else console.log(text);
}

main().then(
  () => process.exit(0),
  (error) => {
    console.error(`live_view_client: ${error.message ?? error}`);
    process.exit(1);
  });
