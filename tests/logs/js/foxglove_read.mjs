// Read a maggibot MCAP log the way the Foxglove apps (Foxglove, Lichtblick) do, and print JSON.
//
//   node foxglove_read.mjs LOG.mcap [--deps NODE_MODULES] [--print TOPIC]... [--seek NS]...
//
// (a) A forward read of every message with @mcap/core's McapIndexedReader (CRCs validated), each
//     decoded with protobufjs from the FileDescriptorSet its channel's schema carries; any decode
//     error, or a message that does not re-encode to its own bytes, fails the run (exit 1).
// (b) For each --seek time [ns], the messages a seek shows: for every topic on its own, the latest
//     message with log time <= the seek time (a reverse read ending there, first message), as
//     Lichtblick's McapIndexedIterableSource.getBackfillMessages asks for them.
//
// Output: {"versions", "counts": {topic: n}, "schemas": {topic: name}, "metadata": [names],
// "attachments": [names], "messages": {topic: [{logTime, publishTime, message}]} (the --print
// topics), "seeks": [{"time", "messages": [{topic, logTime, message}]}]}. Times are strings (ns);
// messages are protobufjs toObject(..., {keepCase, defaults, longs: String}).
// The dependencies (package.json, package-lock.json beside this file) are installed outside the
// repository tree: `npm ci` in build/js (see .ci/run), or the folder given by --deps.

import { readFileSync } from "node:fs";
import { open } from "node:fs/promises";
import { createRequire } from "node:module";
import path from "node:path";
import { fileURLToPath } from "node:url";

const HERE = path.dirname(fileURLToPath(import.meta.url));

function parseArgs(argv) {
  const args = { file: undefined, deps: path.resolve(HERE, "../../../build/js/node_modules"), print: [], seeks: [] };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const value = () => {
      if (i + 1 >= argv.length) throw new Error(`${a} needs a value`);
      return argv[++i];
    };
    if (a === "--deps") args.deps = path.resolve(value());
    else if (a === "--print") args.print.push(value());
    else if (a === "--seek") {
      const v = value();
      if (!/^\d+$/.test(v)) throw new Error(`--seek wants a time in ns (a whole number >= 0), got ${v}`);
      args.seeks.push(BigInt(v));
    } else if (a.startsWith("--")) throw new Error(`unknown option ${a}`);
    else if (args.file === undefined) args.file = a;
    else throw new Error(`one log file only (got ${args.file} and ${a})`);
  }
  if (args.file === undefined) throw new Error("usage: foxglove_read.mjs LOG.mcap [--deps DIR] [--print TOPIC]... [--seek NS]...");
  return args;
}

/** The packages, resolved in the installed node_modules folder (not next to this script). */
function loadDeps(nodeModules) {
  const require = createRequire(path.join(nodeModules, "noop.js"));
  // read package.json as a file: @mcap/core's "exports" do not export it
  const version = (name) => JSON.parse(readFileSync(path.join(nodeModules, name, "package.json"), "utf8")).version;
  const protobufjs = require("protobufjs");
  require("protobufjs/ext/descriptor"); // installs Root.fromDescriptor
  return {
    mcap: require("@mcap/core"),
    protobufjs,
    zstd: require("@lichtblick/wasm-zstd"),
    versions: Object.fromEntries(
      ["@mcap/core", "protobufjs", "@lichtblick/wasm-zstd"].map((n) => [n, version(n)]),
    ),
  };
}

/** IReadable of @mcap/core over a file handle. */
function fileReadable(handle, size) {
  return {
    size: async () => size,
    read: async (offset, length) => {
      if (offset + length > size) throw new Error(`read past the end: ${offset}+${length} > ${size}`);
      const buf = new Uint8Array(Number(length));
      let done = 0;
      while (done < buf.length) {
        const { bytesRead } = await handle.read(buf, done, buf.length - done, Number(offset) + done);
        if (bytesRead === 0) throw new Error(`unexpected end of file at ${Number(offset) + done}`);
        done += bytesRead;
      }
      return buf;
    },
  };
}

const TO_OBJECT = { keepCase: true, defaults: true, longs: String, enums: Number, bytes: String };

/** Per channel id: {topic, schemaName, decode(bytes) -> plain object}; throws on anything odd. */
function decoders(reader, protobufjs) {
  const byId = new Map();
  for (const [id, channel] of reader.channelsById) {
    const schema = reader.schemasById.get(channel.schemaId);
    if (schema === undefined) throw new Error(`channel ${channel.topic}: no schema ${channel.schemaId}`);
    if (schema.encoding !== "protobuf" || channel.messageEncoding !== "protobuf") {
      throw new Error(`channel ${channel.topic}: encodings ${schema.encoding}/${channel.messageEncoding}, not protobuf`);
    }
    const root = protobufjs.Root.fromDescriptor(schema.data, { keepCase: true });
    root.resolveAll();
    const type = root.lookupType(schema.name);
    const decode = (data, where) => {
      let msg;
      try {
        msg = type.decode(data);
      } catch (err) {
        throw new Error(`${channel.topic} ${where}: cannot decode as ${schema.name}: ${err.message}`);
      }
      const again = type.encode(msg).finish();
      if (Buffer.compare(Buffer.from(again), Buffer.from(data)) !== 0) {
        throw new Error(
          `${channel.topic} ${where}: ${schema.name} re-encodes to ${again.length} bytes, not its own ${data.length}`,
        );
      }
      return type.toObject(msg, TO_OBJECT);
    };
    byId.set(id, { topic: channel.topic, schemaName: schema.name, decode });
  }
  return byId;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const { mcap, protobufjs, zstd, versions } = loadDeps(args.deps);
  await zstd.isLoaded;
  const decompressHandlers = {
    zstd: (buffer, decompressedSize) => new Uint8Array(zstd.decompress(buffer, Number(decompressedSize))),
  };
  const handle = await open(args.file, "r");
  try {
    const { size } = await handle.stat();
    const reader = await mcap.McapIndexedReader.Initialize({
      readable: fileReadable(handle, BigInt(size)),
      decompressHandlers,
    });
    const chans = decoders(reader, protobufjs);
    const counts = {};
    const schemas = {};
    for (const c of chans.values()) {
      counts[c.topic] = 0;
      schemas[c.topic] = c.schemaName;
    }
    const printed = Object.fromEntries(args.print.map((t) => [t, []]));
    let last = -1n;
    for await (const m of reader.readMessages({ validateCrcs: true })) {
      const c = chans.get(m.channelId);
      if (c === undefined) throw new Error(`message on unknown channel ${m.channelId}`);
      if (m.logTime < last) throw new Error(`${c.topic}: log time ${m.logTime} before ${last} in a forward read`);
      last = m.logTime;
      const obj = c.decode(m.data, `at ${m.logTime}`);
      counts[c.topic] += 1;
      if (c.topic in printed) {
        printed[c.topic].push({ logTime: String(m.logTime), publishTime: String(m.publishTime), message: obj });
      }
    }
    const metadata = [];
    for await (const md of reader.readMetadata()) metadata.push(md.name);
    const attachments = [];
    for await (const a of reader.readAttachments({ validateCrcs: true })) attachments.push(a.name);

    const topics = [...new Set([...chans.values()].map((c) => c.topic))].sort();
    const seeks = [];
    for (const t of args.seeks) {
      const shown = [];
      for (const topic of topics) {
        for await (const m of reader.readMessages({ endTime: t, topics: [topic], reverse: true, validateCrcs: false })) {
          const c = chans.get(m.channelId);
          shown.push({ topic: c.topic, logTime: m.logTime, message: c.decode(m.data, `seek ${t}`) });
          break;
        }
      }
      shown.sort((a, b) => (a.logTime < b.logTime ? -1 : a.logTime > b.logTime ? 1 : 0));
      seeks.push({ time: String(t), messages: shown.map((s) => ({ ...s, logTime: String(s.logTime) })) });
    }
    process.stdout.write(
      JSON.stringify({ versions, counts, schemas, metadata, attachments, messages: printed, seeks }) + "\n",
    );
  } finally {
    await handle.close();
  }
}

main().catch((err) => {
  process.stderr.write(`foxglove_read: ${err && err.message ? err.message : err}\n`);
  process.exit(1);
});
