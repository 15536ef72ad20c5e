// Test helper: a misbehaving client of the Foxglove WebSocket protocol. It waits for the
// server's advertisement, then sends FRAMES control frames as fast as the socket takes
// them, alternating one that subscribes to every advertised channel and one that
// unsubscribes them all (subscription ids fresh each time, as a real client's are).
// One JSON object per line on stdout:
//   {"event":"open","protocol":P}   {"event":"advertise","channels":N}
//   {"event":"flooded","frames":N,"seconds":S}   {"event":"close","code":N}
//
// node flood.js --url ws://127.0.0.1:8765 [--frames 10000] [--channels-at-least 1]
//               [--end subscribed|unsubscribed]
// --end: the state the last pair leaves (default unsubscribed: an even number of frames).
"use strict";

const WebSocket = require("ws");

function option(name, fallback) {
  const i = process.argv.indexOf(name);
  return i >= 0 ? process.argv[i + 1] : fallback;
}
const url = option("--url", "ws://127.0.0.1:8765");
const frames = Number(option("--frames", "10000"));
const atLeast = Number(option("--channels-at-least", "1"));
const end = option("--end", "unsubscribed");

function emit(obj) {
  process.stdout.write(JSON.stringify(obj) + "\n");
}

const ws = new WebSocket(url, ["foxglove.sdk.v1", "foxglove.websocket.v1"]);
ws.on("error", (err) => {
  emit({ event: "error", message: String(err && err.message) });
  process.exit(4);
});
ws.on("open", () => emit({ event: "open", protocol: ws.protocol }));
ws.on("close", (code) => {
  emit({ event: "close", code });
  process.exit(0);
});

const channels = new Map();
let started = false;
ws.on("message", (data, isBinary) => {
  if (isBinary) return; // message data of what the last frames left subscribed
  let msg;
  try {
    msg = JSON.parse(data.toString());
  } catch {
    return;
  }
  if (msg.op === "advertise") {
    for (const c of msg.channels) channels.set(c.id, c.topic);
    emit({ event: "advertise", channels: channels.size });
  } else if (msg.op === "unadvertise") {
    for (const id of msg.channelIds) channels.delete(id);
  }
  if (!started && channels.size >= atLeast) {
    started = true;
    flood();
  }
});

function flood() {
  const ids = [...channels.keys()];
  const t0 = process.hrtime.bigint();
  let next = 1;
  let live = [];
  const total = end === "subscribed" ? frames + 1 : frames;
  for (let i = 0; i < total; i++) {
    if (i % 2 === 0) {
      live = ids.map((channelId) => ({ id: next++, channelId }));
      ws.send(JSON.stringify({ op: "subscribe", subscriptions: live }));
    } else {
      ws.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: live.map((s) => s.id) }));
      live = [];
    }
  }
  // Reported once the socket has taken every frame (the kernel, not the server, has them).
  const check = () => {
    if (ws.bufferedAmount > 0) return setTimeout(check, 5);
    const seconds = Number(process.hrtime.bigint() - t0) / 1e9;
    emit({ event: "flooded", frames: total, channels: ids.length, seconds });
  };
  check();
}

process.on("SIGTERM", () => process.exit(0));
process.on("SIGINT", () => process.exit(0));
