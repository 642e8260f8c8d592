// Writes the records of write_cdr_dump.py as an MCAP file with the reference writer (@mcap/core
// from the npm registry): ros2msg/cdr or ros1msg/ros1 channels, chunks compressed by the
// zstd or lz4 command (their frame formats are MCAP's), or not at all.
// usage: node write_mcap.mjs <in.dump> <out.mcap> none|zstd|lz4 [chunk_bytes]
import { execFileSync } from "node:child_process";
import { openSync, readFileSync, writeSync, closeSync } from "node:fs";
import { createRequire } from "node:module";

const require = createRequire(process.env.PIPESCAN_NODE_MODULES + "/");
const { McapWriter } = require("@mcap/core");

const [input, output, compression, chunkBytes] = process.argv.slice(2);
const fd = openSync(output, "w");
let pos = 0n;
const writable = {
  write: async (buf) => {
    writeSync(fd, buf);
    pos += BigInt(buf.byteLength);
  },
  position: () => pos,
};
const compressChunk =
  compression === "none"
    ? undefined
    : (data) => ({
        compression,
        compressedData: new Uint8Array(execFileSync(compression, ["-c", "-q"], { input: data })),
      });
const writer = new McapWriter({ writable, chunkSize: Number(chunkBytes ?? 1 << 20), compressChunk });
await writer.start({ profile: "ros2", library: "pipescan-test" });
const schemas = new Map();
const channels = new Map();
const dump = readFileSync(input);
let at = 0;
let sequence = 0;
while (at < dump.length) {
  const hl = dump.readUInt32LE(at);
  const head = JSON.parse(dump.subarray(at + 4, at + 4 + hl).toString());
  const dl = dump.readUInt32LE(at + 4 + hl);
  const data = dump.subarray(at + 8 + hl, at + 8 + hl + dl);
  at += 8 + hl + dl;
  if (!schemas.has(head.type))
    schemas.set(head.type, await writer.registerSchema({ name: head.type, encoding: head.schema_encoding,
                                                         data: new TextEncoder().encode(head.definition) }));
  if (!channels.has(head.topic))
    channels.set(head.topic, await writer.registerChannel({ topic: head.topic, schemaId: schemas.get(head.type),
                                                            messageEncoding: head.message_encoding,
                                                            metadata: new Map() }));
  const t = BigInt(head.ns);
  await writer.addMessage({ channelId: channels.get(head.topic), sequence: sequence++, logTime: t, publishTime: t,
                            data: new Uint8Array(data) });
}
await writer.end();
closeSync(fd);
