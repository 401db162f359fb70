// The agvtwin page: draws what the server streams and sends what the operator does.
// Every figure comes from the server (agvtwin/gui/view.py); this file only draws and asks.
// Coordinates are zone units: column and row of the zone grid, as floats.
"use strict";

let STATES = ["idle", "moving", "waiting", "charging", "paused", "fault"];  // the server's, from hello
const COLOURS = {
  idle: "#8a93a6", moving: "#1f77b4", waiting: "#e6a817",
  charging: "#2e9e48", paused: "#9467bd", fault: "#d62728",
};
const token = new URLSearchParams(location.search).get("token") || sessionStorage.getItem("agvtwin-token");
if (token) sessionStorage.setItem("agvtwin-token", token);
if (new URLSearchParams(location.search).has("token")) history.replaceState(null, "", location.pathname);

const $ = (id) => document.getElementById(id);
const canvas = $("floor");
const ctx = canvas.getContext("2d");

const state = {
  floor: null, image: null, names: [], index: {},
  vehicles: {},                                   // who each AGV is: "MANUFACTURER / SERIAL"
  prev: null, cur: null, prevAt: 0, curAt: 0,   // the last two frames' AGV rows, for smooth motion
  paths: {}, blocked: [], closed: [], waiting: [], clock: null,
  selected: null, heat: null, showHeat: false,
  view: { scale: 1, x: 0, y: 0 },                 // pan and zoom on top of the fit
  layer: null, layerKey: "",                      // the static drawing: map, grid, stations
  frames: 0, drawn: 0,
};

// ---------------------------------------------------------------------------- talking

async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  if (token) headers["Authorization"] = "Bearer " + token;
  const res = await fetch(path, { method, headers, body: body ? JSON.stringify(body) : undefined });
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    const detail = typeof data.detail === "string" ? data.detail
      : Array.isArray(data.detail) ? data.detail.map((d) => d.msg).join("; ") : res.statusText;
    throw new Error(detail);
  }
  return data;
}

function toast(text, bad) {
  const t = $("toast");
  t.textContent = text;
  t.className = bad ? "bad" : "";
  t.hidden = false;
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.hidden = true; }, 3500);
}

async function act(method, path, body, done) {
  try {
    const out = await api(method, path, body);
    if (done) toast(done(out));
    return out;
  } catch (err) {
    toast(err.message, true);
    return null;
  }
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const q = token ? "?token=" + encodeURIComponent(token) : "";
  const ws = new WebSocket(`${scheme}://${location.host}/api/stream${q}`);
  ws.onmessage = (msg) => onMessage(JSON.parse(msg.data));
  ws.onclose = () => {
    $("mode").textContent = "disconnected: retrying";
    $("mode").className = "tag error";
    setTimeout(connect, 1000);
  };
}

function onMessage(m) {
  if (m.type === "hello") {
    state.names = m.names;
    if (m.states) { STATES = m.states; legend(); }
    return;
  }
  state.frames++;
  if (m.order) {
    state.names = m.order;
    state.index = Object.fromEntries(m.order.map((n, i) => [n, i]));
  }
  state.prev = state.cur || m.agvs;
  state.prevAt = state.curAt || performance.now();
  state.cur = m.agvs;
  state.curAt = performance.now();
  if (m.paths) Object.assign(state.paths, m.paths);
  if (m.vehicles) Object.assign(state.vehicles, m.vehicles);
  if (m.blocked) { state.blocked = m.blocked; state.closed = m.closed; state.layerKey = ""; }
  if (m.waiting) state.waiting = m.waiting;
  if (m.reset) $("events").innerHTML = "";
  if (m.events) addEvents(m.events);
  if (m.kpis) showKpis(m.kpis);
  showClock(m.clock);
  $("agv-count").textContent = String(m.agvs.length);
  if (state.frames % 5 === 1) showBatteries();
}

// ---------------------------------------------------------------------------- panels

function showClock(c) {
  state.clock = c;
  const mode = $("mode");
  if (c.error) { mode.textContent = "stopped: " + c.error; mode.className = "tag error"; }
  else if (!c.live) { mode.textContent = "replay"; mode.className = "tag replay"; }
  else { mode.textContent = c.ended ? "live: run ended" : "live"; mode.className = "tag live"; }
  $("clock").textContent = `t = ${fmtTime(c.t)}`;
  $("pause").textContent = c.paused ? "Go on" : "Pause";
  $("achieved").textContent = c.paused ? "paused" : `running ${c.achieved.toFixed(1)}x`;
  const speed = $("speed");
  if (document.activeElement !== speed && Number(speed.value) !== c.speed) speed.value = String(c.speed);
  const bar = $("replay-bar");
  bar.hidden = c.live;
  if (!c.live && !state.replayOnly) {  // a replay shows what happened: no actions on it
    state.replayOnly = true;
    for (const id of ["add-mission", "origin", "destination", "agv-pause", "agv-resume", "agv-charge"]) $(id).disabled = true;
  }
  if (!c.live) {
    const s = $("slider");
    s.min = c.start; s.max = c.end;
    if (document.activeElement !== s) s.value = c.t;
    $("slider-time").textContent = `${fmtTime(c.t)} of ${fmtTime(c.end)}`;
  }
}

function fmtTime(t) {
  const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), s = Math.floor(t % 60);
  const two = (x) => String(x).padStart(2, "0");
  return (h ? `${h}:${two(m)}` : `${m}`) + `:${two(s)}` + ` (${t.toFixed(1)} s)`;
}

function showKpis(k) {
  $("kpi-done").textContent = k.missions_done;
  $("kpi-released").textContent = k.missions_released;
  $("kpi-throughput").textContent = k.throughput_per_hour == null ? "-" : `${k.throughput_per_hour} / h`;
  $("kpi-mean").textContent = k.mean_mission_seconds == null ? "-" : `${k.mean_mission_seconds} s`;
  $("kpi-alarms").textContent = k.alarms;
  $("kpi-faults").textContent = k.faults;
  $("kpi-charging").textContent = k.charging;
  $("kpi-utilisation").textContent = k.utilisation == null ? "-" : `${Math.round(100 * k.utilisation)} %`;
}

function el(tag, text, cls) {
  const e = document.createElement(tag);
  if (text !== undefined) e.textContent = String(text);
  if (cls) e.className = cls;
  return e;
}

function showBatteries() {
  const rows = state.cur || [];
  const shown = Math.min(rows.length, 60);
  const box = $("batteries");
  box.replaceChildren();
  for (let i = 0; i < shown; i++) {
    const soc = rows[i][4];
    const bar = el("div", undefined, soc < 20 ? "bar low" : soc < 40 ? "bar mid" : "bar");
    const fill = el("i");
    fill.style.width = `${Math.min(100, soc)}%`;
    bar.appendChild(fill);
    const name = el("span", state.names[i]);
    name.title = who(state.names[i]);
    box.append(name, bar, el("span", `${soc.toFixed(0)} %`));
  }
  if (rows.length > shown) box.append(el("span"), el("span", `and ${rows.length - shown} more`), el("span"));
}

function addEvents(lines) {
  const list = $("events");
  for (const e of lines) {
    const li = el("li");
    li.dataset.type = e.type;
    li.append(el("time", e.t.toFixed(1)), document.createTextNode(e.text));
    list.prepend(li);
  }
  while (list.children.length > 200) list.lastChild.remove();
}

// "agv-1 — ACME / SN-42": the twin's name and the vehicle's manufacturer and serial number
const who = (name) => state.vehicles[name] ? `${name} — ${state.vehicles[name]}` : name;

async function showDetails() {
  const name = state.selected;
  const box = $("details");
  if (!name) { box.hidden = true; return; }
  box.hidden = false;
  $("details-name").textContent = name;
  try {
    const a = await api("GET", agvPath(name));
    const rows = [
      ["vehicle", a.vehicle], ["state", a.state], ["zone", a.zone ? a.zone.join(", ") : "-"],
      ["mission", a.mission ?? "-"], ["charge", `${(100 * a.state_of_charge).toFixed(1)} %`],
      ["speed", `${a.speed.toFixed(2)} m/s`], ["driven", `${a.odometer_m.toFixed(0)} m`],
      ["delivered", a.delivered], ["charger", a.charger ?? "-"],
      ["fault", a.fault ?? "-"], ["alarm", a.alarm ?? "-"], ["path", `${a.path.length} zone${a.path.length === 1 ? "" : "s"}`],
    ];
    $("details-list").replaceChildren(...rows.flatMap(([k, v]) => [el("dt", k), el("dd", v)]));
  } catch (err) {
    $("details-list").replaceChildren(el("dt", "error"), el("dd", err.message));
  }
}

// ---------------------------------------------------------------------------- drawing

function fit() {
  // pixels per zone and the offset of zone (0, 0)'s corner, for the canvas's size
  const f = state.floor;
  const w = canvas.width, h = canvas.height;
  const span = { cols: f.cols + 2 * f.margin, rows: f.rows + 2 * f.margin };
  const k = Math.min(w / span.cols, h / span.rows) * state.view.scale;
  const ox = (w - span.cols * k) / 2 + state.view.x + f.margin * k;
  const oy = (h - span.rows * k) / 2 + state.view.y + f.margin * k;
  return { k, ox, oy };
}

function toScreen(col, row) {
  const { k, ox, oy } = fit();
  return [ox + col * k, oy + row * k];
}

function toZone(px, py) {
  const { k, ox, oy } = fit();
  return [(px - ox) / k, (py - oy) / k];  // column, row
}

function drawLayer() {
  // map, non-free zones, blocked and closed zones, grid and stations: redrawn only on change
  const key = [canvas.width, canvas.height, state.view.scale, state.view.x, state.view.y,
               JSON.stringify(state.blocked), JSON.stringify(state.closed)].join("|");
  if (key === state.layerKey && state.layer) return;
  state.layerKey = key;
  const layer = state.layer || document.createElement("canvas");
  layer.width = canvas.width; layer.height = canvas.height;
  const g = layer.getContext("2d");
  const f = state.floor;
  const { k, ox, oy } = fit();
  g.fillStyle = "#fafafa";
  g.fillRect(0, 0, layer.width, layer.height);
  if (state.image) {
    g.imageSmoothingEnabled = k < 4;
    g.drawImage(state.image, ox - f.margin * k, oy - f.margin * k,
                (f.cols + 2 * f.margin) * k, (f.rows + 2 * f.margin) * k);
  }
  g.fillStyle = "rgba(60, 60, 70, 0.18)";
  for (let a = 0; a < f.rows; a++) {
    for (let b = 0; b < f.cols; b++) if (f.free[a][b] !== ".") g.fillRect(ox + b * k, oy + a * k, k, k);
  }
  g.fillStyle = "rgba(230, 120, 20, 0.45)";   // closed by the latest map (an obstacle seen)
  for (const [a, b] of state.closed) g.fillRect(ox + b * k, oy + a * k, k, k);
  g.fillStyle = "rgba(214, 39, 40, 0.55)";    // blocked by an operator
  for (const [a, b] of state.blocked) {
    g.fillRect(ox + b * k, oy + a * k, k, k);
  }
  if (k >= 6) {
    g.strokeStyle = "rgba(0, 0, 0, 0.12)";
    g.lineWidth = 1;
    g.beginPath();
    for (let a = 0; a <= f.rows; a++) { g.moveTo(ox, oy + a * k); g.lineTo(ox + f.cols * k, oy + a * k); }
    for (let b = 0; b <= f.cols; b++) { g.moveTo(ox + b * k, oy); g.lineTo(ox + b * k, oy + f.rows * k); }
    g.stroke();
  }
  g.font = `${Math.max(9, Math.min(12, k * 0.4))}px system-ui`;
  for (const s of f.stations) {
    const [a, b] = s.zone;
    g.fillStyle = s.kind === "charger" ? "rgba(46, 158, 72, 0.35)" : "rgba(31, 119, 180, 0.22)";
    g.fillRect(ox + b * k, oy + a * k, k, k);
    g.strokeStyle = s.kind === "charger" ? "#2e9e48" : "#1f77b4";
    g.lineWidth = 2;
    g.strokeRect(ox + b * k + 1, oy + a * k + 1, k - 2, k - 2);
    if (k >= 8) {  // a white halo keeps the name legible over walls
      const label = (s.kind === "charger" ? "\u26a1" : "") + s.name;
      g.lineWidth = 3;
      g.strokeStyle = "rgba(255, 255, 255, 0.9)";
      g.strokeText(label, ox + b * k + 1, oy + a * k - 2);
      g.fillStyle = "#1d2330";
      g.fillText(label, ox + b * k + 1, oy + a * k - 2);
    }
  }
  state.layer = layer;
}

function positions(now) {
  // AGV rows between the last two frames (the stream is 10 Hz, the screen 60)
  const cur = state.cur;
  if (!cur) return [];
  const prev = state.prev && state.prev.length === cur.length ? state.prev : cur;
  const span = Math.max(1, state.curAt - state.prevAt);
  const u = Math.min(1, Math.max(0, (now - state.curAt) / span));
  return cur.map((r, i) => {
    const p = prev[i];
    let da = r[2] - p[2];
    if (da > Math.PI) da -= 2 * Math.PI;
    if (da < -Math.PI) da += 2 * Math.PI;
    return [p[0] + (r[0] - p[0]) * u, p[1] + (r[1] - p[1]) * u, p[2] + da * u, r[3], r[4]];
  });
}

const drawCost = [];  // milliseconds each drawing took (the last 2,000; bench gui reads them)

function draw(now) {
  requestAnimationFrame(draw);
  if (!state.floor) return;
  const began = performance.now();
  resize();
  drawLayer();
  ctx.drawImage(state.layer, 0, 0);
  const { k, ox, oy } = fit();
  if (state.showHeat && state.heat && state.heat.max > 0) {
    for (const [a, b, s] of state.heat.zones) {
      ctx.fillStyle = `rgba(220, 40, 20, ${(0.75 * Math.sqrt(s / state.heat.max)).toFixed(3)})`;
      ctx.fillRect(ox + b * k, oy + a * k, k, k);
    }
  }
  // the paper's waiting strategy: waiting zones and the collision areas they wait for
  for (const [, w, c] of state.waiting) {
    ctx.lineWidth = 2;
    ctx.strokeStyle = "#e6a817";
    ctx.strokeRect(ox + w[1] * k + 2, oy + w[0] * k + 2, k - 4, k - 4);
    ctx.strokeStyle = "#d62728";
    ctx.setLineDash([4, 3]);
    ctx.strokeRect(ox + c[1] * k + 1, oy + c[0] * k + 1, k - 2, k - 2);
    ctx.setLineDash([]);
  }
  const rows = positions(now);
  const many = rows.length > 150;
  // planned paths: from the AGV through the zone centres (all of them, fainter when many)
  ctx.lineWidth = Math.max(1, k * 0.08);
  for (let i = 0; i < rows.length; i++) {
    const name = state.names[i];
    const path = state.paths[name];
    if (!path || path.length < 2) continue;
    const sel = name === state.selected;
    ctx.strokeStyle = sel ? "rgba(20, 20, 20, 0.9)" : `hsla(${(i * 47) % 360}, 70%, 40%, ${many ? 0.15 : 0.45})`;
    ctx.beginPath();
    ctx.moveTo(ox + rows[i][0] * k, oy + rows[i][1] * k);
    for (let j = 1; j < path.length; j++) ctx.lineTo(ox + (path[j][1] + 0.5) * k, oy + (path[j][0] + 0.5) * k);
    ctx.stroke();
  }
  // AGVs: one batch per state colour, then headings, names and battery bars
  const r = Math.max(2.5, 0.42 * k);
  for (let s = 0; s < STATES.length; s++) {
    ctx.fillStyle = COLOURS[STATES[s]];
    ctx.beginPath();
    for (const row of rows) {
      if (row[3] !== s) continue;
      const x = ox + row[0] * k, y = oy + row[1] * k;
      ctx.moveTo(x + r, y);
      ctx.arc(x, y, r, 0, 2 * Math.PI);
    }
    ctx.fill();
  }
  if (r >= 4) {
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = Math.max(1, r * 0.22);
    ctx.beginPath();
    for (const row of rows) {
      const x = ox + row[0] * k, y = oy + row[1] * k;
      ctx.moveTo(x, y);
      ctx.lineTo(x + Math.cos(row[2]) * r, y + Math.sin(row[2]) * r);
    }
    ctx.stroke();
  }
  if (k >= 14 && !many) {
    ctx.font = `${Math.min(13, k * 0.4)}px system-ui`;
    for (let i = 0; i < rows.length; i++) {
      const x = ox + rows[i][0] * k, y = oy + rows[i][1] * k;
      ctx.fillStyle = "#1d2330";
      ctx.fillText(state.names[i].replace("agv-", ""), x + r + 2, y - r * 0.3);
      ctx.fillStyle = "#e6e8ee";
      ctx.fillRect(x - r, y + r + 2, 2 * r, 3);
      const soc = rows[i][4];
      ctx.fillStyle = soc < 20 ? "#d9534f" : soc < 40 ? "#e6a817" : "#2e9e48";
      ctx.fillRect(x - r, y + r + 2, (2 * r * Math.min(100, soc)) / 100, 3);
    }
  }
  const sel = state.index[state.selected];
  if (sel !== undefined && rows[sel]) {
    ctx.strokeStyle = "#111";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(ox + rows[sel][0] * k, oy + rows[sel][1] * k, r + 4, 0, 2 * Math.PI);
    ctx.stroke();
  }
  state.drawn++;
  drawCost.push(performance.now() - began);
  if (drawCost.length > 2000) drawCost.splice(0, 1000);
}

function resize() {
  const ratio = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * ratio), h = Math.round(canvas.clientHeight * ratio);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
}

// ---------------------------------------------------------------------------- acting

function agvAt(col, row) {
  const rows = positions(performance.now());  // where they are drawn, not the last frame
  let best = null, bestD = 0.7;
  rows.forEach((r, i) => {
    const d = Math.hypot(r[0] - col, r[1] - row);
    if (d < bestD) { best = state.names[i]; bestD = d; }
  });
  return best;
}

async function clickAt(px, py) {
  const [col, row] = toZone(px, py);
  const agv = agvAt(col, row);
  if (agv) {
    state.selected = agv;
    showDetails();
    return;
  }
  const a = Math.floor(row), b = Math.floor(col);
  const f = state.floor;
  if (a < 0 || b < 0 || a >= f.rows || b >= f.cols) return;
  if (f.free[a][b] !== ".") { toast(`zone ${a}, ${b} is not free floor`, true); return; }
  const blocked = state.blocked.some(([x, y]) => x === a && y === b);
  const verb = blocked ? "unblock" : "block";
  await act("POST", `/api/zones/${verb}`, { zone: [a, b] },
            () => blocked ? `zone ${a}, ${b} open again` : `zone ${a}, ${b} blocked: the AGVs plan round it`);
}

let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: false }; });
window.addEventListener("mousemove", (e) => {
  if (!drag) {  // over an AGV: who it is, as a tooltip
    if (e.target !== canvas || !state.cur || !state.floor) return;
    const rect = canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    const agv = agvAt(...toZone((e.clientX - rect.left) * ratio, (e.clientY - rect.top) * ratio));
    canvas.title = agv ? who(agv) : "";
    return;
  }
  const ratio = window.devicePixelRatio || 1;
  const dx = (e.clientX - drag.x) * ratio, dy = (e.clientY - drag.y) * ratio;
  if (Math.abs(dx) + Math.abs(dy) > 4) drag.moved = true;
  if (drag.moved) {
    state.view.x += dx; state.view.y += dy;
    drag.x = e.clientX; drag.y = e.clientY;
  }
});
window.addEventListener("mouseup", (e) => {
  if (!drag) return;
  const moved = drag.moved;
  drag = null;
  if (moved || e.target !== canvas) return;
  const rect = canvas.getBoundingClientRect();
  const ratio = window.devicePixelRatio || 1;
  clickAt((e.clientX - rect.left) * ratio, (e.clientY - rect.top) * ratio);
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  const factor = e.deltaY < 0 ? 1.15 : 1 / 1.15;
  state.view.scale = Math.min(40, Math.max(0.5, state.view.scale * factor));
}, { passive: false });

$("pause").addEventListener("click", () => {
  const paused = !(state.clock && state.clock.paused);
  act("POST", "/api/clock", { paused });
});
document.addEventListener("keydown", (e) => {
  if (e.code === "Space" && e.target === document.body) { e.preventDefault(); $("pause").click(); }
});
$("speed").addEventListener("change", (e) => act("POST", "/api/clock", { speed: Number(e.target.value) },
                                                 (c) => `speed ${c.speed}x`));
$("slider").addEventListener("change", (e) => act("POST", "/api/clock", { t: Number(e.target.value) }));
$("heat").addEventListener("change", (e) => { state.showHeat = e.target.checked; if (state.showHeat) loadHeat(); });
$("mission-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const origin = $("origin").value, destination = $("destination").value;
  act("POST", "/api/missions", { origin, destination },
      (m) => `mission ${m.id} from ${origin} to ${destination} added`);
});
const agvPath = (name, action) => `/api/agvs/${encodeURIComponent(name)}` + (action ? `/${action}` : "");
$("agv-pause").addEventListener("click", () => act("POST", agvPath(state.selected, "pause"), null, () => `${state.selected} paused`).then(showDetails));
$("agv-resume").addEventListener("click", () => act("POST", agvPath(state.selected, "resume"), null, () => `${state.selected} goes on`).then(showDetails));
$("agv-charge").addEventListener("click", () => act("POST", agvPath(state.selected, "charge"), null, () => `${state.selected}: charge requested (the nearest free charger, after its mission if it has one)`));
$("agv-close").addEventListener("click", () => { state.selected = null; showDetails(); });

async function loadHeat() {  // every 3 s while the heat map shows (one loop only)
  clearTimeout(loadHeat.timer);
  if (!state.showHeat) return;
  state.heat = await api("GET", "/api/heatmap").catch(() => null);
  loadHeat.timer = setTimeout(loadHeat, 3000);
}

// ---------------------------------------------------------------------------- start

function viewOnly(html) {
  $("readonly").innerHTML = html;
  $("readonly").hidden = false;
  for (const id of ["pause", "speed", "add-mission", "origin", "destination", "agv-pause", "agv-resume", "agv-charge"]) $(id).disabled = true;
}

function legend() {
  $("legend").replaceChildren(...STATES.map((s) => {
    const e = el("span", s);
    e.style.setProperty("--c", COLOURS[s] || "#888");
    return e;
  }));
}

async function start() {
  legend();
  if (!token) {
    viewOnly("view only: open the address <code>agvtwin serve</code> printed (with ?token=...) to act");
  } else {
    api("GET", "/api/token").catch(() => viewOnly(
      "view only: this token is wrong or from an earlier run; open the address <code>agvtwin serve</code> printed"));
  }
  state.floor = await api("GET", "/api/floor");
  const stations = state.floor.stations.filter((s) => s.kind !== "charger").map((s) => s.name);
  for (const id of ["origin", "destination"]) {
    $(id).replaceChildren(...stations.map((n) => el("option", n)));
  }
  if (stations.length > 1) $("destination").selectedIndex = 1;
  const img = new Image();
  img.onload = () => { state.image = img; state.layerKey = ""; };
  img.src = state.floor.map.url + (token ? "?token=" + encodeURIComponent(token) : "");
  connect();
  setInterval(() => { if (state.selected) showDetails(); }, 1000);
  requestAnimationFrame(draw);
}

// for tests and for people at the browser console
function toPage(col, row) {
  // page coordinates (CSS pixels) of a point in zone units
  const [x, y] = toScreen(col, row);
  const ratio = window.devicePixelRatio || 1;
  const rect = canvas.getBoundingClientRect();
  return [rect.left + x / ratio, rect.top + y / ratio];
}

window.agvtwin = {
  state,
  drawCost,
  zoneToScreen: (a, b) => toPage(b + 0.5, a + 0.5),
  agvScreen: (name) => {
    const row = state.cur && state.cur[state.index[name]];
    return row ? toPage(row[0], row[1]) : null;
  },
};
start();
