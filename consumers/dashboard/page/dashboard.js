// hipode-dashboard's page: draws the state the server sends (GET /api/state, then every change as
// a Server-Sent Event "state" on /events). Every text from the bus is set as text, never as HTML.
"use strict";

const SVG = "http://www.w3.org/2000/svg";
const AUGMENTED_COLOURS = ["#d62728", "#ff7f0e", "#e377c2", "#8c564b", "#bcbd22", "#ad1457"];
const REAL_COLOURS = ["#1f77b4", "#17becf", "#2ca02c", "#9467bd", "#7f7f7f", "#00695c"];

function el(tag, attrs, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined && text !== null) e.textContent = String(text);
  return e;
}
function svg(tag, attrs, text) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined && text !== null) e.textContent = String(text);
  return e;
}
function fmt(v, digits) {
  if (v === null || v === undefined || (typeof v === "number" && !isFinite(v))) return "-";
  if (typeof v !== "number") return String(v);
  if (Number.isInteger(v) && Math.abs(v) >= 1000) return v.toLocaleString("en-US");
  return v.toFixed(digits === undefined ? 1 : digits);
}
function rate(v) { return v === null || v === undefined ? "" : fmt(v, 0) + "/s"; }

function fillTable(table, headers, rows) {
  const thead = table.tHead, tbody = table.tBodies[0];
  thead.replaceChildren();
  const hr = el("tr");
  for (const h of headers) hr.appendChild(el("th", {}, h));
  thead.appendChild(hr);
  tbody.replaceChildren(...rows);
}
function row(cells, attrs) {
  const tr = el("tr", attrs);
  for (const c of cells) {
    if (c instanceof Node) { const td = el("td"); td.appendChild(c); tr.appendChild(td); }
    else if (c && typeof c === "object") tr.appendChild(el("td", c.attrs || {}, c.text));
    else tr.appendChild(el("td", {}, c));
  }
  return tr;
}

// ---- the pipeline graph ----------------------------------------------------------------------

// How far a component is, from its own figures: [done, total] or null (no bar without figures).
function progress(c) {
  const m = c.metrics || {};
  const known = m.steps || m.train_steps || m.transitions;
  if (c.state === "done" && known) return [1, 1];  // its last figures may be a step short of the end
  if (m.step !== undefined && m.steps) return [m.step, m.steps];
  if (c.state === "running" && m.train_step !== undefined && m.train_steps && m.accepted === undefined)
    return [m.train_step, m.train_steps];
  if (m.transitions && c.role === "producer") return [c.items_out, m.transitions];
  return null;
}

function drawGraph(state) {
  const box = document.getElementById("graph");
  const comps = new Map();
  for (const c of state.components || []) comps.set(c.name, c);
  // Writers and readers seen on the streams but silent on hipode/status are nodes too.
  const edgesIn = new Map(), edgesOut = new Map();  // stream -> names
  const add = (map, k, v) => { if (!map.has(k)) map.set(k, new Set()); map.get(k).add(v); };
  for (const c of comps.values()) {
    for (const s of c.reads || []) add(edgesOut, s, c.name);
    for (const s of c.writes || []) add(edgesIn, s, c.name);
  }
  for (const s of state.streams || []) {
    for (const w of s.writers) add(edgesIn, s.name, w.name);
    for (const r of s.readers) add(edgesOut, s.name, r.name);
  }
  const streams = new Set([...(state.streams || []).map(s => s.name), ...edgesIn.keys(), ...edgesOut.keys()]);
  const nodes = new Set(comps.keys());
  for (const set of [...edgesIn.values(), ...edgesOut.values()]) for (const n of set) nodes.add(n);
  // Layers: a node one past the streams it reads; a stream one past its writers.
  const layer = new Map();
  for (const n of nodes) layer.set("c:" + n, 0);
  for (const s of streams) layer.set("s:" + s, 1);
  for (let pass = 0; pass < 12; ++pass) {
    let changed = false;
    for (const s of streams) {
      let l = 1;
      for (const w of edgesIn.get(s) || []) l = Math.max(l, layer.get("c:" + w) + 1);
      if (l !== layer.get("s:" + s) && l < 30) { layer.set("s:" + s, l); changed = true; }
      for (const r of edgesOut.get(s) || []) {
        const want = layer.get("s:" + s) + 1;
        if (layer.get("c:" + r) < want && want < 30) { layer.set("c:" + r, want); changed = true; }
      }
    }
    if (!changed) break;
  }
  const columns = new Map();
  for (const [key, l] of layer) { if (!columns.has(l)) columns.set(l, []); columns.get(l).push(key); }
  const W = 190, H = 74, GAPX = 44, GAPY = 16;
  let maxRows = 0;
  for (const keys of columns.values()) { keys.sort(); maxRows = Math.max(maxRows, keys.length); }
  const nCols = Math.max(...columns.keys(), 0) + 1;
  const width = nCols * (W + GAPX) + 20, height = Math.max(1, maxRows) * (H + GAPY) + 20;
  const pos = new Map();
  for (const [l, keys] of columns) {
    const offset = (maxRows - keys.length) * (H + GAPY) / 2;
    keys.forEach((k, i) => pos.set(k, { x: 10 + l * (W + GAPX), y: 10 + offset + i * (H + GAPY) }));
  }
  const g = svg("svg", { width, height, viewBox: `0 0 ${width} ${height}`, role: "img", "aria-label": "pipeline graph" });
  const edge = (a, b) => {
    const p = pos.get(a), q = pos.get(b);
    if (!p || !q) return;
    const x1 = p.x + W, y1 = p.y + H / 2, x2 = q.x, y2 = q.y + H / 2, mx = (x1 + x2) / 2;
    g.appendChild(svg("path", { class: "edge", d: `M${x1},${y1} C${mx},${y1} ${mx},${y2} ${x2},${y2}` }));
  };
  for (const [s, ws] of edgesIn) for (const w of ws) edge("c:" + w, "s:" + s);
  for (const [s, rs] of edgesOut) for (const r of rs) edge("s:" + s, "c:" + r);
  const streamInfo = new Map((state.streams || []).map(s => [s.name, s]));
  for (const s of streams) {
    const p = pos.get("s:" + s), info = streamInfo.get(s);
    const n = svg("g", { "data-stream": s, transform: `translate(${p.x},${p.y})` });
    n.appendChild(svg("rect", { class: "stream-node", width: W, height: H, rx: 30 }));
    n.appendChild(svg("text", { x: W / 2, y: 22, "text-anchor": "middle", "font-weight": "bold", "font-size": 13 }, "stream " + s));
    if (info) {
      const done = info.writers.filter(w => w.state === "complete").length;
      n.appendChild(svg("text", { x: W / 2, y: 40, "text-anchor": "middle", "font-size": 11 },
                        `${fmt(info.transitions, 0)} transitions ${rate(info.per_s)}`));
      n.appendChild(svg("text", { x: W / 2, y: 56, "text-anchor": "middle", "font-size": 11 },
                        `${done}/${info.writers.length} writers complete`));
    }
    g.appendChild(n);
  }
  for (const name of nodes) {
    const p = pos.get("c:" + name), c = comps.get(name);
    const st = c ? c.state : "unknown";
    const n = svg("g", { "data-stage": name, "data-state": st, transform: `translate(${p.x},${p.y})` });
    n.appendChild(svg("rect", { class: "state-" + st, width: W, height: H, rx: 6, "stroke-width": 1.5 }));
    const label = name.length > 27 ? name.slice(0, 13) + "…" + name.slice(-13) : name;
    n.appendChild(svg("text", { x: 8, y: 17, "font-weight": "bold", "font-size": 12 }, label));
    n.appendChild(svg("text", { x: 8, y: 32, "font-size": 10.5, fill: "#444" },
                      c ? `${c.role} · ${c.vendor} · ${st}` : "seen on a stream only"));
    if (c) {
      const io = [], live = c.state === "running";  // a rate of a stage that ended says nothing
      if (c.items_in || c.in_per_s) io.push(`in ${fmt(c.items_in, 0)} ${live ? rate(c.in_per_s) : ""}`);
      if (c.items_out || c.out_per_s) io.push(`out ${fmt(c.items_out, 0)} ${live ? rate(c.out_per_s) : ""}`);
      n.appendChild(svg("text", { x: 8, y: 46, "font-size": 10.5 }, io.join("  ")));
      const pr = progress(c);
      if (pr) {
        const f = Math.max(0, Math.min(1, pr[0] / pr[1]));
        n.appendChild(svg("rect", { x: 8, y: 54, width: W - 60, height: 9, fill: "#eceff1", stroke: "#90a4ae" }));
        n.appendChild(svg("rect", { x: 8, y: 54, width: (W - 60) * f, height: 9, fill: "#42a5f5", "data-progress": f.toFixed(3) }));
        n.appendChild(svg("text", { x: W - 46, y: 63, "font-size": 10 }, Math.round(100 * f) + "%"));
      }
      n.appendChild(svg("title", {}, c.detail || ""));
    }
    g.appendChild(n);
  }
  box.replaceChildren(g);
}

// ---- the score chart -------------------------------------------------------------------------

// series: [{label, augmented, points: [[x, y]], band: [[x, lo, hi]] (optional)}]
function drawChart(box, series, xLabel) {
  const W = 820, H = 340, L = 56, R = 260, T = 14, B = 44;
  const all = [];
  for (const s of series) { for (const p of s.points) all.push(p); for (const b of s.band || []) { all.push([b[0], b[1]]); all.push([b[0], b[2]]); } }
  const g = svg("svg", { width: W, height: H, viewBox: `0 0 ${W} ${H}`, role: "img", "aria-label": "learner scores" });
  if (!all.length) {
    g.appendChild(svg("text", { x: L, y: H / 2, "font-size": 13, fill: "#777" }, "no evaluation yet"));
    box.replaceChildren(g);
    return;
  }
  const xs = all.map(p => p[0]).filter(isFinite), ys = all.map(p => p[1]).filter(v => v !== null && isFinite(v));
  const x0 = 0, x1 = Math.max(1, ...xs);
  let y0 = Math.min(0, ...ys), y1 = Math.max(10, ...ys);
  y1 += (y1 - y0) * 0.05;
  const X = x => L + (x - x0) / (x1 - x0) * (W - L - R), Y = y => T + (1 - (y - y0) / (y1 - y0)) * (H - T - B);
  // Ticks at round numbers: 1, 2 or 5 times a power of ten, about five of them.
  const niceStep = span => { const p = Math.pow(10, Math.floor(Math.log10(span / 5))); const f = span / 5 / p;
                             return p * (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10); };
  const yStep = niceStep(y1 - y0), xStep = niceStep(x1 - x0);
  for (let yv = Math.ceil(y0 / yStep) * yStep; yv <= y1; yv += yStep) {
    g.appendChild(svg("line", { class: "grid", x1: L, x2: W - R, y1: Y(yv), y2: Y(yv) }));
    g.appendChild(svg("text", { x: L - 6, y: Y(yv) + 4, "text-anchor": "end", "font-size": 10 }, fmt(yv, yStep < 1 ? 1 : 0)));
  }
  for (let xv = 0; xv <= x1; xv += xStep)
    g.appendChild(svg("text", { x: X(xv), y: H - B + 16, "text-anchor": "middle", "font-size": 10 }, fmt(Math.round(xv), 0)));
  g.appendChild(svg("line", { class: "axis", x1: L, x2: L, y1: T, y2: H - B }));
  g.appendChild(svg("line", { class: "axis", x1: L, x2: W - R, y1: H - B, y2: H - B }));
  g.appendChild(svg("text", { x: (L + W - R) / 2, y: H - 6, "text-anchor": "middle", "font-size": 11 }, xLabel));
  g.appendChild(svg("text", { x: 12, y: (T + H - B) / 2, "font-size": 11, transform: `rotate(-90 12 ${(T + H - B) / 2})`, "text-anchor": "middle" }, "normalized score"));
  let nAug = 0, nReal = 0;
  series.forEach((s, i) => {
    const colour = s.augmented ? AUGMENTED_COLOURS[nAug++ % AUGMENTED_COLOURS.length] : REAL_COLOURS[nReal++ % REAL_COLOURS.length];
    s.colour = colour;
    if (s.band && s.band.length) {
      const upper = s.band.map(b => `${X(b[0])},${Y(b[2])}`), lower = s.band.slice().reverse().map(b => `${X(b[0])},${Y(b[1])}`);
      g.appendChild(svg("polygon", { points: upper.concat(lower).join(" "), fill: colour, "fill-opacity": 0.15, stroke: "none" }));
    }
    const pts = s.points.filter(p => p[1] !== null).map(p => `${X(p[0])},${Y(p[1])}`).join(" ");
    g.appendChild(svg("polyline", { points: pts, fill: "none", stroke: colour, "stroke-width": 2,
                                    "stroke-dasharray": s.augmented ? "" : "6 4", "data-series": s.label }));
    for (const p of s.points) if (p[1] !== null) g.appendChild(svg("circle", { cx: X(p[0]), cy: Y(p[1]), r: 2.5, fill: colour }));
    const ly = T + 8 + i * 18;
    g.appendChild(svg("line", { x1: W - R + 12, x2: W - R + 40, y1: ly, y2: ly, stroke: colour, "stroke-width": 2.5,
                                "stroke-dasharray": s.augmented ? "" : "6 4" }));
    const label = s.label.length > 34 ? s.label.slice(0, 16) + "…" + s.label.slice(-16) : s.label;
    g.appendChild(svg("text", { x: W - R + 46, y: ly + 4, "font-size": 11 }, label));
  });
  box.replaceChildren(g);
}

// ---- live state ------------------------------------------------------------------------------

function drawLive(state) {
  drawGraph(state);
  const learners = state.learners || [];
  drawChart(document.getElementById("chart"), learners.map(l => ({ label: l.name, augmented: l.augmented, points: l.points })),
            "gradient step");
  fillTable(document.getElementById("learners"),
            ["learner", "algorithm", "data", "step", "score", "best", "return", "real seen", "synthetic seen"],
            learners.map(l => row([l.name, l.algorithm, l.augmented ? "real + synthetic" : "real only", fmt(l.step, 0),
                                   { text: fmt(l.score), attrs: { "data-score": l.score === null ? "" : String(l.score) } },
                                   fmt(l.best), fmt(l.return_mean) + " ± " + fmt(l.return_std), fmt(l.real_seen, 0),
                                   fmt(l.synthetic_seen, 0)],
                                  { "data-learner": l.name })));
  const augmenters = (state.components || []).filter(c => c.role === "augmenter");
  fillTable(document.getElementById("augmenters"),
            ["augmenter", "vendor", "state", "training", "candidates", "accepted", "rejected", "acceptance", "value lift", "published"],
            augmenters.map(c => {
              const m = c.metrics || {};
              const training = m.train_steps ? `${fmt(m.train_step, 0)}/${fmt(m.train_steps, 0)}` : "-";
              return row([c.name, c.vendor, c.state, training, fmt(m.candidates, 0), fmt(m.accepted, 0), fmt(m.rejected, 0),
                          m.acceptance_rate === undefined ? "-" : fmt(100 * m.acceptance_rate) + "%",
                          { text: fmt(m.value_lift, 3), attrs: { "data-value-lift": String(m.value_lift) } }, fmt(c.items_out, 0)],
                         { "data-augmenter": c.name });
            }));
  fillTable(document.getElementById("streams"),
            ["stream", "dataset", "writers complete", "batches", "transitions", "rate", "resent", "repaired", "rejected", "readers complete", "readers"],
            (state.streams || []).map(s => {
              const done = s.writers.filter(w => w.state === "complete").length;
              const readersDone = s.readers.filter(r => r.complete).length;
              const names = s.readers.map(r => r.name + (r.complete ? " ✓" : r.missing ? ` (${r.missing} missing)` : "")).join(", ");
              const problems = s.writers.filter(w => w.state === "aborted" || w.state === "silent")
                                        .map(w => `${w.name}: ${w.state}${w.reason ? " (" + w.reason + ")" : ""}`);
              return row([s.name, s.description ? s.description.dataset : "-", `${done}/${s.writers.length}`, fmt(s.batches, 0),
                          fmt(s.transitions, 0), rate(s.per_s), fmt(s.resent, 0), fmt(s.repaired, 0),
                          { text: fmt(s.rejected, 0), attrs: { "data-rejected": String(s.rejected) } }, `${readersDone}/${s.readers.length}`,
                          { text: names + (problems.length ? "; " + problems.join("; ") : ""), attrs: { class: "text" } }],
                         { "data-stream-row": s.name });
            }));
}

// ---- a finished run or an experiment's results ------------------------------------------------

function drawRun(state) {
  document.getElementById("pipeline-section").hidden = !(state.components && state.components.length);
  if (state.components && state.components.length) drawGraph(state);
  document.getElementById("augmenters-section").hidden = true;
  document.getElementById("streams-section").hidden = true;
  const groups = state.groups || [];
  document.getElementById("chart-hint").textContent =
      "Normalized score at each evaluation: the mean over seeds, its band ± one standard deviation (where more than one seed has the step); solid warm lines: real + synthetic data, dashed cool lines: real data only.";
  // One chart per panel (an experiment's dataset and learner), its conditions as lines.
  const panels = new Map();
  for (const gr of groups) { if (!panels.has(gr.panel)) panels.set(gr.panel, []); panels.get(gr.panel).push(gr); }
  const charts = [];
  for (const [panel, members] of panels) {
    const box = el("div", { class: "panel", "data-panel": panel });
    if (panel) box.appendChild(el("h3", {}, panel));
    const plot = el("div");
    box.appendChild(plot);
    drawChart(plot, members.map(gr => ({ label: gr.line + (gr.seeds > 1 ? ` (${gr.seeds} seeds)` : ""), augmented: gr.augmented,
                                         points: gr.mean, band: gr.seeds > 1 ? gr.band : [] })), "gradient step");
    charts.push(box);
  }
  document.getElementById("chart").replaceChildren(...charts);
  fillTable(document.getElementById("learners"),
            ["group", "data", "seeds", "last (mean ± std)", "best (mean)", "steps"],
            groups.map(gr => row([gr.label, gr.augmented ? "real + synthetic" : "real only", gr.seeds,
                                  { text: fmt(gr.last_mean) + (gr.seeds > 1 ? " ± " + fmt(gr.last_std) : ""),
                                    attrs: { "data-score": String(gr.last_mean) } },
                                  fmt(gr.best_mean), fmt(gr.steps, 0)], { "data-learner": gr.label })));
}

function draw(state) {
  document.getElementById("title").textContent = state.title || "hipode dashboard";
  const facts = [];
  if (state.mode === "live") {
    facts.push(`${state.bus || ""}`, `up ${fmt(state.uptime_s, 0)} s`, `${(state.components || []).length} components`);
  } else {
    facts.push(state.source || "", `${(state.groups || []).length} groups of runs`);
  }
  document.getElementById("facts").textContent = facts.filter(Boolean).join(" · ");
  if (state.mode === "live") drawLive(state); else drawRun(state);
  const notes = [...(state.notes || [])];
  for (const [what, n] of Object.entries(state.dropped || {})) notes.push(`${n} ${what} over the dashboard's limit were not kept`);
  document.getElementById("notes").replaceChildren(...notes.map(n => el("li", {}, n)));
  document.getElementById("notes-section").hidden = notes.length === 0;
  document.body.dataset.version = String(state.version);
}

function connect() {
  const badge = document.getElementById("connection");
  const events = new EventSource("/events");
  events.addEventListener("state", e => {
    const state = JSON.parse(e.data);
    const mode = state.mode === "live" ? "live" : "finished run";
    badge.textContent = mode;
    badge.dataset.connection = mode;
    draw(state);
  });
  events.onerror = () => { badge.textContent = "connection lost, retrying"; badge.dataset.connection = "lost"; };
}

connect();
