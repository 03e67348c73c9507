// whitted view: plain JavaScript, no build step. Fetches the render and, on a click, the ray
// tree of a pixel (the `whitted tree --json` schema, docs/ray-tree.md), and draws it.
"use strict";

const COLORS = { camera: "#ffffff", reflected: "#00e5ff", transmitted: "#ff4fd8", shadow: "#ffd400" };
const $ = (id) => document.getElementById(id);
let info = null, zoom = 1, tree = null, picked = null, surfaces = null;
const orbit = { yaw: 0.6, pitch: 0.35, dist: 3 };

// The render settings of every request; the server refuses bad ones with a 400, shown in the
// status line.
function options() {
  const sampler = $("sampler").value;
  let o = "max_depth=" + encodeURIComponent($("max-depth").value) +
    "&fresnel=" + $("fresnel").value + "&sampler=" + sampler + "&filter=" + $("filter").value;
  if (sampler === "adaptive") {
    o += "&threshold=" + encodeURIComponent($("threshold").value) +
      "&adaptive_depth=" + encodeURIComponent($("adaptive-depth").value);
  } else {
    o += "&spp=" + encodeURIComponent(sampler === "center" ? "1" : $("spp").value);
  }
  return o;
}

// Shows the spp field for the fixed-count samplers, threshold and levels for adaptive.
function showSamplerFields() {
  const adaptive = $("sampler").value === "adaptive";
  for (const el of document.querySelectorAll("header label.adaptive")) el.hidden = !adaptive;
  for (const el of document.querySelectorAll("header label.fixed")) el.hidden = adaptive || $("sampler").value === "center";
}

async function getJson(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(url + ": " + r.status + " " + (await r.text()));
  return r.json();
}

function loadImage(img, url) {
  return new Promise((resolve, reject) => {
    img.onload = resolve;
    img.onerror = () => reject(new Error("cannot load " + url));
    img.src = url;
  });
}

async function refresh() {
  $("status").textContent = "rendering…";
  try {
    info = await getJson("/api/info?" + options());
    $("scene-name").textContent = info.scene + " " + info.width + "×" + info.height;
    zoom = Math.max(1, Math.floor(720 / info.width));
    const w = info.width * zoom, h = info.height * zoom;
    for (const el of [$("render"), $("heat-img")]) { el.style.width = w + "px"; el.style.height = h + "px"; }
    const ov = $("overlay");
    ov.width = w; ov.height = h;
    await loadImage($("render"), "/api/image.png?" + options());
    const kind = $("heat").value;
    if (kind) {
      await loadImage($("heat-img"), "/api/heat.png?kind=" + kind + "&" + options());
      $("heat-img").hidden = false;
    } else {
      $("heat-img").hidden = true;
    }
    if (picked) await pick(picked[0], picked[1]); else { drawOverlay(); draw3d(); }
    $("status").textContent = "ready";
  } catch (e) {
    $("status").textContent = String(e);
  }
}

// ---- projection through the scene's camera (as whitted's Camera::generate_ray inverts)
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];

function project(p) {
  const c = info.camera, d = sub(p, c.origin), z = dot(d, c.forward);
  let sx, sy;
  if (c.kind === "perspective") {
    if (z <= 1e-4) return null;
    sx = dot(d, c.right) / (z * c.scale); sy = dot(d, c.up) / (z * c.scale);
  } else {
    sx = dot(d, c.right) / c.scale; sy = dot(d, c.up) / c.scale;
  }
  const aspect = info.width / info.height;
  return [(sx / aspect + 1) * 0.5 * info.width * zoom, (1 - sy) * 0.5 * info.height * zoom];
}

function clipToCamera(a, b) {
  if (info.camera.kind !== "perspective") return [a, b];
  const c = info.camera, near = 1e-3;
  const za = dot(sub(a, c.origin), c.forward), zb = dot(sub(b, c.origin), c.forward);
  if (za < near && zb < near) return null;
  if (za < near) a = add(a, mul(sub(b, a), (near - za) / (zb - za)));
  else if (zb < near) b = add(a, mul(sub(b, a), (near - za) / (zb - za)));
  return [a, b];
}

function sceneExtent() {
  const [lo, hi] = info.bounds;
  return Math.max(1e-3, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
}

// The segments of the tree: [kind, from, to, blocked].
function segments() {
  const out = [];
  if (!tree) return out;
  const far = 2 * sceneExtent();
  for (const s of tree.samples) {
    for (const n of s.nodes) {
      const end = n.hit ? n.hit.point : add(n.origin, mul(n.dir, far));
      out.push([n.kind, n.origin, end, false]);
      for (const l of n.shadows) {
        if (!l.traced) continue;
        const len = l.blocked ? l.blocker.distance : Math.min(l.distance === null ? far : l.distance, far);
        out.push(["shadow", l.origin, add(l.origin, mul(l.dir, len)), l.blocked]);
      }
    }
  }
  return out;
}

function drawOverlay() {
  const ov = $("overlay"), g = ov.getContext("2d");
  g.clearRect(0, 0, ov.width, ov.height);
  if (!tree) return;
  g.lineWidth = 2;
  for (const [kind, a, b, blocked] of segments()) {
    const ab = clipToCamera(a, b);
    if (!ab) continue;
    const p = project(ab[0]), q = project(ab[1]);
    if (!p || !q) continue;
    g.strokeStyle = COLORS[kind];
    g.setLineDash(blocked ? [6, 4] : []);
    g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke();
  }
  g.setLineDash([]);
  g.strokeStyle = "#ff3030";
  g.strokeRect(picked[0] * zoom - 1, picked[1] * zoom - 1, zoom + 2, zoom + 2);
}

// ---- the orbitable 3-D view (canvas 2D, own perspective)
function draw3d() {
  const cv = $("view3d"), g = cv.getContext("2d");
  g.fillStyle = "#101018"; g.fillRect(0, 0, cv.width, cv.height);
  if (!info) return;
  const [lo, hi] = info.bounds, ext = sceneExtent();
  const centre = mul(add(lo, hi), 0.5);
  const cy = Math.cos(orbit.yaw), sy = Math.sin(orbit.yaw), cp = Math.cos(orbit.pitch), sp = Math.sin(orbit.pitch);
  const back = [sy * cp, sp, -cy * cp];           // from the centre towards the eye
  const eye = add(centre, mul(back, orbit.dist * ext));
  const fwd = mul(back, -1);
  let right = [fwd[2], 0, -fwd[0]];
  const rl = Math.hypot(right[0], right[2]) || 1; right = mul(right, 1 / rl);
  const up = [right[1] * fwd[2] - right[2] * fwd[1], right[2] * fwd[0] - right[0] * fwd[2], right[0] * fwd[1] - right[1] * fwd[0]];
  const f = 1.2 * cv.height;
  const proj = (p) => {
    const d = sub(p, eye), z = dot(d, fwd);
    if (z <= 1e-3) return null;
    return [cv.width / 2 + f * dot(d, right) / z, cv.height / 2 - f * dot(d, up) / z];
  };
  drawSurfaces(g, cv, eye, fwd, right, up, f);
  const line = (a, b, color, dash) => {
    const p = proj(a), q = proj(b);
    if (!p || !q) return;
    g.strokeStyle = color; g.setLineDash(dash ? [6, 4] : []);
    g.beginPath(); g.moveTo(p[0], p[1]); g.lineTo(q[0], q[1]); g.stroke();
  };
  g.lineWidth = 1;
  const corners = [];
  for (let i = 0; i < 8; i++) corners.push([i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2]]);
  for (let i = 0; i < 8; i++) for (const bit of [1, 2, 4]) if (!(i & bit)) line(corners[i], corners[i | bit], "#444", false);
  const cam = info.camera.origin, p = proj(cam);
  if (p) { g.fillStyle = "#fff"; g.fillRect(p[0] - 3, p[1] - 3, 6, 6); g.fillText("camera", p[0] + 5, p[1] - 5); }
  g.lineWidth = 2;
  for (const [kind, a, b, blocked] of segments()) line(a, b, COLORS[kind], blocked);
  g.setLineDash([]);
}

// The scene's surfaces (GET /api/surfaces), rasterised in plain JavaScript into the canvas's
// pixels with a depth buffer: no WebGL, so that any browser, headless ones included, draws them.
// Flat shading by the angle to the view; no back-face culling (planes are seen from both sides);
// triangles crossing the eye's near plane are cut to the part in front. The canvas's
// data-triangles attribute counts the triangles drawn (those with a part in front of the eye).
function drawSurfaces(g, cv, eye, fwd, right, up, f) {
  if (!surfaces) return;
  const W = cv.width, H = cv.height, img = g.getImageData(0, 0, W, H), px = img.data;
  const depth = new Float32Array(W * H);         // 1/z of the nearest surface, 0 = nothing
  const pos = surfaces.positions, near = 1e-3 * sceneExtent();
  // One triangle of view-space points [x, y, z], all at z >= near.
  const fill = (a, b, c, r, gg, bb) => {
    const v = [a, b, c], sx = [], sy = [], iz = [];
    for (const p of v) { sx.push(W / 2 + f * p[0] / p[2]); sy.push(H / 2 - f * p[1] / p[2]); iz.push(1 / p[2]); }
    const area = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sx[2] - sx[0]) * (sy[1] - sy[0]);
    if (area === 0) return;
    const x0 = Math.max(0, Math.floor(Math.min(sx[0], sx[1], sx[2]))), x1 = Math.min(W - 1, Math.ceil(Math.max(sx[0], sx[1], sx[2])));
    const y0 = Math.max(0, Math.floor(Math.min(sy[0], sy[1], sy[2]))), y1 = Math.min(H - 1, Math.ceil(Math.max(sy[0], sy[1], sy[2])));
    for (let y = y0; y <= y1; y++) {
      const py = y + 0.5;
      for (let x = x0; x <= x1; x++) {
        const qx = x + 0.5;
        // Barycentric weights by edge functions; the pixel centre is inside when all three are
        // non-negative.
        const w0 = ((sx[2] - sx[1]) * (py - sy[1]) - (sy[2] - sy[1]) * (qx - sx[1])) / area;
        const w1 = ((sx[0] - sx[2]) * (py - sy[2]) - (sy[0] - sy[2]) * (qx - sx[2])) / area;
        const w2 = 1 - w0 - w1;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const z = w0 * iz[0] + w1 * iz[1] + w2 * iz[2];   // 1/z is linear on the screen
        const i = y * W + x;
        if (z <= depth[i]) continue;
        depth[i] = z;
        px[4 * i] = r; px[4 * i + 1] = gg; px[4 * i + 2] = bb; px[4 * i + 3] = 255;
      }
    }
  };
  let drawn = 0, t = 0;
  for (const s of surfaces.surfaces) {
    for (let k = 0; k < s.count; k++, t++) {
      const o = 9 * t, v = [];
      for (let j = 0; j < 3; j++) {
        const d = [pos[o + 3 * j] - eye[0], pos[o + 3 * j + 1] - eye[1], pos[o + 3 * j + 2] - eye[2]];
        v.push([dot(d, right), dot(d, up), dot(d, fwd)]);
      }
      // Sutherland–Hodgman against the near plane: the part with z >= near, 0 to 4 corners.
      const poly = [];
      for (let j = 0; j < 3; j++) {
        const a = v[j], b = v[(j + 1) % 3];
        if (a[2] >= near) poly.push(a);
        if ((a[2] >= near) !== (b[2] >= near)) {
          const u = (near - a[2]) / (b[2] - a[2]);
          poly.push([a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), near]);
        }
      }
      if (poly.length < 3) continue;
      drawn++;
      const e1 = sub(v[1], v[0]), e2 = sub(v[2], v[0]);
      const n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
      const shade = 0.35 + 0.65 * Math.abs(n[2]) / (Math.hypot(n[0], n[1], n[2]) || 1);
      const [r, gg, bb] = s.color.map((c) => c * shade);
      for (let j = 1; j + 1 < poly.length; j++) fill(poly[0], poly[j], poly[j + 1], r, gg, bb);
    }
  }
  g.putImageData(img, 0, 0);
  cv.dataset.triangles = String(drawn);
}

async function loadSurfaces() {
  surfaces = await getJson("/api/surfaces");
  let note = surfaces.triangles + " triangles";
  for (const m of surfaces.simplified) {
    note += "; mesh " + m.mesh + " simplified from " + m.from + " to " + m.to + " triangles by vertex clustering";
  }
  $("surfaces-note").textContent = note + ".";
}

function setupOrbit() {
  const cv = $("view3d");
  let drag = null;
  cv.addEventListener("mousedown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("mouseup", () => { drag = null; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    orbit.yaw += (e.clientX - drag[0]) * 0.01;
    orbit.pitch = Math.max(-1.5, Math.min(1.5, orbit.pitch + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
    draw3d();
  });
  cv.addEventListener("wheel", (e) => {
    e.preventDefault();
    orbit.dist = Math.max(0.3, Math.min(20, orbit.dist * (e.deltaY > 0 ? 1.1 : 0.9)));
    draw3d();
  });
}

// ---- the tree as an expandable table
const fmt = (x) => (x === null ? "∞" : Number(x).toFixed(4));
const rgb = (c) => "(" + c.map(fmt).join(", ") + ")";
const vec = (v) => "(" + v.map((x) => Number(x).toFixed(3)).join(", ") + ")";

function el(tag, attrs, ...kids) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  for (const k of kids) e.append(k);
  return e;
}

function nodeView(sample, id) {
  const n = sample.nodes[id];
  const what = n.hit ? "hits " + n.hit.material_name + " (" + (n.hit.front_face ? "front" : "back") + ") t=" + fmt(n.t) : "misses";
  const d = el("details", { open: "", class: "node", "data-kind": n.kind, "data-id": String(id) });
  d.append(el("summary", {}, el("span", { class: "k-" + n.kind }, n.kind), " #" + id + " depth " + n.depth + " — " + what + " — contribution " + rgb(n.contribution)));
  const rows = [
    ["origin → dir", vec(n.origin) + " → " + vec(n.dir)],
    ["weight / throughput", rgb(n.weight) + " / " + rgb(n.throughput)],
    ["attenuation (ior " + n.medium_ior + ")", rgb(n.attenuation)],
    ["local / radiance", rgb(n.local) + " / " + rgb(n.radiance)],
  ];
  if (n.hit) rows.push(["point, ng, ns", vec(n.hit.point) + " " + vec(n.hit.ng) + " " + vec(n.hit.ns)]);
  if (n.interface) {
    const i = n.interface;
    rows.push(["interface", "η " + i.eta_i + " → " + i.eta_t + ", " + i.fresnel_mode + " F=" + (i.fresnel === null ? "-" : fmt(i.fresnel)) + (i.tir ? " TIR" : "")]);
  }
  for (const l of n.shadows) {
    rows.push(["shadow → light " + l.light, l.traced ? (l.blocked ? "blocked by " + l.blocker.material_name + " at " + fmt(l.blocker.distance) : "reaches the light") + ", adds " + rgb(l.contribution) : "not traced"]);
  }
  for (const p of n.pruned) rows.push(["pruned", p.kind + " of weight " + rgb(p.weight)]);
  if (n.stop) rows.push(["stop", n.stop]);
  const t = el("table");
  for (const [k, v] of rows) {
    const tr = el("tr", {}, el("td", {}, k), el("td", {}, v));
    if (k === "interface" && n.interface.tir) tr.classList.add("tir");
    t.append(tr);
  }
  d.append(t);
  for (const c of n.children) d.append(nodeView(sample, c));
  return d;
}

function showTree() {
  const counts = { camera: 0, reflected: 0, transmitted: 0, shadow: 0 };
  for (const s of tree.samples) {
    for (const n of s.nodes) {
      counts[n.kind] += 1;
      counts.shadow += n.shadows.filter((l) => l.traced).length;
    }
  }
  const sum = $("summary");
  sum.replaceChildren("pixel " + tree.pixel.join(",") + ": ");
  for (const [k, v] of Object.entries(counts)) {
    sum.append(el("span", { class: "count k-" + k, "data-kind": k, "data-count": String(v) }, k + " " + v));
  }
  const weights = tree.samples.reduce((a, s) => a + s.weight, 0);
  sum.append(el("span", { id: "samples", "data-samples": String(tree.samples.length), "data-weights": String(weights) },
    tree.samples.length + " sample(s), weights sum to " + weights.toFixed(4)));
  if (tree.samples.length === 1) {
    const s0 = tree.samples[0];
    sum.append(el("span", {}, "radiance " + rgb(s0.radiance) + " = Σ contributions " + rgb(s0.contribution_sum)));
  } else {
    sum.append(el("span", {}, "pixel " + rgb(tree.radiance) + " = Σ weight · sample radiance"));
  }
  const table = $("table");
  table.replaceChildren();
  tree.samples.forEach((s, i) => {
    const level = s.level === null ? "" : ", level " + s.level;
    table.append(el("div", { class: "sample", "data-level": s.level === null ? "" : String(s.level) },
      "sample " + i + " at (" + s.position.map(fmt).join(", ") + "), weight " + fmt(s.weight) + level));
    table.append(nodeView(s, 0));
  });
}

async function pick(x, y) {
  picked = [x, y];
  $("status").textContent = "tracing pixel " + x + "," + y + "…";
  tree = await getJson("/api/tree?x=" + x + "&y=" + y + "&" + options());
  showTree();
  drawOverlay();
  draw3d();
  $("status").textContent = "ready";
}

$("overlay").addEventListener("click", (e) => {
  const r = e.target.getBoundingClientRect();
  const x = Math.floor((e.clientX - r.left) / zoom), y = Math.floor((e.clientY - r.top) / zoom);
  if (x >= 0 && y >= 0 && x < info.width && y < info.height) pick(x, y).catch((err) => { $("status").textContent = String(err); });
});
for (const id of ["max-depth", "fresnel", "sampler", "spp", "threshold", "adaptive-depth", "filter", "heat"]) {
  $(id).addEventListener("change", () => { showSamplerFields(); refresh(); });
}

(async () => {
  const first = await getJson("/api/info");
  $("max-depth").value = first.max_depth;
  $("sampler").value = first.sampler;
  $("spp").value = first.spp;
  $("threshold").value = first.threshold;
  $("adaptive-depth").value = first.adaptive_depth;
  $("filter").value = first.filter;
  showSamplerFields();
  setupOrbit();
  await loadSurfaces();
  await refresh();
  draw3d();
})();
