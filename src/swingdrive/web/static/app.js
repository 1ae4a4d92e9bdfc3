// swingdrive web page: collects the form, calls the JSON API, shows what comes back.
// No model code here: every number comes from the server (the library). The drive is drawn in
// SVG; the charts are Plotly.js (served by the app from the installed plotly wheel, no network).
"use strict";

const SVGNS = "http://www.w3.org/2000/svg";
const COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22"];
const DEBOUNCE_MS = 80;    // wait after the last keystroke before recomputing (typing a number: ~100 ms between keys)
const POLL_MS = 150;       // study progress polling
const FPS = 30;            // animation frames per second
const ANIM_STEPS = 180;    // positions of the animation across the range shown
const PLOT_CONFIG = { displaylogo: false, responsive: true, modeBarButtonsToRemove: ["select2d", "lasso2d"] };
const FONT = { family: "system-ui, sans-serif", size: 13 };

const state = {
  drawing: null, pos: 0, playing: null, te: null, job: null, shownStudy: null, rigId: null, seq: 0, timer: null,
  range: "ring", locked: {}, keys: {}, design: null, alloc: null, paperErrors: null, lastTiming: null,
};

const $ = (sel) => document.querySelector(sel);
const byName = (name) => document.querySelector(`[name="${name}"]`);

function el(tag, attrs = {}, parent = null) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// ---------------------------------------------------------------- form <-> config tables
function val(name) { const e = byName(name); return e ? e.value.trim() : ""; }

// "a, b, c" -> ["a", "b", "c"] (a per-rod / per-space list); one value stays a value
function listOrValue(text) {
  if (!text.includes(",")) return text;
  return text.split(",").map((x) => x.trim()).filter((x) => x !== "");
}

// "2: 0.002 @ 30; 4: 0.001" -> [{order, amplitude, phase_deg}]
function parseHarmonics(text) {
  const out = [];
  for (const part of text.split(";").map((x) => x.trim()).filter(Boolean)) {
    const m = part.match(/^([^:]+):([^@]+)(?:@(.+))?$/);
    if (!m) throw new FieldError("errors.wg_profile.harmonics", `WG profile harmonics: '${part}' is not 'order: amplitude @ phase'`);
    const h = { order: m[1].trim(), amplitude: m[2].trim() };
    if (m[3] !== undefined) h.phase_deg = m[3].trim();
    out.push(h);
  }
  return out;
}
function harmonicsText(list) {
  return (list || []).map((h) => `${h.order}: ${h.amplitude}` + (h.phase_deg !== undefined ? ` @ ${h.phase_deg}` : "")).join("; ");
}

class FieldError extends Error { constructor(field, message) { super(message); this.field = field; } }

function errorsTable() {
  const t = {};
  for (const g of ["wg_eccentricity", "rod_eccentricity", "ring_eccentricity"]) {
    const m = val(`errors.${g}.magnitude`), p = val(`errors.${g}.phase_deg`);
    if (m !== "" || p !== "") { t[g] = {}; if (m !== "") t[g].magnitude = m; if (p !== "") t[g].phase_deg = p; }
  }
  const c = val("errors.wg_profile"), h = val("errors.wg_profile.harmonics");
  if (h !== "") { t.wg_profile = { harmonics: parseHarmonics(h) }; if (c !== "") t.wg_profile.constant = c; }
  else if (c !== "") t.wg_profile = c;
  if (val("errors.rod_length") !== "") t.rod_length = listOrValue(val("errors.rod_length"));
  const rp = {};
  if (val("errors.ring_profile.form") !== "") rp.form = val("errors.ring_profile.form");
  for (const k of ["radial", "pitch"]) if (val(`errors.ring_profile.${k}`) !== "") rp[k] = listOrValue(val(`errors.ring_profile.${k}`));
  if (Object.keys(rp).length) t.ring_profile = rp;
  for (const [path, v] of Object.entries(state.locked)) if (path.startsWith("errors.")) t[path.slice(7)] = v;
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
  for (const [path, v] of Object.entries(state.locked)) if (path.startsWith("tolerances.")) t[path.slice(11)] = v;
  return t;
}
function lockedLoad(t) { for (const [path, v] of Object.entries(state.locked)) if (path.startsWith("load.")) t[path.slice(5)] = v; return t; }

function designTable() {
  const design = {};
  for (const e of document.querySelectorAll('[name^="design."]')) design[e.name.slice(7)] = e.value.trim();
  return design;
}

function studyOptions() {
  return { samples: val("options.samples"), seed: val("options.seed"), study_combine: val("options.study_combine"),
           spec: val("options.spec"), confidence: val("options.confidence"), yield_target: val("options.yield_target") };
}

function loadTable() {
  const t = {};
  for (const e of document.querySelectorAll('[name^="load."]')) if (e.value.trim() !== "") t[e.name.slice(5)] = e.value.trim();
  return lockedLoad(t);
}

function body(extra = {}) {
  return {
    design: designTable(), errors: errorsTable(), tolerances: tolerancesTable(), load: loadTable(),
    options: { model: val("options.model"), combine: val("options.combine"), tooth: val("options.tooth"), ...extra },
  };
}

// what each output depends on: an output computed for another key is stale
function keys() {
  let b;
  try { b = body(studyOptions()); } catch (e) { return { design: "bad", te: "bad", study: "bad" }; }
  const d = JSON.stringify(b.design), o = b.options;
  return {
    design: d,
    te: JSON.stringify([b.design, b.errors, o.model, o.combine, o.tooth]),
    study: JSON.stringify([b.design, b.tolerances, o.model, o.study_combine, o.samples, o.seed, o.spec, o.confidence, o.yield_target]),
    load: JSON.stringify([b.design, b.errors, o.model, b.load]),
    explore: JSON.stringify([b.design, b.tolerances, b.load]),
  };
}

function markStale() {
  const k = keys();
  for (const p of document.querySelectorAll(".out")) {
    const dep = p.dataset.depends, have = p.dataset.key;
    p.classList.toggle("stale", have !== undefined && have !== k[dep]);
  }
}
function stamp(panelId, dep, k = keys()) { const p = $(panelId); p.dataset.key = k[dep]; p.classList.remove("stale"); }

// ---------------------------------------------------------------- filling the form from tables
function setVal(name, v) { const e = byName(name); if (e) e.value = v === undefined || v === null ? "" : String(v); }

function lock(path, value, why) {
  state.locked[path] = value;
  const names = { "errors.rod_eccentricity": ["errors.rod_eccentricity.magnitude", "errors.rod_eccentricity.phase_deg"] };
  for (const n of names[path] || [path, `${path}.tolerance`]) {
    const e = byName(n);
    if (e) { e.value = ""; e.disabled = true; e.placeholder = "from file (kept)"; e.title = why; }
  }
}
function unlockAll() {
  for (const path of Object.keys(state.locked)) {
    for (const e of document.querySelectorAll(`[name^="${path}"]`)) { e.disabled = false; e.placeholder = ""; e.title = ""; }
  }
  state.locked = {};
  showLocked();
}
function showLocked() {
  const n = $("#locked-note"), paths = Object.keys(state.locked);
  n.innerHTML = "";
  if (!paths.length) return;
  n.append(`The form cannot show ${paths.join(", ")} (per-rod lists of tables, measured tables or tolerance details); `
    + "their loaded values are kept and used. ");
  const b = document.createElement("button");
  b.type = "button"; b.id = "unlock"; b.textContent = "drop them (edit in the form)";
  b.addEventListener("click", () => { unlockAll(); scheduleUpdate(); });
  n.appendChild(b);
}

function isScalar(v) { return typeof v === "number" || typeof v === "string"; }
function scalarList(v) { return Array.isArray(v) && v.every(isScalar); }

function fillTables(t) {
  unlockAll();
  if (t.design) for (const [k, v] of Object.entries(t.design)) setVal(`design.${k}`, v);
  const e = t.errors || {};
  for (const n of document.querySelectorAll('[name^="errors."]')) n.value = "";
  for (const g of ["wg_eccentricity", "rod_eccentricity", "ring_eccentricity"]) {
    const v = e[g];
    if (v === undefined) continue;
    if (v && !Array.isArray(v) && typeof v === "object") { setVal(`errors.${g}.magnitude`, v.magnitude ?? ""); setVal(`errors.${g}.phase_deg`, v.phase_deg ?? ""); }
    else lock(`errors.${g}`, v, "a list of one eccentricity per rod");
  }
  if (e.wg_profile !== undefined) {
    const w = e.wg_profile;
    if (isScalar(w)) setVal("errors.wg_profile", w);
    else if (w && typeof w === "object" && !("table" in w)) { setVal("errors.wg_profile", w.constant ?? ""); setVal("errors.wg_profile.harmonics", harmonicsText(w.harmonics)); }
    else lock("errors.wg_profile", w, "a measured profile table");
  }
  if (e.rod_length !== undefined) { if (isScalar(e.rod_length) || scalarList(e.rod_length)) setVal("errors.rod_length", [].concat(e.rod_length).join(", ")); else lock("errors.rod_length", e.rod_length, "not a number or list"); }
  if (e.ring_profile !== undefined) {
    const rp = e.ring_profile;
    const fine = rp && typeof rp === "object" && isScalar(rp.form ?? 0) && ["radial", "pitch"].every((k) => rp[k] === undefined || isScalar(rp[k]) || scalarList(rp[k]));
    if (fine) { setVal("errors.ring_profile.form", rp.form ?? ""); for (const k of ["radial", "pitch"]) if (rp[k] !== undefined) setVal(`errors.ring_profile.${k}`, [].concat(rp[k]).join(", ")); }
    else lock("errors.ring_profile", rp, "not numbers or per-space lists");
  }
  if (t.tolerances) {
    for (const n of document.querySelectorAll('[name^="tolerances."][name$=".tolerance"]')) n.value = "";
    for (const [g, v] of Object.entries(t.tolerances)) {
      const simple = v && typeof v === "object" && isScalar(v.tolerance) && Object.keys(v).every((k) => ["tolerance", "distribution"].includes(k));
      if (simple) { setVal(`tolerances.${g}.tolerance`, v.tolerance); if (v.distribution) setVal("tolerances.distribution", v.distribution); }
      else lock(`tolerances.${g}`, v, "tolerance entries with lists, harmonics or cost factors");
    }
  }
  if (t.options) for (const [k, v] of Object.entries(t.options)) if (byName(`options.${k}`)) setVal(`options.${k}`, v);
  if (t.load) {
    for (const n of document.querySelectorAll('[name^="load."]')) n.value = "";
    for (const [k, v] of Object.entries(t.load)) { if (byName(`load.${k}`) && isScalar(v)) setVal(`load.${k}`, v); else lock(`load.${k}`, v, "per-part material tables"); }
  }
  showLocked();
}

// the form in the page address (#...): a link reproduces the page
function saveUrl() {
  let b;
  try { b = body(studyOptions()); } catch (e) { return; }
  const s = { design: b.design, errors: b.errors, tolerances: b.tolerances, load: b.load, options: b.options };
  history.replaceState(null, "", "#" + encodeURIComponent(JSON.stringify(s)));
}
function loadUrl() {
  if (location.hash.length < 2) return false;
  try { fillTables(JSON.parse(decodeURIComponent(location.hash.slice(1)))); return true; }
  catch (e) { showGlobal(`the page address holds no readable form state (${e.message}); the defaults are shown`); return false; }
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
function onEdit() { markStale(); scheduleUpdate(); }
function scheduleUpdate() { clearTimeout(state.timer); state.timer = setTimeout(update, DEBOUNCE_MS); }

async function update() {
  const seq = ++state.seq, t0 = performance.now();
  state.editAt = state.editAt || t0;
  let b;
  clearErrors((f) => f && (f.startsWith("design") || f.startsWith("errors") || f.startsWith("options.model") || f.startsWith("options.combine") || f.startsWith("options.tooth")));
  hideGlobal();
  try { b = body(); } catch (e) {
    if (e instanceof FieldError) { showError(e.field, e.message); setStatus("input needs attention"); markStale(); invalidate(); return; }
    throw e;
  }
  setStatus("computing...");
  const k = keys();
  const exact = b.options.model === "exact";
  try {
    const designKey = JSON.stringify(b.design);
    const drawingP = state.drawing && state.drawingKey === designKey ? Promise.resolve(state.drawing) : api("/api/drawing", b);
    const first = api("/api/view", { ...b, options: { ...b.options, groups: exact ? "combined" : "all" } });
    const [view, drawing] = await Promise.all([first, drawingP]);
    if (seq !== state.seq) return;  // a newer edit is on its way
    state.drawing = drawing; state.drawingKey = designKey;
    const t1 = performance.now();
    showView(view, drawing, k);
    const t2 = performance.now();
    // where an update's time goes (read by the latency test): request+response, drawing
    document.body.dataset.teTiming = JSON.stringify({ request_ms: t1 - t0, render_ms: t2 - t1 });
    document.body.dataset.teUpdatedAt = String(performance.now());
    if (exact) {   // the slow model: combined curve first, then every group
      setStatus("computing the single errors (exact)...");
      const all = await api("/api/view", { ...b, options: { ...b.options, groups: "all" } });
      if (seq !== state.seq) return;
      showView(all, drawing, k);
    }
    setStatus("up to date");
    saveUrl();
    checkFirstOrder(b, seq);
  } catch (e) {
    if (seq !== state.seq) return;
    markStale(); invalidate();
    if (e instanceof ApiError) { showError(e.data.field, e.data.message); setStatus("input needs attention"); }
    else { showGlobal(`cannot reach the server: ${e.message}`); setStatus("offline"); }
  }
}

// a bad input: the outputs of the form keep their old values only marked stale; the checks are withdrawn
function invalidate() {
  for (const id of ["#drive-panel", "#checks-panel", "#te-panel"]) $(id).classList.add("stale");
  const t = $("#checks");
  if (t.rows.length) {
    for (const td of t.querySelectorAll("td.status")) { td.textContent = "?"; td.className = "status unknown"; }
    $("#checks-source").textContent = "The checks are withdrawn until the input is valid again.";
  }
  $("#first-order").hidden = true;
}

function showView(view, drawing, k) {
  state.design = view.summary;
  showChecks(view.checks, view.checks_source, view.summary);
  stamp("#checks-panel", "design", k);
  state.te = view.te;
  drawTE(); drawSpectrum(); teTable();
  stamp("#te-panel", "te", k);
  $("#wg-angle").max = ANIM_STEPS - 1;
  drawDrive(false);  // drawTE placed the marker already
  stamp("#drive-panel", "design", k);
}

// linear / paper against exact for these errors, asked after the chart is drawn (about 0.1 s)
async function checkFirstOrder(b, seq) {
  const fo = $("#first-order");
  if (b.options.model === "exact") { fo.hidden = true; return; }
  let r;
  try { r = (await api("/api/first-order", b)).first_order; } catch (e) { return; }
  if (seq !== state.seq) return;
  if (!r) { fo.hidden = true; return; }
  fo.hidden = false; fo.innerHTML = "";
  fo.classList.toggle("ok-note", !r.warn);
  fo.append(r.message + " ");
  if (r.warn) {
    const btn = document.createElement("button");
    btn.type = "button"; btn.id = "use-exact"; btn.textContent = "use exact";
    btn.addEventListener("click", () => { byName("options.model").value = "exact"; onEdit(); });
    fo.appendChild(btn);
  }
}

// ---------------------------------------------------------------- checks and summary
const STATUS_TEXT = { pass: "pass", warn: "warn", fail: "fail" };

function showChecks(checks, source, s) {
  const t = $("#checks");
  t.innerHTML = "";
  const h = t.createTHead().insertRow();
  for (const x of ["check", "status", "value", "limit", "note"]) { const th = document.createElement("th"); th.textContent = x; h.appendChild(th); }
  const tb = t.createTBody();
  for (const c of checks) {
    const tr = tb.insertRow();
    tr.dataset.status = c.status;
    tr.insertCell().textContent = c.name;
    const st = tr.insertCell(); st.textContent = STATUS_TEXT[c.status] || c.status; st.className = `status ${c.status}`;
    const u = c.unit ? ` ${c.unit}` : "";
    tr.insertCell().textContent = c.value === null || c.value === undefined ? "" : fmt(c.value) + u;
    tr.insertCell().textContent = c.limit === null || c.limit === undefined ? "" : (typeof c.limit === "string" ? c.limit : fmt(c.limit) + u);
    tr.insertCell().textContent = c.message || "";
  }
  const worst = checks.some((c) => c.status === "fail") ? "fail" : checks.some((c) => c.status === "warn") ? "warn" : "pass";
  $("#checks-source").textContent = `Overall: ${worst}. Rules from ${source}.`;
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
  if (typeof v === "boolean") return v ? "yes" : "no";
  if (typeof v === "number") {
    if (v === 0) return "0";
    return Number.isInteger(v) ? String(v) : (Math.abs(v) >= 1e5 || Math.abs(v) < 1e-3 ? v.toExponential(3) : String(+v.toPrecision(4)));
  }
  return String(v);
}

function table(t, headers, rows) {
  t.innerHTML = "";
  const h = t.createTHead().insertRow();
  for (const x of headers) { const th = document.createElement("th"); th.textContent = x; h.appendChild(th); }
  const tb = t.createTBody();
  for (const r of rows) { const tr = tb.insertRow(); for (const c of r) tr.insertCell().textContent = fmt(c); }
}

// ---------------------------------------------------------------- ranges of the TE chart and the animation
function spans() {
  const s = state.design;
  const zk = s ? s.ring_teeth : 12, i = s ? Math.abs(s.signed_ratio) : 6;
  return { mesh: 360 / zk, wg: 360 / i, ring: 360 };
}
function viewRange() {
  const sp = spans()[state.range];
  let x0 = 0;
  const gd = $("#te-chart");
  if (gd.layout && gd.layout.xaxis && gd.layout.xaxis.range && state.range !== "ring") x0 = Math.max(0, Math.min(360 - sp, +gd.layout.xaxis.range[0]));
  return [x0, x0 + sp];
}
function markerRingDeg() { const [a, b] = state.animRange || [0, 360]; return a + (b - a) * state.pos / ANIM_STEPS; }

// ---------------------------------------------------------------- the drive
function polyPoints(pts) { return pts.map((p) => `${p[0]},${p[1]}`).join(" "); }

function drawDrive(marker = true) {
  const d = state.drawing, svg = $("#drive");
  if (!d) return;
  svg.innerHTML = "";
  const f = d.frames, n = f.wg_angle_deg.length;
  // the drive repeats every WG revolution (only the ring has turned on): the frame of a ring angle
  // is that of its WG angle modulo 360 deg, and the ring is turned by the ring angle itself
  const ringDeg = markerRingDeg(), wgDeg = ringDeg * d.signed_ratio;
  const k = ((Math.round((((wgDeg % 360) + 360) % 360) / 360 * n)) % n + n) % n;
  let R = 0;
  for (const p of d.ring_profile) R = Math.max(R, Math.hypot(p[0], p[1]));
  const L = R * 1.12;
  svg.setAttribute("viewBox", `${-L} ${-L} ${2 * L} ${2 * L}`);
  const root = el("g", { transform: "scale(1,-1)" }, svg);   // model frame: y up, angles counter-clockwise
  const sw = L / 300;
  const ring = el("g", { transform: `rotate(${ringDeg.toFixed(4)})`, id: "ring" }, root);
  el("circle", { r: R * 1.08, fill: "#f7dcdc", stroke: "none" }, ring);
  el("polygon", { points: polyPoints(d.ring_profile), fill: "#fcfcfd", stroke: "#d62728", "stroke-width": 2 * sw }, ring);
  el("line", { x1: R * 1.0, y1: 0, x2: R * 1.08, y2: 0, stroke: "#d62728", "stroke-width": 5 * sw }, ring);
  el("circle", { r: d.distribution_radius, fill: "none", stroke: "#999", "stroke-dasharray": `${4 * sw} ${4 * sw}`, "stroke-width": sw }, root);
  const wg = el("g", { transform: `rotate(${f.wg_angle_deg[k]})`, id: "wg" }, root);
  el("polygon", { points: polyPoints(d.wg_profile), fill: "#d5e5f3", stroke: "#1f77b4", "stroke-width": 2 * sw }, wg);
  el("line", { x1: 0, y1: 0, x2: d.distribution_radius * 0.5, y2: 0, stroke: "#1f77b4", "stroke-width": 3 * sw }, wg);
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
  $("#angle-label").textContent = `WG ${wgDeg.toFixed(1)} deg, ring ${ringDeg.toFixed(2)} deg`;
  $("#wg-angle").value = state.pos;
  if (marker) moveMarker(ringDeg);
}

function moveMarker(x) {
  const gd = $("#te-chart");
  if (!gd.data || !gd.layout) return;
  Plotly.relayout(gd, { "shapes[0].x0": x, "shapes[0].x1": x });
}

function togglePlay() {
  const b = $("#play");
  if (state.playing) { clearInterval(state.playing); state.playing = null; b.innerHTML = "&#9654; play"; return; }
  b.innerHTML = "&#10074;&#10074; pause";
  state.playing = setInterval(() => {
    if (!state.drawing) return;
    state.pos = (state.pos + 1) % ANIM_STEPS;
    drawDrive();
  }, 1000 / FPS);
}

// ---------------------------------------------------------------- charts (Plotly)
function baseLayout(xtitle, ytitle, extra = {}) {
  return {
    font: FONT, margin: { l: 70, r: 20, t: 20, b: 40 }, hovermode: "x unified",
    xaxis: { title: { text: xtitle, standoff: 6 }, zeroline: false, showspikes: true, automargin: true },
    yaxis: { title: { text: ytitle }, zeroline: true, zerolinecolor: "#bbb", exponentformat: "power" },
    legend: { orientation: "h", y: -0.22, yanchor: "top" }, ...extra,
  };
}

function drawTE() {
  const te = state.te, gd = $("#te-chart");
  if (!te) return;
  $("#te-message").textContent = te.message || "";
  const traces = te.curves.map((c, k) => ({
    x: c.x, y: c.y, type: "scatter", mode: "lines", name: c.label + (c.below_resolution ? " (0: below resolution)" : ""),
    meta: c.name, line: { color: c.name === "combined" ? "#000" : COLOURS[k % COLOURS.length], width: c.name === "combined" ? 2.2 : 1.3 },
    hovertemplate: "%{y:.4~g} arcsec<extra>%{fullData.name}</extra>", connectgaps: false,
  }));
  const range = viewRange();
  state.animRange = range;
  const layout = baseLayout("ring angle [deg]", "TE [arcsec]", {
    xaxis: { title: { text: "ring angle [deg]", standoff: 6 }, range, zeroline: false, hoverformat: ".3f", ticksuffix: "°", automargin: true },
    shapes: [{ type: "line", xref: "x", yref: "paper", x0: markerRingDeg(), x1: markerRingDeg(), y0: 0, y1: 1, line: { dash: "dash", color: "#444", width: 1 } }],
    uirevision: "te",
  });
  Plotly.react(gd, traces, layout, PLOT_CONFIG);
}

function setRange(name) {
  state.range = name;
  for (const b of document.querySelectorAll("[data-range]")) b.classList.toggle("active", b.dataset.range === name);
  const gd = $("#te-chart");
  const sp = spans()[name], x0 = 0;
  state.animRange = [x0, x0 + sp];
  if (gd.layout) Plotly.relayout(gd, { "xaxis.range": [x0, x0 + sp] });
  state.pos = 0;
  drawDrive();
}

function drawSpectrum() {
  const sp = state.te && state.te.spectrum, gd = $("#spectrum-chart");
  if (!sp) { Plotly.purge(gd); gd.textContent = "no spectrum (no combined TE over a full ring revolution)"; return; }
  if (!gd.classList.contains("js-plotly-plot")) gd.textContent = "";
  const top = sp.max_significant_order ? Math.min(sp.orders.length, Math.ceil(sp.max_significant_order * 1.1) + 1) : 60;
  // stems (one path) at the orders present, markers carry the hover: light for ~1000 orders
  const xs = [], ys = [], mx = [], my = [];
  sp.orders.forEach((o, i) => { const a = sp.amplitude_arcsec[i]; if (a > 0 && o <= top) { xs.push(o, o, null); ys.push(0, a, null); mx.push(o); my.push(a); } });
  Plotly.react(gd, [
    { x: xs, y: ys, type: "scatter", mode: "lines", line: { color: "#1f77b4", width: 2 }, hoverinfo: "skip", showlegend: false },
    { x: mx, y: my, type: "scatter", mode: "markers", marker: { color: "#1f77b4", size: 5 }, name: "order amplitude", showlegend: false,
      hovertemplate: "order %{x}: %{y:.4~g} arcsec<extra></extra>" }],
  baseLayout("order [per ring revolution]", "amplitude [arcsec]", { hovermode: "closest", xaxis: { title: { text: "order [per ring revolution]" }, range: [0, top] }, uirevision: "sp" }), PLOT_CONFIG);
}

function teTable() {
  const te = state.te;
  table($("#te-table"), ["error (as in the legend)", "mean offset [arcsec]", "peak-to-peak [arcsec]", "max |TE| [arcsec]", "rms [arcsec]"],
    te.table.map((r) => [r.label, r.mean_arcsec, r.peak_to_peak_arcsec, r.max_abs_arcsec, r.rms_arcsec]));
  $("#te-resolution").textContent = `Values below ${te.resolution_arcsec.toExponential(0)} arcsec (round-off of cancelling terms) are shown as 0. `
    + `Model ${te.options.model}, ${te.options.combine}. Mean offset: a constant lag of the output (e.g. a rod-length error); peak-to-peak: the variation.`;
}

// ---------------------------------------------------------------- the study
async function runStudy() {
  clearErrors((f) => f && (f.startsWith("tolerances") || f.startsWith("options.samples") || f.startsWith("options.seed") || f.startsWith("options.spec") || f.startsWith("options.confidence") || f.startsWith("options.study")));
  let b;
  try { b = body(studyOptions()); } catch (e) { showError(e.field, e.message); return; }
  $("#study-run").disabled = true;
  $("#study-progress").removeAttribute("value");   // indeterminate until the first chunk reports
  $("#study-status").textContent = `starting: 0 / ${b.options.samples} assemblies (${b.options.model}, ${b.options.study_combine})`;
  showTab("tab-study");
  try {
    const job = await api("/api/study/full", b);
    state.job = job.id; state.jobKey = keys().study;
    $("#study-cancel").disabled = false;
    pollStudy();
  } catch (e) {
    $("#study-run").disabled = false; $("#study-progress").value = 0; $("#study-status").textContent = "";
    if (e instanceof ApiError) showError(e.data.field, e.data.message, "tolerances"); else showGlobal(e.message);
  }
}

async function pollStudy() {
  if (!state.job) return;
  let s;
  try { s = await api(`/api/study/${state.job}`, undefined, { method: "GET" }); }
  catch (e) { showError(null, e.message, "tolerances"); endStudy(); return; }
  if (s.done > 0 || s.state !== "running") $("#study-progress").value = s.progress;
  const elapsed = s.elapsed_s ? `, ${s.elapsed_s.toFixed(1)} s` : "";
  $("#study-status").textContent = `${s.state}: ${s.done} / ${s.total} assemblies${elapsed}${s.message ? " - " + s.message : ""}`;
  if (s.state === "running") { setTimeout(pollStudy, POLL_MS); return; }
  if (s.state === "done") { showStudy(s.result); state.shownStudy = s.id; $("#study-panel").dataset.key = state.jobKey; markStale(); }
  if (s.state === "error") showError(null, s.message, "tolerances");
  endStudy();
}

function endStudy() { state.job = null; $("#study-run").disabled = false; $("#study-cancel").disabled = true; }

async function cancelStudy() {
  if (!state.job) return;
  try { await api(`/api/study/${state.job}/cancel`, {}); } catch (e) { showGlobal(e.message); }
}

const pct = (x) => `${(100 * x).toFixed(2)} %`;
const ci = (v) => (v ? `${fmt(v[0])} ... ${fmt(v[1])}` : "");

function showStudy(r) {
  const gd = $("#study-chart"), e = r.histogram.edges, mids = r.histogram.counts.map((_, i) => (e[i] + e[i + 1]) / 2);
  const shapes = [], ann = [];
  const mark = (x, label, colour) => {
    shapes.push({ type: "line", x0: x, x1: x, yref: "paper", y0: 0, y1: 1, line: { color: colour, width: 2, dash: label === "budget" ? "solid" : "dash" } });
    ann.push({ x, y: 1, yref: "paper", text: `${label} ${fmt(x)}"`, showarrow: false, xanchor: "left", font: { color: colour, size: 12 } });
  };
  mark(r.p95_arcsec, "p95", "#ff7f0e"); mark(r.p99_arcsec, "p99", "#2ca02c");
  if (r.spec_arcsec) mark(r.spec_arcsec, "budget", "#d62728");
  Plotly.react(gd, [{ x: mids, y: r.histogram.counts, type: "bar", width: e[1] - e[0], name: "assemblies", marker: { color: "#4c72b0" },
    hovertemplate: "%{y} assemblies at %{x:.4~g} arcsec<extra></extra>" }],
  baseLayout("peak-to-peak TE [arcsec]", "assemblies", { hovermode: "closest", shapes, annotations: ann, bargap: 0.02 }), PLOT_CONFIG);
  const c = `${Math.round(100 * r.confidence)} % interval`;
  table($("#study-table"), ["metric [arcsec]", "mean", `mean ${c}`, "std", "p50", `p50 ${c}`, "p95", `p95 ${c}`, "p99", `p99 ${c}`],
    r.table.map((x) => [x.metric.replace(/_/g, "-"), x.mean, ci(x.mean_ci), x.std, x.p50, ci(x.p50_ci), x.p95, ci(x.p95_ci), x.p99, ci(x.p99_ci)]));
  const cap = document.createElement("caption");
  cap.textContent = `${r.samples} assemblies, seed ${r.seed}, model ${r.model}, ${r.combine}; values below ${r.resolution_arcsec.toExponential(0)} arcsec shown as 0`;
  $("#study-table").prepend(cap);
  const y = $("#study-yield");
  y.textContent = r.yield === null || r.yield === undefined ? "Give a TE budget to see the yield."
    : `Yield ${pct(r.yield)} of the drives within ${fmt(r.spec_arcsec)} arcsec peak-to-peak (${c} ${pct(r.yield_ci[0])} ... ${pct(r.yield_ci[1])}).`;
  $("#study-jam").textContent = r.jam_fraction
    ? `${pct(r.jam_fraction)} of the assemblies jam: in the rigid model every tooth is rigid, and where the errors make two teeth demand different output angles the drive cannot turn without deforming a part. A real drive takes this up by contact deflection or needs preload; the loaded model shares it among the teeth.`
    : (r.combine === "rigid" ? "No assembly jams." : "");
}

async function runSensitivity() {
  clearErrors((f) => f && f.startsWith("tolerances"));
  const btn = $("#sens-run"); btn.disabled = true; setStatus("computing the Sobol indices...");
  showTab("tab-study");
  try {
    const b = body(studyOptions());
    const r = await api("/api/sensitivity", b);
    Plotly.react($("#sens-chart"), [
      { x: r.indices.map((i) => i.label), y: r.indices.map((i) => i.S1), error_y: { type: "data", array: r.indices.map((i) => i.S1_conf) }, type: "bar", name: "S1 (alone)", hovertemplate: "S1 %{y:.3f}<extra></extra>" },
      { x: r.indices.map((i) => i.label), y: r.indices.map((i) => i.ST), error_y: { type: "data", array: r.indices.map((i) => i.ST_conf) }, type: "bar", name: "ST (with interactions)", hovertemplate: "ST %{y:.3f}<extra></extra>" },
    ], baseLayout("error group", "Sobol index [-]", { barmode: "group", hovermode: "x unified", legend: { orientation: "h", y: 1.15 } }), PLOT_CONFIG);
    table($("#sens-table"), ["error group", "S1", "S1 +-", "ST", "ST +-"], r.indices.map((i) => [i.label, i.S1, i.S1_conf, i.ST, i.ST_conf]));
    const cap = document.createElement("caption");
    cap.textContent = `${r.samples} base samples, ${r.evaluations} evaluations, ${r.model}, ${r.combine}; indices below ${r.resolution} shown as 0; ${r.note}`;
    $("#sens-table").prepend(cap);
    stamp("#sens-panel", "study");
    setStatus("up to date");
  } catch (e) { if (e instanceof ApiError) showError(e.data.field, e.data.message, "tolerances"); else showGlobal(e.message); setStatus("input needs attention"); }
  finally { btn.disabled = false; }
}

async function runAllocation() {
  clearErrors((f) => f && (f.startsWith("tolerances") || f.startsWith("options.spec") || f.startsWith("options.yield")));
  const btn = $("#alloc-run"); btn.disabled = true; setStatus("allocating tolerances...");
  showTab("tab-study");
  const t0 = performance.now();
  const timer = setInterval(() => { $("#alloc-summary").textContent = `allocating (an optimisation over Monte-Carlo samples, then a fresh verification run)... ${((performance.now() - t0) / 1000).toFixed(0)} s`; }, 250);
  try {
    const r = await api("/api/allocate", body(studyOptions()));
    state.alloc = r;
    clearInterval(timer);
    table($("#alloc-table"), ["error group", "tolerance now [mm]", "allocated [mm]", "cost factor"],
      r.rows.map((x) => [x.label, x.initial_mm, x.allocated_mm, x.cost_factor]));
    $("#alloc-summary").textContent = `Budget ${fmt(r.spec_arcsec)} arcsec at ${pct(r.yield_target)} yield: cost ${fmt(r.initial_cost)} -> ${fmt(r.cost)}; `
      + `verified yield ${pct(r.verified_yield)} (interval ${pct(r.verified_yield_ci[0])} ... ${pct(r.verified_yield_ci[1])}, ${r.verify_samples} fresh assemblies). `
      + (r.success ? "" : "The budget cannot be met within the bounds: the tightest tolerances are shown. ")
      + (r.at_upper_bound.length ? `At their loosest bound (the TE barely depends on them): ${r.at_upper_bound.join(", ")}.` : "");
    $("#alloc-apply").disabled = false;
    stamp("#alloc-panel", "study");
    setStatus("up to date");
  } catch (e) { $("#alloc-summary").textContent = ""; if (e instanceof ApiError) showError(e.data.field, e.data.message, "tolerances"); else showGlobal(e.message); setStatus("input needs attention"); }
  finally { clearInterval(timer); btn.disabled = false; }
}

function applyAllocation() {
  if (!state.alloc) return;
  for (const x of state.alloc.rows) setVal(`tolerances.${x.group}.tolerance`, +x.allocated_mm.toPrecision(4));
  onEdit();
}

// ---------------------------------------------------------------- rig
async function uploadRig() {
  clearErrors((f) => f && f.startsWith("rig"));
  const file = $("#rig-file").files[0];
  if (!file) { showError("rig.file", "choose a recording file (.csv, .csv.gz or .parquet) first"); return; }
  const fd = new FormData();
  fd.append("file", file);
  fd.append("config", JSON.stringify(body()));
  const mapping = {};
  for (const k of ["time_col", "input_col", "output_col", "input_lines", "output_lines", "counts_per_line"]) mapping[k] = val(`rig.${k}`);
  fd.append("mapping", JSON.stringify(mapping));
  setStatus("analysing the recording...");
  showTab("tab-rig");
  try {
    const r = await api("/api/rig/mapped", fd);
    state.rigId = r.id;
    Plotly.react($("#rig-chart"), r.curves.map((c, k) => ({ x: c.x, y: c.y, type: "scattergl", mode: "lines", name: c.label, meta: c.name,
      line: { color: k ? "#d62728" : "#000", width: 1.5 }, hovertemplate: "%{y:.4~g} arcsec<extra>%{fullData.name}</extra>" })),
    baseLayout("ring angle [deg]", "TE [arcsec]"), PLOT_CONFIG);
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
    stamp("#rig-panel", "te");
    setStatus("up to date");
  } catch (e) {
    if (e instanceof ApiError) { showError(e.data.field || "rig.file", e.data.message, "rig.file"); if (e.data.field === "rig.mapping") $("#rig-mapping").open = true; }
    else showGlobal(e.message);
    setStatus("recording rejected");
  }
}

// ---------------------------------------------------------------- paper figures
async function runPaper() {
  const btn = $("#paper-run"); btn.disabled = true; setStatus("computing the paper's figures...");
  try {
    const r = await api("/api/paper", body());
    const box = $("#paper-charts"); box.innerHTML = "";
    for (const f of r.figures) {
      const div = document.createElement("div"); div.className = "chart paper"; box.appendChild(div);
      const shapes = [];
      if (f.stated_max_arcsec) for (const s of [1, -1]) shapes.push({ type: "line", xref: "paper", x0: 0, x1: 1, y0: s * f.stated_max_arcsec, y1: s * f.stated_max_arcsec, line: { dash: "dash", color: "#d62728" } });
      const traces = f.curves.map((c, k) => ({ x: c.x, y: c.y, type: "scattergl", mode: "lines", name: c.label, line: { color: k ? "#1f77b4" : "#000", width: 1.4 }, hovertemplate: "%{y:.4~g} arcsec<extra>%{fullData.name}</extra>" }));
      if (f.stated_max_arcsec) traces.push({ x: [null], y: [null], mode: "lines", name: `paper states max |TE| ${fmt(f.stated_max_arcsec)}"`, line: { dash: "dash", color: "#d62728" } });
      Plotly.react(div, traces, baseLayout("ring angle [deg]", "TE [arcsec]", { title: { text: f.title, font: { size: 13 } }, margin: { l: 60, r: 10, t: 36, b: 40 }, shapes, legend: { orientation: "h", y: -0.3 } }), PLOT_CONFIG);
    }
    stamp("#paper-panel", "design");
    setStatus("up to date");
  } catch (e) { if (e instanceof ApiError) showError(e.data.field, e.data.message); else showGlobal(e.message); }
  finally { btn.disabled = false; }
}

// ---------------------------------------------------------------- the loaded drive
async function runLoad() {
  clearErrors((f) => f && f.startsWith("load"));
  const btn = $("#load-run"); btn.disabled = true; setStatus("solving the loaded drive...");
  showTab("tab-load");
  const k = keys();
  try {
    const r = await api("/api/load", body());
    const c = r.cycle, teeth = r.teeth;
    $("#load-warnings").innerHTML = "";
    for (const w of r.warnings || []) { const p = document.createElement("p"); p.className = "warning"; p.textContent = w; $("#load-warnings").appendChild(p); }
    Plotly.react($("#load-curve"), [{ x: r.curve.map((p) => p.angle_arcmin), y: r.curve.map((p) => p.torque_Nm), mode: "lines+markers", marker: { size: 4 }, name: "torque-angle",
      hovertemplate: "%{y:.4~g} N·m at %{x:.4~g} arcmin<extra></extra>" }],
    baseLayout("wind-up of the output [arcmin]", "torque [N·m]", { hovermode: "closest", xaxis: { title: { text: "wind-up of the output [arcmin]" }, zeroline: true } }), PLOT_CONFIG);
    const share = [];
    for (let j = 0; j < teeth; j++) share.push({ x: c.ring_angle_deg, y: c.force_ring_N.map((row) => row[j]), type: "scattergl", mode: "lines", name: `tooth ${j}`,
      line: { width: 1.2, color: COLOURS[j % COLOURS.length] }, hovertemplate: "%{y:.4~g} N<extra>%{fullData.name}</extra>" });
    Plotly.react($("#load-share"), share, baseLayout("ring angle [deg]", "ring contact force [N]"), PLOT_CONFIG);
    const maxOf = (rows) => rows.map((row) => Math.max(...row));
    Plotly.react($("#load-pressure"), [
      { x: c.ring_angle_deg, y: maxOf(c.pressure_ring_MPa), type: "scattergl", mode: "lines", name: "ring contact (max over teeth)", line: { color: "#d62728" }, hovertemplate: "%{y:.4~g} MPa<extra>%{fullData.name}</extra>" },
      { x: c.ring_angle_deg, y: maxOf(c.pressure_wg_MPa), type: "scattergl", mode: "lines", name: "WG contact (max over teeth)", line: { color: "#1f77b4" }, hovertemplate: "%{y:.4~g} MPa<extra>%{fullData.name}</extra>" },
      { x: [c.ring_angle_deg[0], c.ring_angle_deg[c.ring_angle_deg.length - 1]], y: [r.allowable_pressure_MPa, r.allowable_pressure_MPa], mode: "lines", name: `allowable ${fmt(r.allowable_pressure_MPa)} MPa`, line: { dash: "dash", color: "#000" }, hoverinfo: "skip" },
    ], baseLayout("ring angle [deg]", "Hertz pressure p0 [MPa]"), PLOT_CONFIG);
    Plotly.react($("#load-te"), [{ x: c.ring_angle_deg, y: c.loaded_te_arcsec, type: "scattergl", mode: "lines", name: `loaded TE at ${fmt(r.load_torque_Nm)} N·m`, line: { color: "#000" },
      hovertemplate: "%{y:.4~g} arcsec<extra></extra>" }], baseLayout("ring angle [deg]", "TE [arcsec]"), PLOT_CONFIG);
    const two = (a, b) => `${fmt(a)} / ${fmt(b)}`;
    table($("#load-table"), ["quantity", "value"], [
      ["model / contact law", `${r.model} / ${r.contact_law}`], ["output torque [N·m]", r.load_torque_Nm],
      [`rated torque [N·m] (${r.rated_torque_source === "rated_torque" ? "given" : "= torque capacity"})`, r.rated_torque_Nm],
      ["torque capacity at the allowable pressure [N·m]", r.torque_capacity_Nm], ["allowable contact pressure [MPa]", r.allowable_pressure_MPa],
      ["max pressure ring / WG at the output torque [MPa]", two(r.max_pressure_ring_MPa, r.max_pressure_wg_MPa)],
      ["max pressure ring / WG at the rated torque [MPa]", two(r.max_pressure_ring_rated_MPa, r.max_pressure_wg_rated_MPa)],
      ["torsional rigidity (mean / min) [N·m/arcmin]", two(r.rigidity_Nm_per_arcmin, r.rigidity_min_Nm_per_arcmin)],
      ["lost motion (max / mean) [arcmin]", two(r.lost_motion_arcmin, r.lost_motion_mean_arcmin)], ["backlash [arcmin]", r.backlash_arcmin],
      ["preload [N] / its pressure [MPa]", two(r.preload_N, r.preload_pressure_MPa)],
      ["loaded TE mean / ripple [arcsec]", two(r.loaded_te_mean_arcsec, r.loaded_te_ripple_arcsec)],
      ["teeth carrying (min ... max)", [r.teeth_loaded_min, r.teeth_loaded_max]], ["largest share of one tooth [-]", r.max_tooth_share],
    ]);
    stamp("#load-panel", "load", k);
    setStatus("up to date");
  } catch (e) { if (e instanceof ApiError) showError(e.data.field, e.data.message, "load"); else showGlobal(e.message); setStatus("input needs attention"); }
  finally { btn.disabled = false; }
}

// ---------------------------------------------------------------- design exploration: sweep and Pareto front
function sweepControls() {
  const slot = (k) => ({ name: val(`explore.${k}.name`), lo: val(`explore.${k}.lo`), hi: val(`explore.${k}.hi`), n: val(`explore.${k}.n`) });
  const metrics = [...document.querySelectorAll('[name="explore.metric"]:checked')].map((e) => e.value);
  return { p1: slot("p1"), p2: val("explore.p2.name") ? slot("p2") : null, metrics };
}

async function runSweep() {
  clearErrors((f) => f && f.startsWith("explore"));
  const btn = $("#sweep-run"); btn.disabled = true; $("#sweep-status").textContent = "sweeping...";
  const k = keys(), t0 = performance.now();
  try {
    state.sweep = await api("/api/explore/sweep", { ...body(), explore: sweepControls() });
    const sel = $("#sweep-shown"); sel.innerHTML = "";
    for (const m of Object.keys(state.sweep.metrics)) { const o = document.createElement("option"); o.textContent = m; sel.appendChild(o); }
    sel.parentElement.style.display = state.sweep.params.length < 2 ? "none" : "";
    drawSweep();
    stamp("#sweep-panel", "explore", k);
    const n = state.sweep.valid.flat().length, bad = state.sweep.valid.flat().filter((v) => !v).length;
    $("#sweep-status").textContent = `${n} points (${bad} invalid) in ${((performance.now() - t0) / 1000).toFixed(1)} s`;
  } catch (e) {
    if (e instanceof ApiError) showError(e.data.field, e.data.message, "explore.sweep"); else showGlobal(e.message);
    $("#sweep-status").textContent = "";
  } finally { btn.disabled = false; }
}

function drawSweep() {
  const r = state.sweep, gd = $("#sweep-chart");
  if (!r) return;
  const [p, q] = r.params, ptitle = `${p.name} [${p.unit}]`;
  if (!q) {
    const names = Object.keys(r.metrics), n = names.length, gap = 0.06, h = (1 - gap * (n - 1)) / n;
    const traces = [], layout = baseLayout(ptitle, "", { hovermode: "x unified", showlegend: true, height: Math.max(340, 200 * n) });
    names.forEach((m, i) => {
      const M = r.metrics[m], ax = i ? `y${i + 1}` : "y", key = i ? `yaxis${i + 1}` : "yaxis";
      const good = M.values.map((v, j) => (r.valid[j] ? v : null)), bad = M.values.map((v, j) => (r.valid[j] ? null : v));
      traces.push({ x: p.values, y: good, yaxis: ax, mode: "lines+markers", marker: { size: 5 }, name: `${m} [${M.unit}]`, line: { color: COLOURS[i % COLOURS.length] },
        hovertemplate: `%{y:.5~g} ${M.unit}<extra>${m}</extra>` });
      traces.push({ x: p.values, y: bad, yaxis: ax, mode: "markers", marker: { symbol: "x-open", size: 7, color: "#b00020" }, name: `${m}: invalid (undercut / not buildable)`,
        showlegend: i === 0, legendgroup: "invalid", hovertemplate: `%{y:.5~g} ${M.unit} (invalid)<extra>${m}</extra>` });
      layout[key] = { title: { text: `${m} [${M.unit}]`, font: { size: 11 } }, domain: [1 - (i + 1) * h - i * gap, 1 - i * (h + gap)], anchor: "x", exponentformat: "power" };
    });
    layout.xaxis.anchor = n > 1 ? `y${n}` : "y";
    Plotly.react(gd, traces, layout, PLOT_CONFIG);
    return;
  }
  const m = $("#sweep-shown").value || Object.keys(r.metrics)[0], M = r.metrics[m];
  const qtitle = `${q.name} [${q.unit}]`;
  // values[i][j]: i along the 1st parameter, j along the 2nd -> x = 1st, y = 2nd, z[j][i]
  const z = q.values.map((_, j) => p.values.map((_, i) => M.values[i][j]));
  const valid = q.values.map((_, j) => p.values.map((_, i) => (r.valid[i][j] ? 1 : 0)));
  const traces = [
    { type: "heatmap", x: p.values, y: q.values, z, colorscale: "Viridis", reversescale: M.sense === "min", colorbar: { title: { text: `${m} [${M.unit}]`, side: "right" } },
      hovertemplate: `${p.name} %{x:.4~g} ${p.unit}<br>${q.name} %{y:.4~g} ${q.unit}<br>${m} %{z:.5~g} ${M.unit}<extra></extra>` },
    { type: "contour", x: p.values, y: q.values, z: valid, showscale: false, hoverinfo: "skip", name: "validity boundary", showlegend: true,
      contours: { coloring: "none", start: 0.5, end: 0.5, size: 1 }, line: { color: "#fff", width: 3, dash: "dash" } },
  ];
  Plotly.react(gd, traces, baseLayout(ptitle, qtitle, { hovermode: "closest", legend: { orientation: "h", y: -0.2 },
    yaxis: { title: { text: qtitle } }, annotations: [{ xref: "paper", yref: "paper", x: 0, y: 1.06, showarrow: false, xanchor: "left",
      text: "white dashed line: validity boundary (undercut / not buildable beyond it)", font: { size: 11 } }], margin: { l: 70, r: 20, t: 34, b: 40 } }), PLOT_CONFIG);
}

async function runPareto() {
  clearErrors((f) => f && f.startsWith("explore"));
  const btn = $("#pareto-run"); btn.disabled = true;
  const t0 = performance.now(), st = $("#pareto-status");
  const timer = setInterval(() => { st.textContent = `searching... ${((performance.now() - t0) / 1000).toFixed(0)} s`; }, 500);
  st.textContent = "searching...";
  try {
    const ex = { objectives: val("explore.objectives"), population: val("explore.population"), generations: val("explore.generations"), seed: val("explore.seed") };
    state.front = await api("/api/explore/optimize", { ...body(), explore: ex });
    drawPareto();
    const f = state.front;
    st.textContent = `${f.designs.length} designs on the front (${f.front_size} non-dominated of ${f.feasible_evaluations} feasible, ${f.evaluations} evaluated) in ${f.seconds.toFixed(1)} s`;
  } catch (e) {
    if (e instanceof ApiError) showError(e.data.field, e.data.message, "explore"); else showGlobal(e.message);
    st.textContent = "";
  } finally { clearInterval(timer); btn.disabled = false; }
}

function objTitle(f, o) { return `${o} [${f.units[o]}] (${f.senses[o]})`; }

function drawPareto() {
  const f = state.front, gd = $("#pareto-chart");
  if (!f) return;
  const [a, b, c] = f.objectives, get = (o) => f.designs.map((d) => d.objectives[o]);
  const hover = f.objectives.map((o) => `${o} %{customdata[${f.objectives.indexOf(o) + 1}]:.5~g} ${f.units[o]}`).join("<br>");
  const front = { x: get(a), y: get(b), mode: "markers", type: "scatter", name: "Pareto front (click: load into the form)",
    customdata: f.designs.map((d) => [d.index, ...f.objectives.map((o) => d.objectives[o])]),
    marker: { size: 11, line: { width: 1, color: "#333" }, ...(c ? { color: get(c), colorscale: "Viridis", showscale: true, colorbar: { title: { text: `${c} [${f.units[c]}]`, side: "right" } } } : { color: "#1f77b4" }) },
    hovertemplate: `design %{customdata[0]}<br>${hover}<extra></extra>` };
  const P = f.paper.objectives;
  const paper = { x: [P[a]], y: [P[b]], mode: "markers", type: "scatter", name: "the paper's drive (Wei 2020)", marker: { symbol: "star", size: 16, color: "#d62728", line: { width: 1, color: "#000" } },
    hovertemplate: `the paper's drive<br>${f.objectives.map((o) => `${o} ${fmt(P[o])} ${f.units[o]}`).join("<br>")}<extra></extra>` };
  Plotly.react(gd, [front, paper], baseLayout(objTitle(f, a), objTitle(f, b), { hovermode: "closest", yaxis: { title: { text: objTitle(f, b) } } }), PLOT_CONFIG);
  gd.removeAllListeners && gd.removeAllListeners("plotly_click");
  gd.on("plotly_click", (ev) => { const pt = ev.points.find((q) => q.curveNumber === 0); if (pt) loadFrontDesign(pt.customdata[0]); });
  const marginNames = f.designs.length ? Object.keys(f.designs[0].margins).filter((m) => m !== "ratio") : [];  // the ratio is an equality: its margin is 0
  table($("#pareto-table"), ["design", ...f.objectives.map((o) => `${o} [${f.units[o]}]`), "ring_teeth / waves", "r_c [mm]", "r [mm]", "A [rad]", "tightest margin (>= 0: met)", ""],
    f.designs.map((d) => {
      const tight = marginNames.reduce((best, m) => (best === null || d.margins[m] < d.margins[best] ? m : best), null);
      return [d.index, ...f.objectives.map((o) => d.objectives[o]), `${d.design.ring_teeth} / ${d.design.waves}`, d.design.distribution_radius, d.design.roller_radius,
        d.design.swing_coefficient, tight ? `${tight} ${fmt(d.margins[tight])}` : "", ""];
    }));
  const rows = $("#pareto-table").querySelectorAll("tr");
  f.designs.forEach((d, i) => {
    const cell = rows[i + 1] && rows[i + 1].lastElementChild;
    if (!cell) return;
    const btn = document.createElement("button"); btn.type = "button"; btn.textContent = "load"; btn.dataset.design = d.index;
    btn.addEventListener("click", () => loadFrontDesign(d.index)); cell.appendChild(btn);
  });
}

function loadFrontDesign(index) {
  const d = state.front && state.front.designs.find((x) => x.index === index);
  if (!d) return;
  // only the design and its load figures change: the form's errors and tolerances stay as they are
  for (const [k, v] of Object.entries(d.design)) setVal(`design.${k}`, v);
  for (const [k, v] of Object.entries(d.load || {})) if (byName(`load.${k}`) && isScalar(v)) setVal(`load.${k}`, v);
  setStatus(`loaded design ${index} of the Pareto front`);
  onEdit();
  saveUrl();
}

// ---------------------------------------------------------------- downloads and config files
function saveBlob(blob, filename) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = filename;
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
}

async function download(path, filename, extra = {}, slot = "download") {
  clearErrors((f) => f && f.startsWith(slot));
  try {
    const b = { ...body(), ...extra };
    const r = await api(path, b, { raw: true });
    saveBlob(await r.blob(), filename);
    return true;
  } catch (e) {
    if (e instanceof ApiError || e instanceof FieldError) showError(e.data ? e.data.field : e.field, e.message, slot); else showGlobal(e.message);
    return false;
  }
}

async function downloadReport() {
  const btn = $("#download-report"), st = $("#report-status");
  btn.disabled = true;
  const t0 = performance.now();
  const usesStudy = state.shownStudy && !$("#study-panel").classList.contains("stale");
  const what = usesStudy ? "with the study shown" : `with a new study of ${val("options.samples") || 2000} assemblies`;
  const tick = () => { st.textContent = `building the report ${what}... ${((performance.now() - t0) / 1000).toFixed(1)} s`; };
  tick();
  const timer = setInterval(tick, 200);
  const extra = state.rigId ? { rig_id: state.rigId } : {};
  let ok;
  if (usesStudy) ok = await download(`/api/study/${state.shownStudy}/report`, "swingdrive_report.html", extra);
  else ok = await download("/api/report", "swingdrive_report.html", { ...extra, options: { ...body().options, samples: val("options.samples") || "2000", seed: val("options.seed") || "0" } });
  clearInterval(timer);
  st.textContent = ok ? `report written in ${((performance.now() - t0) / 1000).toFixed(1)} s (${what})` : "";
  btn.disabled = false;
}

async function loadConfigFile() {
  clearErrors((f) => f && f.startsWith("config"));
  const file = $("#config-file").files[0];
  if (!file) return;
  const fd = new FormData();
  fd.append("file", file);
  try {
    const t = await api("/api/config/load", fd);
    fillTables(t);
    setStatus(`loaded ${t.name}`);
    onEdit();
  } catch (e) { if (e instanceof ApiError) showError(null, e.data.message, "config"); else showGlobal(e.message); }
  $("#config-file").value = "";
}

// ---------------------------------------------------------------- tabs
function showTab(id) {
  for (const b of document.querySelectorAll("[data-tab]")) b.classList.toggle("active", b.dataset.tab === id);
  for (const t of document.querySelectorAll(".tab")) t.classList.toggle("active", t.id === id);
  for (const gd of document.querySelectorAll(`#${id} .js-plotly-plot`)) Plotly.Plots.resize(gd);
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
  fillTables({ design: d.design, errors: d.errors, tolerances: d.tolerances || {} });
  state.paperErrors = d.errors;
  loadUrl();
  if (!d.features.study) { for (const id of ["#study-run", "#sens-run", "#alloc-run"]) $(id).disabled = true; $("#study-status").textContent = "tolerance analysis not installed"; }
  if (!d.features.rig) { $("#rig-upload").disabled = true; }
  try {
    const f = await api("/api/features", undefined, { method: "GET" });
    if (f.load) { $("#tab-load-button").hidden = false; $("#load-fieldset").hidden = false; }
  } catch (e) { /* an older server: no optional tabs */ }
  for (const e of document.querySelectorAll('[name^="design."], [name^="errors."], [name="options.model"], [name="options.combine"], [name="options.tooth"]')) {
    e.addEventListener("input", onEdit);
    e.addEventListener("change", onEdit);
  }
  for (const e of document.querySelectorAll('[name^="tolerances."], [name="options.samples"], [name="options.seed"], [name="options.spec"], [name="options.confidence"], [name="options.yield_target"], [name="options.study_combine"]')) {
    e.addEventListener("input", () => { markStale(); saveUrl(); });
    e.addEventListener("change", () => { markStale(); saveUrl(); });
  }
  $("#errors-paper").addEventListener("click", () => { fillTables({ errors: state.paperErrors }); onEdit(); });
  $("#errors-zero").addEventListener("click", () => { fillTables({ errors: {} }); onEdit(); });
  $("#play").addEventListener("click", togglePlay);
  $("#wg-angle").addEventListener("input", (ev) => { state.pos = +ev.target.value; drawDrive(); });
  for (const b of document.querySelectorAll("[data-range]")) b.addEventListener("click", () => setRange(b.dataset.range));
  for (const b of document.querySelectorAll("[data-tab]")) b.addEventListener("click", () => showTab(b.dataset.tab));
  $("#study-run").addEventListener("click", runStudy);
  $("#study-cancel").addEventListener("click", cancelStudy);
  $("#sens-run").addEventListener("click", runSensitivity);
  $("#alloc-run").addEventListener("click", runAllocation);
  $("#alloc-apply").addEventListener("click", applyAllocation);
  $("#rig-upload").addEventListener("click", uploadRig);
  $("#paper-run").addEventListener("click", runPaper);
  $("#config-save").addEventListener("click", () => download("/api/config.toml", "swingdrive.toml", {}, "config"));
  $("#config-file").addEventListener("change", loadConfigFile);
  $("#copy-link").addEventListener("click", async () => { saveUrl(); try { await navigator.clipboard.writeText(location.href); setStatus("link copied"); } catch { setStatus("the link is in the address bar"); } });
  $("#download-dxf").addEventListener("click", () => download("/api/profile.dxf", "swingdrive_profiles.dxf"));
  $("#download-csv").addEventListener("click", () => download("/api/profile.csv", "swingdrive_profiles.csv"));
  $("#download-report").addEventListener("click", downloadReport);
  $("#load-run").addEventListener("click", runLoad);
  $("#sweep-run").addEventListener("click", runSweep);
  $("#sweep-shown").addEventListener("change", drawSweep);
  $("#pareto-run").addEventListener("click", runPareto);
  for (const e of document.querySelectorAll('[name^="explore.p"]')) e.addEventListener("change", () => clearErrors((f) => f && f.startsWith("explore")));
  for (const e of document.querySelectorAll('[name^="load."]')) { e.addEventListener("input", () => { markStale(); saveUrl(); }); e.addEventListener("change", () => { markStale(); saveUrl(); }); }
  await update();
}

init();
