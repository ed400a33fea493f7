// A Foxglove WebSocket client that nobody in this project wrote: @foxglove/ws-protocol's
// FoxgloveClient over the `ws` package, decoding each message from its advertised ros2msg schema
// with @foxglove/rosmsg and @foxglove/rosmsg2-serialization (Foxglove's own CDR reader).
//
//   node client.mjs [--garbage] [--stall] URL OUT.jsonl TOPIC [TOPIC ...]
//
// Connects to URL (retrying until the server is up, for at most CONNECT_TIMEOUT_MS), subscribes to
// each TOPIC as soon as it is advertised, and writes one JSON line per message received:
// {"topic", "log_time_ns", "schema", "message"}; the last line is {"done": true, "counts": {...}}
// when the server closes the connection. Integers beyond 2^53 (int64/uint64) are written as strings.
// --garbage: at the first message received, also send what the protocol does not allow (text that is not JSON, a
// subscription to a channel that does not exist, a binary frame too short to be anything).
// --stall: once subscribed, stop reading from the socket (a client that hangs), until the server closes.
import { createWriteStream } from "node:fs";
import wsProtocol from "@foxglove/ws-protocol";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import { WebSocket } from "ws";

const { FoxgloveClient } = wsProtocol;
const SUBPROTOCOL = "foxglove.sdk.v1"; // what foxglove-sdk's server speaks
const CONNECT_TIMEOUT_MS = 120000;
const RETRY_MS = 200;

const args = process.argv.slice(2);
const flags = new Set(args.filter((arg) => arg.startsWith("--")));
const [url, outPath, ...topics] = args.filter((arg) => !arg.startsWith("--"));
if (!url || !outPath || topics.length === 0) {
  console.error("usage: node client.mjs URL OUT.jsonl TOPIC [TOPIC ...]");
  process.exit(2);
}
const out = createWriteStream(outPath);
const wanted = new Set(topics);
const counts = {};
const started = Date.now();

function json(value) {
  return JSON.stringify(value, (_, v) => (typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? Array.from(v) : v));
}

function connect() {
  const ws = new WebSocket(url, [SUBPROTOCOL]);
  let opened = false;
  ws.on("open", () => { opened = true; });
  let garbageSent = false;
  function sendGarbage() {
    garbageSent = true;
    ws.send("this is not JSON");
    ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 999, channelId: 99999 }] }));
    ws.send(Buffer.from([1, 2, 3]));
  }
  ws.on("error", () => {});
  ws.on("close", () => {
    if (!opened) {
      if (Date.now() - started > CONNECT_TIMEOUT_MS) {
        console.error(`no server at ${url} after ${CONNECT_TIMEOUT_MS} ms`);
        process.exit(1);
      }
      setTimeout(connect, RETRY_MS);
      return;
    }
    out.end(json({ done: true, counts }) + "\n", () => process.exit(0));
  });
  const client = new FoxgloveClient({ ws });
  const bySubscription = new Map();
  client.on("advertise", (channels) => {
    for (const channel of channels) {
      if (!wanted.has(channel.topic)) continue;
      if (channel.encoding !== "cdr" || channel.schemaEncoding !== "ros2msg") {
        console.error(`${channel.topic}: unexpected encoding ${channel.encoding}/${channel.schemaEncoding}`);
        process.exit(1);
      }
      const reader = new MessageReader(parse(channel.schema, { ros2: true }));
      bySubscription.set(client.subscribe(channel.id), { channel, reader });
      counts[channel.topic] = 0;
      console.error(`subscribed to ${channel.topic} (${channel.schemaName})`);
    }
    if (flags.has("--stall") && bySubscription.size === wanted.size) {
      ws._socket.pause();
    }
  });
  client.on("message", ({ subscriptionId, timestamp, data }) => {
    const { channel, reader } = bySubscription.get(subscriptionId);
    const message = reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    counts[channel.topic] += 1;
    if (flags.has("--garbage") && !garbageSent) sendGarbage();
    out.write(json({ topic: channel.topic, log_time_ns: timestamp, schema: channel.schemaName, message }) + "\n");
  });
}

connect();
