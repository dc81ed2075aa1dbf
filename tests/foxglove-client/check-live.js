// Connects the official Foxglove WebSocket client (@foxglove/ws-protocol, the client
// Lichtblick and the older Foxglove apps are built on) to a `sailbench sail --live` server,
// offering only `foxglove.websocket.v1`, and checks what a Foxglove panel needs: serverInfo
// with the `time` capability, the advertised channels, decoded messages and the server's time.
//
// Usage: node check-live.js ws://127.0.0.1:PORT
// Prints one JSON line with what it saw and exits 0, or prints why and exits 1. Gives up
// after 60 s.
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const url = process.argv[2];
if (!url) {
  console.error("usage: node check-live.js ws://HOST:PORT");
  process.exit(2);
}

const WANT_TOPICS = ["env/pose", "rudder/cmd", "power/energy", "/tf", "/pool"];
const WANT_POSES = 20;
const WANT_TIMES = 20;

function fail(why) {
  console.error(`check-live: ${why}`);
  process.exit(1);
}

const timer = setTimeout(() => fail(`timed out; saw ${JSON.stringify(seen())}`), 60_000);

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = new Map();
const subscribed = new Map();
let serverInfo = null;
const poses = [];
const times = [];

function seen() {
  return {
    protocol: ws.protocol,
    serverInfo,
    channels: [...channels.keys()],
    poses: poses.length,
    times: times.length,
    firstTimeNs: times.length ? String(times[0]) : null,
    lastTimeNs: times.length ? String(times[times.length - 1]) : null,
    lastPoseNs: poses.length ? String(poses[poses.length - 1].timeNs) : null,
  };
}

function done() {
  if (!serverInfo || poses.length < WANT_POSES || times.length < WANT_TIMES) {
    return;
  }
  for (let i = 1; i < times.length; i++) {
    if (times[i] < times[i - 1]) fail(`time went back: ${times[i - 1]} then ${times[i]}`);
  }
  for (let i = 1; i < poses.length; i++) {
    if (poses[i].timeNs <= poses[i - 1].timeNs) fail("pose log times do not go forward");
  }
  // The server's time is the messages' clock: the last time sent covers the poses before it.
  const lastTime = times[times.length - 1];
  const before = poses.filter((p) => p.timeNs <= lastTime).length;
  if (before === 0) fail(`no pose at or before the last server time ${lastTime}`);
  clearTimeout(timer);
  console.log(JSON.stringify(seen()));
  client.close();
  process.exit(0);
}

client.on("error", (e) => fail(`client error: ${e && e.message ? e.message : e}`));
client.on("close", (e) => fail(`closed before done (code ${e && e.code}); saw ${JSON.stringify(seen())}`));
client.on("open", () => {
  if (ws.protocol !== "foxglove.websocket.v1") {
    fail(`server chose subprotocol '${ws.protocol}', expected foxglove.websocket.v1`);
  }
});
client.on("serverInfo", (info) => {
  serverInfo = { name: info.name, capabilities: info.capabilities };
  if (!info.capabilities.includes("time")) {
    fail(`serverInfo lacks the time capability: ${JSON.stringify(info.capabilities)}`);
  }
});
client.on("advertise", (list) => {
  for (const c of list) {
    channels.set(c.topic, c);
    if (c.topic === "env/pose" && c.encoding !== "json") fail(`env/pose encoding ${c.encoding}`);
  }
  if (WANT_TOPICS.every((t) => channels.has(t)) && subscribed.size === 0) {
    for (const t of ["env/pose", "power/energy"]) {
      subscribed.set(client.subscribe(channels.get(t).id), t);
    }
  }
});
client.on("time", ({ timestamp }) => {
  times.push(timestamp);
  done();
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = subscribed.get(subscriptionId);
  if (!topic) fail(`message for unknown subscription ${subscriptionId}`);
  const text = new TextDecoder().decode(data);
  let msg;
  try {
    msg = JSON.parse(text);
  } catch (e) {
    fail(`${topic} message is not JSON: ${text.slice(0, 80)}`);
  }
  if (BigInt(msg.header.time_ns) !== timestamp) {
    fail(`${topic}: header time ${msg.header.time_ns} != log time ${timestamp}`);
  }
  if (topic === "env/pose") {
    if (typeof msg.x_m !== "number" || msg.x_m < 0 || msg.x_m > 8) fail(`pose x ${msg.x_m}`);
    poses.push({ timeNs: timestamp });
  }
  done();
});
