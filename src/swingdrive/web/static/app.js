// swingdrive web page: collects the form, calls the JSON API, draws what comes back in SVG.
// No model code here: every number comes from the server (the library); this file only draws.
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"];
const DEBOUNCE_MS = 350;   // wait after the last keystroke before recomputing
const POLL_MS = 200;       // study progress polling
const FPS = 30;            // animation frames per second

const state = { drawing: null, frame: 0, playing: null, te: null, job: null, rigId: null, seq: 0, timer: null };

const $ = (sel) => document.querySelector(sel);
const byName = (name) => document.querySelector(`[name="${name}"]`);

function el(tag, attrs = {}, parent = null) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// ---------------------------------------------------------------- form <-> request body
function val(name) { const e = byName(name); return e ? e.value.trim() : ""; }

function errorsTable() {
  const t = {};
  for (const g of ["wg_eccentricity", "rod_eccentricity", "ring_eccentricity"]) {
    const m = val(`errors.${g}.magnitude`), p = val(`errors.${g}.phase_deg`);
    if (m !== "" || p !== "") { t[g] = {}; if (m !== "") t[g].magnitude = m; if (p !== "") t[g].phase_deg = p; }
  }
  for (const g of ["wg_profile", "rod_length"]) if (val(`errors.${g}`) !== "") t[g] = val(`errors.${g}`);
  const rp = {};
  for (const k of ["form", "radial", "pitch"]) if (val(`errors.ring_profile.${k}`) !== "") rp[k] = val(`errors.ring_profile.${k}`);
  if (Object.keys(rp).length) t.ring_profile = rp;
  return t;
}

function tolerancesTable() {
  const t = {}, dist = val("tolerances.distribution");
  for (const g of ["wg_eccentricity", "wg_profile", "rod_eccentricity", "rod_length", "ring_eccentricity", "ring_profile"]) {
    const v = val(`tolerances.${g}.tolerance`);
    if (v === "") continue;
    t[g] = { tolerance: v };
    if (!g.endsWith("eccentricity")) t[g].distribution = dist;
  }
  return t;
}

function body(extra = {}) {
  const design = {};
  for (const e of document.querySelectorAll('[name^="design."]')) design[e.name.slice(7)] = e.value.trim();
  return {
    design, errors: errorsTable(), tolerances: tolerancesTable(),
    options: { model: val("options.model"), combine: val("options.combine"), tooth: val("options.tooth"), ...extra },
  };
}

function fill(prefix, obj) {
  for (const [k, v] of Object.entries(obj)) {
    const name = `${prefix}.${k}`;
    if (v !== null && typeof v === "object") fill(name, v);
    else { const e = byName(name); if (e) e.value = String(v); }
  }
}

// ---------------------------------------------------------------- errors next to fields
function clearErrors(scope) {
  for (const d of document.querySelectorAll(".field-error")) {
    const f = d.dataset.errorFor;
    if (!scope || scope(f)) d.textContent = "";
  }
  for (const e of document.querySelectorAll(".invalid")) if (!scope || scope(e.name)) e.classList.remove("invalid");
  if (!scope) hideGlobal();
}
function hideGlobal() { const g = $("#global-error"); g.hidden = true; g.textContent = ""; }
function showGlobal(msg) { const g = $("#global-error"); g.textContent = msg; g.hidden = false; }

function showError(field, message, fallback) {
  // The most specific error slot the field path reaches: errors.wg_eccentricity.magnitude -> errors.wg_eccentricity
  let f = field || fallback || "";
  const input = field ? byName(field) : null;
  if (input) input.classList.add("invalid");
  while (f) {
    const slot = document.querySelector(`[data-error-for="${f}"]`);
    if (slot) { slot.textContent = message; return; }
    f = f.includes(".") ? f.slice(0, f.lastIndexOf(".")) : "";
  }
  if (fallback) { const slot = document.querySelector(`[data-error-for="${fallback}"]`); if (slot) { slot.textContent = message; return; } }
  showGlobal(message);
}

class ApiError extends Error { constructor(status, data) { super(data.message || `HTTP ${status}`); this.status = status; this.data = data; } }

async function api(path, payload, { method = "POST", raw = false } = {}) {
  const init = { method, headers: {} };
  if (payload instanceof FormData) init.body = payload;
  else if (payload !== undefined) { init.body = JSON.stringify(payload); init.headers["Content-Type"] = "application/json"; }
  const r = await fetch(path, init);
  if (!r.ok) {
    let data;
    try { data = await r.json(); } catch { data = { message: `HTTP ${r.status}` }; }
    throw new ApiError(r.status, data);
  }
  return raw ? r : r.json();
}

function setStatus(text) { $("#status").textContent = text; }

// ---------------------------------------------------------------- update cycle
function scheduleUpdate() { clearTimeout(state.timer); state.timer = setTimeout(update, DEBOUNCE_MS); }

async function update() {
  const seq = ++state.seq;
  const b = body();
  setStatus("computing...");
  clearErrors((f) => f && !f.startsWith("options.samples") && !f.startsWith("options.seed") && !f.startsWith("rig") && !f.startsWith("download") && !f.startsWith("tolerances"));
  hideGlobal();
  try {
    const [design, te, drawing] = await Promise.all([
      api("/api/design", b), api("/api/te", b), api("/api/drawing", b),
    ]);
    if (seq !== state.seq) return;  // a newer edit is on its way
    showSummary(design.summary);
    state.te = te; drawTE();
    state.drawing = drawing; state.frame = Math.min(state.frame, drawing.frames.wg_angle_deg.length - 1);
    $("#wg-angle").max = drawing.frames.wg_angle_deg.length - 1;
    drawDrive();
    for (const id of ["#drive", "#te-chart"]) $(id).classList.remove("stale");
    setStatus("up to date");
  } catch (e) {
    if (seq !== state.seq) return;
    for (const id of ["#drive", "#te-chart"]) $(id).classList.add("stale");
    if (e instanceof ApiError) { showError(e.data.field, e.data.message); setStatus("input needs attention"); }
    else { showGlobal(`cannot reach the server: ${e.message}`); setStatus("offline"); }
  }
}

// ---------------------------------------------------------------- design summary
function showSummary(s) {
  const w = $("#warnings");
  w.innerHTML = "";
  const msgs = s.warnings || [];
  const p = document.createElement("p");
  p.className = msgs.length ? "warning" : "ok";
  p.textContent = msgs.length ? msgs.join("; ") : `No undercut: ring margin ${fmt(s.ring_undercut_margin_mm)} mm, swing coefficient ${fmt(s.swing_coefficient_margin_rad)} rad below its undercut limit.`;
  w.appendChild(p);
  const rows = [
    ["movable teeth Zb", s.movable_teeth], ["ratio i", s.signed_ratio], ["base swing angle beta0 [deg]", s.beta0_deg],
    ["full swing 2A [deg]", s.swing_deg], ["ring min curvature radius [mm]", s.ring_min_curvature_radius_mm],
    ["ring undercut margin [mm]", s.ring_undercut_margin_mm], ["WG undercut margin [mm]", s.wg_undercut_margin_mm],
    ["undercut limit of A [rad]", s.undercut_limit_swing_coefficient_rad],
    ["WG pressure angle (lift) [deg]", s.wg_pressure_angle_deg], ["ring pressure angle (lift) [deg]", s.ring_pressure_angle_deg],
    ["best ring transmission angle [deg]", s.ring_max_transmission_angle_deg],
    ["WG profile radius [mm]", [s.wg_profile_radius_min_mm, s.wg_profile_radius_max_mm]],
    ["ring profile radius [mm]", [s.ring_profile_radius_min_mm, s.ring_profile_radius_max_mm]],
  ];
  table($("#summary"), ["quantity", "value"], rows);
}

function fmt(v) {
  if (v === null || v === undefined) return "-";
  if (Array.isArray(v)) return v.map(fmt).join(" ... ");
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : (Math.abs(v) >= 1e4 || Math.abs(v) < 1e-3 && v !== 0 ? v.toExponential(3) : v.toPrecision(4));
  return String(v);
}

// TE below a micro-arcsecond is round-off of a cancellation (e.g. the eccentricities in the loaded
// drive), not a result: show it as 0 rather than as 1.6e-13
const ARCSEC_FLOOR = 1e-6;
function arcsec(v) {
  return typeof v === "number" && Math.abs(v) < ARCSEC_FLOOR ? 0 : v;
}

function table(t, headers, rows) {
  t.innerHTML = "";
  const h = t.createTHead().insertRow();
  for (const x of headers) { const th = document.createElement("th"); th.textContent = x; h.appendChild(th); }
  const tb = t.createTBody();
  for (const r of rows) { const tr = tb.insertRow(); for (const c of r) tr.insertCell().textContent = fmt(c); }
}

// ---------------------------------------------------------------- the drive
function polyPoints(pts) { return pts.map((p) => `${p[0]},${p[1]}`).join(" "); }

function drawDrive() {
  const d = state.drawing, svg = $("#drive");
  if (!d) return;
  svg.innerHTML = "";
  const f = d.frames, k = state.frame;
  let R = 0;
  for (const p of d.ring_profile) R = Math.max(R, Math.hypot(p[0], p[1]));
  const L = R * 1.12;
  svg.setAttribute("viewBox", `${-L} ${-L} ${2 * L} ${2 * L}`);
  const root = el("g", { transform: "scale(1,-1)" }, svg);   // model frame: y up, angles counter-clockwise
  const sw = L / 300;
  // ring (turned by the ring angle), with a body marker on its x axis
  const ring = el("g", { transform: `rotate(${f.ring_angle_deg[k]})`, id: "ring" }, root);
  el("circle", { r: R * 1.08, fill: "#f7dcdc", stroke: "none" }, ring);
  el("polygon", { points: polyPoints(d.ring_profile), fill: "#fcfcfd", stroke: "#d62728", "stroke-width": 2 * sw }, ring);
  el("line", { x1: R * 1.0, y1: 0, x2: R * 1.08, y2: 0, stroke: "#d62728", "stroke-width": 5 * sw }, ring);
  // distribution circle
  el("circle", { r: d.distribution_radius, fill: "none", stroke: "#999", "stroke-dasharray": `${4 * sw} ${4 * sw}`, "stroke-width": sw }, root);
  // wave generator (turned by the WG angle), with a body marker
  const wg = el("g", { transform: `rotate(${f.wg_angle_deg[k]})`, id: "wg" }, root);
  el("polygon", { points: polyPoints(d.wg_profile), fill: "#d5e5f3", stroke: "#1f77b4", "stroke-width": 2 * sw }, wg);
  el("line", { x1: 0, y1: 0, x2: d.distribution_radius * 0.5, y2: 0, stroke: "#1f77b4", "stroke-width": 3 * sw }, wg);
  // rods, rollers, contact points
  const r = d.roller_radius;
  for (let j = 0; j < d.movable_teeth; j++) {
    const o1 = f.O1[k][j], o2 = f.O2[k][j], lift = f.lift[k][j];
    el("line", { x1: o2[0], y1: o2[1], x2: o1[0], y2: o1[1], stroke: "#555", "stroke-width": 4 * sw, "stroke-linecap": "round" }, root);
    el("circle", { cx: o1[0], cy: o1[1], r, fill: lift ? "#ff7f0e" : "#2ca02c", "fill-opacity": 0.55, stroke: "#222", "stroke-width": sw, class: "roller" }, root);
    el("circle", { cx: o2[0], cy: o2[1], r: 3 * sw * 1.5, fill: "#111" }, root);
    el("circle", { cx: f.M[k][j][0], cy: f.M[k][j][1], r: 2.5 * sw, fill: "#1f77b4" }, root);
    el("circle", { cx: f.N[k][j][0], cy: f.N[k][j][1], r: 2.5 * sw, fill: "#d62728" }, root);
  }
  el("path", { d: `M ${-4 * sw * 3} 0 H ${4 * sw * 3} M 0 ${-4 * sw * 3} V ${4 * sw * 3}`, stroke: "#000", "stroke-width": sw }, root);
  $("#angle-label").textContent = `WG ${f.wg_angle_deg[k].toFixed(0)} deg, ring ${f.ring_angle_deg[k].toFixed(2)} deg`;
  $("#wg-angle").value = k;
  drawTE();  // moves the marker
}

function togglePlay() {
  const b = $("#play");
  if (state.playing) { clearInterval(state.playing); state.playing = null; b.innerHTML = "&#9654; play"; return; }
  b.innerHTML = "&#10074;&#10074; pause";
  state.playing = setInterval(() => {
    if (!state.drawing) return;
    state.frame = (state.frame + 1) % state.drawing.frames.wg_angle_deg.length;
    drawDrive();
  }, 1000 / FPS);
}

// ---------------------------------------------------------------- charts
function niceTicks(lo, hi, n = 6) {
  if (!(hi > lo)) { hi = lo + 1; lo = lo - 1; }
  const raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 2.5, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const ticks = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) ticks.push(Math.abs(t) < step * 1e-9 ? 0 : t);
  return ticks;
}

function lineChart(svg, series, opts) {
  svg.innerHTML = "";
  const W = 720, H = +svg.getAttribute("viewBox").split(" ")[3], m = { l: 62, r: 12, t: 12, b: 40 };
  let xlo = Infinity, xhi = -Infinity, ylo = Infinity, yhi = -Infinity;
  for (const s of series) {
    for (let i = 0; i < s.x.length; i++) {
      const y = s.y[i];
      xlo = Math.min(xlo, s.x[i]); xhi = Math.max(xhi, s.x[i]);
      if (y !== null && Number.isFinite(y)) { ylo = Math.min(ylo, y); yhi = Math.max(yhi, y); }
    }
  }
  if (!Number.isFinite(xlo)) { xlo = 0; xhi = 1; }
  if (!Number.isFinite(ylo)) { ylo = -1; yhi = 1; }
  const pad = (yhi - ylo) * 0.06 || 1; ylo -= pad; yhi += pad;
  const sx = (x) => m.l + (x - xlo) / (xhi - xlo || 1) * (W - m.l - m.r);
  const sy = (y) => H - m.b - (y - ylo) / (yhi - ylo) * (H - m.t - m.b);
  for (const t of niceTicks(ylo, yhi)) {
    el("line", { x1: m.l, x2: W - m.r, y1: sy(t), y2: sy(t), class: "grid" }, svg);
    el("text", { x: m.l - 6, y: sy(t) + 4, "text-anchor": "end" }, svg).textContent = fmt(t);
  }
  for (const t of niceTicks(xlo, xhi, 8)) {
    el("line", { x1: sx(t), x2: sx(t), y1: m.t, y2: H - m.b, class: "grid" }, svg);
    el("text", { x: sx(t), y: H - m.b + 15, "text-anchor": "middle" }, svg).textContent = fmt(t);
  }
  el("rect", { x: m.l, y: m.t, width: W - m.l - m.r, height: H - m.t - m.b, fill: "none", class: "axis" }, svg);
  if (ylo < 0 && yhi > 0) el("line", { x1: m.l, x2: W - m.r, y1: sy(0), y2: sy(0), stroke: "#999" }, svg);
  el("text", { x: (m.l + W - m.r) / 2, y: H - 6, "text-anchor": "middle" }, svg).textContent = opts.xlabel;
  el("text", { x: 14, y: (m.t + H - m.b) / 2, "text-anchor": "middle", transform: `rotate(-90 14 ${(m.t + H - m.b) / 2})` }, svg).textContent = opts.ylabel;
  series.forEach((s, k) => {
    let d = "", pen = false;
    for (let i = 0; i < s.x.length; i++) {
      const y = s.y[i];
      if (y === null || !Number.isFinite(y)) { pen = false; continue; }   // masked point: a gap, never a number
      d += `${pen ? "L" : "M"}${sx(s.x[i]).toFixed(1)},${sy(y).toFixed(1)}`;
      pen = true;
    }
    const colour = s.colour || COLOURS[k % COLOURS.length];
    el("path", { d, fill: "none", stroke: colour, "stroke-width": s.width || 1.2, "data-name": s.name, class: "curve" }, svg);
  });
  if (opts.legend) {  // HTML legend under the chart: wraps, never overlaps the curves
    opts.legend.innerHTML = "";
    series.forEach((s, k) => {
      const item = document.createElement("span");
      item.className = "item";
      const sw = document.createElement("span");
      sw.className = "sw";
      sw.style.background = s.colour || COLOURS[k % COLOURS.length];
      item.append(sw, document.createTextNode(s.label));
      opts.legend.appendChild(item);
    });
  }
  if (opts.marker !== undefined && opts.marker >= xlo && opts.marker <= xhi)
    el("line", { x1: sx(opts.marker), x2: sx(opts.marker), y1: m.t, y2: H - m.b, stroke: "#000", "stroke-dasharray": "3 3", id: "marker" }, svg);
  return { sx, sy };
}

function drawTE() {
  const te = state.te, svg = $("#te-chart");
  if (!te) return;
  $("#te-message").textContent = te.message || "";
  const series = te.curves.map((c, k) => ({
    ...c, colour: c.name === "combined" ? "#000" : COLOURS[k % COLOURS.length], width: c.name === "combined" ? 1.8 : 1.0,
  }));
  const marker = state.drawing ? state.drawing.frames.ring_angle_deg[state.frame] : undefined;
  lineChart(svg, series, { xlabel: "ring angle [deg]", ylabel: "TE [arcsec]", marker, legend: $("#te-legend") });
  table($("#te-table"), ["error", "max |TE| [arcsec]", "peak-to-peak [arcsec]"],
    te.table.map((r) => [r.name, arcsec(r.max_abs_arcsec), arcsec(r.peak_to_peak_arcsec)]));
}

function histogram(svg, counts, edges, marks) {
  svg.innerHTML = "";
  const W = 720, H = +svg.getAttribute("viewBox").split(" ")[3], m = { l: 62, r: 12, t: 12, b: 40 };
  const lo = edges[0], hi = edges[edges.length - 1], top = Math.max(...counts, 1);
  const sx = (x) => m.l + (x - lo) / (hi - lo || 1) * (W - m.l - m.r);
  const sy = (y) => H - m.b - y / top * (H - m.t - m.b);
  for (const t of niceTicks(0, top, 4)) {
    el("line", { x1: m.l, x2: W - m.r, y1: sy(t), y2: sy(t), class: "grid" }, svg);
    el("text", { x: m.l - 6, y: sy(t) + 4, "text-anchor": "end" }, svg).textContent = fmt(t);
  }
  for (const t of niceTicks(lo, hi, 8)) el("text", { x: sx(t), y: H - m.b + 15, "text-anchor": "middle" }, svg).textContent = fmt(t);
  counts.forEach((c, i) => el("rect", { x: sx(edges[i]), y: sy(c), width: Math.max(0.5, sx(edges[i + 1]) - sx(edges[i]) - 1), height: sy(0) - sy(c), fill: "#4c72b0", class: "bar" }, svg));
  el("rect", { x: m.l, y: m.t, width: W - m.l - m.r, height: H - m.t - m.b, fill: "none", class: "axis" }, svg);
  let k = 1;
  for (const [label, x] of Object.entries(marks)) {
    el("line", { x1: sx(x), x2: sx(x), y1: m.t, y2: H - m.b, stroke: COLOURS[k], "stroke-width": 1.5 }, svg);
    el("text", { x: sx(x) + 4, y: m.t + 14 * k, fill: COLOURS[k] }, svg).textContent = `${label} ${fmt(x)}"`;
    k++;
  }
  el("text", { x: (m.l + W - m.r) / 2, y: H - 6, "text-anchor": "middle" }, svg).textContent = "peak-to-peak TE [arcsec]";
  el("text", { x: 14, y: (m.t + H - m.b) / 2, "text-anchor": "middle", transform: `rotate(-90 14 ${(m.t + H - m.b) / 2})` }, svg).textContent = "assemblies";
}

// ---------------------------------------------------------------- the study
async function runStudy() {
  clearErrors((f) => f && (f.startsWith("tolerances") || f.startsWith("options.samples") || f.startsWith("options.seed")));
  const b = body({ samples: val("options.samples"), seed: val("options.seed") });
  b.options.combine = b.options.combine === "single" ? "loaded" : b.options.combine;
  try {
    const job = await api("/api/study", b);
    state.job = job.id;
    $("#study-run").disabled = true; $("#study-cancel").disabled = false;
    pollStudy();
  } catch (e) {
    if (e instanceof ApiError) showError(e.data.field, e.data.message, "tolerances"); else showGlobal(e.message);
  }
}

async function pollStudy() {
  if (!state.job) return;
  let s;
  try { s = await api(`/api/study/${state.job}`, undefined, { method: "GET" }); }
  catch (e) { showError(null, e.message, "tolerances"); endStudy(); return; }
  $("#study-progress").value = s.progress;
  $("#study-status").textContent = `${s.state}: ${s.done} / ${s.total} assemblies${s.message ? " - " + s.message : ""}`;
  if (s.state === "running") { setTimeout(pollStudy, POLL_MS); return; }
  if (s.state === "done") showStudy(s.result);
  if (s.state === "error") showError(null, s.message, "tolerances");
  endStudy();
}

function endStudy() { state.job = null; $("#study-run").disabled = false; $("#study-cancel").disabled = true; }

async function cancelStudy() {
  if (!state.job) return;
  const id = state.job;
  try { await api(`/api/study/${id}/cancel`, {}); } catch (e) { showGlobal(e.message); }
}

function showStudy(r) {
  histogram($("#study-chart"), r.histogram.counts, r.histogram.edges, { p95: r.p95_arcsec, p99: r.p99_arcsec });
  table($("#study-table"), ["metric [arcsec]", "mean", "std", "p50", "p95", "p99"],
    r.table.map((x) => [x.metric, x.mean, x.std, x.p50, x.p95, x.p99]));
  const cap = document.createElement("caption");
  cap.textContent = `${r.samples} assemblies, seed ${r.seed}, ${r.model}, ${r.combine}` + (r.jam_fraction ? `, ${(100 * r.jam_fraction).toFixed(2)} % jam` : "");
  $("#study-table").prepend(cap);
}

// ---------------------------------------------------------------- rig
async function uploadRig() {
  clearErrors((f) => f && f.startsWith("rig"));
  const file = $("#rig-file").files[0];
  if (!file) { showError("rig.file", "choose a recording file (.csv, .csv.gz or .parquet) first"); return; }
  const fd = new FormData();
  fd.append("file", file);
  fd.append("config", JSON.stringify(body()));
  setStatus("analysing the recording...");
  try {
    const r = await api("/api/rig", fd);
    state.rigId = r.id;
    lineChart($("#rig-chart"), r.curves.map((c, k) => ({ ...c, colour: k ? "#d62728" : "#000" })), { xlabel: "ring angle [deg]", ylabel: "TE [arcsec]", legend: $("#rig-legend") });
    const s = r.summary;
    table($("#rig-table"), ["quantity", "value"], [
      ["file", s.source], ["samples", s.samples], ["duration [s]", s.duration_s], ["input speed [r/min]", s.input_speed_rpm],
      ["measured ratio", s.measured_ratio], ["revolutions averaged", s.revolutions],
      ["TE peak-to-peak [arcsec]", s.te_peak_to_peak_arcsec], ["TE rms [arcsec]", s.te_rms_arcsec],
      ...(r.comparison ? [["max |measured - model| [arcsec]", r.comparison.max_diff_arcsec],
        ["rms difference [arcsec]", r.comparison.rms_diff_arcsec], ["correlation", r.comparison.correlation],
        ["model shift [deg]", r.comparison.shift_deg]] : []),
      ...((s.data && s.data.repairs) || []).map((x) => ["data repair", x]),
    ]);
    $("#rig-hint").textContent = r.message || "";
    setStatus("up to date");
  } catch (e) {
    if (e instanceof ApiError) showError(e.data.field || "rig.file", e.data.message, "rig.file"); else showGlobal(e.message);
    setStatus("recording rejected");
  }
}

// ---------------------------------------------------------------- downloads
async function download(path, filename, extra = {}) {
  clearErrors((f) => f && f.startsWith("download"));
  const b = { ...body(), ...extra };
  try {
    const r = await api(path, b, { raw: true });
    const blob = await r.blob();
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
  } catch (e) {
    if (e instanceof ApiError) showError(e.data.field, e.data.message, "download"); else showGlobal(e.message);
  }
}

// ---------------------------------------------------------------- start
async function init() {
  let d;
  try { d = await api("/api/defaults", undefined, { method: "GET" }); }
  catch (e) { showGlobal(`cannot load defaults: ${e.message}`); return; }
  for (const [name, choices] of Object.entries(d.choices)) {
    const s = byName(`design.${name}`);
    for (const c of choices) { const o = document.createElement("option"); o.textContent = c; s.appendChild(o); }
  }
  fill("design", d.design);
  fill("errors", d.errors);
  state.paperErrors = d.errors;
  for (const [g, t] of Object.entries(d.tolerances || {})) { const e = byName(`tolerances.${g}.tolerance`); if (e) e.value = t.tolerance; }
  if (!d.features.study) { $("#study-run").disabled = true; $("#study-status").textContent = "tolerance analysis not installed"; }
  if (!d.features.rig) { $("#rig-upload").disabled = true; }
  for (const e of document.querySelectorAll('[name^="design."], [name^="errors."], [name^="options."]')) {
    if (e.name === "options.samples" || e.name === "options.seed") continue;
    e.addEventListener("input", scheduleUpdate);
    e.addEventListener("change", scheduleUpdate);
  }
  $("#errors-paper").addEventListener("click", () => { fill("errors", state.paperErrors); update(); });
  $("#errors-zero").addEventListener("click", () => { for (const e of document.querySelectorAll('[name^="errors."]')) e.value = ""; update(); });
  $("#play").addEventListener("click", togglePlay);
  $("#wg-angle").addEventListener("input", (ev) => { state.frame = +ev.target.value; drawDrive(); });
  $("#study-run").addEventListener("click", runStudy);
  $("#study-cancel").addEventListener("click", cancelStudy);
  $("#rig-upload").addEventListener("click", uploadRig);
  $("#download-dxf").addEventListener("click", () => download("/api/profile.dxf", "swingdrive_profiles.dxf"));
  $("#download-csv").addEventListener("click", () => download("/api/profile.csv", "swingdrive_profiles.csv"));
  $("#download-report").addEventListener("click", () => download("/api/report", "swingdrive_report.html", state.rigId ? { rig_id: state.rigId } : {}));
  await update();
}

init();
