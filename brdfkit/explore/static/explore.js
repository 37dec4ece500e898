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
  watch: null,           // when set, called after each view is drawn and on an error (brdfkit bench explore)
  urlTimer: null,        // set while the URL is still to follow the latest change (URL_DELAY_MS)
  urlQuery: null,        // the latest good state's canonical query, for the URL
};
window.explore = explore;

const $ = (id) => document.getElementById(id);
const SETTING_KEYS = ["view", "light", "light_phi", "phi_d", "radius", "exposure", "channel", "cos"];

function showError(message) {
  explore.error = message;
  const box = $("error");
  box.textContent = message || "";
  box.hidden = !message;
  if (message && explore.watch) explore.watch();
}

// --- the state as a URL query --------------------------------------------------------------------

function specText(m) {
  const controls = explore.schema.models[m.name] || [];
  // a parameter typed in another form (roughness for alpha) is sent instead of it
  const replaced = new Set(controls.filter((c) => c.instead_of && (m.values[c.name] ?? "").trim() !== "")
                                   .map((c) => c.instead_of));
  const pairs = [];
  for (const c of controls) {
    const text = (m.values[c.name] ?? "").trim();
    if (text === "" || text === c.default || replaced.has(c.name)) continue;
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
  clearTimeout(explore.urlTimer);  // the URL waits for this change (it would otherwise land among its views)
  explore.urlTimer = null;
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
  const t = {sent: performance.now()};  // where the time goes: sent, received, parsed, drawn, on screen
  fetch("/api/views?" + q + (q ? "&" : "") + "views=" + view)
    .then((r) => r.text().then((text) => {
      t.received = performance.now();
      const body = JSON.parse(text);
      t.parsed = performance.now();
      return {ok: r.ok, body, server: serverTiming(r.headers.get("Server-Timing"))};
    }))
    .then(({ok, body, server}) => {
      if (!ok) { showError(body.error || "the server could not compute this view"); followUrl(); return; }
      if (explore.error) showError(null);
      // drawn, then on screen: the next frame after the canvas (or the image decoder) is done
      return draw(view, body).then(() => { t.drawn = performance.now(); })
        .then(() => new Promise((r) => requestAnimationFrame(() => r()))).then(() => {
        const t0 = explore.changedAt[seq];
        const now = performance.now();
        const inServer = (server.wait || 0) + (server.compute || 0);
        explore.drawn[view] = {seq, ms: t0 === undefined ? null : now - t0,
                               stages: {wait: t.sent - t0, server_wait: server.wait, compute: server.compute,
                                        cpu: server.cpu, network: t.received - t.sent - inServer,
                                        parse: t.parsed - t.received, draw: t.drawn - t.parsed,
                                        frame: now - t.drawn}};
        afterResponse(body, seq, view);
        if (explore.watch) explore.watch();  // brdfkit bench explore and the tests: a view was drawn
      });
    })
    .catch((err) => showError("no answer from the brdfkit explore server (" + err + "); is it still running?"))
    .finally(() => {
      explore.inflight[view] = false;
      if (explore.pending[view]) request(view);
    });
}

// The server's Server-Timing header ("wait;dur=1.2, compute;dur=8.0, cpu;dur=7.9") as {wait: 1.2, ...}, ms.
function serverTiming(header) {
  const out = {};
  for (const part of (header || "").split(",")) {
    const m = /^\s*(\w+);dur=([0-9.]+)\s*$/.exec(part);
    if (m) out[m[1]] = Number(m[2]);
  }
  return out;
}

// What every answer carries besides its view: the legend, the exports and the URL, set by the last
// answer of the latest change.  The URL follows URL_DELAY_MS after the last answer of the last change
// (a drag updates it when it stops; a new change cancels the wait): one history.replaceState costs
// Chromium ~10–25 ms of CPU, which a change's views would otherwise wait for on a busy machine.
const URL_DELAY_MS = 250;

function afterResponse(body, seq, view) {
  explore.legend = body.legend;
  paintModelColours(body.legend.colours);
  const busy = explore.schema.views.some((v) => v !== view && (explore.inflight[v] || explore.pending[v]));
  if (seq !== explore.seq || busy) return;
  setText("plot-command", body.plot_command);
  setText("materials", body.materials);
  setText("shared", body.legend.shared ? "Shared by the models: " + body.legend.shared : "");
  adoptConsumed(body);
  explore.urlQuery = body.query;
  followUrl();
}

// The URL, URL_DELAY_MS from now: the last good state's (a change refused leaves it at the one before).
function followUrl() {
  clearTimeout(explore.urlTimer);
  explore.urlTimer = explore.urlQuery === null ? null : setTimeout(() => {
    explore.urlTimer = null;
    const q = "?" + explore.urlQuery;
    if (location.search !== q) history.replaceState(null, "", q);
  }, URL_DELAY_MS);
}

// A value typed in a form the model turns into another parameter (roughness: the model sets alpha =
// roughness², its own rule) comes back from the server as that parameter; the controls then show what
// the model holds, so the next move of the alpha slider does not send both.
function adoptConsumed(body) {
  let any = false;
  explore.models.forEach((m, i) => {
    const held = body.models[i];
    if (!held || held.name !== m.name) return;
    const consumed = (explore.schema.models[m.name] || []).some((c) => c.kind === "text" &&
      (m.values[c.name] ?? "").trim() !== "" && held.values[c.name] === "");
    if (consumed) { m.values = {...held.values}; any = true; }
  });
  if (any) renderModels();
}

function setText(id, text) {
  const e = $(id);
  if (e.textContent !== text) e.textContent = text;
}

// An array the server sent as bytes (brdfkit/explore/views.py, _array): float64 (f64), float32 (f32)
// or uint8 (u8); a typed array, or rows of one for a 2-D array.
const ARRAY_TYPES = {f64: Float64Array, f32: Float32Array, u8: Uint8Array};

function arr(o) {
  const key = Object.keys(ARRAY_TYPES).find((k) => k in o);
  const bin = atob(o[key]);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  const flat = new ARRAY_TYPES[key](bytes.buffer);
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

// A canvas view's legend: each model's whole label in its colour, wrapped after ", " or " (" to fit
// the width (a label names every parameter that differs: cut, it could hide the one that matters).
function legendLines(ctx, labels, width) {
  return labels.map((label) => {
    const lines = [];
    let line = "";
    for (const piece of label.split(/(?<=, )|(?<= \()/)) {
      if (line && ctx.measureText(line + piece).width > width) { lines.push(line.trimEnd()); line = "   " + piece; }
      else line += piece;
    }
    return lines.concat(line ? [line.trimEnd()] : []);
  });
}

function legendHeight(lines) {
  return 8 + 16 * lines.reduce((n, l) => n + l.length, 0);
}

// Draws the legend from the top left; returns the y below it.
function drawLegend(ctx, lines, colours) {
  let y = 8;
  ctx.textAlign = "left";
  lines.forEach((ls, m) => {
    ctx.fillStyle = colours[m];
    ctx.fillRect(8, y, 12, 10);
    ctx.fillStyle = "#333";
    for (const l of ls) { ctx.fillText(l, 26, y + 9); y += 16; }
  });
  return y;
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
  const legend = legendLines(ctx, P.labels, w - 34);
  P.legend = legend;
  const legendH = legendHeight(legend);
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
  drawLegend(ctx, legend, P.colours);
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
  ctx.setLineDash([]);
  L.surfaces.forEach((s, m) => {  // one path a model: its rings of constant θ and every other meridian
    const rows = s.x.length, cols = s.x[0].length;
    const to = (i, j, first) => {
      const [u, v] = P(s.x[i][j], s.y[i][j], s.z[i][j]);
      if (first) ctx.moveTo(u, v); else ctx.lineTo(u, v);
    };
    ctx.beginPath();
    for (let i = 0; i < rows; i++) for (let j = 0; j < cols; j++) to(i, j, j === 0);
    for (let j = 0; j < cols; j += 2) for (let i = 0; i < rows; i++) to(i, j, i === 0);
    ctx.strokeStyle = L.colours[m];
    ctx.lineWidth = 0.7;
    ctx.stroke();
  });
  ctx.globalAlpha = 1;
  line([[0, 0, 0], [L.v[0] * e, L.v[1] * e, L.v[2] * e]], "#333", 1.5, [5, 4]);
  const [vu, vv] = P(L.v[0] * e, L.v[1] * e, L.v[2] * e);
  ctx.fillStyle = "#333";
  ctx.fillText("v", vu - 12, vv);
  drawLegend(ctx, legendLines(ctx, L.labels, w - 34), L.colours);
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

// The colour scale sampled at 256 steps (the slice's pixels and its colour bar), kept while the
// server sends the same scale.
function scaleLut(scale) {
  const key = JSON.stringify(scale);
  if (explore.lutKey !== key) {
    explore.lut = Array.from({length: 256}, (_, i) => scaleColour(scale, i / 255));
    explore.lutKey = key;
  }
  return explore.lut;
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
  const barW = 70, gap = 46, left = 50, bottom = 42;
  const width = Math.max(60, (w - left - barW - gap * (n - 1)) / n);
  // each image's label, wrapped to the image's width (the last one's: the colour bar is beside it)
  const wrap = (room) => leg.labels.map((lab, m) => legendLines(ctx, [lab], m < n - 1 ? room + gap - 8 : room)[0]);
  const topOf = (labels) => 12 + 14 * Math.max(...labels.map((l) => l.length));
  let labels = wrap(width), top = topOf(labels), side = Math.max(60, Math.min(h - top - bottom, width));
  if (side < width) {  // the height limits the images: wrap to their side
    labels = wrap(side);
    top = topOf(labels);
    side = Math.max(60, Math.min(h - top - bottom, width));
  }
  const floorRgb = hexRgb(d.below_floor_colour), horizonRgb = hexRgb(d.below_horizon_colour);
  const ticks = [0, 20, 40, 60, 80];
  const lut = scaleLut(d.colourscale);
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
    ctx.fillStyle = leg.colours[m];
    ctx.textAlign = "left";
    labels[m].forEach((l, k) => ctx.fillText(l, x0, top - 6 - 14 * (labels[m].length - 1 - k)));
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
    const c = lut[Math.round(255 * (1 - y / side))];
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
    cap.textContent = leg.labels[i];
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
  const legend = legendLines(ctx, leg.labels, w - 34);
  const legendH = legendHeight(legend) + 16;  // and the line that says which curve is which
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
  const below = drawLegend(ctx, legend, leg.colours);
  ctx.fillStyle = "#333";
  ctx.fillText("solid: albedo · dotted: energy lost, 1 − albedo · dashed: 1 (energy conservation)", 8, below + 9);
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
    const colour = colours[i] || "#888";
    if (card.dataset.colour !== colour) { card.dataset.colour = colour; card.style.borderLeftColor = colour; }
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
