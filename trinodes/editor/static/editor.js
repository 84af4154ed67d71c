// trinodes edit: the page. The image is shown in WebGL2 through OCIO's GLSL ES 3.0 shaders (the
// preview LUT while editing, the display/view always); the point cloud and the triangles in
// three.js. Protocol: trinodes/editor/protocol.py.
import * as THREE from "three";
import { OrbitControls } from "/static/vendor/OrbitControls.js";

const $ = (id) => document.getElementById(id);
const status = (text) => { $("status").textContent = text; };

// ---------------------------------------------------------------------------------------------
// payloads fetched by HTTP
const f32 = (p) => new Float32Array(p.buffer, p.offset, p.length / 4);
const u8 = (p) => new Uint8Array(p.buffer, p.offset, p.length);

// ---------------------------------------------------------------------------------------------
// the image: WebGL2 with OCIO's shaders
const VERTEX = `#version 300 es
in vec2 aPos; out vec2 vUv;
void main() { vUv = vec2(aPos.x * 0.5 + 0.5, 0.5 - aPos.y * 0.5); gl_Position = vec4(aPos, 0.0, 1.0); }`;

function fragmentSource(lut, display) {
  return `#version 300 es
precision highp float; precision highp int; precision highp sampler2D; precision highp sampler3D;
uniform sampler2D uSource; uniform sampler2D uExact;
uniform int uAfter; uniform float uSplit;
in vec2 vUv; out vec4 fragColor;
${lut.text}
${display.text}
void main() {
  vec4 src = vec4(texture(uSource, vUv).rgb, 1.0);
  vec4 c;
  if (vUv.x < uSplit) c = src;
  else if (uAfter == 1) c = vec4(texture(uExact, vUv).rgb, 1.0);
  else c = ${lut.function}(src);
  c = ${display.function}(c);
  fragColor = vec4(clamp(c.rgb, 0.0, 1.0), 1.0);
}`;
}

class ImageView {
  constructor(canvas) {
    this.canvas = canvas;
    const gl = canvas.getContext("webgl2", { antialias: false, premultipliedAlpha: false });
    if (!gl) throw new Error("WebGL2 is not available");
    this.gl = gl;
    gl.getExtension("EXT_color_buffer_float");
    this.floatLinear = !!gl.getExtension("OES_texture_float_linear");
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    const buf = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 3, -1, -1, 3]), gl.STATIC_DRAW);
    this.source = this.exact = null;
    this.width = this.height = 0;
    this.lut = this.display = null;       // {header, payload}
    this.program = null; this.programKey = "";
    this.ocioTextures = [];                // [{texture, target, unit}]
    this.after = 0;                        // 0: the LUT on the source, 1: the exact render
    this.split = 0;                        // x < split shows the source (before)
  }

  imageTexture(data, width, height, old) {
    const gl = this.gl;
    const tex = old || gl.createTexture();
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB16F, width, height, 0, gl.RGB, gl.HALF_FLOAT, data);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return tex;
  }

  setSource(data, width, height) {
    this.width = width; this.height = height;
    this.source = this.imageTexture(data, width, height, this.source);
    this.fit();
  }

  // the drawing buffer: the proxy at the size it is shown (never above the proxy's own)
  // (half that while a vertex is dragged: the preview keeps up on a software GL too)
  fit(zoom = this.zoom || 1, dragging = false) {
    this.zoom = zoom;
    if (!this.width) return;
    const box = this.canvas.parentElement.getBoundingClientRect();
    const dpr = (window.devicePixelRatio || 1) * (dragging ? 0.5 : 1);
    const scale = Math.min(1, zoom * dpr * Math.min(box.width / this.width, box.height / this.height));
    const w = Math.max(1, Math.round(this.width * scale)), h = Math.max(1, Math.round(this.height * scale));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w; this.canvas.height = h;
    }
  }

  setExact(data, width, height) { this.exact = this.imageTexture(data, width, height, this.exact); }

  setShader(role, header, payload) { this[role] = { header, payload }; this.program = null; }

  build() {
    const gl = this.gl;
    const key = this.lut.header.text + "\n" + this.display.header.text;
    if (this.programKey !== key || !this.programObj) {
      const compile = (type, src) => {
        const s = gl.createShader(type);
        gl.shaderSource(s, src); gl.compileShader(s);
        if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
        return s;
      };
      const p = gl.createProgram();
      gl.attachShader(p, compile(gl.VERTEX_SHADER, VERTEX));
      gl.attachShader(p, compile(gl.FRAGMENT_SHADER, fragmentSource(this.lut.header, this.display.header)));
      gl.bindAttribLocation(p, 0, "aPos");
      gl.linkProgram(p);
      if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
      if (this.programObj) gl.deleteProgram(this.programObj);
      this.programObj = p; this.programKey = key;
    }
    const p = this.programObj;
    gl.useProgram(p);
    for (const t of this.ocioTextures) gl.deleteTexture(t.texture);
    this.ocioTextures = [];
    let unit = 2;
    for (const role of ["lut", "display"]) {
      const { header, payload } = this[role];
      for (const t of header.textures) {
        this.ocioTextures.push(this.uploadTexture(t, payload, unit));
        gl.uniform1i(gl.getUniformLocation(p, t.sampler), unit);
        unit += 1;
      }
      for (const u of header.uniforms) {
        const loc = gl.getUniformLocation(p, u.name);
        if (u.type === "float") gl.uniform1f(loc, u.value);
        else if (u.type === "bool") gl.uniform1i(loc, u.value ? 1 : 0);
        else if (u.type === "vec3") gl.uniform3fv(loc, u.value);
        else if (u.type === "float[]") gl.uniform1fv(loc, u.value);
        else if (u.type === "int[]") gl.uniform1iv(loc, u.value);
      }
    }
    gl.uniform1i(gl.getUniformLocation(p, "uSource"), 0);
    gl.uniform1i(gl.getUniformLocation(p, "uExact"), 1);
    this.program = p;
  }

  uploadTexture(t, payload, unit) {
    const gl = this.gl;
    const data = new Float32Array(payload.buffer, payload.offset + 4 * t.offset, t.count);
    const texture = gl.createTexture();
    gl.activeTexture(gl.TEXTURE0 + unit);
    const target = t.dims === 3 ? gl.TEXTURE_3D : gl.TEXTURE_2D;
    gl.bindTexture(target, texture);
    const [internal, format] = t.channels === 3 ? [gl.RGB32F, gl.RGB] : [gl.R32F, gl.RED];
    if (t.dims === 3) {
      gl.texImage3D(target, 0, internal, t.width, t.height, t.depth, 0, format, gl.FLOAT, data);
      gl.texParameteri(target, gl.TEXTURE_WRAP_R, gl.CLAMP_TO_EDGE);
    } else {
      gl.texImage2D(target, 0, internal, t.width, t.height, 0, format, gl.FLOAT, data);
    }
    const filter = t.linear && this.floatLinear ? gl.LINEAR : gl.NEAREST;
    gl.texParameteri(target, gl.TEXTURE_MIN_FILTER, filter);
    gl.texParameteri(target, gl.TEXTURE_MAG_FILTER, filter);
    gl.texParameteri(target, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(target, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    return { texture, target, unit };
  }

  ready() { return this.source && this.lut && this.display; }

  drawTo(framebuffer, split, after) {
    const gl = this.gl;
    if (!this.program) this.build();
    gl.bindFramebuffer(gl.FRAMEBUFFER, framebuffer);
    if (framebuffer) gl.viewport(0, 0, this.width, this.height);
    else gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.useProgram(this.program);
    gl.activeTexture(gl.TEXTURE0); gl.bindTexture(gl.TEXTURE_2D, this.source);
    gl.activeTexture(gl.TEXTURE1); gl.bindTexture(gl.TEXTURE_2D, this.exact || this.source);
    for (const t of this.ocioTextures) {
      gl.activeTexture(gl.TEXTURE0 + t.unit); gl.bindTexture(t.target, t.texture);
    }
    gl.uniform1i(gl.getUniformLocation(this.program, "uAfter"), after);
    gl.uniform1f(gl.getUniformLocation(this.program, "uSplit"), split);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  draw() { if (this.ready()) this.drawTo(null, this.split, this.after); }

  // the whole edited image at proxy resolution, 8-bit RGBA, rows top first
  pixels(after) {
    const gl = this.gl;
    const fb = gl.createFramebuffer();
    const tex = gl.createTexture();
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, tex);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA8, this.width, this.height, 0, gl.RGBA,
                  gl.UNSIGNED_BYTE, null);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
    this.drawTo(fb, 0, after);
    const raw = new Uint8Array(this.width * this.height * 4);
    gl.readPixels(0, 0, this.width, this.height, gl.RGBA, gl.UNSIGNED_BYTE, raw);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.deleteFramebuffer(fb); gl.deleteTexture(tex);
    const out = new Uint8Array(raw.length);
    const row = this.width * 4;
    for (let y = 0; y < this.height; y++) {
      out.set(raw.subarray((this.height - 1 - y) * row, (this.height - y) * row), y * row);
    }
    this.draw();
    return out;
  }
}

// ---------------------------------------------------------------------------------------------
// the point cloud: three.js
class CloudView {
  constructor(canvas) {
    this.canvas = canvas;
    // no MSAA: with a software GL (SwiftShader) it doubled the cloud's frame time
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.addEventListener("change", () => this.render());
    this.points = null;
    this.handles = [];
    this.triangles = [];
    new ResizeObserver(() => this.resize()).observe(canvas);
  }

  resize() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!w || !h) return;
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  setFrame(base) {
    const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
    this.black = v3(base.black); this.white = v3(base.white);
    this.a = v3(base.a); this.u = v3(base.u); this.v = v3(base.v);
    this.mid = this.black.clone().lerp(this.white, 0.5);
    const geometry = new THREE.BufferGeometry().setFromPoints([this.black, this.white]);
    this.scene.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: 0x999999 })));
    this.camera.up.copy(this.a);
    this.controls.target.copy(this.mid);
    this.oblique();
  }

  oblique() {
    const d = this.black.distanceTo(this.white);
    const pos = this.mid.clone().addScaledVector(this.a, 1.1 * d).addScaledVector(this.u, 0.9 * d)
      .addScaledVector(this.v, -0.5 * d);
    this.camera.position.copy(pos);
    this.controls.update();
    this.render();
  }

  downAxis() {
    const d = this.black.distanceTo(this.white);
    const pos = this.mid.clone().addScaledVector(this.a, 2.2 * d).addScaledVector(this.u, 1e-4 * d);
    this.camera.position.copy(pos);
    this.controls.update();
    this.render();
  }

  setCloud(positions, colors) {
    if (this.points) { this.scene.remove(this.points); this.points.geometry.dispose(); }
    const g = new THREE.BufferGeometry();
    g.setAttribute("position", new THREE.BufferAttribute(new Float32Array(positions), 3));
    g.setAttribute("color", new THREE.BufferAttribute(new Uint8Array(colors), 3, true));
    const m = new THREE.PointsMaterial({ size: 2.5, sizeAttenuation: false, vertexColors: true });
    this.points = new THREE.Points(g, m);
    this.scene.add(this.points);
    this.render();
  }

  setTriangles(vertices, colors) {
    if (this.handles.length !== vertices.length) this.makeTriangles(vertices.length);
    vertices.forEach((vtx, i) => {
      const c = colors[i] || [255, 255, 255];
      const color = new THREE.Color(c[0] / 255, c[1] / 255, c[2] / 255);
      const [face, edges] = this.triangles[i];
      for (const mesh of [face, edges]) {
        const pos = mesh.geometry.attributes.position;
        pos.setXYZ(0, this.black.x, this.black.y, this.black.z);
        pos.setXYZ(1, this.white.x, this.white.y, this.white.z);
        pos.setXYZ(2, vtx[0], vtx[1], vtx[2]);
        pos.needsUpdate = true;
        mesh.geometry.computeBoundingSphere();
        mesh.material.color.copy(color);
      }
      this.handles[i].position.set(vtx[0], vtx[1], vtx[2]);
      this.handles[i].material.color.copy(color);
    });
    this.render();
  }

  makeTriangles(k) {
    for (const o of [...this.handles, ...this.triangles.flat()]) {
      this.scene.remove(o); o.geometry.dispose();
    }
    this.handles = []; this.triangles = [];
    const d = this.black.distanceTo(this.white);
    for (let i = 0; i < k; i++) {
      const tri = new THREE.BufferGeometry();
      tri.setAttribute("position", new THREE.BufferAttribute(new Float32Array(9), 3));
      const face = new THREE.Mesh(tri, new THREE.MeshBasicMaterial({
        transparent: true, opacity: 0.22, side: THREE.DoubleSide, depthWrite: false }));
      const edgeGeometry = new THREE.BufferGeometry();
      edgeGeometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(9), 3));
      const edges = new THREE.LineLoop(edgeGeometry, new THREE.LineBasicMaterial());
      const handle = new THREE.Mesh(new THREE.SphereGeometry(0.025 * d, 16, 12),
                                    new THREE.MeshBasicMaterial({ depthTest: false }));
      handle.renderOrder = 10;                 // drawn over the cloud: always grabbable
      handle.userData.triangle = i;
      this.triangles.push([face, edges]);
      this.handles.push(handle);
      this.scene.add(face, edges, handle);
    }
  }

  render() {
    if (this.queued) return;
    this.queued = true;
    requestAnimationFrame(() => { this.queued = false; this.renderer.render(this.scene, this.camera); });
  }

  screen(p) {
    const rect = this.canvas.getBoundingClientRect();
    const q = p.clone().project(this.camera);
    return { x: rect.left + (q.x + 1) / 2 * rect.width, y: rect.top + (1 - q.y) / 2 * rect.height };
  }

  ray(event) {
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1,
                                  -((event.clientY - rect.top) / rect.height) * 2 + 1);
    const caster = new THREE.Raycaster();
    caster.setFromCamera(ndc, this.camera);
    return caster;
  }

  pick(event) {
    const hits = this.ray(event).intersectObjects(this.handles, false);
    if (hits.length) return hits[0].object.userData.triangle;
    let best = null, bestD = 14;          // else the nearest handle within 14 px
    for (const h of this.handles) {
      const s = this.screen(h.position);
      const dd = Math.hypot(s.x - event.clientX, s.y - event.clientY);
      if (dd < bestD) { bestD = dd; best = h.userData.triangle; }
    }
    return best;
  }

  // cylindrical (theta, r) of the pointer on the plane across the axis at height h, or null
  hueAt(event, h) {
    const ray = this.ray(event).ray;
    let p = new THREE.Vector3();
    const centre = this.black.clone().addScaledVector(this.a, h);
    if (Math.abs(ray.direction.dot(this.a)) > 0.15) {
      const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(this.a, centre);
      if (!ray.intersectPlane(plane, p)) return null;
    } else {                               // seen from the side: the plane facing the camera
      const normal = new THREE.Vector3();
      this.camera.getWorldDirection(normal);
      const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, centre);
      if (!ray.intersectPlane(plane, p)) return null;
    }
    p.sub(this.black);
    const x = p.dot(this.u), y = p.dot(this.v);
    return { theta: Math.atan2(y, x), r: Math.hypot(x, y) };
  }

  // height along the axis of the point of the axis nearest the pointer's ray
  heightAt(event) {
    const ray = this.ray(event).ray;
    const w0 = ray.origin.clone().sub(this.black);
    const b = ray.direction.dot(this.a), d = ray.direction.dot(w0), e = this.a.dot(w0);
    const denom = 1 - b * b;
    if (denom < 1e-6) return null;
    return (e - b * d) / denom;
  }
}

// ---------------------------------------------------------------------------------------------
// the editor
const editor = {
  ws: null, info: null, base: null, values: null, prefix: [], filter: null, gamut: null,
  edits: [], structure: null, display: null, view: null, seq: 0, sentSeq: 0, exactSeq: -1,
  latestFinal: true, undo: [], redo: [], waiters: [], before: false, firstImage: null,
  error: null, counts: { sent: 0, lut: 0, exact: 0 }, timeline: {},
};
const image = new ImageView($("preview"));
const cloud = new CloudView($("cloud"));

const deg = (x) => x * 180 / Math.PI;
const wrapDeg = (x) => ((x + 180) % 360 + 360) % 360 - 180;

function vertexOf(t) {
  const b = editor.base, v = editor.values[t];
  const th = (b.theta_deg[t] + v.rotate_deg) * Math.PI / 180;
  const r = b.r[t] * v.scale_radius, h = b.h[t] * v.scale_height;
  return [0, 1, 2].map((i) => b.black[i] + h * b.a[i] + r * Math.cos(th) * b.u[i]
                              + r * Math.sin(th) * b.v[i]);
}

function buildEdits() {
  const edits = editor.prefix.map((e) => structuredClone(e));
  editor.values.forEach((v, t) => {
    const e = { triangle: t };
    if (v.scale_height !== 1) e.scale_height = v.scale_height;
    if (v.scale_radius !== 1) e.scale_radius = v.scale_radius;
    if (v.rotate_deg !== 0) e.rotate_deg = v.rotate_deg;
    if (Object.keys(e).length > 1) edits.push(e);
  });
  return edits;
}

function snapshot() {
  return structuredClone({ values: editor.values, edits: editor.edits, filter: editor.filter,
                           gamut: editor.gamut });
}
function restore(s) {
  editor.values = s.values; editor.edits = s.edits; editor.filter = s.filter; editor.gamut = s.gamut;
}
function pushUndo() {
  editor.undo.push(snapshot());
  if (editor.undo.length > 100) editor.undo.shift();
  editor.redo = [];
}
function undo() {
  if (!editor.undo.length) return;
  editor.redo.push(snapshot()); restore(editor.undo.pop()); changed(true);
}
function redo() {
  if (!editor.redo.length) return;
  editor.undo.push(snapshot()); restore(editor.redo.pop()); changed(true);
}

let queued = null;
function send(final) {
  editor.seq += 1;
  editor.sentSeq = editor.seq;
  editor.latestFinal = final;
  editor.counts.sent += 1;
  editor.ws.send(JSON.stringify({ type: "edit", seq: editor.seq, edits: editor.edits,
                                  filter: editor.filter, gamut: editor.gamut, final }));
}
// a change: redraw handles and rows now; send the latest at most once an animation frame while
// dragging, at once when final
function changed(final, fromValues = true) {
  if (fromValues) editor.edits = buildEdits();
  drawHandles();
  fillRows();
  if (final) {
    if (queued) { cancelAnimationFrame(queued); queued = null; }
    send(true);
  } else if (!queued) {
    queued = requestAnimationFrame(() => { queued = null; send(false); });
  }
}

function drawHandles() {
  const vertices = editor.values.map((_, t) => vertexOf(t));
  editor.handleColors = editor.handleColors || vertices.map(() => [255, 255, 255]);
  cloud.setTriangles(vertices, editor.handleColors);
}

function settle() {
  if (!image.ready()) return;                 // the image, its LUT and display shader first
  if (editor.exactSeq >= editor.sentSeq || (editor.error && editor.error.seq >= editor.sentSeq)) {
    const waiters = editor.waiters; editor.waiters = [];
    waiters.forEach((w) => w());
  }
}

let drawQueued = false;
function drawImage() {
  if (drawQueued) return;
  drawQueued = true;
  requestAnimationFrame(() => {
    drawQueued = false;
    image.split = editor.before ? 1 : Number($("wipe").value);
    image.draw();
    if (editor.firstImage === null && image.ready()) {
      editor.firstImage = performance.now();
      mark("first image");
    }
  });
}
new ResizeObserver(() => { image.fit(); drawImage(); }).observe($("image-pane"));

// -- messages from the server -----------------------------------------------------------------
const mark = (name) => { if (!(name in editor.timeline)) editor.timeline[name] = performance.now(); };
mark("script");

function onInit(msg) {
  mark("init");
  const info = msg.info;
  editor.info = info;
  editor.base = info.base;
  editor.prefix = info.base.prefix;
  editor.values = info.base.values;
  editor.edits = msg.state.edits;
  editor.filter = msg.state.filter;
  editor.gamut = msg.state.gamut;
  editor.structure = msg.state.structure;
  editor.lights = msg.state.lights ?? null;
  editor.display = info.display; editor.view = info.view;
  $("graph-name").textContent = info.graph;
  // where the preview ends before the output, and why (a node a 3-D LUT cannot hold)
  const end = info.section_end, note = $("section-note");
  note.hidden = !end;
  note.textContent = end ? `Preview ends before ${end.node} (${end.op}): ${end.why}.` : "";
  cloud.setFrame(info.base);
  buildPanel();
  fillDisplays();
  drawHandles();
}

async function fetchBytes(url) {
  const response = await fetch(url);
  if (!response.ok) return null;              // replaced by a newer one already
  const buffer = await response.arrayBuffer();
  return { buffer, offset: 0, length: buffer.byteLength };
}

async function onDisplay(msg) {
  const [shader, points, colors] = await Promise.all(
    [msg.urls.shader, msg.urls.points, msg.urls.colors].map(fetchBytes));
  if (!shader || !points || !colors) return;
  editor.display = msg.display; editor.view = msg.view;
  mark("display");
  image.setShader("display", msg.shader, shader);
  cloud.setCloud(f32(points), u8(colors));
  editor.handleColors = msg.vertex_colors;
  editor.lightColors = msg.light_colors;
  drawHandles(); fillRows(); fillLights();
  drawImage();
  settle();
}

// the lights of a graph with fit_illuminants: a swatch and the numbers per light, w0's thumbnail
async function onLights(msg) {
  editor.lights = msg.lights;
  const payload = await fetchBytes(msg.url);
  if (payload) {
    const canvas = $("weights");
    canvas.width = msg.width; canvas.height = msg.height;
    const grey = u8(payload), rgba = new ImageData(msg.width, msg.height);
    for (let i = 0; i < grey.length; i++) {
      rgba.data[4 * i] = rgba.data[4 * i + 1] = rgba.data[4 * i + 2] = grey[i];
      rgba.data[4 * i + 3] = 255;
    }
    canvas.getContext("2d").putImageData(rgba, 0, 0);
  }
  fillLights();
  settle();
}

function fillLights() {
  const panel = $("lights"), list = $("light-list");
  panel.hidden = !editor.lights;
  if (!editor.lights) return;
  list.innerHTML = "";
  editor.lights.forEach((rgb, j) => {
    const item = document.createElement("span"); item.className = "light";
    const sw = document.createElement("span"); sw.className = "swatch";
    sw.dataset.testid = "light-swatch";
    const c = (editor.lightColors || [])[j] || [255, 255, 255];
    sw.style.background = `rgb(${c[0]},${c[1]},${c[2]})`;
    item.append(sw, `${j + 1}: ${rgb.map((x) => x.toFixed(3)).join(" ")}`);
    list.appendChild(item);
  });
}

async function onLut(msg) {
  mark("lut announced");
  const payload = await fetchBytes(msg.url);
  mark("lut");
  if (!payload || msg.seq < editor.lutSeq) return;
  editor.lutSeq = msg.seq;
  editor.counts.lut += 1;
  if (msg.seq === editor.sentSeq) editor.structure = msg.structure;
  editor.handleColors = msg.vertex_colors;
  image.setShader("lut", msg.shader, payload);
  if (editor.exactSeq < msg.seq) image.after = 0;
  drawImage();
  settle();
}

async function fetchImage(msg) {
  const response = await fetch(msg.url);
  if (!response.ok) return null;
  return new Uint16Array(await response.arrayBuffer());
}

async function onSource(msg) {
  mark("source announced");
  image.setSource(await fetchImage(msg), msg.width, msg.height);
  mark("source");
  drawImage();
  settle();
}

async function onExact(msg) {
  if (msg.seq !== editor.sentSeq) return;     // a newer edit was sent since: its render follows
  const data = await fetchImage(msg);
  if (!data || msg.seq !== editor.sentSeq) return;
  image.setExact(data, msg.width, msg.height);
  image.after = 1;
  editor.counts.exact += 1;
  editor.exactSeq = msg.seq;
  editor.error = null;
  drawImage();
  status("exact");
  settle();
}
editor.lutSeq = -1;

// -- the panel ----------------------------------------------------------------------------------
function scrubbable(label, input, step) {
  label.classList.add("scrub");
  label.addEventListener("pointerdown", (e) => {
    const x0 = e.clientX, v0 = Number(input.value);
    let moved = false;
    const move = (ev) => {
      if (!moved) { pushUndo(); moved = true; }
      input.value = String(+(v0 + (ev.clientX - x0) * step).toFixed(4));
      input.dispatchEvent(new CustomEvent("scrub"));
    };
    const up = () => {
      window.removeEventListener("pointermove", move); window.removeEventListener("pointerup", up);
      if (moved) input.dispatchEvent(new CustomEvent("scrubend"));
    };
    window.addEventListener("pointermove", move); window.addEventListener("pointerup", up);
  });
}

// a number field: typed, or dragged left/right on its grip (or on ``label``)
function numberInput(onValue, step, scrubStep, label) {
  const input = document.createElement("input");
  input.type = "number"; input.step = String(step);
  const grip = document.createElement("span");
  grip.className = "grip"; grip.textContent = "\u2194"; grip.title = "drag to change";
  input.grip = grip;
  scrubbable(grip, input, scrubStep);
  input.addEventListener("change", () => {
    if (input.value === "" || !isFinite(Number(input.value))) return;
    pushUndo(); onValue(Number(input.value)); changed(true);
  });
  input.addEventListener("scrub", () => { onValue(Number(input.value)); changed(false); });
  input.addEventListener("scrubend", () => { onValue(Number(input.value)); changed(true); });
  if (label) scrubbable(label, input, scrubStep);
  return input;
}

function factorList() {
  const f = editor.filter ? editor.filter.factor : 1;
  return Array.isArray(f) ? f.slice() : editor.values.map(() => (f === undefined ? 1 : f));
}

function buildPanel() {
  const body = document.querySelector("#triangles tbody");
  body.innerHTML = "";
  editor.rows = editor.values.map((_, t) => {
    const tr = document.createElement("tr");
    const cells = [0, 1, 2, 3, 4, 5, 6].map(() => document.createElement("td"));
    cells.forEach((c) => tr.appendChild(c));
    const sw = document.createElement("span"); sw.className = "swatch"; cells[0].appendChild(sw);
    cells[1].textContent = editor.base.names[t];
    cells[1].title = "drag the vertex in the cloud";
    const hue = numberInput((x) => {
      editor.values[t].rotate_deg = x - editor.base.theta_deg[t];
    }, 1, 0.5, cells[1]);
    const rot = numberInput((x) => { editor.values[t].rotate_deg = x; }, 1, 0.5);
    const rad = numberInput((x) => { editor.values[t].scale_radius = Math.max(0, x); }, 0.05, 0.005);
    const hgt = numberInput((x) => { editor.values[t].scale_height = x; }, 0.05, 0.005);
    const fac = numberInput((x) => {
      const list = factorList(); list[t] = Math.max(0, x);
      editor.filter = { ...(editor.filter || {}), factor: list };
    }, 0.05, 0.005);
    fac.dataset.testid = `factor-${t}`;
    cells[6].className = "per";
    [hue, rot, rad, hgt, fac].forEach((inp, i) => cells[2 + i].append(inp.grip, inp));
    rot.dataset.testid = `rotate-${t}`; rad.dataset.testid = `radius-${t}`;
    body.appendChild(tr);
    return { sw, hue, rot, rad, hgt, fac };
  });
  const per = $("per-triangle");
  per.checked = Array.isArray(editor.filter && editor.filter.factor);
  document.body.classList.toggle("per-triangle", per.checked);
  per.disabled = !editor.filter;
  $("factor").disabled = !editor.filter;
  per.onchange = () => {
    pushUndo();
    const list = factorList();
    editor.filter = { ...(editor.filter || {}), factor: per.checked ? list : list[0] };
    document.body.classList.toggle("per-triangle", per.checked);
    changed(true);
  };
  const factor = $("factor");
  factor.onchange = () => {
    if (factor.value === "" || !isFinite(Number(factor.value))) return;
    pushUndo();
    editor.filter = { ...(editor.filter || {}), factor: Math.max(0, Number(factor.value)) };
    changed(true);
  };
  const gamut = $("gamut");
  gamut.innerHTML = "";
  for (const m of editor.info.gamut_methods) gamut.add(new Option(m, m));
  gamut.disabled = !editor.gamut;
  gamut.onchange = () => {
    pushUndo();
    editor.gamut = { ...(editor.gamut || {}), method: gamut.value };
    changed(true);
  };
  fillRows();
}

function fillRows() {
  if (!editor.rows) return;
  const active = document.activeElement;
  const set = (input, v) => { if (input !== active) input.value = String(+v.toFixed(3)); };
  const factors = factorList();
  editor.rows.forEach((row, t) => {
    const v = editor.values[t];
    set(row.hue, wrapDeg(editor.base.theta_deg[t] + v.rotate_deg));
    set(row.rot, v.rotate_deg); set(row.rad, v.scale_radius); set(row.hgt, v.scale_height);
    set(row.fac, factors[t]);
    const c = (editor.handleColors || [])[t] || [255, 255, 255];
    row.sw.style.background = `rgb(${c[0]},${c[1]},${c[2]})`;
  });
  const f = editor.filter ? editor.filter.factor : 1;
  if ($("factor") !== active) $("factor").value = String(Array.isArray(f) ? f[0] : (f ?? 1));
  $("per-triangle").checked = Array.isArray(f);
  document.body.classList.toggle("per-triangle", Array.isArray(f));
  if (editor.gamut) $("gamut").value = editor.gamut.method || "preserve_hue";
}

function fillDisplays() {
  const d = $("display"), v = $("view");
  d.innerHTML = "";
  for (const name of Object.keys(editor.info.displays)) d.add(new Option(name, name));
  d.value = editor.display;
  const views = () => {
    v.innerHTML = "";
    for (const name of editor.info.displays[d.value]) v.add(new Option(name, name));
  };
  views();
  v.value = editor.view;
  d.onchange = () => { views(); v.onchange(); };
  v.onchange = () => editor.ws.send(JSON.stringify({ type: "display", display: d.value,
                                                     view: v.value }));
}

// -- dragging a vertex ------------------------------------------------------------------------
let drag = null;
$("cloud").addEventListener("pointerdown", (e) => {
  if (!editor.values || e.button !== 0) return;
  const t = cloud.pick(e);
  if (t === null) return;
  e.preventDefault(); e.stopPropagation();
  cloud.controls.enabled = false;
  try { $("cloud").setPointerCapture(e.pointerId); } catch (err) { /* a synthetic pointer */ }
  const v = editor.values[t];
  const h = editor.base.h[t] * v.scale_height;
  image.fit(undefined, true);
  drag = { t, moved: false, start: structuredClone(v), h, height: e.shiftKey,
           at: e.shiftKey ? cloud.heightAt(e) : cloud.hueAt(e, h) };
  if (drag.at && drag.height === false) drag.theta = drag.at.theta;
}, { capture: true });

$("cloud").addEventListener("pointermove", (e) => {
  if (!drag || !drag.at) return;
  const v = editor.values[drag.t];
  if (drag.height) {
    const h = cloud.heightAt(e);
    if (h === null || Math.abs(drag.at) < 1e-6) return;
    if (!drag.moved) { pushUndo(); drag.moved = true; }
    v.scale_height = Math.max(0, drag.start.scale_height * h / drag.at);
  } else {
    const p = cloud.hueAt(e, drag.h);
    if (!p) return;
    if (!drag.moved) { pushUndo(); drag.moved = true; }
    v.rotate_deg += wrapDeg(deg(p.theta - drag.theta));
    drag.theta = p.theta;
    if (drag.at.r > 1e-9) v.scale_radius = Math.max(0, drag.start.scale_radius * p.r / drag.at.r);
  }
  changed(false);
});

function endDrag(e) {
  if (!drag) return;
  const moved = drag.moved;
  drag = null;
  cloud.controls.enabled = true;
  image.fit(undefined, false);
  drawImage();
  if (moved) changed(true);
}
$("cloud").addEventListener("pointerup", endDrag);
$("cloud").addEventListener("pointercancel", endDrag);

// -- buttons and keys -----------------------------------------------------------------------------
$("undo").onclick = undo;
$("redo").onclick = redo;
function toggleBefore() {
  editor.before = !editor.before;
  $("before-after").textContent = editor.before ? "Before" : "After";
  drawImage();
}
$("before-after").onclick = toggleBefore;
$("wipe").oninput = drawImage;
$("down-axis").onclick = () => cloud.downAxis();
window.addEventListener("keydown", (e) => {
  const typing = e.target instanceof HTMLInputElement && e.target.type !== "range"
    || e.target instanceof HTMLSelectElement;
  if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === "z") {
    if (typing) return;
    e.preventDefault();
    if (e.shiftKey) redo(); else undo();
  } else if (!typing && e.key === "b" && !e.ctrlKey && !e.metaKey && !e.altKey) {
    toggleBefore();
  }
});
let zoom = 1;
$("image-pane").addEventListener("wheel", (e) => {
  e.preventDefault();
  zoom = Math.min(16, Math.max(0.25, zoom * Math.exp(-e.deltaY * 0.001)));
  $("image-box").style.transform = `scale(${zoom})`;
  image.fit(zoom); drawImage();
}, { passive: false });

async function post(url) {
  const response = await fetch(url, {
    method: "POST", headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ edits: editor.edits, filter: editor.filter, gamut: editor.gamut }) });
  const result = await response.json();
  status(result.error ? `error: ${result.error}` : `wrote ${result.saved}`);
  return result;
}
$("save").onclick = () => post("/api/save");
$("export").onclick = () => post("/api/export");

// -- connection -----------------------------------------------------------------------------------
function connect() {
  const ws = new WebSocket(`ws://${location.host}/ws`);
  editor.ws = ws;
  ws.onmessage = (event) => {
    const msg = JSON.parse(event.data);
    if (msg.type === "init") onInit(msg);
    else if (msg.type === "source") onSource(msg);
    else if (msg.type === "exact") onExact(msg);
    else if (msg.type === "lut") onLut(msg);
    else if (msg.type === "display") onDisplay(msg);
    else if (msg.type === "lights") onLights(msg);
    else if (msg.type === "error") {
      editor.error = msg;
      status(`error: ${msg.message}`);
      settle();
    }
  };
  ws.onopen = () => { mark("websocket open"); status("connected"); };
  ws.onclose = () => status("disconnected (is trinodes edit still running?)");
}
connect();

// -- the testable interface -----------------------------------------------------------------------
window.trinodes = {
  handles() {
    if (!editor.values) return [];
    return editor.values.map((_, t) => {
      const v = vertexOf(t);
      const s = cloud.screen(new THREE.Vector3(v[0], v[1], v[2]));
      return { triangle: t, x: s.x, y: s.y };
    });
  },
  state() {
    return structuredClone({ structure: editor.structure, edits: editor.edits,
                             filter: editor.filter, gamut: editor.gamut, display: editor.display,
                             view: editor.view, lights: editor.lights ?? null });
  },
  idle() {
    return new Promise((resolve) => { editor.waiters.push(resolve); settle(); });
  },
  // mode "lut" forces the preview LUT path (for checks against OCIO's CPU processor)
  previewPixels(mode) {
    const after = mode === "lut" ? 0 : image.after;
    const data = image.pixels(after);
    return { width: image.width, height: image.height, data: Array.from(data) };
  },
  firstImage() { return editor.firstImage; },   // ms after navigation start
  // edits sent, LUTs and exact renders shown; when the first of each step happened (ms)
  stats() { return structuredClone({ ...editor.counts, timeline: editor.timeline }); },
  lookDownAxis() { cloud.downAxis(); },
};
