// brdfkit explore: the page lays out what the server computed with brdfkit's own models.
// No BRDF is evaluated here: every number drawn comes from /api/views.
"use strict";

const explore = {
  schema: null,          // /api/schema: each model's controls (ranges from brdfkit.params), the settings
  models: [],            // [{name, values: {param: text}}], in the order drawn
  settings: {},          // view, light, light_phi, phi_d, radius, exposure, channel, cos
  last: {},              // view name -> the last response drawn for it
  drawn: {},             // view name -> {seq, ms}: the latest change drawn and its latency
  seq: 0,                // increases with every change of the state
  changedAt: {},         // seq -> performance.now() of the change
  inflight: {},          // view name -> true while its request is out
  pending: {},           // view name -> true when a change came in meanwhile
  error: null,
  only: null,            // when set, the views still asked for (brdfkit bench explore times one alone)
};
window.explore = explore;

const $ = (id) => document.getElementById(id);
const SETTING_KEYS = ["view", "light", "light_phi", "phi_d", "radius", "exposure", "channel", "cos"];

function showError(message) {
  explore.error = message;
  const box = $("error");
  box.textContent = message || "";
  box.hidden = !message;
}

// --- the state as a URL query --------------------------------------------------------------------

function specText(m) {
  const controls = explore.schema.models[m.name] || [];
  const pairs = [];
  for (const c of controls) {
    const text = (m.values[c.name] ?? "").trim();
    if (text === "" || text === c.default) continue;
    if (c.kind === "text" && text.includes("=")) {   // a table: key=value pairs become dotted keys
      for (const piece of text.split(",")) {
        if (piece.includes("=")) pairs.push(c.name + "." + piece.trim());
        else if (pairs.length) pairs[pairs.length - 1] += "," + piece.trim();
      }
    } else {
      pairs.push(c.name + "=" + text);
    }
  }
  return m.name + (pairs.length ? ":" + pairs.join(",") : "");
}

function enc(text) {
  return encodeURIComponent(text).replace(/%3A/g, ":").replace(/%2C/g, ",").replace(/%3D/g, "=");
}

function query() {
  const parts = explore.models.map((m) => "m=" + enc(specText(m)));
  const d = explore.schema.defaults;
  for (const k of SETTING_KEYS) {
    const v = explore.settings[k];
    if (v === undefined || String(v) === String(d[k])) continue;
    parts.push(k + "=" + enc(k === "cos" ? (v ? "1" : "0") : String(v)));
  }
  return parts.join("&");
}

// --- requests: one per view, the latest state only ------------------------------------------------

function changed(keys) {
  // keys: the settings that changed, or null when the models did (every view then)
  explore.seq += 1;
  explore.changedAt[explore.seq] = performance.now();
  for (const view of explore.schema.views) {
    if (explore.only && !explore.only.includes(view)) continue;  // a benchmark timing one view alone
    if (keys === null || keys.some((k) => explore.schema.reads[view].includes(k))) {
      request(view);  // in the schema's order: the numpy views first, the lit sphere last
    }
  }
}

function request(view) {
  if (explore.inflight[view]) { explore.pending[view] = true; return; }
  explore.inflight[view] = true;
  explore.pending[view] = false;
  const seq = explore.seq;
  const q = query();
  const t = {sent: performance.now()};  // where the time goes: sent, answered, drawn, on screen
  fetch("/api/views?" + q + (q ? "&" : "") + "views=" + view)
    .then((r) => r.json().then((body) => ({ok: r.ok, body})))
    .then(({ok, body}) => {
      t.answered = performance.now();
      if (!ok) { showError(body.error || "the server could not compute this view"); return; }
      if (explore.error) showError(null);
      // drawn, then on screen: the next frame after the canvas (or the image decoder) is done
      return draw(view, body).then(() => { t.drawn = performance.now(); })
        .then(() => new Promise((r) => requestAnimationFrame(() => r()))).then(() => {
        const t0 = explore.changedAt[seq];
        const now = performance.now();
        explore.drawn[view] = {seq, ms: t0 === undefined ? null : now - t0,
                               stages: {wait: t.sent - t0, server: t.answered - t.sent, draw: t.drawn - t.answered,
                                        frame: now - t.drawn}};
        afterResponse(body);
      });
    })
    .catch((err) => showError("no answer from the brdfkit explore server (" + err + "); is it still running?"))
    .finally(() => {
      explore.inflight[view] = false;
      if (explore.pending[view]) request(view);
    });
}

function afterResponse(body) {
  history.replaceState(null, "", "?" + body.query);
  $("plot-command").textContent = body.plot_command;
  $("materials").textContent = body.materials;
  $("shared").textContent = body.legend.shared ? "Shared by the models: " + body.legend.shared : "";
  explore.legend = body.legend;
  paintModelColours(body.legend.colours);
}

// An array the server sent as float64 bytes: a Float64Array, or rows of one for a 2-D array.
function arr(o) {
  const bin = atob(o.f64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  const flat = new Float64Array(bytes.buffer);
  if (o.shape.length === 1) return flat;
  const [rows, cols] = o.shape;
  return Array.from({length: rows}, (_, i) => flat.subarray(i * cols, (i + 1) * cols));
}
explore.arr = arr;

// --- the views ------------------------------------------------------------------------------------

function draw(view, body) {
  explore.last[view] = body;
  const data = body.views[view];
  const leg = fitLegend(body.legend);
  explore.lastLabels = leg.labels;
  if (view === "polar") return drawPolar(data, leg);
  if (view === "lobe") return drawLobe(data, leg);
  if (view === "slice") return drawSlice(data, leg);
  if (view === "sphere") return drawSphere(data, leg);
  if (view === "albedo") return drawAlbedo(data, leg);
  return Promise.resolve();
}

// The polar slice on a 2-D canvas (plotly's redraw of two 1433-point polar curves took ~50 ms a
// change here): the server's curves at their radius, the grid, v dashed at −θ_view.
function drawPolar(d, leg) {
  explore.polarData = {curves: d.curves.map((c) => ({theta: arr(c.theta_deg), r: arr(c.r), f: arr(c.f), peak: c.peak})),
                       scale: d.scale, range: d.range, axis: d.axis, view: d.view_deg,
                       colours: leg.colours, labels: leg.labels};
  paintPolar();
  $("polar-note").textContent = `v at θ = ${d.view_deg}°, dashed; radius ${d.scale}` +
    (d.requested === "auto" ? ` (auto: peaks ${d.ratio.toPrecision(3)}× apart)` : "") +
    (d.scale === "log" ? "; down to f_floor = 10⁻⁴ × the peak" : "");
  return Promise.resolve();
}

function niceTicks(top, count) {
  const raw = top / count, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((st) => st >= raw);
  const out = [];
  for (let t = step; t <= top * 1.0001; t += step) out.push(Number(t.toPrecision(6)));
  return out;
}

function canvasIn(id) {
  const box = $(id);
  let canvas = box.querySelector("canvas");
  if (!canvas) { canvas = document.createElement("canvas"); box.appendChild(canvas); }
  const w = box.clientWidth || 440, h = box.clientHeight || 360, dpr = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.style.width = w + "px"; }
  if (canvas.height !== Math.round(h * dpr)) { canvas.height = Math.round(h * dpr); canvas.style.height = h + "px"; }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, w, h);
  ctx.font = "12px sans-serif";
  return {canvas, ctx, w, h};
}

function paintPolar() {
  const P = explore.polarData;
  if (!P) return;
  const {ctx, w, h} = canvasIn("polar");
  const legendH = 16 * P.labels.length + 8;
  const cx = w / 2, cy = h - 42, R = Math.max(40, Math.min(w / 2 - 34, cy - legendH - 16));
  const [lo, hi] = P.range, log = P.scale === "log";
  const rho = (r) => (log ? (Math.log10(r) - Math.log10(lo)) / (Math.log10(hi) - Math.log10(lo)) : (r - lo) / (hi - lo)) * R;
  const at = (deg, q) => [cx + q * Math.sin(deg * Math.PI / 180), cy - q * Math.cos(deg * Math.PI / 180)];
  // grid: rings at the radial ticks, spokes every 30°
  const ticks = log ? Array.from({length: Math.floor(Math.log10(hi)) - Math.ceil(Math.log10(lo)) + 1},
                                 (_, i) => Math.pow(10, Math.ceil(Math.log10(lo)) + i))
                    : niceTicks(hi, 4);
  ctx.strokeStyle = "#ddd";
  ctx.lineWidth = 1;
  ctx.fillStyle = "#555";
  ctx.textAlign = "center";
  for (const t of ticks) {
    const q = rho(t);
    if (!(q > 0 && q <= R + 0.5)) continue;
    ctx.beginPath();
    ctx.arc(cx, cy, q, Math.PI, 2 * Math.PI);
    ctx.stroke();
    ctx.fillText(log ? "1e" + Math.round(Math.log10(t)) : String(t), cx - q, cy + 14);
  }
  for (let deg = -90; deg <= 90; deg += 30) {
    const [x, y] = at(deg, R);
    ctx.beginPath();
    ctx.moveTo(cx, cy);
    ctx.lineTo(x, y);
    ctx.stroke();
    const [tx, ty] = at(deg, R + 14);
    ctx.fillText(deg + "°", tx, ty + 4);
  }
  ctx.fillText("← " + P.axis, cx - R / 2, cy + 30);
  ctx.fillText("θ_l (deg)", cx + R / 2, cy + 30);
  // v, dashed, at −θ_view
  ctx.setLineDash([5, 4]);
  ctx.strokeStyle = "#555";
  ctx.beginPath();
  ctx.moveTo(cx, cy);
  const [vx, vy] = at(-P.view, R);
  ctx.lineTo(vx, vy);
  ctx.stroke();
  ctx.setLineDash([]);
  ctx.fillText("v", vx - 8, vy);
  // the curves (a gap where r is missing: below the horizon on a log radius)
  P.curves.forEach((c, m) => {
    ctx.strokeStyle = P.colours[m];
    ctx.lineWidth = 1.8;
    ctx.beginPath();
    let pen = false;
    for (let i = 0; i < c.theta.length; i++) {
      const r = c.r[i];
      if (!Number.isFinite(r) || (log && r <= 0)) { pen = false; continue; }
      const [x, y] = at(c.theta[i], Math.min(Math.max(rho(r), 0), R * 1.02));
      if (pen) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      pen = true;
    }
    ctx.stroke();
  });
  ctx.textAlign = "left";
  P.labels.forEach((lab, m) => {
    ctx.fillStyle = P.colours[m];
    ctx.fillRect(8, 8 + 16 * m, 12, 10);
    ctx.fillStyle = "#333";
    ctx.fillText(lab.length > 70 ? lab.slice(0, 69) + "…" : lab, 26, 17 + 16 * m);
  });
}

// The 3-D lobe is a wireframe on a 2-D canvas, turned by dragging: the server's surface points
// r(ω)·ω projected, nothing else (a WebGL surface costs a software-rendered browser 100–300 ms a frame).
const lobeCamera = {yaw: -0.35, pitch: 0.35};

function drawLobe(d, leg) {
  explore.lobeData = {surfaces: d.surfaces.map((s) => ({x: arr(s.x), y: arr(s.y), z: arr(s.z), f: arr(s.f),
                                                         peak: s.peak})),
                      extent: d.extent, v: d.v, colours: leg.colours, labels: leg.labels, scale: d.scale};
  paintLobe();
  $("lobe-note").textContent = `r(ω) = f(l = ω, v) over the hemisphere of l, v dashed; radius ${d.scale}` +
    (d.scale === "log" ? " (decades above f_floor)" : "") + "; drag to turn it";
  return Promise.resolve();
}

function lobeCanvas() {
  const box = $("lobe");
  let canvas = box.querySelector("canvas");
  if (canvas) return canvas;
  canvas = document.createElement("canvas");
  canvas.setAttribute("aria-label", "3-D lobe: drag to turn");
  box.appendChild(canvas);
  let last = null;
  canvas.addEventListener("pointerdown", (ev) => { canvas.setPointerCapture(ev.pointerId); last = [ev.clientX, ev.clientY]; });
  canvas.addEventListener("pointerup", () => { last = null; });
  canvas.addEventListener("pointermove", (ev) => {
    if (!last || !ev.buttons) return;
    lobeCamera.yaw += (ev.clientX - last[0]) * 0.01;
    lobeCamera.pitch = Math.max(-0.2, Math.min(1.5, lobeCamera.pitch + (ev.clientY - last[1]) * 0.01));
    last = [ev.clientX, ev.clientY];
    paintLobe();
  });
  return canvas;
}

function paintLobe() {
  const L = explore.lobeData;
  if (!L) return;
  const canvas = lobeCanvas();
  const box = $("lobe");
  const w = box.clientWidth || 440, h = box.clientHeight || 360, dpr = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(w * dpr)) { canvas.width = Math.round(w * dpr); canvas.style.width = w + "px"; }
  if (canvas.height !== Math.round(h * dpr)) { canvas.height = Math.round(h * dpr); canvas.style.height = h + "px"; }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, w, h);
  const e = L.extent, k = Math.min(w, 1.6 * h) * 0.4 / e, cx = w / 2, cy = h * 0.72;
  const cy_ = Math.cos(lobeCamera.yaw), sy = Math.sin(lobeCamera.yaw);
  const cp = Math.cos(lobeCamera.pitch), sp = Math.sin(lobeCamera.pitch);
  const P = (x, y, z) => {
    const x1 = x * cy_ - y * sy, y1 = x * sy + y * cy_;
    return [cx + k * x1, cy - k * (z * cp - y1 * sp)];
  };
  const line = (pts, style, width, dash) => {
    ctx.beginPath();
    ctx.setLineDash(dash || []);
    ctx.strokeStyle = style;
    ctx.lineWidth = width;
    pts.forEach(([x, y, z], i) => { const [u, v] = P(x, y, z); if (i) ctx.lineTo(u, v); else ctx.moveTo(u, v); });
    ctx.stroke();
  };
  // the surface's disc (z = 0) and the axes
  const ring = Array.from({length: 73}, (_, i) => [e * Math.cos(i * Math.PI / 36), e * Math.sin(i * Math.PI / 36), 0]);
  line(ring, "#bbb", 1, [3, 3]);
  ctx.font = "12px sans-serif";
  ctx.fillStyle = "#666";
  for (const [a, name] of [[[e, 0, 0], "x"], [[0, e, 0], "y"], [[0, 0, e], "n"]]) {
    line([[0, 0, 0], a], "#999", 1);
    const [u, v] = P(...a);
    ctx.fillText(name, u + 3, v - 3);
  }
  ctx.globalAlpha = L.surfaces.length > 1 ? 0.75 : 0.9;
  L.surfaces.forEach((s, m) => {
    const rows = s.x.length, cols = s.x[0].length;
    for (let i = 0; i < rows; i++) {  // rings of constant θ
      line(Array.from({length: cols}, (_, j) => [s.x[i][j], s.y[i][j], s.z[i][j]]), L.colours[m], 0.7);
    }
    for (let j = 0; j < cols; j += 2) {  // meridians of constant φ
      line(Array.from({length: rows}, (_, i) => [s.x[i][j], s.y[i][j], s.z[i][j]]), L.colours[m], 0.7);
    }
  });
  ctx.globalAlpha = 1;
  line([[0, 0, 0], [L.v[0] * e, L.v[1] * e, L.v[2] * e]], "#333", 1.5, [5, 4]);
  const [vu, vv] = P(L.v[0] * e, L.v[1] * e, L.v[2] * e);
  ctx.fillStyle = "#333";
  ctx.fillText("v", vu - 12, vv);
  L.labels.forEach((lab, m) => {
    ctx.fillStyle = L.colours[m];
    ctx.fillRect(8, 8 + 16 * m, 12, 10);
    ctx.fillStyle = "#333";
    ctx.fillText(lab.length > 70 ? lab.slice(0, 69) + "…" : lab, 26, 17 + 16 * m);
  });
  ctx.setLineDash([]);
}

// A colour of the server's colour scale ([[position, "#rrggbb"], ...]) at t in [0, 1], as [r, g, b].
function scaleColour(scale, t) {
  const rgb = (hex) => [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
  t = Math.min(1, Math.max(0, t));
  for (let i = 1; i < scale.length; i++) {
    if (t <= scale[i][0]) {
      const [p0, c0] = scale[i - 1], [p1, c1] = scale[i];
      const u = (t - p0) / (p1 - p0 || 1), a = rgb(c0), b = rgb(c1);
      return a.map((x, k) => Math.round(x + u * (b[k] - x)));
    }
  }
  return rgb(scale[scale.length - 1][1]);
}

function hexRgb(hex) {
  return [1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16));
}

// The θh/θd slices on a canvas: each pixel coloured by the server's log10 f on one scale from f_floor
// to the peak; masked pixels in the colours brdfkit plot uses.
function drawSlice(d, leg) {
  explore.sliceData = {images: d.images.map((im) => ({log10_f: arr(im.log10_f), code: arr(im.code)})),
                       floor: d.floor, peak: d.peak, labels: leg.labels, colours: leg.colours};
  const {ctx, w, h} = canvasIn("slice");
  const n = d.images.length, lo = Math.log10(d.floor), hi = Math.log10(d.peak > 0 ? d.peak : 1);
  const barW = 70, gap = 46, left = 50, top = 28, bottom = 42;
  const side = Math.max(60, Math.min(h - top - bottom, (w - left - barW - gap * (n - 1)) / n));
  const floorRgb = hexRgb(d.below_floor_colour), horizonRgb = hexRgb(d.below_horizon_colour);
  const ticks = [0, 20, 40, 60, 80];
  const lut = Array.from({length: 256}, (_, i) => scaleColour(d.colourscale, i / 255));  // the scale, sampled once
  explore.sliceData.images.forEach((im, m) => {
    const rows = im.log10_f.length, cols = im.log10_f[0].length;
    const img = ctx.createImageData(cols, rows);
    for (let i = 0; i < rows; i++) {
      for (let j = 0; j < cols; j++) {
        const code = im.code[i][j], z = im.log10_f[i][j];
        const c = code === d.codes.shown ? lut[Math.max(0, Math.min(255, Math.round(255 * (z - lo) / (hi - lo || 1))))]
                : code === d.codes.below_horizon ? horizonRgb : floorRgb;
        const o = 4 * ((rows - 1 - i) * cols + j);  // θd grows upward
        img.data[o] = c[0]; img.data[o + 1] = c[1]; img.data[o + 2] = c[2]; img.data[o + 3] = 255;
      }
    }
    const x0 = left + m * (side + gap);
    const tmp = document.createElement("canvas");
    tmp.width = cols;
    tmp.height = rows;
    tmp.getContext("2d").putImageData(img, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(tmp, x0, top, side, side);
    ctx.strokeStyle = "#888";
    ctx.strokeRect(x0, top, side, side);
    ctx.fillStyle = "#444";
    ctx.textAlign = "center";
    for (const t of ticks) {
      ctx.fillText(String(t), x0 + side * t / 90, top + side + 14);
      if (m === 0) { ctx.textAlign = "right"; ctx.fillText(String(t), x0 - 4, top + side * (1 - t / 90) + 4); ctx.textAlign = "center"; }
    }
    ctx.fillText("θh (deg)", x0 + side / 2, top + side + 30);
    const room = Math.max(12, Math.floor(side / 6.5));
    const lab = leg.labels[m].length > room ? leg.labels[m].slice(0, room - 1) + "…" : leg.labels[m];
    ctx.fillStyle = leg.colours[m];
    ctx.fillText(lab, x0 + side / 2, top - 8);
  });
  ctx.save();
  ctx.translate(14, top + side / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.fillStyle = "#444";
  ctx.textAlign = "center";
  ctx.fillText("θd (deg)", 0, 0);
  ctx.restore();
  // the colour bar, with a tick at each decade
  const bx = left + n * side + (n - 1) * gap + 18;
  for (let y = 0; y < side; y++) {
    const c = scaleColour(d.colourscale, 1 - y / side);
    ctx.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
    ctx.fillRect(bx, top + y, 14, 1.5);
  }
  ctx.fillStyle = "#444";
  ctx.textAlign = "left";
  for (let k = Math.ceil(lo); k <= Math.floor(hi); k++) {
    ctx.fillText("1e" + k, bx + 18, top + side * (1 - (k - lo) / (hi - lo || 1)) + 4);
  }
  ctx.fillText("f (1/sr)", bx - 4, top - 8);
  const floorText = `grey: f below f_floor = 10⁻${d.decades} × the peak (${d.floor.toPrecision(3)} 1/sr)`;
  $("slice-note").textContent = `φd = ${d.phi_d_deg}°; one log colour scale for all; ${floorText}` +
    (d.images.some((im) => im.below_horizon) ? "; white: l or v below the horizon" : "");
  return Promise.resolve();
}

function drawSphere(d, leg) {
  const box = $("sphere");
  const loads = [];
  while (box.children.length > d.images.length) box.lastChild.remove();
  d.images.forEach((src, i) => {
    let fig = box.children[i];
    if (!fig) {
      fig = document.createElement("figure");
      const img = document.createElement("img");
      img.alt = "lit sphere";
      img.draggable = false;
      fig.appendChild(img);
      fig.appendChild(document.createElement("figcaption"));
      box.appendChild(fig);
      attachLightDrag(img);
    }
    const img = fig.querySelector("img");
    loads.push(new Promise((resolve) => { img.onload = resolve; img.onerror = resolve; }));
    img.src = src;
    img.dataset.model = String(i);
    const cap = fig.querySelector("figcaption");
    cap.textContent = leg.labels[i].slice(0, 40);
    cap.style.color = leg.colours[i];
  });
  $("sphere-note").textContent = `directional light ${d.irradiance.toPrecision(4)} W/m² at θ = ${explore.settings.light}°, ` +
    `φ = ${explore.settings.light_phi}°; exposure ${d.exposure >= 0 ? "+" : ""}${d.exposure.toFixed(2)} stops ` +
    `(${d.how}); ${(100 * d.clipped).toPrecision(2)} % of pixels clipped`;
  return Promise.all(loads);
}

// Directional albedo against the view angle, the energy lost (1 − albedo, dotted) and the 1 line.
function drawAlbedo(d, leg) {
  explore.albedoData = d;
  const {ctx, w, h} = canvasIn("albedo");
  const legendH = 16 * (leg.labels.length + 1) + 8;
  const left = 52, right = 12, top = legendH + 8, bottom = 40;
  const pw = w - left - right, ph = Math.max(60, h - top - bottom);
  const ymax = 1.1 * Math.max(1, ...d.curves.map((c) => Math.max(...c.albedo)));
  const ymin = Math.min(0, ...d.curves.map((c) => Math.min(...c.lost)));
  const X = (t) => left + pw * t / 90, Y = (a) => top + ph * (1 - (a - ymin) / (ymax - ymin));
  ctx.strokeStyle = "#ddd";
  ctx.fillStyle = "#444";
  ctx.lineWidth = 1;
  ctx.textAlign = "center";
  for (let t = 0; t <= 90; t += 15) {
    ctx.beginPath(); ctx.moveTo(X(t), top); ctx.lineTo(X(t), top + ph); ctx.stroke();
    ctx.fillText(String(t), X(t), top + ph + 14);
  }
  ctx.fillText("θ_view: v from the normal (deg)", left + pw / 2, top + ph + 30);
  ctx.textAlign = "right";
  for (const a of niceTicks(ymax, 5).concat(ymin < 0 ? [0] : [0])) {
    ctx.beginPath(); ctx.moveTo(left, Y(a)); ctx.lineTo(left + pw, Y(a)); ctx.stroke();
    ctx.fillText(String(a), left - 4, Y(a) + 4);
  }
  ctx.strokeStyle = "#888";
  ctx.strokeRect(left, top, pw, ph);
  const curve = (xs, ys, colour, dash, width) => {
    ctx.setLineDash(dash);
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    xs.forEach((x, i) => (i ? ctx.lineTo(X(x), Y(ys[i])) : ctx.moveTo(X(x), Y(ys[i]))));
    ctx.stroke();
    ctx.setLineDash([]);
  };
  curve([0, 90], [1, 1], "#555", [6, 4], 1);
  d.curves.forEach((c, m) => {
    curve(c.theta_deg, c.albedo, leg.colours[m], [], 1.8);
    curve(c.theta_deg, c.lost, leg.colours[m], [2, 3], 1.4);
    ctx.fillStyle = leg.colours[m];
    c.theta_deg.forEach((t, i) => ctx.fillRect(X(t) - 1.5, Y(c.albedo[i]) - 1.5, 3, 3));
  });
  ctx.textAlign = "left";
  leg.labels.forEach((lab, m) => {
    ctx.fillStyle = leg.colours[m];
    ctx.fillRect(8, 8 + 16 * m, 12, 10);
    ctx.fillStyle = "#333";
    ctx.fillText(lab.length > 70 ? lab.slice(0, 69) + "…" : lab, 26, 17 + 16 * m);
  });
  ctx.fillStyle = "#333";
  ctx.fillText("solid: albedo · dotted: energy lost, 1 − albedo · dashed: 1 (energy conservation)", 8, 17 + 16 * leg.labels.length);
  const lost0 = d.curves.map((c) => `${(100 * c.lost[0]).toFixed(1)} %`).join(", ");
  $("albedo-note").textContent = `deterministic quadrature (the validation's); energy lost at normal view: ${lost0}`;
  return Promise.resolve();
}

// --- PNG export ------------------------------------------------------------------------------------

function download(href, name) {
  const a = document.createElement("a");
  a.href = href;
  a.download = name;
  document.body.appendChild(a);
  a.click();
  a.remove();
}

function spherePng() {
  const imgs = Array.from($("sphere").querySelectorAll("img"));
  const canvas = document.createElement("canvas");
  canvas.width = Math.max(1, imgs.length) * 168;
  canvas.height = 160;
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  imgs.forEach((img, i) => ctx.drawImage(img, i * 168, 0, 160, 160));
  return canvas.toDataURL("image/png");
}

function exportPng(view) {
  if (view === "sphere") return Promise.resolve(spherePng());
  return Promise.resolve($(view).querySelector("canvas").toDataURL("image/png"));
}
explore.exportPng = exportPng;

// --- controls -------------------------------------------------------------------------------------

function numberValue(text) {
  const x = Number(text);
  return Number.isFinite(x) ? x : null;
}

// A slider for a control: linear over a closed range; over a range open above, logarithmic
// from 1/1000 to 100 times the default (the text box beside it takes any value the model allows).
function sliderMap(c) {
  const d = numberValue((c.default || "").split(",")[0]);
  if (c.lo !== null && c.hi !== null) {
    return {toSlider: (x) => (x - c.lo) / (c.hi - c.lo) * 1000, fromSlider: (s) => c.lo + (c.hi - c.lo) * s / 1000};
  }
  const base = d && d > 0 ? d : 1;
  const a = base / 1000, b = base * 100;
  return {toSlider: (x) => 1000 * Math.log(Math.max(x, a) / a) / Math.log(b / a),
          fromSlider: (s) => a * Math.pow(b / a, s / 1000)};
}

function fmt(x) {
  return String(Number(x.toPrecision(4)));
}

function controlRow(m, c, index) {
  const row = document.createElement("div");
  row.className = "row";
  const label = document.createElement("label");
  label.textContent = c.name;
  label.title = "allowed: " + c.allowed;
  row.appendChild(label);
  const id = `m${index}-${c.name}`;
  label.htmlFor = id;
  const value = m.values[c.name] ?? c.default;
  const set = (text) => {
    m.values[c.name] = text;
    if (m.fit && !isFit(m)) {  // an edited stand-in is a model like any other: no longer labelled a fit
      delete m.fit;
      const note = row.closest(".model") && row.closest(".model").querySelector(".fit");
      if (note) note.remove();
    }
    changed(null);
  };
  if (c.kind === "choice") {
    const sel = document.createElement("select");
    sel.id = id;
    for (const ch of c.choices) sel.add(new Option(ch, ch));
    sel.value = value;
    sel.addEventListener("change", () => set(sel.value));
    row.appendChild(sel);
  } else if (c.kind === "bool") {
    const box = document.createElement("input");
    box.type = "checkbox";
    box.id = id;
    box.checked = value === "true";
    box.addEventListener("change", () => set(box.checked ? "true" : "false"));
    row.appendChild(box);
  } else if (c.kind === "number" || c.kind === "integer" || c.kind === "colour") {
    const map = sliderMap(c);
    const slider = document.createElement("input");
    slider.type = "range";
    slider.min = "0";
    slider.max = "1000";
    slider.step = "1";
    slider.id = id + "-slider";
    const text = document.createElement("input");
    text.type = "text";
    text.className = "num";
    text.id = id;
    text.value = value;
    text.title = "allowed: " + c.allowed;
    const first = numberValue(value.split(",")[0]);
    if (first !== null) slider.value = String(map.toSlider(first));
    slider.addEventListener("input", () => {
      let x = map.fromSlider(Number(slider.value));
      if (c.kind === "integer") x = Math.round(x);
      text.value = fmt(x);
      set(text.value);
    });
    text.addEventListener("change", () => {
      const x = numberValue(text.value.split(",")[0]);
      if (x !== null) slider.value = String(map.toSlider(x));
      set(text.value);
    });
    row.appendChild(slider);
    row.appendChild(text);
  } else {
    const text = document.createElement("input");
    text.type = "text";
    text.className = "textparam";
    text.id = id;
    text.value = value;
    text.placeholder = c.default === "" ? "not given" : c.default;
    text.title = c.allowed;
    text.addEventListener("change", () => set(text.value));
    row.appendChild(text);
  }
  return row;
}

function renderModels() {
  const box = $("models");
  box.innerHTML = "";
  explore.models.forEach((m, i) => {
    const card = document.createElement("div");
    card.className = "model";
    card.dataset.index = String(i);
    const head = document.createElement("div");
    head.className = "head";
    const sel = document.createElement("select");
    sel.className = "model-name";
    sel.setAttribute("aria-label", `model ${i + 1}`);
    for (const name of Object.keys(explore.schema.models)) sel.add(new Option(name, name));
    sel.value = m.name;
    sel.addEventListener("change", () => {
      explore.models[i] = {name: sel.value, values: {}};
      renderModels();
      changed(null);
    });
    head.appendChild(sel);
    const dup = document.createElement("button");
    dup.type = "button";
    dup.className = "duplicate";
    dup.textContent = "duplicate";
    dup.disabled = explore.models.length >= explore.schema.max_models;
    dup.addEventListener("click", () => {
      explore.models.splice(i + 1, 0, {name: m.name, values: {...m.values}});
      renderModels();
      changed(null);
    });
    const rm = document.createElement("button");
    rm.type = "button";
    rm.className = "remove";
    rm.textContent = "remove";
    rm.disabled = explore.models.length <= 1;
    rm.addEventListener("click", () => {
      explore.models.splice(i, 1);
      renderModels();
      changed(null);
    });
    const fits = document.createElement("button");
    fits.type = "button";
    fits.className = "stand-ins";
    fits.textContent = "+ fitted stand-ins";
    fits.title = "add the models brdfkit fit fits to this one (BRDF space), each labelled with its residual";
    fits.addEventListener("click", () => addStandIns(i, fits));
    head.appendChild(dup);
    head.appendChild(rm);
    card.appendChild(head);
    card.appendChild(fits);
    if (isFit(m)) {
      const note = document.createElement("div");
      note.className = "note fit";
      note.textContent = fitText(m.fit);
      card.appendChild(note);
    }
    for (const c of explore.schema.models[m.name] || []) card.appendChild(controlRow(m, c, i));
    box.appendChild(card);
  });
  $("add").disabled = explore.models.length >= explore.schema.max_models;
  if (explore.legend) paintModelColours(explore.legend.colours);
}

// --- fitted stand-ins: fitted by the server (brdfkit.fit), added as models ------------------------

// Whether model m is (still) the stand-in the fit gave: editing one of its values makes it a model like any other.
function isFit(m) {
  return !!(m.fit && specText(m) === m.fit.spec);
}

function fitText(fit) {
  return `fit (${fit.stand_in}) to ${fit.truth}: residual ${fit.residual.toPrecision(3)} (relative RMS of f·cos θl)` +
    (fit.note ? "; " + fit.note : "");
}
explore.fitText = fitText;

function fitLegend(leg) {
  const labels = leg.labels.map((lab, i) => {
    const m = explore.models[i];
    return m && isFit(m) ? `${lab} — fit, residual ${m.fit.residual.toPrecision(3)}` : lab;
  });
  return {...leg, labels};
}

function addStandIns(i, button) {
  const q = query();
  button.disabled = true;
  button.textContent = "fitting…";
  return fetch("/api/stand-ins?" + q + (q ? "&" : "") + "of=" + (i + 1))
    .then((r) => r.json().then((body) => ({ok: r.ok, body})))
    .then(({ok, body}) => {
      if (!ok) { showError(body.error || "the server could not fit stand-ins"); return; }
      if (explore.error) showError(null);
      const truth = specText(explore.models[i]);
      const added = body.stand_ins.map((f) => {
        const m = {name: f.name, values: {...f.values}};
        m.fit = {spec: specText(m), stand_in: f.stand_in, residual: f.residual, note: f.note, truth};
        return m;
      });
      explore.models.splice(i + 1, 0, ...added);
      explore.standIns = body;
      renderModels();
      changed(null);
    })
    .catch((err) => showError("no answer from the brdfkit explore server (" + err + "); is it still running?"))
    .finally(() => { button.disabled = false; button.textContent = "+ fitted stand-ins"; });
}

function paintModelColours(colours) {
  document.querySelectorAll("#models .model").forEach((card, i) => {
    card.style.borderLeftColor = colours[i] || "#888";
  });
}

function settingControl(key) {
  const s = explore.schema.settings[key];
  const slider = $(key), text = $(key + "-text");
  slider.min = String(s.lo);
  slider.max = String(s.hi);
  slider.title = text.title = "allowed: " + s.allowed;
  slider.addEventListener("input", () => setSetting(key, Number(slider.value)));
  text.addEventListener("change", () => setSetting(key, text.value.trim()));
}

function setSetting(key, value) {
  explore.settings[key] = value;
  syncSettings();
  changed([key]);
}

function syncSettings() {
  const st = explore.settings;
  for (const key of ["view", "light", "light_phi", "phi_d"]) {
    const x = numberValue(st[key]);
    if (x !== null) $(key).value = String(x);
    if (document.activeElement !== $(key + "-text")) $(key + "-text").value = String(st[key]);
  }
  $("radius").value = st.radius;
  $("channel").value = st.channel;
  if (document.activeElement !== $("exposure")) $("exposure").value = String(st.exposure);
  $("cos").checked = !!st.cos;
  const v = numberValue(st.view);
  if (v !== null) {  // the viewer drawn at −θ, as in the plots
    const t = -v * Math.PI / 180;
    const x = 100 * Math.sin(t), y = -100 * Math.cos(t);
    $("view-knob").setAttribute("cx", x);
    $("view-knob").setAttribute("cy", y);
    $("view-line").setAttribute("x2", x);
    $("view-line").setAttribute("y2", y);
  }
}

function attachViewPad() {
  const pad = $("view-pad");
  const hi = explore.schema.settings.view.hi;
  const move = (ev) => {
    const r = pad.getBoundingClientRect();
    const x = (ev.clientX - r.left) / r.width * 220 - 110, y = (ev.clientY - r.top) / r.height * 118 - 112;
    let deg = Math.abs(Math.atan2(x, -y) * 180 / Math.PI);
    deg = Math.min(hi, Math.max(0, Math.round(deg * 2) / 2));
    setSetting("view", deg);
  };
  pad.addEventListener("pointerdown", (ev) => { pad.setPointerCapture(ev.pointerId); move(ev); });
  pad.addEventListener("pointermove", (ev) => { if (ev.buttons) move(ev); });
}

// Dragging on a sphere puts the light in the direction of the normal under the pointer.
function attachLightDrag(img) {
  const move = (ev) => {
    const r = img.getBoundingClientRect();
    const x = 2 * (ev.clientX - r.left) / r.width - 1, y = 1 - 2 * (ev.clientY - r.top) / r.height;
    const rr = x * x + y * y;
    if (rr >= 1) return;
    const theta = Math.acos(Math.sqrt(1 - rr)) * 180 / Math.PI;
    const phi = Math.atan2(y, x) * 180 / Math.PI;
    explore.settings.light = Math.round(theta * 2) / 2;
    explore.settings.light_phi = Math.round(phi);
    syncSettings();
    changed(["light", "light_phi"]);
  };
  img.addEventListener("pointerdown", (ev) => { img.setPointerCapture(ev.pointerId); move(ev); });
  img.addEventListener("pointermove", (ev) => { if (ev.buttons) move(ev); });
}

function attachSettings() {
  for (const key of ["view", "light", "light_phi", "phi_d"]) settingControl(key);
  for (const r of explore.schema.radii) $("radius").add(new Option(r, r));
  for (const c of explore.schema.channels) $("channel").add(new Option(c, c));
  $("radius").addEventListener("change", () => setSetting("radius", $("radius").value));
  $("channel").addEventListener("change", () => setSetting("channel", $("channel").value));
  $("exposure").addEventListener("change", () => setSetting("exposure", $("exposure").value.trim()));
  $("cos").addEventListener("change", () => setSetting("cos", $("cos").checked));
  attachViewPad();
  $("add").addEventListener("click", () => {
    const last = explore.models[explore.models.length - 1];
    explore.models.push(last ? {name: last.name, values: {}} : {name: "lambert", values: {}});
    renderModels();
    changed(null);
  });
  document.querySelectorAll("button[data-png]").forEach((b) => b.addEventListener("click", () =>
    exportPng(b.dataset.png).then((url) => download(url, `brdfkit-explore-${b.dataset.png}.png`))));
  document.querySelectorAll("button[data-copy]").forEach((b) => b.addEventListener("click", () =>
    navigator.clipboard && navigator.clipboard.writeText($(b.dataset.copy).textContent)));
  $("stand-ins").textContent = "+ fitted stand-ins: brdfkit fit's best Lambert, Phong, Blinn-Phong or microfacet " +
    "model for that one (those of another kind than its own), in BRDF space, added as models.";
}

// --- start: the URL's state, checked and made canonical by the server --------------------------------

function adopt(body) {
  explore.models = body.models.map((m) => ({name: m.name, values: {...m.values}}));
  explore.settings = {...body.settings};
  renderModels();
  syncSettings();
}

// Show the state of a URL query (checked by the server; a bad one is named on the page).
function load(q) {
  return fetch("/api/views?" + q + (q ? "&" : "") + "views=polar")
    .then((r) => r.json().then((body) => ({ok: r.ok, body})))
    .then(({ok, body}) => {
      if (!ok) {
        showError(body.error + "\n(the URL asks for this; fix it, or start again at " + location.pathname + ")");
        return;
      }
      showError(null);
      adopt(body);
      changed(null);
    });
}
explore.load = load;

function start() {
  fetch("/api/schema").then((r) => r.json()).then((schema) => {
    explore.schema = schema;
    explore.settings = {...schema.defaults};
    attachSettings();
    return load(location.search.replace(/^\?/, ""));
  }).catch((err) => showError("could not start: " + err)).finally(() => { explore.ready = true; });
}

start();
