// The Digitise tab: a front and a side photograph, their frames and mesh points clicked as
// on the tablet (rig/studio/digitise.py holds the clicks and writes the view files), the
// guide to the next point, merging with its disagreements (a merge of the reference mesh is
// rigged by the server and is the viewport's head; another mesh's turns over the viewport),
// and the whole head fitted to it.
//
// A click is the puck's button 1 at that place of the photograph (its pixels); keys are
// the puck's buttons: 1 or Space record at the mouse, 2 or Backspace undo, 3 or H hidden,
// 4 or F finish. Drag a placed point or frame corner to move it; drag elsewhere to pan,
// wheel to zoom.

const TURN_DEG_PER_S = 40;
const HIT_PX = 7;                // a press this near a placed point drags it
const DRAG_PX = 3;               // moved more than this: a drag, not a click

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

export class Digitise {
  constructor(studio, panel, face) {
    this.studio = studio;
    this.panel = panel;
    this.state = null;
    this.layout = null;
    this.images = {};            // photo name -> HTMLImageElement (loaded)
    this.zoom = {front: null, side: null};   // per view: {scale, ox, oy}: canvas = (photo - o) * scale
    this.mouse = null;           // the mouse on the photograph, photo pixels
    this.drag = null;
    const token = new URLSearchParams(location.search).get("token");
    this.token = token ? `token=${encodeURIComponent(token)}` : "";
    this.build();
    this.overlay = el("canvas", {id: "merged", width: 512, height: 512, title: "the merged head, turning"});
    // over the viewport (z-index 1) and a photograph behind or over it (backdrop.js: 0 to 3)
    this.overlay.style.cssText = "position:absolute; left:0; top:0; z-index:4; display:none; pointer-events:none;";
    face.style.position = "relative";
    face.prepend(this.overlay);
    this.turnStart = performance.now();
    this.turning = false;        // the overlay's animation frames are requested only while it shows
    this.wake();
    document.addEventListener("keydown", (e) => this.key(e));
  }

  send(msg) { return this.studio.send(Object.assign({action: "digitise"}, msg)); }
  get view() { return this.state ? this.state.current : "front"; }
  get work() { return this.state ? this.state.views[this.view] : null; }

  // ---------------------------------------------------------------- building the panel
  build() {
    const p = this.panel;
    const button = (id, text, title, onclick) => el("button", {id, title, onclick}, text);
    const radio = (v) => {
      const r = el("input", {type: "radio", name: "dg-view", value: v});
      r.addEventListener("change", () => this.send({op: "select", view: v}));
      return el("label", {}, r, v);
    };
    p.append(
      el("div", {class: "row"}, "View", radio("front"), radio("side"),
         el("label", {}, "file ", el("input", {id: "dg-file", size: 14})),
         button("dg-open", "Open", "read this view file: to finish a view begun with the puck, or to go on",
                () => this.send({op: "open", view: this.view, path: this.$("#dg-file").value})),
         button("dg-name", "Save as", "write this view's clicks to this file from now on",
                () => this.send({op: "file", view: this.view, path: this.$("#dg-file").value})),
         button("dg-clear", "Start afresh", "forget this view's clicks (its file is rewritten at the next click)",
                () => this.send({op: "clear", view: this.view}))),
      el("div", {class: "row"}, "Photograph",
         el("select", {id: "dg-photos"}),
         button("dg-use", "Use", "show this workspace photograph for the view",
                () => this.send({op: "photo", view: this.view, photo: this.$("#dg-photos").value})),
         el("input", {id: "dg-upload", type: "file", accept: "image/jpeg,image/png,image/webp"}),
         button("dg-refresh", "↻", "list the workspace's photographs again", () => this.listPhotos())),
      el("div", {class: "row"},
         button("dg-record", "Record (1)", "the puck's button 1: record the point under the cursor", () => this.press("record")),
         button("dg-undo", "Undo (2)", "the puck's button 2: undo the last click", () => this.press("undo")),
         button("dg-hidden", "Hidden (3)", "the puck's button 3: the next point is hidden in this photograph", () => this.press("hidden")),
         button("dg-finish", "Finish (4)", "the puck's button 4: finish the view", () => this.press("finish")),
         button("dg-zoom-in", "+", "zoom in", () => this.zoomBy(1.25)),
         button("dg-zoom-out", "−", "zoom out", () => this.zoomBy(0.8)),
         button("dg-fit", "fit", "the whole photograph", () => { this.zoom[this.view] = null; this.draw(); })),
      el("div", {id: "dg-prompt", class: "message"}),
      el("div", {class: "row dg-work"},
         el("canvas", {id: "dg-photo", width: 530, height: 490}),
         el("div", {},
            el("canvas", {id: "dg-guide", width: 170, height: 200, title: "the reference mesh: the next point lit"}),
            el("div", {id: "dg-next"}),
            el("div", {id: "dg-hidden-list"}))),
      el("div", {class: "row"}, "Tablet",
         el("input", {id: "dg-tablet-url", size: 34, placeholder: "summa:///dev/ttyUSB0 or sim+summa://?scenario=..."}),
         button("dg-tablet-open", "Open tablet", "its puck drives this tab's cursor",
                () => this.send({op: "tablet", url: this.$("#dg-tablet-url").value})),
         button("dg-tablet-close", "Close", "", () => this.send({op: "tablet_close"})),
         el("span", {id: "dg-tablet"})),
      el("div", {class: "row"},
         el("label", {}, "facets ", el("input", {id: "dg-facets", value: "mask.facets", size: 12})),
         el("label", {}, "into ", el("input", {id: "dg-out", value: "subject.pts", size: 12})),
         el("label", {}, "tolerance ", el("input", {id: "dg-tolerance", value: "0.02", size: 5})),
         button("dg-merge", "Merge", "merge the two views into a mirrored head of digitised points", () => this.send({
           op: "merge", facets: this.$("#dg-facets").value, path: this.$("#dg-out").value,
           tolerance: parseFloat(this.$("#dg-tolerance").value)}))),
      el("div", {id: "dg-merged"}),
      el("div", {class: "row"},
         el("label", {}, "fit ", el("input", {id: "dg-to", value: "realistic", size: 10})),
         el("label", {}, "into ", el("input", {id: "dg-head", value: "subject.head", size: 12})),
         button("dg-fit-head", "Fit whole head", "warp a whole rigged head onto the merged points and show it",
                () => this.studio.send({action: "digitise_fit", to: this.$("#dg-to").value, path: this.$("#dg-head").value})),
         el("span", {id: "dg-fitted"})),
    );
    const canvas = this.$("#dg-photo");
    canvas.style.cssText = "background:#111; cursor:crosshair; touch-action:none;";
    canvas.addEventListener("pointerdown", (e) => this.down(e));
    canvas.addEventListener("pointermove", (e) => this.moveTo(e));
    canvas.addEventListener("pointerup", (e) => this.up(e));
    canvas.addEventListener("pointerleave", () => { this.mouse = null; this.draw(); });
    canvas.addEventListener("wheel", (e) => { e.preventDefault(); this.zoomBy(e.deltaY < 0 ? 1.2 : 1 / 1.2, this.at(e)); },
                            {passive: false});
    this.$("#dg-upload").addEventListener("change", (e) => this.upload(e.target.files[0]));
    this.listPhotos();
  }

  $(sel) { return this.panel.querySelector(sel); }

  async listPhotos() {
    try {
      const reply = await fetch(`photos${this.token ? "?" + this.token : ""}`);
      const names = (await reply.json()).photos || [];
      const select = this.$("#dg-photos");
      const was = select.value;
      select.replaceChildren(...names.map((n) => el("option", {value: n}, n)));
      if (names.includes(was)) select.value = was;
    } catch (err) { this.studio.show(`photographs: ${err.message}`, true); }
  }

  // A photograph from this computer: sent to the workspace (checked there), then shown.
  async upload(file) {
    if (!file) return null;
    const reply = await fetch(`photos?name=${encodeURIComponent(file.name)}${this.token ? "&" + this.token : ""}`,
                              {method: "POST", body: file, headers: {"Content-Type": "application/octet-stream"}});
    const body = await reply.json();
    this.$("#dg-upload").value = "";
    if (!reply.ok) { this.studio.show(body.error, true); return null; }
    await this.listPhotos();
    this.$("#dg-photos").value = body.name;
    this.send({op: "photo", view: this.view, photo: body.name});
    return body.name;
  }

  // ---------------------------------------------------------------- state from the server
  setLayout(layout) { this.layout = layout.digitise || null; this.drawGuide(); }

  show(state) {
    if (!state) return;
    this.wake();
    this.state = state;
    const work = this.work;
    this.panel.querySelectorAll("input[name=dg-view]").forEach((r) => { r.checked = r.value === state.current; });
    const file = this.$("#dg-file");
    if (document.activeElement !== file && file.dataset.view !== state.current + work.file) {
      file.value = work.file;
      file.dataset.view = state.current + work.file;
    }
    this.$("#dg-prompt").textContent = `${work.name}: ${work.said ? work.said + " · " : ""}${work.prompt}` +
      (state.error ? ` · ${state.error}` : "");
    this.$("#dg-tablet").textContent = state.tablet
      ? `${state.tablet}: ` + (work.tablet_ready ? "drives the cursor"
                               : `press frame corner ${work.tablet_corners + 1} with the puck`) : "no tablet";
    if (work.photo && !(work.photo.name in this.images)) this.load(work.photo.name);
    const select = this.$("#dg-photos");
    if (work.photo && document.activeElement !== select && [...select.options].some((o) => o.value === work.photo.name)) {
      select.value = work.photo.name;
    }
    const hidden = work.placing_frame ? [] : Object.entries(work.points).filter(([, p]) => p === null).map(([n]) => n);
    this.$("#dg-hidden-list").textContent = hidden.length ? `hidden here: ${hidden.join(", ")}` : "";
    this.showMerged(state.merged);
    this.$("#dg-fitted").textContent = state.fitted ? `shown: ${state.fitted}` : "";
    this.draw();
    this.drawGuide();
  }

  load(name) {
    const img = new Image();
    img.onload = () => { this.images[name] = img; this.draw(); };
    img.onerror = () => this.studio.show(`${name}: cannot be shown`, true);
    img.src = `photo?name=${encodeURIComponent(name)}${this.token ? "&" + this.token : ""}`;
    this.images[name] = null;
  }

  showMerged(merged) {
    const box = this.$("#dg-merged");
    if (!merged) { box.replaceChildren(); return; }
    const rows = merged.disagreements.map((d) => el("tr", {class: merged.worst.includes(d.number) ? "worst" : ""},
      el("td", {}, `point ${d.number}`), el("td", {}, `front ${d.front.toFixed(4)}`),
      el("td", {}, `side ${d.side.toFixed(4)}`), el("td", {}, `apart ${d.apart.toFixed(4)}`)));
    box.replaceChildren(
      el("div", {}, `wrote ${merged.path}: ${merged.positions.length} points, ${merged.triangles.length} triangles` +
                    (merged.estimated.length ? `; estimated (hidden in one view): ${merged.estimated.join(", ")}` : "")),
      merged.disagreements.length
        ? el("div", {}, `heights disagree by more than ${merged.tolerance}:`, el("table", {id: "dg-disagree"}, ...rows))
        : el("div", {}, `the two views agree on every height within ${merged.tolerance}`),
      el("div", {id: "dg-rigged"}, merged.rigged ? `rigged as ${merged.rigged}: in the viewport, the sliders move it`
                                   : merged.unrigged ? `not rigged: ${merged.unrigged}` : ""));
  }

  // ---------------------------------------------------------------- the photograph
  fitZoom(work) {
    const c = this.$("#dg-photo");
    const s = Math.min(c.width / work.photo.width, c.height / work.photo.height);
    return {scale: s, ox: -(c.width / s - work.photo.width) / 2, oy: -(c.height / s - work.photo.height) / 2};
  }

  zoomOf(work) {
    if (!this.zoom[work.name]) this.zoom[work.name] = this.fitZoom(work);
    return this.zoom[work.name];
  }

  // Photo pixels <-> canvas pixels, and the page coordinates of a photo pixel (tests click there).
  toCanvas(work, p) { const z = this.zoomOf(work); return [(p[0] - z.ox) * z.scale, (p[1] - z.oy) * z.scale]; }
  toPhoto(work, c) { const z = this.zoomOf(work); return [z.ox + c[0] / z.scale, z.oy + c[1] / z.scale]; }
  toPage(px, py) {
    const r = this.$("#dg-photo").getBoundingClientRect();
    const [cx, cy] = this.toCanvas(this.work, [px, py]);
    return [r.left + cx, r.top + cy];
  }

  at(e) {
    const c = this.$("#dg-photo"), r = c.getBoundingClientRect();
    return [(e.clientX - r.left) * c.width / r.width, (e.clientY - r.top) * c.height / r.height];
  }

  zoomBy(factor, about) {
    const work = this.work;
    if (!work || !work.photo) return;
    const c = this.$("#dg-photo");
    const centre = about || [c.width / 2, c.height / 2];
    const z = this.zoomOf(work), fixed = this.toPhoto(work, centre);
    const scale = Math.max(0.02, Math.min(40, z.scale * factor));
    this.zoom[work.name] = {scale, ox: fixed[0] - centre[0] / scale, oy: fixed[1] - centre[1] / scale};
    this.draw();
  }

  // What a press on the canvas lands on: a placed point or corner (to drag), else nothing.
  hit(work, c) {
    let best = null, bestD = HIT_PX;
    const consider = (what, p) => {
      const q = this.toCanvas(work, p), d = Math.hypot(q[0] - c[0], q[1] - c[1]);
      if (d < bestD) { bestD = d; best = what; }
    };
    if (!work.placing_frame) {
      work.corners.forEach((p, i) => consider({corner: i + 1}, p));
      for (const [n, p] of Object.entries(work.points)) if (p) consider({number: parseInt(n, 10)}, p);
    }
    return best;
  }

  down(e) {
    const work = this.work;
    if (!work || !work.photo) { this.studio.show(`view ${this.view}: open its photograph first`, true); return; }
    const c = this.at(e);
    this.$("#dg-photo").setPointerCapture(e.pointerId);
    this.drag = {start: c, last: c, target: this.hit(work, c), moved: false, zoom: {...this.zoomOf(work)}};
  }

  moveTo(e) {
    const work = this.work;
    if (!work || !work.photo) return;
    const c = this.at(e);
    this.mouse = this.toPhoto(work, c);
    const d = this.drag;
    if (d) {
      if (Math.hypot(c[0] - d.start[0], c[1] - d.start[1]) > DRAG_PX) d.moved = true;
      if (d.moved && !d.target) {           // pan: the photograph follows the mouse
        const z = this.zoom[work.name];
        z.ox = d.zoom.ox - (c[0] - d.start[0]) / z.scale;
        z.oy = d.zoom.oy - (c[1] - d.start[1]) / z.scale;
      }
      d.last = c;
    }
    this.draw();
  }

  up(e) {
    const d = this.drag, work = this.work;
    this.drag = null;
    if (!d || !work) return;
    const p = this.toPhoto(work, this.at(e));
    if (d.target && d.moved) this.send(Object.assign({op: "move", view: work.name, x: p[0], y: p[1]}, d.target));
    else if (!d.moved) this.send({op: "press", view: work.name, button: "record", x: p[0], y: p[1]});
    this.draw();
  }

  press(button) {
    const msg = {op: "press", view: this.view, button};
    if (button === "record") {
      if (!this.mouse) { this.studio.show("record: put the mouse on the photograph (or click it)", true); return; }
      [msg.x, msg.y] = this.mouse;
    }
    this.send(msg);
  }

  key(e) {
    if (this.studio.panel !== "digitise") return;
    if (["INPUT", "SELECT", "TEXTAREA"].includes(e.target.tagName) && e.target.type !== "range") return;
    const mod = e.ctrlKey || e.metaKey;
    const k = e.key.toLowerCase();
    let button = null;
    if (k === "1" || k === " ") button = "record";
    else if (k === "2" || k === "backspace" || (mod && k === "z")) button = "undo";
    else if (k === "3" || k === "h") button = "hidden";
    else if (k === "4" || k === "f") button = "finish";
    if (!button) return;
    e.preventDefault();
    this.press(button);
  }

  draw() {
    const c = this.$("#dg-photo"), g = c.getContext("2d"), work = this.work;
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = "#111";
    g.fillRect(0, 0, c.width, c.height);
    if (!work) return;
    if (!work.photo) {
      g.fillStyle = "#999";
      g.fillText(`open the ${work.name} photograph: upload it, or pick one of the workspace`, 20, 30);
      return;
    }
    const z = this.zoomOf(work), img = this.images[work.photo.name];
    if (img) {
      g.imageSmoothingEnabled = z.scale < 2;
      g.drawImage(img, -z.ox * z.scale, -z.oy * z.scale, work.photo.width * z.scale, work.photo.height * z.scale);
    }
    const corners = work.corners.map((p) => this.toCanvas(work, p));
    g.lineWidth = 1;
    g.strokeStyle = work.placing_frame ? "#fc6" : "#6cf";
    if (corners.length === 2) {
      g.setLineDash([5, 4]);
      g.strokeRect(corners[0][0], corners[0][1], corners[1][0] - corners[0][0], corners[1][1] - corners[0][1]);
      g.setLineDash([]);
    }
    corners.forEach(([x, y], i) => { this.cross(g, x, y, 7, g.strokeStyle); g.fillStyle = g.strokeStyle; g.fillText(`corner ${i + 1}`, x + 6, y - 6); });
    const worst = this.state.merged ? this.state.merged.worst : [];
    for (const [n, p] of Object.entries(work.points)) {
      if (!p) continue;
      let [x, y] = this.toCanvas(work, p);
      if (this.drag && this.drag.moved && this.drag.target && this.drag.target.number === parseInt(n, 10)) [x, y] = this.drag.last;
      g.fillStyle = "#5e5";
      g.beginPath(); g.arc(x, y, 3, 0, 2 * Math.PI); g.fill();
      g.fillText(n, x + 5, y - 4);
      if (worst.includes(parseInt(n, 10))) {
        g.strokeStyle = "#f44"; g.lineWidth = 2;
        g.beginPath(); g.arc(x, y, 11, 0, 2 * Math.PI); g.stroke();
        g.lineWidth = 1;
      }
    }
    if (work.cursor && this.state.tablet) { const [x, y] = this.toCanvas(work, work.cursor); this.cross(g, x, y, 14, "#f6f"); }
  }

  cross(g, x, y, r, color) {
    g.strokeStyle = color;
    g.beginPath(); g.moveTo(x - r, y); g.lineTo(x + r, y); g.moveTo(x, y - r); g.lineTo(x, y + r); g.stroke();
  }

  // ---------------------------------------------------------------- the guide
  // The reference mesh's points as this view sees them, the next one lit.
  drawGuide() {
    const c = this.$("#dg-guide"), g = c.getContext("2d"), work = this.work;
    g.fillStyle = "#1f2228"; g.fillRect(0, 0, c.width, c.height);
    if (!this.layout || !work) return;
    const side = work.angle === 90;
    const pts = this.layout.points;
    const xs = pts.map((p) => (side ? p.side[0] : p.front[0])), ys = pts.map((p) => p.front[1]);
    const [x0, x1] = [Math.min(...xs, side ? 0 : -Math.max(...xs)), Math.max(...xs)];
    const [y0, y1] = [Math.min(...ys), Math.max(...ys)];
    const s = Math.min((c.width - 30) / Math.max(1e-6, x1 - x0), (c.height - 40) / Math.max(1e-6, y1 - y0));
    const at = (h, y) => [15 + (h - x0) * s, 15 + (y1 - y) * s];
    const hAt = (p) => (side ? p.side[0] : p.front[0]);
    g.strokeStyle = "#3a4150";
    for (const [a, b] of this.layout.lines) {
      const [pa, pb] = [pts[a - 1], pts[b - 1]];
      const [qa, qb] = [at(hAt(pa), pa.front[1]), at(hAt(pb), pb.front[1])];
      g.beginPath(); g.moveTo(...qa); g.lineTo(...qb); g.stroke();
      if (!side) { g.beginPath(); g.moveTo(...at(-hAt(pa), pa.front[1])); g.lineTo(...at(-hAt(pb), pb.front[1])); g.stroke(); }
    }
    const next = work.finished ? null : work.next;
    for (const p of pts) {
      const [x, y] = at(hAt(p), p.front[1]);
      const done = work.points[String(p.number)] !== undefined;
      g.fillStyle = p.number === next ? "#ff4" : done ? "#5a5" : "#889";
      g.beginPath(); g.arc(x, y, p.number === next ? 6 : 2.5, 0, 2 * Math.PI); g.fill();
      if (!side && p.front[0] > 1e-3) { g.fillStyle = "#444a55"; g.beginPath(); g.arc(...at(-p.front[0], p.front[1]), 2, 0, 2 * Math.PI); g.fill(); }
    }
    const label = this.$("#dg-next");
    const point = next ? pts.find((p) => p.number === next) : null;
    label.textContent = work.finished ? "view finished" : work.placing_frame ? "place the frame on the photograph"
      : work.corners.length < 2 ? `frame corner ${work.corners.length + 1}`
      : point ? `next: point ${next}, ${point.label}` : next ? `next: point ${next}` : "";
  }

  // ---------------------------------------------------------------- the merged head
  // Drawn over the viewport, turning, while the tab shows a merge that could not be rigged
  // (its points are not the reference mesh's) and no fitted head yet; a rigged merge is the
  // viewport's own head.
  // It turns in animation frames of its own only while it shows: a page that asked for
  // every frame would have the browser run its frame lifecycle on every one.
  wake() {
    if (this.turning) return;
    this.turning = true;
    requestAnimationFrame((t) => this.turn(t));
  }

  turn(t) {
    const merged = this.state && this.state.merged;
    const on = merged && !merged.rigged && !this.state.fitted && this.studio.panel === "digitise";
    const display = on ? "block" : "none";
    if (this.overlay.style.display !== display) this.overlay.style.display = display;
    if (!on) { this.turning = false; return; }
    requestAnimationFrame((t2) => this.turn(t2));
    const view = document.getElementById("viewport");
    const c = this.overlay;
    if (c.width !== view.width || c.height !== view.height) { c.width = view.width; c.height = view.height; }
    c.style.width = `${view.clientWidth}px`; c.style.height = `${view.clientHeight}px`;
    const g = c.getContext("2d");
    // the viewport's own background, so the overlay reads as the viewport showing another head
    const bg = this.studio.viewport?.mesh?.info.background ?? [0, 0, 0];
    g.fillStyle = `rgb(${bg.map((v) => Math.round(v * 255)).join(", ")})`;
    g.fillRect(0, 0, c.width, c.height);
    const a = ((t - this.turnStart) / 1000 * TURN_DEG_PER_S) * Math.PI / 180;
    this.orbit = a;
    const cos = Math.cos(a), sin = Math.sin(a), s = Math.min(c.width, c.height);
    // as the viewport's orthographic camera: the [-0.5, 0.5] box fills the shorter side
    const P = merged.positions.map(([x, y, z]) => [x * cos - z * sin, y, x * sin + z * cos]);
    const scr = P.map(([x, y]) => [c.width / 2 + x * s, c.height / 2 - y * s]);
    const tris = merged.triangles.map((t3) => ({t: t3, depth: (P[t3[0]][2] + P[t3[1]][2] + P[t3[2]][2]) / 3}));
    tris.sort((u, v) => u.depth - v.depth);
    for (const {t: [i, j, k]} of tris) {
      const u = [P[j][0] - P[i][0], P[j][1] - P[i][1], P[j][2] - P[i][2]];
      const v = [P[k][0] - P[i][0], P[k][1] - P[i][1], P[k][2] - P[i][2]];
      const n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
      const len = Math.hypot(...n) || 1;
      const light = 0.25 + 0.75 * Math.abs(n[2] / len);
      const shade = Math.round(200 * light);
      g.fillStyle = `rgb(${shade}, ${Math.round(shade * 0.82)}, ${Math.round(shade * 0.72)})`;
      g.strokeStyle = "#222";
      g.beginPath(); g.moveTo(...scr[i]); g.lineTo(...scr[j]); g.lineTo(...scr[k]); g.closePath(); g.fill(); g.stroke();
    }
    g.fillStyle = "#ddd";
    g.fillText(`merged: ${merged.path}`, 10, 16);
  }
}
