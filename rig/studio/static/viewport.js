// The face viewport: WebGL2 drawing with the renderer's own shaders (served from
// /shaders/, turned into GLSL ES 3.00), so the page looks like `faces render`:
// same camera (faces_core/render/camera.py), colours, light, modes and draw order.
// As the renderer does, the skin facets none of whose corners is compressed are drawn with
// "plain" programs (compiled with CREASES 0: a cheaper fragment shader, the same image),
// the creased facets first with the normal ones.
// In "shaded" mode the page draws the natural look (faces_core/render/natural.py) with its
// shaders: skin per pixel with folds, the eyes by their own shader with the lids' shadow,
// then the brows and lashes as strands (hair.vert poses them from this frame's positions,
// read from a texture). A quick frame (a drag) is drawn as the live loop's renderer draws
// (its live tier): the skin lit per vertex (skin_vertex.*) with its back faces culled, a
// third of the strands three times as wide; and at half the canvas's pixels each way (the
// page's CSS scales it up), its skin a third of the facets (the mesh message's lighter
// element buffer, rig/studio/light_skin.py, on the same vertices): a fraction of the
// refined frame's work for software GL, which pays per facet. The refined frame after it
// is full size, per pixel, on the full mesh. "faces" draws the thesis look.

const HALF_EXTENT = 0.5, DEPTH_RANGE = 2.0, PERSPECTIVE_DISTANCE = 3.0;
const ATTRIBUTES = ["in_position", "in_normal", "in_color", "in_surface", "in_crease", "in_rest",
                    "in_albedo", "in_skin", "in_eye"];
const SIZES = [3, 3, 3, 3, 3, 3, 3, 4, 4];
const LID_POINTS = 96;      // as natural.py
const HEADER_BYTES = 36;

// Camera, as camera.py: row-major 4x4 arrays.
export function viewMatrix(orbitDeg, projection) {
  const a = -orbitDeg * Math.PI / 180, c = Math.cos(a), s = Math.sin(a);
  const z = projection === "perspective" ? -PERSPECTIVE_DISTANCE : 0;
  return [c, 0, s, 0,  0, 1, 0, 0,  -s, 0, c, z,  0, 0, 0, 1];
}

export function projectionMatrix(aspect, projection) {
  let hw = HALF_EXTENT, hh = HALF_EXTENT;
  if (aspect >= 1) hw *= aspect; else hh /= aspect;
  if (projection !== "perspective") {
    return [1 / hw, 0, 0, 0,  0, 1 / hh, 0, 0,  0, 0, -1 / DEPTH_RANGE, 0,  0, 0, 0, 1];
  }
  const near = 0.1, far = PERSPECTIVE_DISTANCE + 2.0, focal = PERSPECTIVE_DISTANCE - HALF_EXTENT;
  return [focal / hw, 0, 0, 0,  0, focal / hh, 0, 0,
          0, 0, -(far + near) / (far - near), -2 * far * near / (far - near),  0, 0, -1, 0];
}

// A shader compiled without creases (crease.glsl), as the renderer's `without_creases`.
export function withoutCreases(text) {
  const end = text.indexOf("\n");
  return `${text.slice(0, end)}\n#define CREASES 0${text.slice(end)}`;
}

function transpose(m) {
  const out = new Float32Array(16);
  for (let r = 0; r < 4; r++) for (let c = 0; c < 4; c++) out[c * 4 + r] = m[r * 4 + c];
  return out;
}

export class Viewport {
  constructor(canvas) {
    this.canvas = canvas;
    // No multisampling on the canvas itself: a refined frame is drawn multisampled into
    // our own framebuffer (4 samples, as `faces render`) and resolved onto the canvas; a
    // frame in the middle of a drag is drawn straight to the canvas, which software GL
    // does in half the time. The drawing buffer is not preserved (each frame is drawn
    // whole, so the browser hands it to the compositor without copying it), and the
    // canvas may be shown out of step with the rest of the page (desynchronized).
    const gl = canvas.getContext("webgl2", {antialias: false, preserveDrawingBuffer: false, desynchronized: true,
                                            powerPreference: "high-performance"});
    if (!gl) throw new Error("this browser has no WebGL2");
    this.gl = gl;
    this.msaa = null;
    this.refined = false;      // the canvas shows the current face and view, multisampled
    this.mode = "shaded";
    this.look = "natural";     // or "faces"
    this.orbit = 0;
    this.projection = "ortho";
    this.tint = {blush: 0, pallor: 0};
    this.clearAlpha = 1;       // 0: the background left clear, a photograph behind shows (backdrop.js)
    this.mesh = null;
    this.fullWidth = canvas.width;     // the refined frame's size (the canvas's, as the page made it)
    this.fullHeight = canvas.height;
    this.quickScale = 0.5;     // a quick frame's size each way, of the full size
    this.quickLight = true;    // a quick frame draws the lighter skin (false: the full one, to compare)
    this.quickLightEyes = true;    // ... and, with it, the lighter eyes (false: the full eyes, to compare)
    this.lastDraw = null;      // what the last frame drew: refined, width, height, pixels, draw calls, culled,
                               // facets (all drawn) and skinFacets (the skin's: the light skin's in a quick frame)
    this.drawn = 0;            // frames drawn (for tests and the benchmark)
    this.lastSeq = 0;          // the seq of the last frame drawn
    this.creasedIndexCount = 0;  // skin indices drawn creased (at the start of the index buffer)
    this.onDrawn = null;
  }

  async init(base, query) {
    const load = async (name) => {
      const r = await fetch(`${base}/shaders/${name}${query}`);
      if (!r.ok) throw new Error(`shader ${name}: ${r.status}`);
      return r.text();
    };
    const names = ["face.vert", "gouraud.frag", "flat.frag", "cornea.frag", "wire.vert", "wire.frag",
                   "natural.vert", "skin.frag", "eye.frag", "skin_vertex.vert", "skin_vertex.frag", "hair.vert",
                   "hair.frag"];
    const src = Object.fromEntries(await Promise.all(names.map(async (n) => [n, await load(n)])));
    this.programs = {
      face: this.program(src["face.vert"], src["gouraud.frag"]),
      flat: this.program(src["face.vert"], src["flat.frag"]),
      cornea: this.program(src["face.vert"], src["cornea.frag"]),
      wire: this.program(src["wire.vert"], src["wire.frag"]),
      plainFace: this.program(withoutCreases(src["face.vert"]), withoutCreases(src["gouraud.frag"])),
      plainFlat: this.program(withoutCreases(src["face.vert"]), withoutCreases(src["flat.frag"])),
      skin: this.program(src["natural.vert"], src["skin.frag"]),
      vertexSkin: this.program(withoutCreases(src["skin_vertex.vert"]), withoutCreases(src["skin_vertex.frag"])),
      vertexFold: this.program(src["skin_vertex.vert"], src["skin_vertex.frag"]),
      plainSkin: this.program(withoutCreases(src["natural.vert"]), withoutCreases(src["skin.frag"])),
      // as the renderer's eye program: each eye vertex measures only its own eye's lids
      eye: this.program(withoutCreases(src["natural.vert"]).replace("#define CREASES 0",
                                                                    "#define CREASES 0\n#define LID_SHADOW 1\n#define LID_SPLIT 1"),
                        src["eye.frag"]),
      hair: this.program(src["hair.vert"], src["hair.frag"]),
    };
  }

  program(vsrc, fsrc) {
    const gl = this.gl;
    const shader = (type, text) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, text);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vsrc));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fsrc));
    ATTRIBUTES.forEach((name, i) => gl.bindAttribLocation(p, i, name));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    const uniforms = {};
    const count = gl.getProgramParameter(p, gl.ACTIVE_UNIFORMS);
    for (let i = 0; i < count; i++) {
      const info = gl.getActiveUniform(p, i);
      uniforms[info.name] = {loc: gl.getUniformLocation(p, info.name), type: info.type};
    }
    return {p, uniforms};
  }

  // The mesh message: "MSH1", uint32 JSON length, JSON, triangles, edges, colours, flags,
  // rest positions, the natural look's arrays and strands, then a quick frame's triangles.
  setMesh(buffer) {
    const gl = this.gl;
    const view = new DataView(buffer);
    const length = view.getUint32(4, true);
    const info = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 8, length)));
    let offset = 8 + length;
    const part = (i, Type) => {
      const bytes = info.lengths[i];
      const arr = new Type(buffer.slice(offset, offset + bytes));
      offset += bytes;
      return arr;
    };
    let triangles = part(0, Uint32Array), edges = part(1, Uint32Array);
    const colors = part(2, Float32Array), flags = part(3, Float32Array), rest = part(4, Float32Array);
    const albedo = part(5, Float32Array), skinData = part(6, Float32Array), eyeData = part(7, Float32Array);
    const ribbons = part(8, Float32Array), ribbonIndices = part(9, Uint32Array);
    let quick = part(10, Uint32Array);     // a quick frame's: the skin, the sclera, the cornea, decimated
    if (this.mesh) this.release();
    const buf = (target, data, usage) => {
      const b = gl.createBuffer();
      gl.bindBuffer(target, b);
      gl.bufferData(target, data, usage);
      return b;
    };
    const n = info.vertices;
    const m = {info, n, indexType: gl.UNSIGNED_INT, indexSize: 4};
    if (n <= 65536) {    // 16-bit indices where they suffice: much cheaper for software GL
      triangles = Uint16Array.from(triangles);
      edges = Uint16Array.from(edges);
      quick = Uint16Array.from(quick);
      m.indexType = gl.UNSIGNED_SHORT;
      m.indexSize = 2;
    }
    m.motion = buf(gl.ARRAY_BUFFER, n * 24, gl.DYNAMIC_DRAW);   // position and normal, interleaved
    m.color = buf(gl.ARRAY_BUFFER, colors, gl.STATIC_DRAW);
    m.surface = buf(gl.ARRAY_BUFFER, flags, gl.STATIC_DRAW);
    m.crease = buf(gl.ARRAY_BUFFER, new Float32Array(n * 3), gl.DYNAMIC_DRAW);   // zero: no creases
    m.rest = buf(gl.ARRAY_BUFFER, rest, gl.STATIC_DRAW);
    m.albedo = buf(gl.ARRAY_BUFFER, albedo, gl.STATIC_DRAW);
    m.skin = buf(gl.ARRAY_BUFFER, skinData, gl.STATIC_DRAW);
    m.eye = buf(gl.ARRAY_BUFFER, eyeData, gl.STATIC_DRAW);
    m.creased = false;
    m.positions = new Float32Array(n * 3);   // the face as the frames so far left it
    m.normals = new Float32Array(n * 3);
    m.moving = new Float32Array(n * 6);      // both, as the motion buffer holds them
    const vao = (indices) => {
      const v = gl.createVertexArray();
      gl.bindVertexArray(v);
      [m.motion, m.motion, m.color, m.surface, m.crease, m.rest, m.albedo, m.skin, m.eye].forEach((b, i) => {
        gl.bindBuffer(gl.ARRAY_BUFFER, b);
        gl.enableVertexAttribArray(i);
        if (i < 2) gl.vertexAttribPointer(i, SIZES[i], gl.FLOAT, false, 24, 12 * i);
        else gl.vertexAttribPointer(i, SIZES[i], gl.FLOAT, false, 0, 0);
      });
      const b = buf(gl.ELEMENT_ARRAY_BUFFER, indices, gl.DYNAMIC_DRAW);
      gl.bindVertexArray(null);
      return [v, b];
    };
    [m.faceVao, m.triangleBuffer] = vao(triangles);
    [m.wireVao, m.edgeBuffer] = vao(edges);
    [m.quickVao, m.quickBuffer] = vao(quick);
    if (ribbonIndices.length) this.setStrands(m, ribbons, ribbonIndices, buf);
    // The skin's facets in front-to-back order; each creased frame puts those touching
    // compressed skin first (`orderSkin`), the cornea's stay last.
    m.skinTriangles = triangles.slice(0, info.skin_indices);
    m.quickSkinTriangles = quick.slice(0, info.light_skin_indices + info.light_sclera_indices);
    this.creasedIndexCount = 0;
    this.quickCreasedIndexCount = 0;
    this.mesh = m;
    this.headVersion = info.head_version;
  }

  // The brows and lashes (hair.py): ribbon vertices (the skin triangle's corners as int32,
  // the root in it, the point's offset and tangent in its frame, side, along, width,
  // kind) and their triangles; the positions texture hair.vert reads, one texel a vertex.
  setStrands(m, ribbons, indices, buf) {
    const gl = this.gl, prog = this.programs.hair.p;
    m.hairVao = gl.createVertexArray();
    gl.bindVertexArray(m.hairVao);
    m.hairBuffer = buf(gl.ARRAY_BUFFER, ribbons, gl.STATIC_DRAW);
    const stride = 64;
    const attrib = (name, size, offset, integer) => {
      const loc = gl.getAttribLocation(prog, name);
      if (loc < 0) return;
      gl.enableVertexAttribArray(loc);
      if (integer) gl.vertexAttribIPointer(loc, size, gl.INT, stride, offset);
      else gl.vertexAttribPointer(loc, size, gl.FLOAT, false, stride, offset);
    };
    attrib("in_triangle", 3, 0, true);
    attrib("in_bary", 3, 12, false);
    attrib("in_offset", 3, 24, false);
    attrib("in_local_tangent", 3, 36, false);
    attrib("in_strand", 4, 48, false);
    m.hairIndexBuffer = buf(gl.ELEMENT_ARRAY_BUFFER, indices, gl.STATIC_DRAW);
    gl.bindVertexArray(null);
    // the refined frame's strands, then a quick frame's (the live tier's: a third, every
    // other point of each), drawn from after them
    m.hairCount = Math.min(m.info.natural.strand_indices, indices.length);
    m.liveHairCount = Math.min(m.info.natural.live_strand_indices, indices.length - m.hairCount);
    m.texWidth = Math.min(m.n, 2048);
    const rows = Math.ceil(m.n / m.texWidth);
    m.texData = new Float32Array(m.texWidth * rows * 3);
    m.hairTexture = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, m.hairTexture);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB32F, m.texWidth, rows, 0, gl.RGB, gl.FLOAT, m.texData);
    gl.bindTexture(gl.TEXTURE_2D, null);
  }

  release() {
    const gl = this.gl, m = this.mesh;
    if (m.hairVao) {
      gl.deleteBuffer(m.hairBuffer);
      gl.deleteBuffer(m.hairIndexBuffer);
      gl.deleteTexture(m.hairTexture);
      gl.deleteVertexArray(m.hairVao);
    }
    [m.motion, m.color, m.surface, m.crease, m.rest, m.albedo, m.skin, m.eye, m.triangleBuffer, m.edgeBuffer,
     m.quickBuffer].forEach((b) => gl.deleteBuffer(b));
    gl.deleteVertexArray(m.faceVao);
    gl.deleteVertexArray(m.wireVao);
    gl.deleteVertexArray(m.quickVao);
    this.mesh = null;
  }

  // A frame message (rig/studio/mesh.py frame_message): magic, seq, head version, vertex
  // count n, blush, pallor, creased, vertices sent, compressed vertices; then positions
  // and normals of all n vertices, or (fewer sent) the indices of the vertices changed
  // since the last frame and their positions and normals; then, when creased, the indices
  // of the compressed vertices and their compression (the others have none).
  setFrame(buffer) {
    const gl = this.gl, m = this.mesh;
    const header = new DataView(buffer, 0, HEADER_BYTES);
    const seq = header.getUint32(4, true), n = header.getUint32(12, true);
    if (!m || n !== m.n) return false;
    this.tint = {blush: header.getFloat32(16, true), pallor: header.getFloat32(20, true)};
    const creased = header.getUint32(24, true) === 1;
    const sent = header.getUint32(28, true), compressed = header.getUint32(32, true);
    let offset = HEADER_BYTES;
    const take = (Type, count) => { const a = new Type(buffer, offset, count); offset += count * 4; return a; };
    if (sent === n) {
      m.positions.set(take(Float32Array, n * 3));
      m.normals.set(take(Float32Array, n * 3));
    } else {
      const index = take(Uint32Array, sent), p = take(Float32Array, sent * 3), q = take(Float32Array, sent * 3);
      for (let k = 0; k < sent; k++) {
        const v = 3 * index[k], i = 3 * k;
        m.positions[v] = p[i]; m.positions[v + 1] = p[i + 1]; m.positions[v + 2] = p[i + 2];
        m.normals[v] = q[i]; m.normals[v + 1] = q[i + 1]; m.normals[v + 2] = q[i + 2];
      }
    }
    const p = m.positions, q = m.normals, both = m.moving;
    for (let v = 0, i = 0, j = 0; v < n; v++, i += 3, j += 6) {
      both[j] = p[i]; both[j + 1] = p[i + 1]; both[j + 2] = p[i + 2];
      both[j + 3] = q[i]; both[j + 4] = q[i + 1]; both[j + 5] = q[i + 2];
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, m.motion);      // one upload a frame
    gl.bufferSubData(gl.ARRAY_BUFFER, 0, both);
    if (m.hairTexture) {       // the strands ride on this frame's skin
      m.texData.set(m.positions);
      gl.bindTexture(gl.TEXTURE_2D, m.hairTexture);
      gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, 0, m.texWidth, m.texData.length / (3 * m.texWidth), gl.RGB, gl.FLOAT,
                       m.texData);
      gl.bindTexture(gl.TEXTURE_2D, null);
    }
    if (creased || m.creased) {    // zeros once after a creased frame, as the renderer does
      let compression = null;
      if (creased) {
        compression = new Float32Array(n * 3);
        const index = take(Uint32Array, compressed), c = take(Float32Array, compressed * 3);
        for (let k = 0; k < compressed; k++) compression.set(c.subarray(3 * k, 3 * k + 3), 3 * index[k]);
      }
      gl.bindBuffer(gl.ARRAY_BUFFER, m.crease);
      gl.bufferSubData(gl.ARRAY_BUFFER, 0, compression || new Float32Array(n * 3));
      m.creased = creased;
      this.orderSkin(compression);
    }
    this.frameSeq = seq;
    this.haveFrame = true;
    return true;
  }

  // As the renderer's `_order_skin`: the skin facets with a corner compressed beyond
  // PLAIN_BELOW first (drawn creased), then the rest (drawn plain), each part keeping the
  // front-to-back order. Without compression the original order comes back. The quick
  // frame's lighter skin is split the same way (its facets are the full skin's vertices').
  orderSkin(compression) {
    const m = this.mesh;
    let strong = null;
    if (compression) {
      const limit = m.info.plain_below * m.info.plain_below;
      strong = new Uint8Array(m.n);
      for (let v = 0, i = 0; v < m.n; v++, i += 3) {
        const x = compression[i], y = compression[i + 1], z = compression[i + 2];
        strong[v] = x * x + y * y + z * z > limit ? 1 : 0;
      }
    }
    this.creasedIndexCount = this.orderFacets(m.faceVao, m.skinTriangles, strong, this.creasedIndexCount);
    this.quickCreasedIndexCount = this.orderFacets(m.quickVao, m.quickSkinTriangles, strong,
                                                   this.quickCreasedIndexCount);
  }

  // One element buffer's skin (`skin`, at its start) with the facets touching a `strong`
  // vertex first; returns how many indices those are (`before`: as it was ordered).
  orderFacets(vao, skin, strong, before) {
    const gl = this.gl;
    let ordered = skin, count = 0;
    if (strong) {
      const facets = skin.length / 3, creased = new Uint8Array(facets);
      for (let f = 0; f < facets; f++) {
        creased[f] = strong[skin[3 * f]] | strong[skin[3 * f + 1]] | strong[skin[3 * f + 2]];
        count += 3 * creased[f];
      }
      ordered = new skin.constructor(skin.length);
      let k = 0;
      for (const want of [1, 0]) {      // the creased facets, then the plain ones
        for (let f = 0; f < facets; f++) {
          if (creased[f] !== want) continue;
          ordered[k++] = skin[3 * f]; ordered[k++] = skin[3 * f + 1]; ordered[k++] = skin[3 * f + 2];
        }
      }
    }
    if (count === 0 && before === 0) return 0;   // already in the plain order
    gl.bindVertexArray(vao);          // (the element buffer belongs to the VAO)
    gl.bufferSubData(gl.ELEMENT_ARRAY_BUFFER, 0, ordered);
    gl.bindVertexArray(null);
    return count;
  }

  setUniforms(prog) {
    const gl = this.gl, m = this.mesh, info = m.info;
    gl.useProgram(prog.p);
    const view = viewMatrix(this.orbit, this.projection);
    const proj = projectionMatrix(this.canvas.width / this.canvas.height, this.projection);
    const t = info.towards_light;
    const toLight = [0, 1, 2].map((r) => view[r * 4] * t[0] + view[r * 4 + 1] * t[1] + view[r * 4 + 2] * t[2]);
    const rotate = (t) => [0, 1, 2].map((r) => view[r * 4] * t[0] + view[r * 4 + 1] * t[1] + view[r * 4 + 2] * t[2]);
    const nat = info.natural;
    const lids = {};
    for (const [name, index] of [["u_upper_lid[0]", nat.upper_lid], ["u_lower_lid[0]", nat.lower_lid]]) {
      const points = new Float32Array(LID_POINTS * 3);
      index.forEach((v, k) => points.set(m.positions.subarray(3 * v, 3 * v + 3), 3 * k));
      lids[name] = points;
    }
    const values = Object.assign({}, info.uniforms, nat.uniforms, lids, {
      u_key_dir: rotate(nat.key), u_fill_dir: rotate(nat.fill), u_rim_dir: rotate(nat.rim),
      "u_sh[0]": nat.sh, u_sheen: 1.0, u_upper_count: nat.upper_lid.length, u_lower_count: nat.lower_lid.length,
      u_eye_split_x: nat.eye_split_x, u_upper_split: nat.upper_split, u_lower_split: nat.lower_split,
      u_view: transpose(view), u_proj: transpose(proj), u_to_light: toLight,
      u_perspective: this.projection === "perspective" ? 1 : 0,
      u_blush: Math.min(Math.max(this.tint.blush, 0), 1), u_pallor: Math.min(Math.max(this.tint.pallor, 0), 1),
      u_flat: this.mode === "flat" ? 1 : 0,
      u_pixel: 2.0 / (proj[5] * this.canvas.height), u_positions: 1, u_positions_width: m.texWidth || 1,
      u_width_scale: 1.0, u_side: 1.0,   // the page draws the skin's front side only
    });
    for (const [name, u] of Object.entries(prog.uniforms)) {
      const v = values[name];
      if (v === undefined) continue;
      if (u.type === gl.FLOAT_MAT4) gl.uniformMatrix4fv(u.loc, false, v);
      else if (u.type === gl.FLOAT_VEC3) gl.uniform3fv(u.loc, v);
      else if (u.type === gl.FLOAT_VEC2) gl.uniform2fv(u.loc, v);
      else if (u.type === gl.INT || u.type === gl.BOOL || u.type === gl.SAMPLER_2D) gl.uniform1i(u.loc, v);
      else gl.uniform1f(u.loc, v);
    }
  }

  multisampled() {
    const gl = this.gl, w = this.canvas.width, h = this.canvas.height;
    if (this.msaa && this.msaa.w === w && this.msaa.h === h) return this.msaa;
    if (this.msaa) {
      gl.deleteFramebuffer(this.msaa.fbo);
      this.msaa.buffers.forEach((b) => gl.deleteRenderbuffer(b));
    }
    const samples = Math.min(4, gl.getParameter(gl.MAX_SAMPLES));
    const rb = (format) => {
      const b = gl.createRenderbuffer();
      gl.bindRenderbuffer(gl.RENDERBUFFER, b);
      gl.renderbufferStorageMultisample(gl.RENDERBUFFER, samples, format, w, h);
      return b;
    };
    const color = rb(gl.RGBA8), depth = rb(gl.DEPTH_COMPONENT24);
    const fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, color);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    this.msaa = {fbo, buffers: [color, depth], w, h, samples};
    return this.msaa;
  }

  // The canvas's drawing buffer at `scale` of the full size each way; the page's CSS keeps
  // its size on screen, so a smaller frame is scaled up there. Changed only when a face
  // starts or stops changing.
  resize(scale) {
    const w = Math.max(1, Math.round(this.fullWidth * scale)), h = Math.max(1, Math.round(this.fullHeight * scale));
    if (this.canvas.width !== w) this.canvas.width = w;
    if (this.canvas.height !== h) this.canvas.height = h;
  }

  // Draw the current frame: refined (full size, multisampled, as `faces render`) or quick
  // (a drag: the live tier's look at `quickScale` of the pixels each way).
  draw(refined = true) {
    const gl = this.gl, m = this.mesh;
    if (!m || !this.haveFrame) return;
    this.drawStartedAt = performance.now();     // (the benchmark's figures)
    this.resize(refined ? 1 : this.quickScale);
    const target = refined ? this.multisampled() : null;
    gl.bindFramebuffer(gl.FRAMEBUFFER, target ? target.fbo : null);
    this.drawCalls = 0;
    this.facets = 0;
    this.skinFacets = 0;
    this.culled = false;
    this.drawScene(refined);
    if (target) {
      const w = this.canvas.width, h = this.canvas.height;
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, target.fbo);
      gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
      gl.blitFramebuffer(0, 0, w, h, 0, 0, w, h, gl.COLOR_BUFFER_BIT, gl.NEAREST);
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    }
    this.refined = refined;
    const width = this.canvas.width, height = this.canvas.height;
    this.lastDraw = {refined, width, height, pixels: width * height * (target ? target.samples : 1),
                     drawCalls: this.drawCalls, culled: this.culled, facets: this.facets,
                     skinFacets: this.skinFacets};
    this.drawIssuedAt = performance.now();
    this.drawn += 1;
    this.lastSeq = this.frameSeq;
    if (this.onDrawn) this.onDrawn(this.frameSeq);
  }

  // Wait until the GPU has done all it was asked (the benchmark's end mark). gl.finish
  // does not wait in Chromium; reading a pixel back does.
  sync() {
    const gl = this.gl;
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
  }

  drawElements(mode, count, type, offset) {
    this.gl.drawElements(mode, count, type, offset);
    this.drawCalls += 1;
    if (mode === this.gl.TRIANGLES) this.facets += count / 3;
  }

  // The scene: refined (per pixel, all strands) or quick (a third of them).
  drawScene(perPixel = true) {
    const gl = this.gl, m = this.mesh;
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    const [r, g, b] = m.info.background, a = this.clearAlpha;
    gl.clearColor(r * a, g * a, b * a, a);
    gl.clearDepth(1.0);
    gl.colorMask(true, true, true, true);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.disable(gl.CULL_FACE);
    // A shaded quick frame draws the lighter skin (light_skin.py: a third of the facets, on
    // the same vertices); flat and wire show the mesh's own facets, so keep them.
    const light = !perPixel && this.quickLight && this.mode === "shaded";
    const faceVao = light ? m.quickVao : m.faceVao;
    // Its sclera and cornea are decimated too (light_eyes: the limbus, the pupil's edge and
    // the eyeball along the lids' edges kept), in the same split.
    const sclera = light ? m.info.light_sclera_indices : m.info.sclera_indices;
    const skin = light ? m.info.light_skin_indices + sclera : m.info.skin_indices;
    const creased = light ? this.quickCreasedIndexCount : this.creasedIndexCount;
    const cornea = light ? m.info.light_cornea_indices : m.info.cornea_indices;
    if (this.mode === "wire") {
      // Hidden-line wireframe: the surface fills the depth buffer only, pushed back a little.
      gl.colorMask(false, false, false, false);
      gl.enable(gl.POLYGON_OFFSET_FILL);
      gl.polygonOffset(1.0, 1.0);
      this.setUniforms(this.programs.plainFace);     // depth only: creases do not matter
      gl.bindVertexArray(m.faceVao);
      this.drawElements(gl.TRIANGLES, skin + cornea, m.indexType, 0);
      gl.disable(gl.POLYGON_OFFSET_FILL);
      gl.colorMask(true, true, true, true);
      this.setUniforms(this.programs.wire);
      gl.bindVertexArray(m.wireVao);
      this.drawElements(gl.LINES, m.info.edge_indices, m.indexType, 0);
    } else if (this.mode === "shaded" && this.look === "natural") {
      // As natural.py: creased skin per pixel with folds, the plain skin, then the eyes
      // (the sclera's facets end the skin part, the cornea's follow) with the eye shader.
      gl.colorMask(true, true, true, false);    // the shaders put luma in alpha; the canvas keeps 1
      gl.bindVertexArray(faceVao);
      // a quick frame's skin with its back faces culled, as the live tier's first pass (not
      // its second, for the few facets whose inside can show): a quarter of the facets face
      // away from the front, and software GL pays more per facet here than per pixel
      this.culled = !perPixel;
      if (this.culled) gl.enable(gl.CULL_FACE);
      if (creased) {
        this.setUniforms(perPixel ? this.programs.skin : this.programs.vertexFold);
        this.drawElements(gl.TRIANGLES, creased, m.indexType, 0);
      }
      if (skin - sclera > creased) {
        this.setUniforms(perPixel ? this.programs.plainSkin : this.programs.vertexSkin);
        this.drawElements(gl.TRIANGLES, skin - sclera - creased, m.indexType, creased * m.indexSize);
      }
      this.skinFacets = (skin - sclera) / 3;
      gl.disable(gl.CULL_FACE);
      if (light && !this.quickLightEyes) {     // the full eyes, from the full buffer
        this.setUniforms(this.programs.eye);
        gl.bindVertexArray(m.faceVao);
        const eyes = m.info.sclera_indices + m.info.cornea_indices;
        this.drawElements(gl.TRIANGLES, eyes, m.indexType, (m.info.skin_indices - m.info.sclera_indices) * m.indexSize);
      } else if (sclera + cornea) {
        this.setUniforms(this.programs.eye);
        this.drawElements(gl.TRIANGLES, sclera + cornea, m.indexType, (skin - sclera) * m.indexSize);
      }
      if (m.hairCount) {      // as natural.py: blended over the face, not writing depth
        gl.enable(gl.BLEND);
        gl.blendFuncSeparate(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA, gl.ZERO, gl.ONE);
        gl.depthMask(false);
        gl.activeTexture(gl.TEXTURE1);
        gl.bindTexture(gl.TEXTURE_2D, m.hairTexture);
        this.setUniforms(this.programs.hair);
        const width = this.programs.hair.uniforms.u_width_scale;
        if (width && !perPixel) gl.uniform1f(width.loc, m.info.natural.live_strand_width);
        gl.bindVertexArray(m.hairVao);
        if (perPixel) this.drawElements(gl.TRIANGLES, m.hairCount, gl.UNSIGNED_INT, 0);
        else this.drawElements(gl.TRIANGLES, m.liveHairCount, gl.UNSIGNED_INT, m.hairCount * 4);
        gl.bindTexture(gl.TEXTURE_2D, null);
        gl.activeTexture(gl.TEXTURE0);
        gl.depthMask(true);
        gl.disable(gl.BLEND);
      }
      gl.colorMask(true, true, true, true);
    } else {
      // Creased facets first with the normal programs, then the rest with the plain ones.
      const flat = this.mode === "flat";
      gl.bindVertexArray(faceVao);
      if (creased) {
        this.setUniforms(flat ? this.programs.flat : this.programs.face);
        this.drawElements(gl.TRIANGLES, creased, m.indexType, 0);
      }
      if (skin > creased) {
        this.setUniforms(flat ? this.programs.plainFlat : this.programs.plainFace);
        this.drawElements(gl.TRIANGLES, skin - creased, m.indexType, creased * m.indexSize);
      }
      this.skinFacets = skin / 3;
      if (cornea) {
        this.setUniforms(this.programs.cornea);
        this.drawElements(gl.TRIANGLES, cornea, m.indexType, skin * m.indexSize);
      }
    }
    if (this.clearAlpha < 1) {
      // Over a clear background the head is opaque: every facet writes alpha 1 (wire.frag's).
      gl.colorMask(false, false, false, true);
      gl.disable(gl.DEPTH_TEST);
      this.setUniforms(this.programs.wire);
      gl.bindVertexArray(faceVao);
      this.drawElements(gl.TRIANGLES, skin + cornea, m.indexType, 0);
      gl.colorMask(true, true, true, true);
      gl.enable(gl.DEPTH_TEST);
    }
    gl.bindVertexArray(null);
  }

  // Drag to orbit about the vertical axis (positive: the camera moves to the subject's left).
  enableOrbit(onChange) {
    let down = null;
    this.canvas.addEventListener("pointerdown", (e) => { down = {x: e.clientX, orbit: this.orbit}; this.canvas.setPointerCapture(e.pointerId); });
    this.canvas.addEventListener("pointermove", (e) => {
      if (!down) return;
      this.orbit = Math.max(-180, Math.min(180, down.orbit - (e.clientX - down.x) * 0.5));
      onChange();
    });
    const up = () => { down = null; };
    this.canvas.addEventListener("pointerup", up);
    this.canvas.addEventListener("pointercancel", up);
  }
}
