// formation live: draws the world and the robots streamed by `formation-cli serve`, and sends
// the operator's velocity commands. It speaks the server's Foxglove WebSocket protocol
// (foxglove.websocket.v1) like the Foxglove app: subscribe to /robots, /links, /leader/path,
// /leader; advertise /cmd_vel and publish geometry_msgs/Twist JSON on it (binary 0x01 frames).
"use strict";

const $ = (id) => document.getElementById(id);
const canvas = $("view");
const ctx = canvas.getContext("2d");
const decoder = new TextDecoder();
const encoder = new TextEncoder();

const SUBSCRIBE = ["/robots", "/links", "/leader/path", "/leader"];
const CMD_CHANNEL = 1;   // our client channel id
const SEND_PERIOD = 100; // ms between commands while a key or the stick is held

const state = { grid: null, robots: [], links: [], path: [], leader: null, drawPending: false };
const topicsBySub = new Map();
let ws = null;
let advertised = false;

function log(text, level) {
  const div = document.createElement("div");
  div.className = level === 2 ? "e" : level === 1 ? "w" : "";
  div.textContent = text;
  const box = $("log");
  box.prepend(div);
  while (box.childElementCount > 4) box.lastElementChild.remove();
}

// --- the world: a foxglove.Grid with cells [occupancy, r, g, b, a], row 0 at the bottom
function loadGrid(grid) {
  const raw = atob(grid.data);
  const cols = grid.column_count, stride = grid.cell_stride, rowStride = grid.row_stride;
  const rows = Math.floor(raw.length / rowStride);
  const off = {};
  for (const f of grid.fields) off[f.name] = f.offset;
  const img = new ImageData(cols, rows);
  for (let r = 0; r < rows; r++) {
    for (let c = 0; c < cols; c++) {
      const i = r * rowStride + c * stride;
      const o = ((rows - 1 - r) * cols + c) * 4; // image row 0 is the top
      img.data[o] = raw.charCodeAt(i + off.red);
      img.data[o + 1] = raw.charCodeAt(i + off.green);
      img.data[o + 2] = raw.charCodeAt(i + off.blue);
      img.data[o + 3] = 255;
    }
  }
  const bitmap = document.createElement("canvas");
  bitmap.width = cols; bitmap.height = rows;
  bitmap.getContext("2d").putImageData(img, 0, 0);
  const cell = grid.cell_size.x;
  state.grid = { bitmap, x0: grid.pose.position.x, y0: grid.pose.position.y, w: cols * cell, h: rows * cell };
  schedule();
}

// --- scene messages
const rgb = (c) => `rgb(${Math.round(c.r * 255)},${Math.round(c.g * 255)},${Math.round(c.b * 255)})`;

function onRobots(msg) {
  state.robots = [];
  for (const e of msg.entities) {
    for (const c of e.cylinders) state.robots.push({ x: c.pose.position.x, y: c.pose.position.y, r: c.size.x / 2, color: rgb(c.color), id: e.id });
    for (const s of e.spheres) state.robots.push({ x: s.pose.position.x, y: s.pose.position.y, r: s.size.x / 2, color: rgb(s.color), id: e.id });
  }
  document.title = `formation live: ${state.robots.length} robots`;
}

function lineLists(msg) {
  const out = [];
  for (const e of msg.entities) for (const l of e.lines) out.push({ type: l.type, color: rgb(l.color), px: l.thickness, pts: l.points });
  return out;
}

function onMessage(topic, msg) {
  if (topic === "/robots") onRobots(msg);
  else if (topic === "/links") state.links = lineLists(msg);
  else if (topic === "/leader/path") state.path = lineLists(msg);
  else if (topic === "/leader") {
    state.leader = msg;
    $("driver").textContent = msg.driver + (msg.operator_connected ? " (operator connected)" : "");
    $("pos").textContent = `${msg.position.x.toFixed(2)}, ${msg.position.y.toFixed(2)} m`;
    $("time").textContent = `${(msg.timestamp.sec + msg.timestamp.nsec * 1e-9).toFixed(2)} s`;
  }
  schedule();
}

// --- drawing
function schedule() {
  if (state.drawPending) return;
  state.drawPending = true;
  requestAnimationFrame(draw);
}

function draw() {
  state.drawPending = false;
  const dpr = window.devicePixelRatio || 1;
  const W = canvas.clientWidth, H = canvas.clientHeight;
  if (canvas.width !== Math.round(W * dpr) || canvas.height !== Math.round(H * dpr)) {
    canvas.width = Math.round(W * dpr); canvas.height = Math.round(H * dpr);
  }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#f2f2f2";
  ctx.fillRect(0, 0, W, H);
  const g = state.grid;
  if (!g) return;
  const margin = 10;
  const s = Math.min((W - 2 * margin) / g.w, (H - 2 * margin) / g.h);
  const ox = (W - g.w * s) / 2, oy = (H - g.h * s) / 2;
  const X = (x) => ox + (x - g.x0) * s;
  const Y = (y) => oy + (g.h - (y - g.y0)) * s;
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(g.bitmap, ox, oy, g.w * s, g.h * s);
  const strokes = (list) => {
    for (const l of list) {
      ctx.strokeStyle = l.color; ctx.lineWidth = l.px;
      ctx.beginPath();
      if (l.type === 2) {
        for (let i = 0; i + 1 < l.pts.length; i += 2) { ctx.moveTo(X(l.pts[i].x), Y(l.pts[i].y)); ctx.lineTo(X(l.pts[i + 1].x), Y(l.pts[i + 1].y)); }
      } else {
        l.pts.forEach((p, i) => (i ? ctx.lineTo(X(p.x), Y(p.y)) : ctx.moveTo(X(p.x), Y(p.y))));
      }
      ctx.stroke();
    }
  };
  ctx.setLineDash([6, 4]); strokes(state.path); ctx.setLineDash([]);
  strokes(state.links);
  for (const r of state.robots) {
    ctx.beginPath();
    ctx.arc(X(r.x), Y(r.y), Math.max(r.r * s, 4), 0, 2 * Math.PI);
    ctx.fillStyle = r.color; ctx.fill();
    ctx.lineWidth = 1; ctx.strokeStyle = "rgba(0,0,0,.55)"; ctx.stroke();
  }
  document.body.dataset.drawn = String(state.robots.length); // robots on screen (tests read it)
}
window.addEventListener("resize", schedule);

// --- operator input: keys and the gamepad's left stick
const keys = new Set();
const KEYMAP = { ArrowUp: [0, 1], KeyW: [0, 1], ArrowDown: [0, -1], KeyS: [0, -1], ArrowLeft: [-1, 0], KeyA: [-1, 0], ArrowRight: [1, 0], KeyD: [1, 0] };
window.addEventListener("keydown", (e) => { if (KEYMAP[e.code]) { keys.add(e.code); e.preventDefault(); } });
window.addEventListener("keyup", (e) => keys.delete(e.code));
window.addEventListener("blur", () => keys.clear());

function wanted() {
  const speed = parseFloat($("speed").value);
  let x = 0, y = 0;
  for (const k of keys) { x += KEYMAP[k][0]; y += KEYMAP[k][1]; }
  const n = Math.hypot(x, y);
  if (n > 0) return [(x / n) * speed, (y / n) * speed];
  for (const pad of navigator.getGamepads ? navigator.getGamepads() : []) {
    if (!pad || pad.axes.length < 2) continue;
    const ax = pad.axes[0], ay = -pad.axes[1];
    const m = Math.hypot(ax, ay);
    if (m > 0.15) { const k = (Math.min(m, 1) * speed) / m; return [ax * k, ay * k]; }
  }
  return [0, 0];
}

let lastSent = [0, 0];
function sendCommand(v) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return;
  if (!advertised) {
    ws.send(JSON.stringify({ op: "advertise", channels: [{ id: CMD_CHANNEL, topic: "/cmd_vel", encoding: "json", schemaName: "geometry_msgs/Twist" }] }));
    advertised = true;
  }
  const body = encoder.encode(JSON.stringify({ linear: { x: v[0], y: v[1], z: 0 }, angular: { x: 0, y: 0, z: 0 } }));
  const frame = new Uint8Array(5 + body.length);
  frame[0] = 0x01;
  new DataView(frame.buffer).setUint32(1, CMD_CHANNEL, true);
  frame.set(body, 5);
  ws.send(frame);
  $("cmd").textContent = `${v[0].toFixed(2)}, ${v[1].toFixed(2)} m/s`;
}

setInterval(() => {
  const v = wanted();
  const moving = v[0] !== 0 || v[1] !== 0;
  if (moving || lastSent[0] !== 0 || lastSent[1] !== 0) sendCommand(v); // and one zero on release
  lastSent = v;
}, SEND_PERIOD);

$("speed").addEventListener("input", () => { $("speedv").textContent = parseFloat($("speed").value).toFixed(1); });

// --- the WebSocket
function connect(port) {
  ws = new WebSocket(`ws://${location.hostname}:${port}`, ["foxglove.websocket.v1"]);
  ws.binaryType = "arraybuffer";
  advertised = false;
  ws.onopen = () => { $("conn").textContent = "connected"; };
  ws.onclose = () => { $("conn").textContent = "disconnected, retrying…"; setTimeout(() => connect(port), 1000); };
  ws.onmessage = (ev) => {
    if (typeof ev.data === "string") {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.op === "advertise") {
        const subs = msg.channels.filter((c) => SUBSCRIBE.includes(c.topic)).map((c) => ({ id: c.id, channelId: c.id }));
        for (const c of msg.channels) topicsBySub.set(c.id, c.topic);
        ws.send(JSON.stringify({ op: "subscribe", subscriptions: subs }));
      } else if (msg.op === "status") {
        log(msg.message, msg.level);
      }
      return;
    }
    const view = new DataView(ev.data);
    if (view.byteLength < 13 || view.getUint8(0) !== 0x01) return; // time frames and others
    const topic = topicsBySub.get(view.getUint32(1, true));
    try { onMessage(topic, JSON.parse(decoder.decode(new Uint8Array(ev.data, 13)))); } catch (e) { console.error(e); }
  };
}

(async () => {
  try {
    const cfg = await (await fetch("/config.json")).json();
    if (cfg.v_max > 0) $("speed").max = String(cfg.v_max);
    loadGrid(await (await fetch("/world.json")).json());
    connect(cfg.ws_port);
  } catch (e) {
    $("conn").textContent = "cannot load the world";
    log(String(e), 2);
  }
})();
