// The studio page: one WebSocket to the server, which holds the state; this page shows
// it, sends the user's changes as checked JSON messages, and draws the face it streams.
import {Viewport} from "./viewport.js";
import {Backdrop} from "./backdrop.js";
import {Digitise} from "./digitise.js";

const $ = (sel) => document.querySelector(sel);
const token = new URLSearchParams(location.search).get("token");
const query = token ? `?token=${encodeURIComponent(token)}` : "";
const LAWS = {
  linear: (u) => u, accelerate: (u) => 1 - Math.cos(u * Math.PI / 2),
  decelerate: (u) => Math.sin(u * Math.PI / 2), "accelerate-decelerate": (u) => (1 - Math.cos(Math.PI * u)) / 2,
};

const studio = {
  seq: 0, state: null, layout: null, errors: [], messages: [], sliders: {}, drags: new Set(),
  playing: null, selected: null, panel: "actions",
};
window.studio = studio;
let readyResolve;
studio.ready = new Promise((r) => { readyResolve = r; });

const viewport = new Viewport($("#viewport"));
studio.viewport = viewport;
const digitise = studio.digitise = new Digitise(studio, $("#digitise"), $("#face"));
// A face that keeps changing (a drag, playback, the rig) is drawn quickly on every change
// and refined (multisampled, exactly as `faces render`) once it has been still for a moment
// and no slider is held: a refined draw costs software GL several quick ones, and one
// started mid-drag would hold up the frames of the moves after it.
// A change is drawn at once when nothing was drawn since the last animation frame began
// (waiting for the next one would only add latency); more changes within that frame are
// drawn together at the next, so the page never draws faster than the screen shows.
// The face is moving while changes come within REFINE_AFTER_MS of each other, or of the
// animation frame after a draw: a page held up by its draws (software GL, where showing a
// frame waits for its draw) reads the changes that came meanwhile only then, and must not
// take the wait for a pause (each would then be drawn refined, which holds it up longer).
const REFINE_AFTER_MS = 120;
let drawPending = false, drewThisFrame = false, refineTimer = null, lastChange = 0, freeAgain = 0;
const backdrop = studio.backdrop = new Backdrop(studio, viewport, (msg) => send(msg), token);
backdrop.onRedraw = () => requestDraw();
function drawFace(refined) {
  viewport.draw(refined);
  backdrop.follow();
  if (!drewThisFrame) {
    drewThisFrame = true;
    requestAnimationFrame(() => { drewThisFrame = false; freeAgain = performance.now(); });
  }
}
function scheduleRefine(delay = REFINE_AFTER_MS) {
  clearTimeout(refineTimer);
  refineTimer = setTimeout(() => requestAnimationFrame(() => {
    if (studio.drags.size > 0 || viewport.refined) return;
    const quiet = performance.now() - Math.max(lastChange, freeAgain);
    if (quiet >= REFINE_AFTER_MS) drawFace(true);
    else scheduleRefine(REFINE_AFTER_MS - quiet);    // held up by a draw: more changes may be on their way
  }), delay);
}
studio.dragEnded = (id) => { studio.drags.delete(id); scheduleRefine(); };
function requestDraw() {
  viewport.refined = false;    // what the canvas shows is out of date until the refined draw
  const now = performance.now();
  const busy = now - Math.max(lastChange, freeAgain) < REFINE_AFTER_MS || studio.drags.size > 0;
  lastChange = now;
  scheduleRefine();
  if (drawPending) return;
  if (!drewThisFrame) { drawFace(!busy); return; }
  drawPending = true;
  requestAnimationFrame(() => { drawPending = false; drawFace(!busy); });
}
viewport.enableOrbit(() => { $("#orbit").textContent = `${Math.round(viewport.orbit)}°`; requestDraw(); });
$("#front").onclick = () => { viewport.orbit = 0; $("#orbit").textContent = "0°"; requestDraw(); };

// ------------------------------------------------------------------ the connection
let ws;
function send(msg) {
  msg.seq = ++studio.seq;
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg));
  return msg.seq;
}
studio.send = send;
studio.show = (text, error) => show(text, error);
studio.sendRaw = (text) => ws.send(text);

function show(text, error = false) {
  const el = $("#message");
  el.textContent = text;
  el.className = error ? "message error" : "message";
  if (error) studio.errors.push(text); else studio.messages.push(text);
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  ws = new WebSocket(`${scheme}://${location.host}/ws${query}`);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { $("#connection").textContent = "connected"; $("#connection").className = "status up"; };
  ws.onclose = () => {
    $("#connection").textContent = "disconnected: retrying";
    $("#connection").className = "status down";
    setTimeout(connect, 1000);
  };
  ws.onmessage = (event) => {
    if (event.data instanceof ArrayBuffer) return onBinary(event.data);
    const msg = JSON.parse(event.data);
    if (msg.type === "welcome") {
      // A new connection counts its messages afresh, as the server does for it.
      studio.seq = 0; studio.lastOk = null; viewport.lastSeq = 0; studio.state = null;
      studio.layout = msg.layout;
      build(msg.layout);
      backdrop.build(msg.layout);
      digitise.setLayout(msg.layout);
      applyState(msg.state);
    } else if (msg.type === "state") applyState(msg.state);
    else if (msg.type === "values") applyValues(msg.values);
    else if (msg.type === "rig") showRig(msg.rig, studio.state && studio.state.takes);
    else if (msg.type === "error") show(msg.message, true);
    else if (msg.type === "ok") {
      if (msg.saved) show(`saved ${msg.saved}`);
      if (msg.opened) show(`opened ${msg.opened}`);
      if (msg.committed) show(`committed ${msg.committed} (index ${msg.index})`);
      if (msg.action === "rig_start" && msg.mapping) {
        $("#rig-mapping").value = msg.mapping;
        show(`rig: ${msg.mapping}` + (msg.take ? `, recording ${msg.take}` : ""));
      }
      studio.lastOk = msg;
    }
  };
}

function onBinary(buffer) {
  const magic = new TextDecoder().decode(new Uint8Array(buffer, 0, 4));
  if (magic === "MSH1") { viewport.setMesh(buffer); return; }
  const at = performance.now();
  if (viewport.setFrame(buffer)) {
    studio.frameArrived = {seq: viewport.frameSeq, at, decoded: performance.now()};
    requestDraw();
    if (!studio.readyDone) { studio.readyDone = true; requestAnimationFrame(() => readyResolve()); }
  }
}

// ------------------------------------------------------------------ building the page
function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function slider(id, min, max, step, onValue) {
  // Every gesture is one undo step: the first input of a drag starts it, the rest continue it.
  const input = el("input", {type: "range", min, max, step, value: 0, id});
  input.addEventListener("pointerdown", () => studio.drags.delete(id));
  input.addEventListener("input", () => {
    const drag = studio.drags.has(id);
    studio.drags.add(id);
    onValue(parseFloat(input.value), drag);
  });
  input.addEventListener("change", () => studio.dragEnded(id));
  return input;
}

function build(layout) {
  const groups = $("#groups");
  groups.replaceChildren();
  for (const group of layout.groups) {
    const fs = el("fieldset", {}, el("legend", {}, group.name));
    for (const unit of group.units) {
      const code = unit.code;
      const out = el("span", {}, "0");
      const sides = el("span", {class: "sides"});
      let side = "both";
      const input = slider(`slider-${code}`, 0, 1, 0.01, (value, drag) => {
        setText(out, value.toFixed(2));
        send({action: "set", name: code, side, value, drag});
      });
      if (unit.bilateral) {
        for (const s of ["l", "r", "both"]) {
          const r = el("input", {type: "radio", name: `side-${code}`, value: s});
          if (s === "both") r.checked = true;
          r.addEventListener("change", () => { side = s; studio.drags.delete(input.id); refreshSliders(); });
          sides.append(el("label", {}, r, s === "both" ? "Both" : s.toUpperCase()));
        }
      }
      studio.sliders[code] = {input, out, side: () => side};
      fs.append(el("div", {class: "unit"}, el("label", {for: input.id}, `${code} ${unit.name}`), input, out, sides));
    }
    groups.append(fs);
  }
  buildBars(layout.bars);
  buildRigStarts(layout.rig_starts);
}

function buildExpressions(state) {
  const box = $("#expression-sliders");
  const lib = $("#library");
  const key = state.library.map((e) => e.name).join(",") + state.library_version + "/" + state.head_version;
  if (box.dataset.key === key) return;
  box.dataset.key = key;
  box.replaceChildren();
  lib.replaceChildren();
  for (const e of state.library) {
    const out = el("span", {}, "0");
    const input = slider(`expr-${e.name}`, 0, 1, 0.01, (value, drag) => {
      setText(out, value.toFixed(2));
      send({action: "set", name: e.name, value, drag});
    });
    box.append(el("div", {class: "unit"}, el("label", {}, `${e.index} ${e.name}`), input, out,
                  el("button", {onclick: () => send({action: "expression_load", name: e.name})}, "sculpt")));
    const body = Object.entries(e.actions).map(([k, v]) => `${k}=${v}`).join(" ");
    lib.append(el("div", {class: "thumb", title: body},
      el("img", {src: `thumb/${encodeURIComponent(e.name)}.png?v=${state.library_version}.${state.head_version}`, alt: e.name}),
      `${e.index} ${e.name}`, el("br"),
      el("button", {onclick: () => send({action: "expression_load", name: e.name})}, "sculpt")));
  }
}

// ------------------------------------------------------------------ Construct and Modify
function buildBars(bars) {
  const box = $("#bars");
  box.replaceChildren();
  const sel = (id, options) => el("select", {id}, ...options.map((o) => el("option", {value: o}, o)));
  // A valuator bar: dragging replaces its step; releasing leaves the step and re-centres it.
  const bar = (label, id, min, max, rest, makeStep) => {
    const out = el("span", {}, String(rest));
    const step = Math.pow(10, Math.floor(Math.log10((max - min) / 200)));
    const input = el("input", {type: "range", min, max, step, value: rest, id});
    let dragging = false;
    input.addEventListener("input", () => {
      const v = parseFloat(input.value);
      setText(out, v.toFixed(3));
      send({action: "construct", step: makeStep(v), drag: dragging});
      dragging = true;
    });
    input.addEventListener("change", () => { dragging = false; input.value = rest; setText(out, String(rest)); });
    return el("div", {class: "bar"}, el("label", {for: id}, label), input, out);
  };
  const lim = bars.limits;   // each bar's range (the server refuses a step outside it)
  const range = (name) => [lim[name].min, lim[name].max, lim[name].rest];
  const skull = el("fieldset", {}, el("legend", {}, "Construct: skull proportions"));
  ["x", "y", "z"].forEach((a, i) => skull.append(bar(`scale ${a}`, `skull-${a}`, ...range("skull_proportions"), (v) => {
    const s = [1, 1, 1]; s[i] = v; return {skull_proportions: s};
  })));
  const face = el("fieldset", {}, el("legend", {}, "Modify: face proportions (soft tissue)"));
  ["x", "y", "z"].forEach((a, i) => face.append(bar(`thickness ${a}`, `face-${a}`, ...range("face_proportions"), (v) => {
    const s = [1, 1, 1]; s[i] = v; return {face_proportions: s};
  })));
  const trial = el("div", {class: "row", id: "trial"}, el("span", {id: "trial-text"}, ""),
    el("button", {id: "keep", onclick: () => send({action: "construct_keep"})}, "Keep"),
    el("button", {id: "ignore", onclick: () => send({action: "construct_ignore"})}, "Ignore"));
  box.append(trial);
  const regions = el("fieldset", {}, el("legend", {}, "Regions (the at / to bars)"));
  const layer = sel("region-layer", ["skull", "face"]), region = sel("region-name", bars.regions), axis = sel("region-axis", bars.axes);
  axis.value = "y";
  const at = el("input", {id: "region-at", type: "number", min: lim.region.min, max: lim.region.max, step: 0.05,
                          value: lim.region.rest});
  regions.append(el("div", {class: "row"}, layer, region, axis, "at", at));
  regions.append(bar("to", "region-to", ...range("region"), (v) => {
    const step = {}; step[`${layer.value}_region`] = region.value;
    return Object.assign(step, {axis: axis.value, at: parseFloat(at.value), to: v});
  }));
  at.addEventListener("change", () => { $("#region-to").value = at.value; });
  const part = (kind, names) => {
    const fs = el("fieldset", {}, el("legend", {}, kind === "bone" ? "Construct: bones" : "Modify: features"));
    const name = sel(`${kind}-name`, Object.keys(names)), side = sel(`${kind}-side`, ["both", "l", "r"]);
    fs.append(el("div", {class: "row"}, name, "side", side));
    const base = () => {
      const step = {}; step[kind] = name.value;
      if (names[name.value]) step.side = side.value;
      return step;
    };
    ["x", "y", "z"].forEach((a, i) => fs.append(bar(`shift ${a}`, `${kind}-shift-${a}`, ...range("shift"), (v) => {
      const s = [0, 0, 0]; s[i] = v; return Object.assign(base(), {shift: s});
    })));
    fs.append(bar("scale", `${kind}-scale`, ...range("scale"), (v) => Object.assign(base(), {scale: v})));
    if (kind === "bone") ["x", "y", "z"].forEach((a, i) => fs.append(bar(`rotate ${a} (°)`, `bone-rotate-${a}`, ...range("rotate"), (v) => {
      const r = [0, 0, 0]; r[i] = v; return Object.assign(base(), {rotate: r});
    })));
    return fs;
  };
  box.append(skull, regions, part("bone", bars.bones), face, part("feature", bars.features));
}

// ------------------------------------------------------------------ state from the server
// Write to the page only what changed: rewriting even the same text repaints it, which on
// a software-composited page costs as much as drawing the face.
// A text of one node has that node's data changed, not the node replaced: a new node would
// have its style calculated again on every message (only its layout is needed).
function setText(node, text) {
  const only = node.firstChild;
  if (only && only.nodeType === Node.TEXT_NODE && !only.nextSibling) {
    if (only.data !== text) only.data = text;
  } else if (node.textContent !== text) node.textContent = text;
}
function setValue(input, value) { if (input.value !== String(value)) input.value = value; }

// A state message carries the fields that changed since the last one (the welcome: all).
function applyState(changed) {
  const state = studio.state = Object.assign(studio.state || {}, changed);
  if (viewport.mode !== state.mode) {   // the face may have been drawn before its state came
    viewport.mode = state.mode;
    requestDraw();
  }
  document.querySelectorAll("input[name=mode]").forEach((r) => { r.checked = r.value === state.mode; });
  refreshSliders();
  buildExpressions(state);
  for (const e of state.library) {
    const input = document.getElementById(`expr-${e.name}`);
    if (input && !studio.drags.has(input.id)) setValue(input, state.expressions[e.name] || 0);
  }
  const ed = Object.entries(state.editor).map(([k, v]) => `${k}=${v.toFixed(2)}`).join(" ");
  setText($("#editor-summary"), ed ? `sculpting: ${ed}` : "sculpting: neutral face");
  for (const name of ["blush", "pallor"]) if (!studio.drags.has(name)) setValue($(`#${name}`), state.tint[name]);
  $("#pupil-rest").checked = state.pupil === null;
  if (state.pupil !== null) setValue($("#pupil"), state.pupil);
  placeGazeDot(state.gaze);
  $("#steps").replaceChildren(...state.steps.map((s) => el("li", {}, JSON.stringify(s))));
  $("#trial").style.display = state.pending_step ? "flex" : "none";
  if (state.pending_step) $("#trial-text").textContent = `on trial: ${JSON.stringify(state.pending_step)}`;
  showScript(state.script);
  showRig(state.rig, state.takes);
  backdrop.showState(state.backdrop);
  if (changed.digitise) digitise.show(state.digitise);
  showSurfaces(state.surfaces);
  requestDraw();
}

// A slider moved (here or on another page): the values only, cheap enough for every move.
function applyValues(values) {
  if (!studio.state) return;
  Object.assign(studio.state, values);
  refreshSliders();
  for (const [name, level] of Object.entries(values.expressions)) {
    const input = document.getElementById(`expr-${name}`);
    if (input && !studio.drags.has(input.id)) setValue(input, level);
  }
  for (const name of ["blush", "pallor"]) if (!studio.drags.has(name)) setValue($(`#${name}`), values.tint[name]);
  if ($("#pupil-rest").checked !== (values.pupil === null)) $("#pupil-rest").checked = values.pupil === null;
  if (values.pupil !== null) setValue($("#pupil"), values.pupil);
  placeGazeDot(values.gaze);
  const ed = Object.entries(values.editor).map(([k, v]) => `${k}=${v.toFixed(2)}`).join(" ");
  setText($("#editor-summary"), ed ? `sculpting: ${ed}` : "sculpting: neutral face");
}

function refreshSliders() {
  const values = studio.state ? studio.state.editor : {};
  for (const [code, s] of Object.entries(studio.sliders)) {
    if (studio.drags.has(s.input.id)) continue;
    const side = s.side();
    const v = values[code + (side === "both" ? "" : side.toUpperCase())] || 0;
    setValue(s.input, v);
    setText(s.out, v.toFixed(2));
  }
}

// ------------------------------------------------------------------ controls
document.querySelectorAll("input[name=mode]").forEach((r) => r.addEventListener("change", () => send({action: "mode", mode: r.value})));
$("#reset").onclick = () => send({action: "reset"});
document.addEventListener("click", (e) => {
  const t = e.target;
  if (t.dataset && t.dataset.undo) send({action: "undo", target: t.dataset.undo});
  if (t.dataset && t.dataset.redo) send({action: "redo", target: t.dataset.redo});
  if (t.dataset && t.dataset.panel) selectPanel(t.dataset.panel);
});
function selectPanel(name) {
  studio.panel = name;
  document.querySelectorAll("nav button").forEach((b) => b.classList.toggle("active", b.dataset.panel === name));
  document.querySelectorAll(".panel").forEach((p) => p.classList.toggle("active", p.id === name));
  if (name === "script") drawTimeline();
  digitise.wake();      // its overlay shows on its own tab
}
for (const name of ["blush", "pallor"]) {
  $(`#${name}`).addEventListener("input", (e) => send({action: "tint", name, value: parseFloat(e.target.value)}));
}
$("#pupil").addEventListener("input", (e) => send({action: "pupil", value: parseFloat(e.target.value)}));
$("#pupil-rest").addEventListener("change", (e) => send({action: "pupil", value: e.target.checked ? null : parseFloat($("#pupil").value)}));
const pad = $("#gazepad");
let gazing = false;
function gazeAt(e) {
  const r = pad.getBoundingClientRect();
  const x = Math.max(-0.95, Math.min(0.95, ((e.clientX - r.left) / r.width) * 2 - 1));
  const y = Math.max(-0.95, Math.min(0.95, 1 - ((e.clientY - r.top) / r.height) * 2));
  // the pad is the viewer's view: right on the pad is the subject's left (+x)
  send({action: "gaze", x: x * 0.9, y: y * 0.9, z: parseFloat($("#gaze-z").value)});
}
pad.addEventListener("pointerdown", (e) => { gazing = true; pad.setPointerCapture(e.pointerId); gazeAt(e); });
pad.addEventListener("pointermove", (e) => { if (gazing) gazeAt(e); });
pad.addEventListener("pointerup", () => { gazing = false; });
$("#gaze-z").addEventListener("input", (e) => send({action: "gaze", z: parseFloat(e.target.value)}));
$("#gaze-off").onclick = () => send({action: "gaze", off: true});
function placeGazeDot(gaze) {
  const dot = $("#gazedot");
  const [x, y] = gaze ? [gaze[0] / 0.9, gaze[1] / 0.9] : [0, 0];
  const left = `${(x + 1) / 2 * 140 - 5}px`, top = `${(1 - y) / 2 * 140 - 5}px`;
  if (dot.style.left !== left) dot.style.left = left;     // a style write per message would recalculate style
  if (dot.style.top !== top) dot.style.top = top;
}
$("#commit").onclick = () => send({action: "commit", name: $("#expr-name").value.trim(),
  description: $("#expr-description").value, replace: $("#expr-replace").checked});
$("#library-save").onclick = () => send({action: "library_save", path: $("#library-path").value.trim()});
$("#head-save").onclick = () => send({action: "head_save", path: $("#head-path").value.trim()});
$("#recipe-save").onclick = () => send({action: "recipe_save", path: $("#recipe-path").value.trim()});
$("#recipe-open").onclick = () => send({action: "recipe_open", path: $("#recipe-path").value.trim()});

// ------------------------------------------------------------------ the script timeline
const TRACK = 20, LEFT = 110;
$("#script-open").onclick = () => send({action: "script_open", path: $("#script-path").value.trim(),
                                        add: $("#script-add").checked});
$("#script-new").onclick = () => send({action: "script_new"});
$("#script-save").onclick = () => send({action: "script_save", path: $("#script-path").value.trim()});
$("#scrub").addEventListener("input", (e) => setFrame(parseInt(e.target.value, 10)));
$("#play").onclick = () => togglePlay();

function setFrame(frame) {
  const s = studio.state && studio.state.script;
  if (!s || !s.actions) return;
  studio.frame = frame;
  $("#scrub").value = frame;
  $("#frame-label").textContent = `frame ${frame}`;
  send({action: "script_frame", frame});
  drawTimeline();
}
function togglePlay() {
  const s = studio.state && studio.state.script;
  if (studio.playing) { clearInterval(studio.playing); studio.playing = null; $("#play").textContent = "▶ Play"; return; }
  if (!s || !s.actions) return;
  $("#play").textContent = "❚❚ Pause";
  let frame = studio.frame ?? s.first;
  studio.playing = setInterval(() => {
    frame = frame >= s.last ? s.first : frame + 1;
    setFrame(frame);
  }, 1000 / s.fps);
}
function stepFrame(delta) {
  const s = studio.state && studio.state.script;
  if (!s || !s.actions) return;
  setFrame(Math.max(0, Math.min(Math.max(s.last, 1), (studio.frame ?? s.first) + delta)));
}

function showScript(s) {
  $("#script-error").textContent = s && s.error ? s.error : "";
  if (!s || !s.actions) { drawTimeline(); return; }
  if (s.path) $("#script-path").value = s.path;
  $("#scrub").max = Math.max(s.last, 1);
  if (studio.frame === undefined) studio.frame = s.frame;
  $("#scrub").value = studio.frame;
  $("#frame-label").textContent = `frame ${studio.frame} of ${s.first}–${s.last} at ${s.fps} fps`;
  if (studio.selected !== null && studio.selected >= s.actions.length) studio.selected = null;
  editAction();
  drawTimeline();
}

function timelineScale(s) {
  const canvas = $("#timeline");
  const last = Math.max(s.last + 5, 10);
  return {x: (f) => LEFT + (f / last) * (canvas.width - LEFT - 10), f: (x) => Math.round((x - LEFT) / (canvas.width - LEFT - 10) * last)};
}

function curveValue(a, f) {
  if (a.keys.length) {
    const k = a.keys;
    for (let i = 1; i < k.length; i++) if (f <= k[i][0]) {
      const u = (f - k[i - 1][0]) / Math.max(1, k[i][0] - k[i - 1][0]);
      return k[i - 1][1][0] + (k[i][1][0] - k[i - 1][1][0]) * (LAWS[a.law] || LAWS.linear)(u);
    }
    return k[k.length - 1][1][0];
  }
  const u = a.end_frame > a.start_frame ? (f - a.start_frame) / (a.end_frame - a.start_frame) : 1;
  return a.start[0] + (a.end[0] - a.start[0]) * (LAWS[a.law] || LAWS.linear)(Math.min(1, Math.max(0, u)));
}

function drawTimeline() {
  const canvas = $("#timeline"), g = canvas.getContext("2d");
  const s = studio.state && studio.state.script;
  const rows = s && s.actions ? s.actions.length + s.morphs.length : 0;
  canvas.height = Math.max(60, 24 + rows * TRACK);
  canvas.style.height = `${canvas.height}px`;
  g.fillStyle = "#15171b"; g.fillRect(0, 0, canvas.width, canvas.height);
  if (!s || !s.actions) { g.fillStyle = "#888"; g.fillText("no script open", 10, 20); return; }
  const sc = timelineScale(s);
  g.fillStyle = "#888"; g.font = "11px sans-serif";
  for (let f = 0; f <= s.last + 5; f += Math.max(1, Math.round((s.last + 5) / 10))) { g.fillText(String(f), sc.x(f) - 3, 12); }
  s.actions.forEach((a, i) => {
    const y = 18 + i * TRACK;
    g.fillStyle = i === studio.selected ? "#3b4660" : "#23262d";
    g.fillRect(0, y, canvas.width, TRACK - 2);
    g.fillStyle = "#ccc";
    g.fillText(`${a.name}${a.kind === "au" && a.side !== "both" ? "" : ""} ${a.law}`.slice(0, 18), 4, y + 13);
    const x0 = sc.x(a.start_frame), x1 = sc.x(a.end_frame);
    g.fillStyle = a.kind === "expression" ? "#6a5a2a" : a.kind === "au" ? "#2f5a7a" : "#4a3a6a";
    g.fillRect(x0, y + 1, Math.max(3, x1 - x0), TRACK - 4);
    g.strokeStyle = "#fc6"; g.beginPath();   // the key curve: value 0 at the bottom, 1 at the top
    for (let f = a.start_frame; f <= a.end_frame; f += Math.max(0.25, (a.end_frame - a.start_frame) / 40)) {
      const v = curveValue(a, f), px = sc.x(f), py = y + TRACK - 3 - v * (TRACK - 6);
      if (f === a.start_frame) g.moveTo(px, py); else g.lineTo(px, py);
    }
    g.stroke();
    for (const [kf] of a.keys) { g.fillStyle = "#fc6"; g.fillRect(sc.x(kf) - 1.5, y + 2, 3, 3); }
  });
  s.morphs.forEach((m, k) => {     // the conformation script's head changes, below the actions
    const y = 18 + (s.actions.length + k) * TRACK;
    g.fillStyle = "#20281f"; g.fillRect(0, y, canvas.width, TRACK - 2);
    g.fillStyle = "#cdc"; g.fillText(`${m.from}→${m.to}`.slice(0, 18), 4, y + 13);
    g.fillStyle = "#3f6a3a";
    g.fillRect(sc.x(m.start_frame), y + 1, Math.max(3, sc.x(m.end_frame) - sc.x(m.start_frame)), TRACK - 4);
  });
  const px = sc.x(studio.frame ?? 0);
  g.strokeStyle = "#f55"; g.beginPath(); g.moveTo(px, 14); g.lineTo(px, canvas.height); g.stroke();
}

// Click selects an action; dragging its body moves it, dragging its right end stretches it.
const timeline = $("#timeline");
let grab = null;
timeline.addEventListener("pointerdown", (e) => {
  const s = studio.state && studio.state.script;
  if (!s || !s.actions) return;
  const r = timeline.getBoundingClientRect();
  const x = e.clientX - r.left, y = e.clientY - r.top, i = Math.floor((y - 18) / TRACK);
  const sc = timelineScale(s);
  if (y < 18) { setFrame(Math.max(0, sc.f(x))); return; }
  if (i < 0 || i >= s.actions.length) return;   // (head changes are edited in their own script)
  studio.selected = i;
  editAction();
  const a = s.actions[i];
  const stretch = Math.abs(x - sc.x(a.end_frame)) < 6;
  grab = {i, x0: x, stretch, start: a.start_frame, end: a.end_frame, sc};
  timeline.setPointerCapture(e.pointerId);
  drawTimeline();
});
timeline.addEventListener("pointerup", (e) => {
  if (!grab) return;
  const r = timeline.getBoundingClientRect();
  const df = grab.sc.f(e.clientX - r.left) - grab.sc.f(grab.x0);
  const g = grab; grab = null;
  if (!df) return;
  const start = g.stretch ? g.start : Math.max(0, g.start + df);
  const end = g.stretch ? Math.max(g.start, g.end + df) : start + (g.end - g.start);
  send({action: "script_edit", op: "update", index: g.i, item: {start_frame: start, end_frame: end}});
});

function editAction() {
  const box = $("#action-editor");
  const s = studio.state && studio.state.script;
  box.replaceChildren();
  const add = el("button", {id: "action-add", onclick: () => send({action: "script_edit", op: "add",
    item: {kind: "au", name: "AU12", side: "both", start_frame: studio.frame || 0, end_frame: (studio.frame || 0) + 10,
           start: [0], end: [1], law: "linear"}})}, "Add action");
  box.append(add);
  if (!s || !s.actions || studio.selected === null) return;
  const i = studio.selected, a = s.actions[i];
  const field = (name, value, size = 5) => el("input", {id: `edit-${name}`, value, size});
  const fields = {
    name: field("name", a.name.replace(/[LR]$/, (m) => a.kind === "au" ? "" : m), 10),
    start_frame: field("start_frame", a.start_frame), end_frame: field("end_frame", a.end_frame),
    start: field("start", a.start[0]), end: field("end", a.end[0]), law: field("law", a.law, 12),
    side: field("side", a.side ? {both: "both", left: "l", right: "r"}[a.side] : "both", 4),
    keys: field("keys", a.keys.map(([f, v]) => `${f}:${v[0]}`).join(" "), 28),
  };
  const apply = el("button", {id: "action-apply", onclick: () => {
    const item = {kind: a.kind, name: fields.name.value.trim(), start_frame: parseInt(fields.start_frame.value, 10),
                  end_frame: parseInt(fields.end_frame.value, 10), law: fields.law.value.trim()};
    if (!a.keys.length) { item.start = [parseFloat(fields.start.value)]; item.end = [parseFloat(fields.end.value)]; }
    else {   // a keyed action: its key curve as "frame:value" pairs
      item.keys = fields.keys.value.trim().split(/\s+/).map((kv) => kv.split(":").map(Number)).map(([f, v]) => [f, [v]]);
      delete item.start_frame; delete item.end_frame;
    }
    if (a.kind === "au") item.side = fields.side.value.trim();
    send({action: "script_edit", op: "update", index: i, item});
  }}, "Apply");
  const del = el("button", {id: "action-delete", onclick: () => { studio.selected = null; send({action: "script_edit", op: "delete", index: i}); }}, "Delete");
  box.append(`#${i} ${a.kind}`);
  for (const [k, f] of Object.entries(fields)) {
    if ((k === "start" || k === "end") && a.keys.length) continue;
    if ((k === "keys" || k === "start_frame" || k === "end_frame") && a.keys.length && k !== "keys") continue;
    if (k === "keys" && !a.keys.length) continue;
    if (k === "side" && a.kind !== "au") continue;
    box.append(el("label", {}, k.replace("_", " "), " ", f));
  }
  box.append(apply, del);
}

// ------------------------------------------------------------------ the live rig
$("#rig-start").onclick = () => startRig();
$("#rig-stop").onclick = () => send({action: "rig_stop"});
$("#dub-start").onclick = () => {
  const msg = {action: "rig_overdub", ...rigFrom(), targets: $("#dub-targets").value,
               mode: $("#dub-mode").value, out: $("#dub-out").value.trim()};
  if ($("#dub-first").value.trim()) msg.first = parseInt($("#dub-first").value, 10);
  if ($("#dub-last").value.trim()) msg.last = parseInt($("#dub-last").value, 10);
  send(msg);
};
// What the rig starts from: the choice (a workspace mapping, this page's sliders, a shipped
// mapping, a device found, a simulated one), put into the workspace as the mapping file named.
function buildRigStarts(offers) {
  const select = $("#rig-from");
  const groups = {};
  select.replaceChildren();
  for (const o of offers) {
    if (!groups[o.group]) { groups[o.group] = el("optgroup", {label: o.group}); select.append(groups[o.group]); }
    groups[o.group].append(el("option", {value: o.id}, o.label));
  }
  studio.rigStarts = Object.fromEntries(offers.map((o) => [o.id, o]));
  const chosen = studio.rigStarts[select.value];
  if (chosen && !$("#rig-mapping").value) $("#rig-mapping").value = chosen.file;
}
$("#rig-from").addEventListener("change", (e) => { $("#rig-mapping").value = studio.rigStarts[e.target.value].file; });
function rigFrom() {
  const msg = {start_from: $("#rig-from").value, port: parseInt(location.port || (location.protocol === "https:" ? 443 : 80), 10)};
  const mapping = $("#rig-mapping").value.trim();
  if (mapping) msg.mapping = mapping;
  if (token) msg.token = token;
  return msg;
}
function startRig() {
  const msg = {action: "rig_start", ...rigFrom()};
  if ($("#rig-record").checked) {
    msg.record = true;
    if ($("#rig-take").value.trim()) msg.take = $("#rig-take").value.trim();
  }
  send(msg);
}
$("#surfaces-on").onclick = () => send({action: "surfaces", mapping: $("#rig-mapping").value.trim()});
$("#surfaces-off").onclick = () => send({action: "surfaces", off: true});
function showSurfaces(s) {
  const sent = s && s.sent ? Object.entries(s.sent).map(([d, n]) => `${d}: ${n} sent`).join(", ") : "";
  $("#surfaces-status").textContent = !s ? "" : [s.mapping, sent, ...(s.warnings || [])].filter(Boolean).join(" · ");
}
function showRig(rig, takes) {
  studio.rig = rig;
  if (studio.state && studio.state.next_take) $("#rig-take").placeholder = studio.state.next_take;
  const status = $("#rig-status");
  if (!rig) status.textContent = "the rig is not running";
  else {
    const lat = rig.latency_ms || {};
    const ms = (v) => (v === null || v === undefined ? "–" : v.toFixed(1));
    const dub = rig.overdub ? ` · overdub ${rig.overdub.targets.join(",")} (${rig.overdub.mode}) frame ${rig.overdub.frame} into ${rig.overdub.out}` : "";
    status.textContent = `${rig.mapping}: ${rig.running ? "running" : "stopped"}${dub}` +
      (rig.take ? ` · take ${rig.take}${rig.recording ? " (recording)" : ""}` : "") +
      ` · ${rig.frames || 0} frames · latency p50 ${ms(lat.p50_ms)} ms, p95 ${ms(lat.p95_ms)} ms` +
      (rig.error ? ` · ${rig.error}` : "");
    status.className = rig.error ? "error" : "";
    $("#rig-devices").replaceChildren(...(rig.devices || []).map((d) => el("tr", {},
      el("td", {class: d.connected ? "up" : "down"}, d.connected ? "● connected" : "○ lost"),
      el("td", {}, d.name), el("td", {}, d.kind), el("td", {}, d.url), el("td", {}, `${d.events} events`))));
    let meters = Object.entries(rig.values || {}).filter(([k]) => !k.startsWith("gaze"));
    if (meters.length > 24) meters = meters.filter(([, v]) => v > 0);   // a large mapping: what moves
    $("#rig-meters").replaceChildren(...meters.map(([k, v]) => el("div", {class: "meter"}, el("span", {}, k),
      el("div", {class: "track"}, Object.assign(el("div", {class: "fill"}), {style: `width: ${Math.round(v * 100)}%`})),
      el("span", {}, v.toFixed(2)))));
  }
  if (takes) {
    $("#takes").replaceChildren(...takes.map((t) => el("div", {class: "row"}, t.name,
      t.script ? el("button", {onclick: () => { $("#script-path").value = t.script; send({action: "script_open", path: t.script}); selectPanel("script"); }}, "open in timeline")
               : " (no script yet)")));
  }
}

// ------------------------------------------------------------------ keyboard
document.addEventListener("keydown", (e) => {
  const typing = ["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName) && e.target.type !== "range";
  if (typing || studio.panel === "digitise") return;      // the Digitise tab has its own keys
  const target = {construct: "construct", script: "script"}[studio.panel] || "expression";
  const mod = e.ctrlKey || e.metaKey;
  if (mod && e.key.toLowerCase() === "z") { e.preventDefault(); send({action: e.shiftKey ? "redo" : "undo", target}); }
  else if (mod && e.key.toLowerCase() === "y") { e.preventDefault(); send({action: "redo", target}); }
  else if (e.key === " " && studio.panel === "script") { e.preventDefault(); togglePlay(); }
  else if (e.key === "." || (e.key === "ArrowRight" && studio.panel === "script")) stepFrame(1);
  else if (e.key === "," || (e.key === "ArrowLeft" && studio.panel === "script")) stepFrame(-1);
  else if (e.key.toLowerCase() === "r" && !mod) {   // record: start the rig recording a take, or stop it
    if (studio.rig && studio.rig.running) send({action: "rig_stop"}); else { $("#rig-record").checked = true; startRig(); }
  }
});

// ------------------------------------------------------------------ measuring (faces bench studio)
// Time from a slider's input event to the viewport having drawn the face it asked for;
// studio.phases holds when, after the input, each step of the way was reached.
studio.measureSlider = async (code, moves) => {
  const input = studio.sliders[code].input;
  const out = [];
  studio.arrivals = [];
  studio.phases = [];
  for (let i = 0; i < moves; i++) {
    const t0 = performance.now();
    input.value = ((i % 50) / 50 + 0.01).toFixed(2);
    input.dispatchEvent(new Event("input"));
    const want = studio.seq;
    await new Promise((resolve) => {
      let done = false;      // one read-back a move: a second would wait on the GPU again
      const finish = () => { if (!done) { done = true; viewport.onDrawn = null; viewport.sync(); resolve(); } };
      const check = () => { if (done) return; if (viewport.lastSeq >= want) finish(); else requestAnimationFrame(check); };
      viewport.onDrawn = (seq) => { if (seq >= want) finish(); };
      check();
    });
    const t1 = performance.now();
    out.push(t1 - t0);
    studio.arrivals.push(studio.frameArrived.at - t0);
    studio.phases.push({frame: studio.frameArrived.at - t0,
                        decoded: studio.frameArrived.decoded - t0,
                        draw_start: viewport.drawStartedAt - t0, draw_issued: viewport.drawIssuedAt - t0,
                        finished: t1 - t0, ...viewport.lastDraw});
  }
  input.dispatchEvent(new Event("change"));
  return out;
};
// Frames drawn per second while a slider is dragged (one input event per animation frame).
studio.dragFps = async (code, seconds) => {
  const input = studio.sliders[code].input;
  const start = viewport.drawn, t0 = performance.now();
  let i = 0;
  while (performance.now() - t0 < seconds * 1000) {
    input.value = (0.5 + 0.45 * Math.sin(i++ / 10)).toFixed(3);
    input.dispatchEvent(new Event("input"));
    await new Promise((r) => requestAnimationFrame(r));
  }
  input.dispatchEvent(new Event("change"));
  return (viewport.drawn - start) / ((performance.now() - t0) / 1000);
};

viewport.init("", query).then(connect).catch((err) => show(`viewport: ${err.message}`, true));
