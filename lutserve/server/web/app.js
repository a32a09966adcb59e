// The lutserve page: the table's map, a click queries the policy, a push
// recovery simulated on the server. Plain JavaScript and canvas, nothing
// from another host.
"use strict";

const $ = (id) => document.getElementById(id);
const UNITS = { T_s0: "s", T_s1: "s", p: "m", p_x: "m", p_y: "m", cost: "(objective)", source: "" };
const SOURCE = { 0: ["table", [228, 228, 228]], 2: ["critical_line", [214, 39, 40]],
                 3: ["foothold_bound", [255, 127, 14]], 4: ["flagged_cell", [148, 103, 189]] };
const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
const M = { left: 62, right: 12, top: 12, bottom: 44 };  // the map's margins [px]
const S = { table: null, axes: {}, data: null, shape: null, dtype: null, range: null,
            plane: "sagittal", marker: null, painted: false };

function showError(e) { $("error").textContent = e && e.message ? e.message : String(e); }

function authHeaders(extra) {
  const h = Object.assign({}, extra || {});
  const token = $("token").value.trim();
  if (token) h["Authorization"] = "Bearer " + token;
  return h;
}

async function api(path, init) {
  init = init || {};
  const r = await fetch(path, Object.assign({}, init, { headers: authHeaders(init.headers) }));
  if (!r.ok && r.status !== 304) {
    throw new Error(path + ": " + r.status + " " + (await r.text()));
  }
  return r;
}

function coords(name) {
  const a = S.axes[name];
  const out = new Float64Array(a.num);
  for (let i = 0; i < a.num; i++) out[i] = a.min + (a.max - a.min) * i / (a.num - 1);
  return out;
}

function planeAxes() { return S.plane === "sagittal" ? ["x", "xdot"] : ["y", "ydot"]; }

function colour(t) {  // viridis-like, t in [0, 1]
  const k = Math.min(Math.max(t, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(k), VIRIDIS.length - 2);
  const f = k - i;
  return VIRIDIS[i].map((c, j) => Math.round(c + f * (VIRIDIS[i + 1][j] - c)));
}

function buildControls() {
  const t = S.table;
  for (const a of t.axes) S.axes[a.name] = a;
  const is3d = t.kind === "3d";
  $("title").textContent = `${t.path}: ${is3d ? "3-D" : "2-D"} table over ` +
    t.axes.map((a) => `${a.name} (${a.num})`).join(", ") + `, live: ${t.live}` +
    `, time shift: ${t.time_shift ? "on" : "off"}`;
  const fields = is3d ? ["T_s0", "T_s1", "p_x", "p_y", "cost", "source"]
                      : ["T_s0", "T_s1", "p", "cost", "source"];
  $("field").innerHTML = fields.map((f) => `<option value="${f}">${f}</option>`).join("");
  for (const id of ["plane-label", "stance-label", "accel-y-label"]) $(id).hidden = !is3d;
  buildSliders();
  buildCommands();
  $("table-info").textContent = JSON.stringify({ table_hash: t.table_hash, params: t.params,
    grid: t.grid, provenance: t.provenance, lutgen_version: t.lutgen_version }, null, 1);
}

function buildSliders() {
  const pair = planeAxes();
  const box = $("sliders");
  box.innerHTML = "";
  for (const a of S.table.axes) {
    if (pair.includes(a.name)) continue;
    const label = document.createElement("label");
    label.innerHTML = `${a.name} <span id="val-${a.name}"></span><br>` +
      `<input type="range" id="idx-${a.name}" min="0" max="${a.num - 1}" step="1">`;
    box.appendChild(label);
    const input = label.querySelector("input");
    input.dataset.set = "0";  // the server picks the nominal slice until moved
    input.addEventListener("input", () => { input.dataset.set = "1"; sliderText(a.name); });
    input.addEventListener("change", () => loadMap().catch(showError));
  }
}

// a quantity's name with its units; none for a dimensionless one (units "1": mu)
function named(name, units) { return units === "1" ? name : `${name} [${units}]`; }

// an input per command a query may give (the table's own when left empty)
function buildCommands() {
  const box = $("commands");
  box.innerHTML = "";
  for (const c of S.table.commands) {
    const label = document.createElement("label");
    label.textContent = `${named(c.name, c.units)} `;
    label.title = c.meaning;
    const input = document.createElement("input");
    Object.assign(input, { id: c.name, type: "number", step: "any", placeholder: "table's own" });
    label.appendChild(input);
    box.appendChild(label);
  }
}

function sliderText(name) {
  const v = coords(name)[Number($("idx-" + name).value)];
  const u = S.axes[name].units;
  $("val-" + name).textContent = `= ${v.toFixed(3)}${u === "1" ? "" : " " + u}`;
}

function fixedCoordinate(name) { return coords(name)[Number($("idx-" + name).value)]; }

async function loadMap() {
  const field = $("field").value;
  const q = new URLSearchParams({ plane: S.plane });
  for (const input of document.querySelectorAll("#sliders input")) {
    if (input.dataset.set === "1") q.set(input.id.slice(4), input.value);
  }
  const r = await api(`/v1/table/field/${field}?${q}`);
  S.shape = r.headers.get("X-Shape").split(",").map(Number);
  S.dtype = r.headers.get("X-Dtype");
  for (const kv of (r.headers.get("X-Fixed") || "").split(",").filter(Boolean)) {
    const [name, idx] = kv.split("=");
    $("idx-" + name).value = idx;
    sliderText(name);
  }
  const buf = await r.arrayBuffer();
  S.data = S.dtype === "uint8" ? new Uint8Array(buf) : new Float32Array(buf);
  S.field = field;
  let lo = Infinity, hi = -Infinity;
  if (S.dtype !== "uint8") {
    for (const v of S.data) { if (v < lo) lo = v; if (v > hi) hi = v; }
    if (!(hi > lo)) hi = lo + 1e-9;
  }
  S.range = [lo, hi];
  draw();
  drawColourbar();
  if (!S.painted) {
    S.painted = true;
    const map = $("map");
    map.dataset.paintMs = performance.now().toFixed(1);
    map.dataset.ready = "1";
  }
}

function plotBox() {
  const c = $("map");
  return { x0: M.left, y0: M.top, w: c.width - M.left - M.right, h: c.height - M.top - M.bottom };
}

function draw() {
  const c = $("map"), ctx = c.getContext("2d"), b = plotBox();
  ctx.clearRect(0, 0, c.width, c.height);
  const [na, nb] = S.shape;
  const img = new ImageData(na, nb);
  for (let i = 0; i < na; i++) {
    for (let j = 0; j < nb; j++) {
      const v = S.data[i * nb + j];
      const rgb = S.dtype === "uint8" ? (SOURCE[v] || [[0], [0, 0, 0]])[1]
                                      : colour((v - S.range[0]) / (S.range[1] - S.range[0]));
      const o = 4 * ((nb - 1 - j) * na + i);  // first axis across, second up
      img.data[o] = rgb[0]; img.data[o + 1] = rgb[1]; img.data[o + 2] = rgb[2]; img.data[o + 3] = 255;
    }
  }
  const off = document.createElement("canvas");
  off.width = na; off.height = nb;
  off.getContext("2d").putImageData(img, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, b.x0, b.y0, b.w, b.h);
  drawAxes(ctx, b);
  drawCriticalLine(ctx, b);
  if (S.marker) {
    const [px, py] = toPixel(S.marker[0], S.marker[1]);
    ctx.strokeStyle = "#000"; ctx.fillStyle = "#fff"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(px, py, 5, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  }
}

function toPixel(a, v) {
  const [na, nv] = planeAxes().map((n) => S.axes[n]), b = plotBox();
  return [b.x0 + (a - na.min) / (na.max - na.min) * b.w,
          b.y0 + b.h - (v - nv.min) / (nv.max - nv.min) * b.h];
}

function ticks(lo, hi, n) {
  const out = [];
  for (let k = 0; k <= n; k++) out.push(lo + (hi - lo) * k / n);
  return out;
}

function drawAxes(ctx, b) {
  const [an, vn] = planeAxes(), A = S.axes[an], V = S.axes[vn];
  ctx.strokeStyle = "#444"; ctx.fillStyle = "#222"; ctx.lineWidth = 1;
  ctx.strokeRect(b.x0, b.y0, b.w, b.h);
  ctx.font = "12px sans-serif";
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (const t of ticks(A.min, A.max, 4)) {
    const [px] = toPixel(t, V.min);
    ctx.fillText(t.toFixed(2), px, b.y0 + b.h + 4);
  }
  ctx.fillText(named(an, A.units), b.x0 + b.w / 2, b.y0 + b.h + 22);
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (const t of ticks(V.min, V.max, 4)) {
    const [, py] = toPixel(A.min, t);
    ctx.fillText(t.toFixed(2), b.x0 - 4, py);
  }
  ctx.save(); ctx.translate(14, b.y0 + b.h / 2); ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center"; ctx.fillText(named(vn, V.units), 0, 0); ctx.restore();
}

function drawCriticalLine(ctx, b) {
  // a = -T_c * v across the plot, clipped to it
  const P = S.table.params, Tc = Math.sqrt(P.z_c / P.g);
  const [an, vn] = planeAxes(), A = S.axes[an], V = S.axes[vn];
  const v1 = Math.max(V.min, -A.max / Tc), v2 = Math.min(V.max, -A.min / Tc);
  if (!(v2 > v1)) return;
  const [x1, y1] = toPixel(-Tc * v1, v1), [x2, y2] = toPixel(-Tc * v2, v2);
  ctx.save(); ctx.beginPath(); ctx.rect(b.x0, b.y0, b.w, b.h); ctx.clip();
  ctx.setLineDash([6, 4]); ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
  ctx.beginPath(); ctx.moveTo(x1, y1); ctx.lineTo(x2, y2); ctx.stroke(); ctx.restore();
}

function drawColourbar() {
  const c = $("colorbar"), ctx = c.getContext("2d"), b = plotBox();
  ctx.clearRect(0, 0, c.width, c.height);
  ctx.font = "12px sans-serif"; ctx.fillStyle = "#222";
  if (S.dtype === "uint8") {
    let y = b.y0;
    for (const [, [name, rgb]] of Object.entries(SOURCE)) {
      ctx.fillStyle = `rgb(${rgb})`; ctx.fillRect(2, y, 14, 14);
      ctx.fillStyle = "#222"; ctx.textAlign = "left"; ctx.textBaseline = "top";
      ctx.fillText(name.replace("_", " "), 2, y + 16);
      y += 40;
    }
    return;
  }
  for (let k = 0; k < b.h; k++) {
    ctx.fillStyle = `rgb(${colour(1 - k / (b.h - 1))})`;
    ctx.fillRect(2, b.y0 + k, 16, 1);
  }
  ctx.textAlign = "left"; ctx.textBaseline = "middle";
  for (const t of ticks(0, 1, 4)) {
    const v = S.range[0] + t * (S.range[1] - S.range[0]);
    ctx.fillText(v.toPrecision(3), 22, b.y0 + (1 - t) * b.h);
  }
  ctx.save(); ctx.translate(c.width - 6, b.y0 + b.h / 2); ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center";
  ctx.fillText(`${S.field} ${UNITS[S.field] ? "[" + UNITS[S.field] + "]" : ""}`, 0, 0);
  ctx.restore();
}

function numberOrNull(id) {
  const s = $(id).value.trim();
  return s === "" ? null : Number(s);
}

async function onClick(ev) {
  const b = plotBox();
  const px = ev.offsetX, py = ev.offsetY;
  if (px < b.x0 || px > b.x0 + b.w || py < b.y0 || py > b.y0 + b.h) return;
  const [an, vn] = planeAxes(), A = S.axes[an], V = S.axes[vn];
  const a = A.min + (px - b.x0) / b.w * (A.max - A.min);
  const v = V.min + (b.y0 + b.h - py) / b.h * (V.max - V.min);
  const st = {};
  st[an] = a; st[vn] = v;
  const is3d = S.table.kind === "3d";
  if (is3d) for (const n of ["x", "xdot", "y", "ydot"]) if (!(n in st)) st[n] = fixedCoordinate(n);
  const body = { x: st.x, xdot: st.xdot, t_elapsed: numberOrNull("t_elapsed") };
  for (const c of S.table.commands) body[c.name] = numberOrNull(c.name);
  if (is3d) Object.assign(body, { y: st.y, ydot: st.ydot, stance: $("stance").value });
  const t0 = performance.now();
  const r = await api("/v1/query", { method: "POST", body: JSON.stringify(body),
                                     headers: { "Content-Type": "application/json" } });
  const plan = await r.json();
  const ms = performance.now() - t0;
  S.marker = [a, v];
  draw();
  showPlan(st, plan, ms, is3d);
}

function showPlan(st, plan, ms, is3d) {
  const el = $("plan");
  const d = el.dataset;
  for (const k of Object.keys(d)) delete d[k];
  d.x = String(st.x); d.xdot = String(st.xdot);
  if (is3d) { d.y = String(st.y); d.ydot = String(st.ydot); }
  d.t_s0 = String(plan.T_s0); d.t_s1 = String(plan.T_s1);
  if (is3d) { d.p_x = String(plan.p_x); d.p_y = String(plan.p_y); } else { d.p = String(plan.p); }
  d.source = plan.source; d.reason = plan.reason; d.ms = ms.toFixed(2);
  // one more per plan shown: two plans can take the same time to 0.01 ms
  S.shown = (S.shown || 0) + 1; d.seq = String(S.shown);
  const state = is3d ? `x ${st.x.toFixed(4)} m, xdot ${st.xdot.toFixed(4)} m/s, ` +
                       `y ${st.y.toFixed(4)} m, ydot ${st.ydot.toFixed(4)} m/s`
                     : `x ${st.x.toFixed(4)} m, xdot ${st.xdot.toFixed(4)} m/s`;
  const foot = is3d ? `p_x ${plan.p_x.toFixed(4)} m, p_y ${plan.p_y.toFixed(4)} m`
                    : `p ${plan.p.toFixed(4)} m`;
  el.innerHTML = `${state}<br>T_s0 ${plan.T_s0.toFixed(4)} s, T_s1 ${plan.T_s1.toFixed(4)} s, ` +
    `${foot}<br><span class="${plan.source}">${plan.source}` +
    `${plan.reason ? " (" + plan.reason + ")" : ""}</span>, ${ms.toFixed(1)} ms`;
}

async function onSimulate() {
  const is3d = S.table.kind === "3d";
  const body = { onset: Number($("onset").value), duration: Number($("duration").value),
                 accel: Number($("accel").value), t_end: Number($("t_end").value),
                 controller: $("controller").value };
  if (is3d) body.accel_y = Number($("accel_y").value);
  const r = await api("/v1/simulate", { method: "POST", body: JSON.stringify(body),
                                        headers: { "Content-Type": "application/json" } });
  const sim = await r.json();
  drawTrajectory(sim, is3d, body);
  const c = $("trajectory");
  c.dataset.steps = String(sim.n_steps);
  c.dataset.fell = String(sim.fell);
  $("sim-summary").textContent = `${sim.n_steps} steps, ` +
    (sim.fell ? `fell at ${sim.fall_t.toFixed(2)} s` :
     (sim.settle_time === null ? "did not settle" : `back on the gait ${sim.settle_time.toFixed(2)} s after the push`)) +
    `, ${(100 * sim.live_share).toFixed(1)}% of the plans live (${sim.controller})`;
}

function panel(ctx, box, t, series, label, push) {
  let lo = Infinity, hi = -Infinity;
  for (const s of series) for (const v of s.y) { if (v < lo) lo = v; if (v > hi) hi = v; }
  if (!(hi > lo)) { hi = lo + 1; }
  const pad = 0.05 * (hi - lo); lo -= pad; hi += pad;
  const tx = (x) => box.x0 + x / t[t.length - 1] * box.w;
  const ty = (y) => box.y0 + box.h - (y - lo) / (hi - lo) * box.h;
  ctx.strokeStyle = "#444"; ctx.lineWidth = 1; ctx.strokeRect(box.x0, box.y0, box.w, box.h);
  if (push) {
    ctx.fillStyle = "rgba(214, 39, 40, 0.15)";
    ctx.fillRect(tx(push.onset), box.y0, tx(push.onset + push.duration) - tx(push.onset), box.h);
  }
  for (const s of series) {
    ctx.strokeStyle = s.colour; ctx.lineWidth = s.width || 1.5;
    ctx.beginPath();
    s.y.forEach((v, i) => { const X = tx(t[i]), Y = ty(v); if (i) ctx.lineTo(X, Y); else ctx.moveTo(X, Y); });
    ctx.stroke();
  }
  ctx.fillStyle = "#222"; ctx.font = "12px sans-serif"; ctx.textAlign = "left";
  ctx.textBaseline = "top"; ctx.fillText(label, box.x0 + 4, box.y0 + 3);
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  ctx.fillText(hi.toFixed(2), box.x0 - 4, box.y0 + 6);
  ctx.fillText(lo.toFixed(2), box.x0 - 4, box.y0 + box.h - 6);
  return { tx, ty };
}

function drawTrajectory(sim, is3d, push) {
  const c = $("trajectory"), ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  const left = 50, w = c.width - left - 10, h = (c.height - 50) / 2;
  const top = { x0: left, y0: 8, w, h }, bottom = { x0: left, y0: 18 + h, w, h };
  const t = sim.t;
  if (is3d) {
    const p = panel(ctx, top, t, [{ y: sim.com_x, colour: "#1f77b4" }, { y: sim.foot_x, colour: "#555", width: 1 },
                                  { y: sim.com_y, colour: "#2ca02c" }, { y: sim.foot_y, colour: "#999", width: 1 }],
                    "CoM x (blue), y (green) and stance foot (grey) [m]; dots: footholds", push);
    ctx.fillStyle = "#d62728";
    for (const s of sim.steps) {
      for (const f of [s.foot_x, s.foot_y]) { ctx.beginPath(); ctx.arc(p.tx(s.t), p.ty(f), 3, 0, 2 * Math.PI); ctx.fill(); }
    }
    panel(ctx, bottom, t, [{ y: sim.com_vx, colour: "#1f77b4" }, { y: sim.com_vy, colour: "#2ca02c" }],
          "CoM velocity x, y [m/s]", push);
  } else {
    const p = panel(ctx, top, t, [{ y: sim.com, colour: "#1f77b4" }, { y: sim.foot, colour: "#555", width: 1 }],
                    "CoM (blue) and stance foot (grey) [m]; dots: footholds", push);
    ctx.fillStyle = "#d62728";
    for (const s of sim.steps) { ctx.beginPath(); ctx.arc(p.tx(s.t), p.ty(s.foot), 3, 0, 2 * Math.PI); ctx.fill(); }
    panel(ctx, bottom, t, [{ y: sim.com_v, colour: "#1f77b4" }], "CoM velocity [m/s]", push);
  }
  ctx.fillStyle = "#222"; ctx.textAlign = "center"; ctx.textBaseline = "top";
  ctx.fillText("t [s] (0 to " + t[t.length - 1].toFixed(1) + "); shaded: the push", left + w / 2, c.height - 18);
}

async function start() {  // the table, then its map (again after a token is entered)
  $("error").textContent = "";
  const r = await api("/v1/table");
  S.table = await r.json();
  buildControls();
  await loadMap();
  await simulateLimits();
}

async function simulateLimits() {  // off on this server (lutserve serve --simulate off): said
  const lim = await (await api("/v1/simulate")).json();
  $("simulate").disabled = !lim.enabled;
  if (!lim.enabled) {
    $("sim-summary").textContent = "simulations are switched off on this server " +
      "(lutserve serve --simulate off)";
  }
}

function main() {
  $("field").addEventListener("change", () => loadMap().catch(showError));
  $("plane").addEventListener("change", () => {
    S.plane = $("plane").value; S.marker = null; buildSliders(); loadMap().catch(showError);
  });
  $("map").addEventListener("click", (ev) => onClick(ev).catch(showError));
  $("simulate").addEventListener("click", () => onSimulate().catch(showError));
  $("token").addEventListener("change", () => start().catch(showError));
  start().catch(showError);
}

main();
