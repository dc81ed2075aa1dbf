// Reads a sailbench recording with the official TypeScript MCAP reader (@mcap/core, with the
// chunk decompression of @mcap/support) and decodes every message with the .msg parser and
// CDR reader Foxglove uses for ros2msg channels (@foxglove/rosmsg,
// @foxglove/rosmsg2-serialization). No plugin: these are what Foxglove opens a file with.
// Prints one JSON line: per topic, the message count and the first message's fields; exits
// non-zero when a record or a message does not read (run by tests/recording.rs).
"use strict";

const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers } = require("@mcap/support");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");

function plain(v) {
  if (typeof v === "bigint") return v.toString();
  if (Array.isArray(v) || ArrayBuffer.isView(v)) return Array.from(v, plain);
  if (v && typeof v === "object") {
    return Object.fromEntries(Object.entries(v).map(([k, x]) => [k, plain(x)]));
  }
  return v;
}

async function main() {
  const path = process.argv[2];
  const reader = new McapStreamReader({
    decompressHandlers: await loadDecompressHandlers(),
    validateCrcs: true,
  });
  reader.append(fs.readFileSync(path));
  const schemas = new Map();
  const channels = new Map();
  const topics = {};
  let messages = 0;
  let footer = false;
  for (let rec; (rec = reader.nextRecord()); ) {
    if (rec.type === "Schema") {
      schemas.set(rec.id, rec);
    } else if (rec.type === "Channel") {
      // The summary section repeats the channels: keep the first.
      if (channels.has(rec.id)) continue;
      const schema = schemas.get(rec.schemaId);
      if (schema.encoding !== "ros2msg" || rec.messageEncoding !== "cdr") {
        throw new Error(`${rec.topic}: ${schema.encoding}/${rec.messageEncoding}`);
      }
      const text = new TextDecoder().decode(schema.data);
      const defs = parse(text, { ros2: true });
      channels.set(rec.id, {
        topic: rec.topic,
        schema: schema.name,
        reader: new MessageReader(defs),
      });
      topics[rec.topic] = { schema: schema.name, count: 0, first: null };
    } else if (rec.type === "Message") {
      const ch = channels.get(rec.channelId);
      const msg = ch.reader.readMessage(rec.data);
      if (ch.reader.lastReadHadTrailingBytes()) {
        throw new Error(`${ch.topic}: trailing bytes after message ${messages}`);
      }
      if (BigInt(msg.header.time_ns) !== rec.logTime) {
        throw new Error(`${ch.topic}: header time ${msg.header.time_ns}, log time ${rec.logTime}`);
      }
      const t = topics[ch.topic];
      if (t.count === 0) t.first = plain(msg);
      t.count += 1;
      messages += 1;
    } else if (rec.type === "Footer") {
      footer = true;
    }
  }
  if (!reader.done()) throw new Error(`${reader.bytesRemaining()} bytes left unread`);

  // Then as Foxglove reads a large file: from the summary's chunk indexes and each chunk's
  // message indexes, in log-time order.
  const bytes = fs.readFileSync(path);
  const indexed = await McapIndexedReader.Initialize({
    readable: {
      size: async () => BigInt(bytes.length),
      read: async (offset, size) => bytes.subarray(Number(offset), Number(offset + size)),
    },
    decompressHandlers: await loadDecompressHandlers(),
  });
  let byIndex = 0;
  let last = 0n;
  for await (const m of indexed.readMessages()) {
    if (m.logTime < last) throw new Error(`indexed read: log time ${m.logTime} after ${last}`);
    last = m.logTime;
    byIndex += 1;
  }
  const stats = indexed.statistics;
  console.log(
    JSON.stringify({
      messages,
      footer,
      indexed_messages: byIndex,
      chunk_indexes: indexed.chunkIndexes.length,
      statistics_messages: stats ? stats.messageCount.toString() : null,
      topics,
    }),
  );
}

main().catch((e) => {
  console.error(`check-mcap: ${e && e.stack ? e.stack : e}`);
  process.exit(1);
});
