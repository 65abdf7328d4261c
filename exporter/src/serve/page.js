"use strict";
// Element kinds: their parameters and their factor (num, den), descending powers of s.
const KINDS = {
  gain: { label: "gain k", params: ["k"], tf: p => [[p.k], [1]] },
  integrator: { label: "integrator 1/s", params: [], tf: () => [[1], [1, 0]] },
  zero: { label: "real zero", params: ["z"], tf: p => [[1 / p.z, 1], [1]] },
  pole: { label: "real pole", params: ["p"], tf: p => [[1], [1 / p.p, 1]] },
  leadlag: { label: "lead/lag", params: ["z", "p"], tf: p => [[1 / p.z, 1], [1 / p.p, 1]] },
  czeros: { label: "complex zeros", params: ["wn", "zeta"], tf: p => [[1 / (p.wn * p.wn), 2 * p.zeta / p.wn, 1], [1]] },
  cpoles: { label: "complex poles", params: ["wn", "zeta"], tf: p => [[1], [1 / (p.wn * p.wn), 2 * p.zeta / p.wn, 1]] },
  notch: { label: "notch", params: ["wn", "zz", "zp"],
    tf: p => [[1 / (p.wn * p.wn), 2 * p.zz / p.wn, 1], [1 / (p.wn * p.wn), 2 * p.zp / p.wn, 1]] },
};
const DEFAULTS = { k: 1, z: 10, p: 100, wn: 30, zeta: 0.7, zz: 0.05, zp: 0.7 };
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];

let session = null;
let state = { elements: [], prefilter: null };
const undo = [], redo = [];
let sequence = 0;

const $ = id => document.getElementById(id);
const status = (text, error) => { $("status").textContent = text; $("status").className = error ? "error" : ""; };

function mul(a, b) {
  const r = new Array(a.length + b.length - 1).fill(0);
  a.forEach((x, i) => b.forEach((y, j) => { r[i + j] += x * y; }));
  return r;
}
function compose(elements) {
  return elements.reduce(([n, d], e) => { const [en, ed] = KINDS[e.kind].tf(e.values); return [mul(n, en), mul(d, ed)]; },
    [[1], [1]]);
}
// Roots of a polynomial (descending coefficients), Durand-Kerner.
function roots(c) {
  c = c.slice(); while (c.length > 1 && c[0] === 0) c.shift();
  const n = c.length - 1; if (n < 1) return [];
  const a = c.map(x => x / c[0]);
  let z = Array.from({ length: n }, (_, k) => ({ re: 0.4 * Math.cos(2.3 * k + 0.5) * 10, im: 0.9 * Math.sin(2.3 * k + 0.5) * 10 }));
  const cm = (x, y) => ({ re: x.re * y.re - x.im * y.im, im: x.re * y.im + x.im * y.re });
  const cd = (x, y) => { const q = y.re * y.re + y.im * y.im; return { re: (x.re * y.re + x.im * y.im) / q, im: (x.im * y.re - x.re * y.im) / q }; };
  for (let it = 0; it < 2000; it++) {
    let moved = 0;
    z = z.map((zi, i) => {
      let p = { re: 1, im: 0 };
      for (let k = 1; k <= n; k++) p = { re: cm(p, zi).re + a[k], im: cm(p, zi).im };
      let q = { re: 1, im: 0 };
      z.forEach((zj, j) => { if (j !== i) q = cm(q, { re: zi.re - zj.re, im: zi.im - zj.im }); });
      const step = cd(p, q); moved = Math.max(moved, Math.hypot(step.re, step.im) / (1 + Math.hypot(zi.re, zi.im)));
      return { re: zi.re - step.re, im: zi.im - step.im };
    });
    if (moved < 1e-14) break;
  }
  return z;
}
// K (num, den) as elements: gain, integrators, real and complex zeros and poles.
function decompose(num, den) {
  const els = [];
  const lowest = c => { for (let i = c.length - 1; i >= 0; i--) if (c[i] !== 0) return [c[i], c.length - 1 - i]; return [0, 0]; };
  const [n0, nz] = lowest(num), [d0, dz] = lowest(den);
  els.push({ kind: "gain", values: { k: n0 / d0 } });
  for (let i = nz; i < dz; i++) els.push({ kind: "integrator", values: {} });
  const factors = (rs, real, pair) => {
    const used = new Array(rs.length).fill(false);
    rs.forEach((r, i) => {
      if (used[i] || Math.hypot(r.re, r.im) < 1e-12) return;
      used[i] = true;
      if (Math.abs(r.im) < 1e-7 * Math.max(1, Math.abs(r.re))) { els.push(real(-r.re)); return; }
      const j = rs.findIndex((o, k) => !used[k] && Math.abs(o.re - r.re) < 1e-6 * Math.abs(r.re) + 1e-9 && Math.abs(o.im + r.im) < 1e-6 * Math.abs(r.im) + 1e-9);
      if (j >= 0) used[j] = true;
      const wn = Math.hypot(r.re, r.im);
      els.push(pair(wn, -r.re / wn));
    });
  };
  factors(roots(num), z => ({ kind: "zero", values: { z } }), (wn, zeta) => ({ kind: "czeros", values: { wn, zeta } }));
  factors(roots(den), p => ({ kind: "pole", values: { p } }), (wn, zeta) => ({ kind: "cpoles", values: { wn, zeta } }));
  return els;
}

// The server's secret of this start, from the URL `qft serve` printed (/?token=...): every API
// request carries it, and the server refuses requests without it.
const TOKEN = new URLSearchParams(location.search).get("token") || "";
async function api(path, body) {
  const headers = { "X-Qft-Token": TOKEN };
  const init = body === undefined ? { headers }
    : { method: "POST", headers: { ...headers, "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const r = await fetch(path, init);
  const answer = await r.json().catch(() => ({ error: `HTTP ${r.status}` }));
  if (!r.ok) throw Object.assign(new Error(answer.error || `HTTP ${r.status}`), { answer });
  return answer;
}
function design() {
  const [num, den] = compose(state.elements);
  return { controller: { num, den }, prefilter: state.prefilter, specs: session.design.specs };
}

// --- drawing ---------------------------------------------------------------
const NS = "http://www.w3.org/2000/svg";
function node(parent, tag, attrs, text) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  parent.appendChild(e); return e;
}
function axes(svg, box, xr, yr, xlog, xlabel, ylabel) {
  const [x0, y0, w, h] = box;
  const sx = v => x0 + w * ((xlog ? Math.log10(v) : v) - xr[0]) / (xr[1] - xr[0]);
  const sy = v => y0 + h * (1 - (v - yr[0]) / (yr[1] - yr[0]));
  node(svg, "rect", { x: x0, y: y0, width: w, height: h, fill: "none", stroke: "#999" });
  const ticks = (lo, hi, n) => { const s = Math.pow(10, Math.floor(Math.log10((hi - lo) / n))); const st = [1, 2, 5, 10].map(m => m * s).find(m => (hi - lo) / m <= n);
    const t = []; for (let v = Math.ceil(lo / st) * st; v <= hi + 1e-9; v += st) t.push(+v.toFixed(10)); return t; };
  for (const v of xlog ? [...Array(xr[1] - xr[0] + 1).keys()].map(i => i + xr[0]) : ticks(xr[0], xr[1], 8)) {
    const x = x0 + w * (v - xr[0]) / (xr[1] - xr[0]);
    node(svg, "line", { x1: x, x2: x, y1: y0, y2: y0 + h, stroke: "#eee" });
    node(svg, "text", { x, y: y0 + h + 13, "text-anchor": "middle" }, xlog ? `1e${v}` : v);
  }
  for (const v of ticks(yr[0], yr[1], 6)) {
    node(svg, "line", { x1: x0, x2: x0 + w, y1: sy(v), y2: sy(v), stroke: "#eee" });
    node(svg, "text", { x: x0 - 4, y: sy(v) + 4, "text-anchor": "end" }, v);
  }
  node(svg, "text", { x: x0 + w / 2, y: y0 + h + 27, "text-anchor": "middle" }, xlabel);
  node(svg, "text", { x: 12, y: y0 + h / 2, transform: `rotate(-90 12 ${y0 + h / 2})`, "text-anchor": "middle" }, ylabel);
  return { sx, sy, clip: (x, y) => x >= x0 && x <= x0 + w && y >= y0 && y <= y0 + h };
}
const path = (pts, s) => pts.map((p, i) => `${i ? "L" : "M"}${s.sx(p[0]).toFixed(1)},${s.sy(p[1]).toFixed(1)}`).join("");
// Clips what `svg` draws after it to the plot area `box`.
function clipTo(svg, box, id) {
  const c = node(node(svg, "defs", {}), "clipPath", { id });
  node(c, "rect", { x: box[0], y: box[1], width: box[2], height: box[3] });
  return node(svg, "g", { "clip-path": `url(#${id})` });
}
const NICHOLS = { box: [50, 10, 575, 470], x: [-360, 0], y: [-40, 120] };
function drawNichols(loop) {
  const svg = $("nichols"); svg.replaceChildren();
  const s = axes(svg, NICHOLS.box, NICHOLS.x, NICHOLS.y, false, "open-loop phase (deg)", "open-loop gain (dB)");
  const area = clipTo(svg, NICHOLS.box, "nichols-area");
  const dots = (pts, color, r, cls) => { const g = node(area, "g", { fill: color, class: cls });
    for (const [p, gdb] of pts) { const x = s.sx(p), y = s.sy(gdb); if (s.clip(x, y)) node(g, "circle", { cx: x, cy: y, r }); } };
  session.chart.templates.forEach((t, i) => {
    node(area, "path", { d: path(loop.templates[i], s) + "Z", fill: COLORS[i % 10], "fill-opacity": 0.18, stroke: COLORS[i % 10], class: "template" });
    dots(t.bound, COLORS[i % 10], 1.3, "bound");
  });
  dots(session.chart.u_contour, "#000", 1.3, "u-contour");
  node(area, "path", { d: path(loop.curve, s), fill: "none", stroke: "#000", "stroke-width": 1.6, id: "loop" });
  loop.marks.forEach((m, i) => {
    node(svg, "circle", { cx: s.sx(m[0]), cy: s.sy(m[1]), r: 4, fill: COLORS[i % 10], stroke: "#000", class: "mark" });
    node(svg, "text", { x: s.sx(m[0]) + 6, y: s.sy(m[1]) - 4 }, session.chart.templates[i].w);
  });
}
function drawPlot(id, series, xr, yr, xlog, xl, yl) {
  const svg = $(id); svg.replaceChildren();
  const box = [48, 8, 340, 214], s = axes(svg, box, xr, yr, xlog, xl, yl), area = clipTo(svg, box, `${id}-area`);
  series.forEach(([pts, color, dash]) => {
    node(area, "path", { d: path(pts, s), fill: "none", stroke: color, "stroke-dasharray": dash || "", "stroke-width": 1.4 });
  });
}
function drawResponse(r) {
  const zip = (x, y) => x.map((v, i) => [v, y[i]]), lw = r.w;
  drawPlot("bode", [[zip(lw, r.bu_db), "#d62728", "4 3"], [zip(lw, r.bl_db), "#d62728", "4 3"], [zip(lw, r.t_db), "#999"], [zip(lw, r.ft_db), "#1f77b4"]],
    [-2, 3], [-60, 10], true, "rad/s (nominal |T| grey, |F T| blue, Bu/Bl red)", "dB");
  const top = Math.max(1200, ...r.force) * 1.05;
  drawPlot("step", [[zip(r.t, r.force), "#1f77b4"]], [0, 3], [Math.min(0, ...r.force), top], false, "t (s), 1000 N reference step", "F (N)");
}

// --- the spec table --------------------------------------------------------
function fmt(x) { return Math.abs(x) >= 1e4 || (Math.abs(x) < 1e-3 && x !== 0) ? x.toExponential(3) : x.toFixed(4); }
function specRows(a) {
  const minOf = f => Math.min(...a.frequencies.map((_, i) => f(i)));
  const rows = [
    ["robust tracking: spread of |T| <= |Bu| - |Bl| (dB, least margin)", minOf(i => a.allowed_db[i] - a.spread_db[i]), a.tracking_met, "", ""],
    ["|F T| of every plant within [Bl, Bu] (dB, least margin)", minOf(i => Math.min(a.upper_db[i] - a.pf_max_db[i], a.pf_min_db[i] - a.lower_db[i])), a.within_bounds, "", ""],
    [`M bound: max |T| <= M, a stability margin (at ${fmt(a.worst_m_frequency)} rad/s)`, a.m_bound - a.worst_m, a.m_bound_met, a.worst_m, a.m_bound],
    ["closed loops stable (plants with an unstable one)", -a.unstable_plants, a.unstable_plants === 0, a.unstable_plants, 0],
  ];
  for (const key of ["sensitivity", "input_disturbance", "control_effort"]) {
    const r = a[key]; if (!r) continue;
    rows.push([`${key.replace("_", " ")} (at ${fmt(r.frequency)} rad/s)`, r.limit_at_worst - r.worst, r.met, r.worst, r.limit_at_worst]);
  }
  return rows;
}
function drawSpecs(a) {
  const body = $("spec-table").querySelector("tbody"); body.replaceChildren();
  for (const [name, margin, met, worst, limit] of specRows(a)) {
    const tr = document.createElement("tr"); tr.className = met ? "met" : "unmet";
    for (const text of [name, worst === "" ? "" : fmt(worst), limit === "" ? "" : fmt(limit), fmt(margin), met ? "met" : "NOT MET"]) {
      const td = document.createElement("td"); td.textContent = text; tr.appendChild(td);
    }
    tr.lastChild.className = "verdict"; body.appendChild(tr);
  }
  const c = a.crossover_rad_s, b = a.bandwidth_rad_s;
  $("analysis-note").textContent = `${a.plants} plants, ${a.dense} dense frequencies; crossover ${c ? fmt(c) : "none"} rad/s, bandwidth ${b ? fmt(b) : "none"} rad/s.`;
}

// --- the element list ------------------------------------------------------
function tfText(name, c) { return `${name}: num [${c.num.map(fmt).join(", ")}], den [${c.den.map(fmt).join(", ")}]`; }
function drawElements() {
  const box = $("elements"); box.replaceChildren();
  state.elements.forEach((e, i) => {
    const row = document.createElement("div"); row.className = "element"; row.dataset.element = i;
    const label = document.createElement("span"); label.className = "kind"; label.textContent = KINDS[e.kind].label; row.appendChild(label);
    for (const p of KINDS[e.kind].params) {
      const input = document.createElement("input"); input.type = "number"; input.step = "any"; input.name = p;
      input.value = +e.values[p].toPrecision(6); input.title = p;
      input.addEventListener("change", () => {
        const v = Number(input.value);
        if (input.value.trim() === "" || !Number.isFinite(v) || (p === "k" ? v === 0 : v <= 0)) {
          status(`${p} must be a finite number ${p === "k" ? "other than 0" : "greater than 0"}`, true);
          input.value = e.values[p]; return;
        }
        edit(s => { s.elements[i].values[p] = v; });
      });
      const l = document.createElement("label"); l.textContent = p + " "; l.appendChild(input); row.appendChild(l);
    }
    const rm = document.createElement("button"); rm.textContent = "remove";
    rm.addEventListener("click", () => edit(s => { s.elements.splice(i, 1); })); row.appendChild(rm);
    box.appendChild(row);
  });
  const d = design();
  $("k-text").textContent = tfText("K(s)", d.controller);
  $("f-text").textContent = tfText("F(s)", d.prefilter);
}

// --- edits, undo, and the live analysis ------------------------------------
const copy = s => JSON.parse(JSON.stringify(s));
function edit(change) {
  undo.push(copy(state)); redo.length = 0;
  change(state);
  refresh();
}
function restore(from, to) { if (!from.length) return; to.push(copy(state)); state = from.pop(); refresh(); }
let timer = null;
function refresh() {
  drawElements();
  const mine = ++sequence;
  document.body.dataset.state = "busy";
  api("/api/loop", design()).then(loop => { if (mine === sequence) drawNichols(loop); }).catch(e => status(e.message, true));
  clearTimeout(timer);
  timer = setTimeout(async () => {
    try {
      const t0 = performance.now();
      const [a, r] = await Promise.all([api("/api/analyze", design()), api("/api/response", design())]);
      if (mine !== sequence) return;
      drawSpecs(a); drawResponse(r);
      const met = a.tracking_met && a.within_bounds && a.m_bound_met && a.unstable_plants === 0 && ["sensitivity", "input_disturbance", "control_effort"].every(k => !a[k] || a[k].met);
      status(`analysed ${a.plants} plants in ${((performance.now() - t0) / 1000).toFixed(2)} s: ${met ? "every spec met" : "a spec is not met"}`, false);
      document.body.dataset.state = "ready"; document.body.dataset.met = met;
    } catch (e) { if (mine === sequence) { status(e.message, true); document.body.dataset.state = "error"; } }
  }, 120);
}

// Dragging the loop vertically multiplies the gain.
function dragGain() {
  const svg = $("nichols"); let start = null;
  const y = ev => { const r = svg.getBoundingClientRect(); return (ev.clientY - r.top) * 520 / r.height; };
  svg.addEventListener("pointerdown", ev => { start = { y: y(ev), k: null }; svg.setPointerCapture(ev.pointerId); });
  svg.addEventListener("pointermove", ev => {
    if (!start) return;
    const ddb = -(y(ev) - start.y) * (NICHOLS.y[1] - NICHOLS.y[0]) / NICHOLS.box[3];
    if (Math.abs(ddb) < 0.2) return;
    let g = state.elements.findIndex(e => e.kind === "gain");
    if (start.k === null) { undo.push(copy(state)); redo.length = 0; if (g < 0) { state.elements.unshift({ kind: "gain", values: { k: 1 } }); g = 0; } start.k = state.elements[g].values.k; }
    state.elements[g].values.k = start.k * Math.pow(10, ddb / 20);
    refresh();
  });
  svg.addEventListener("pointerup", () => { start = null; });
}

async function main() {
  session = await api("/api/session");
  state = { elements: decompose(session.design.controller.num, session.design.controller.den), prefilter: session.design.prefilter };
  $("undo").onclick = () => restore(undo, redo);
  $("redo").onclick = () => restore(redo, undo);
  document.addEventListener("keydown", ev => { if (ev.ctrlKey && ev.key === "z") restore(undo, redo); if (ev.ctrlKey && ev.key === "y") restore(redo, undo); });
  $("add").onclick = () => edit(s => { const kind = $("add-kind").value; const values = {};
    for (const p of KINDS[kind].params) values[p] = DEFAULTS[p]; s.elements.push({ kind, values }); });
  $("auto").onclick = async () => {
    status("designing (the engine over 3^10 plants) ...");
    try {
      const r = await api("/api/design", {});
      edit(s => { s.elements = decompose(r.design.controller.num, r.design.controller.den); s.prefilter = r.design.prefilter; });
      status(`designed: structure ${r.outcome.structure}, cost ${fmt(r.outcome.cost)} V/N`);
    } catch (e) { status(`no design: ${e.message}`, true); }
  };
  $("fit").onclick = async () => {
    try { const r = await api("/api/prefilter", design()); edit(s => { s.prefilter = r.prefilter; }); status(`prefilter of order ${r.order} fitted`); }
    catch (e) { status(`no prefilter: ${e.message}`, true); }
  };
  $("export").onclick = async () => {
    try {
      const path = `/api/export?folder=${encodeURIComponent($("folder").value)}`;
      // An existing folder is replaced only when asked (409 otherwise).
      const r = await api(path, design()).catch(e => {
        if (e.answer && e.answer.exists && confirm(`${e.message}\n\nReplace it?`)) return api(`${path}&overwrite=true`, design());
        throw e;
      });
      status(`exported ${r.paths.length} files: ${r.paths.map(p => p.split("/").pop()).join(", ")}`);
      document.body.dataset.exported = r.paths.join("\n");
    } catch (e) { status(`export failed: ${e.message}`, true); }
  };
  dragGain();
  refresh();
}
main().catch(e => status(e.message, true));
