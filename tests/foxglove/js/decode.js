// Test helper: Foxglove's own ROS 2 CDR reader (@foxglove/rosmsg2-serialization) on
// messages given as JSON lines on stdin: {"schemaName":N,"schema":TEXT,"data":BASE64}.
// Prints one JSON line per message: {"ok":true,"message":{...}} or {"ok":false,"error":E}
// (uint64 and int64 as strings, typed arrays as lists). Readers are kept per schema.
"use strict";

const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const readline = require("readline");

const readers = new Map();
function emit(obj) {
  process.stdout.write(
    JSON.stringify(obj, (_key, value) => {
      if (typeof value === "bigint") return value.toString();
      if (ArrayBuffer.isView(value) && !(value instanceof DataView)) return Array.from(value);
      return value;
    }) + "\n",
  );
}

const lines = readline.createInterface({ input: process.stdin, crlfDelay: Infinity });
lines.on("line", (line) => {
  if (!line) return;
  try {
    const { schemaName, schema, data } = JSON.parse(line);
    let reader = readers.get(schemaName);
    if (!reader) {
      reader = new MessageReader(parse(schema, { ros2: true }));
      readers.set(schemaName, reader);
    }
    emit({ ok: true, message: reader.readMessage(Buffer.from(data, "base64")) });
  } catch (err) {
    emit({ ok: false, error: String(err && err.message) });
  }
});
