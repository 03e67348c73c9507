// whitted view: plain JavaScript, no build step. Fetches the render and, on a click, the ray
// tree of a pixel (the `whitted tree --json` schema, docs/ray-tree.md), and draws it.
"use strict";

const COLORS = { camera: "#ffffff", reflected: "#00e5ff", transmitted: "#ff4fd8", shadow: "#ffd400" };
const $ = (id) => document.getElementById(id);
let info = null, zoom = 1, tree = null, picked = null;
const orbit = { yaw: 0.6, pitch: 0.35, dist: 3 };

function options() {
  return "max_depth=" + encodeURIComponent($("max-depth").value) +
    "&fresnel=" + $("fresnel").value + "&spp=" + $("spp").value;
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
    if (picked) await pick(picked[0], picked[1]); else drawOverlay();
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
  const s0 = tree.samples[0];
  sum.append(el("span", {}, "radiance " + rgb(s0.radiance) + " = Σ contributions " + rgb(s0.contribution_sum)));
  const table = $("table");
  table.replaceChildren();
  tree.samples.forEach((s, i) => {
    table.append(el("div", { class: "sample" }, "sample " + i + " at (" + s.position.map(fmt).join(", ") + ")"));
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
for (const id of ["max-depth", "fresnel", "spp", "heat"]) $(id).addEventListener("change", refresh);

(async () => {
  const first = await getJson("/api/info");
  $("max-depth").value = first.max_depth;
  setupOrbit();
  await refresh();
  draw3d();
})();
