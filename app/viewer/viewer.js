// hexapose viewer: plans through the service's API and draws what it answers. It holds no
// kinematics of its own: the robot's shape comes from the plan's `geometry`.
"use strict";

const $ = (id) => document.getElementById(id);
const RAD = Math.PI / 180;
const LEGS = ["RF", "RM", "RR", "LR", "LM", "LF"];
const JOINTS = ["coxa", "femur", "tibia"];
const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf"];
const state = { robots: {}, backends: [], plan: null, k: 0, playing: false, overlays: [] };

function headers() {
  const h = { "Content-Type": "application/json" };
  const key = $("apikey").value;
  if (key) h["X-API-Key"] = key;
  return h;
}

async function api(method, path, body) {
  const resp = await fetch(path, { method, headers: headers(), body: body && JSON.stringify(body) });
  const data = await resp.json().catch(() => ({}));
  if (!resp.ok) {
    const d = data.detail;
    const why = Array.isArray(d) ? d.map((e) => `${(e.loc || []).join(".")}: ${e.msg}`).join("; ") : d;
    throw new Error(`${resp.status}: ${why || resp.statusText}`);
  }
  return data;
}

function status(text, bad = false) {
  $("status").textContent = text;
  $("status").className = bad ? "bad" : "";
}

async function robotDescription() {
  const file = $("robotfile").files[0];
  if (file) return JSON.parse(await file.text());
  const name = $("robot").value;
  if (!state.robots[name]) state.robots[name] = await api("GET", `/v1/robots/${name}`);
  return state.robots[name];
}

function num(id) {
  const v = $(id).value;
  return v === "" ? null : Number(v);
}

async function request(backend) {
  const robot = await robotDescription();
  const support = LEGS.filter((l) => $(`leg-${l}`).checked);
  const h = robot.standing.body_height;
  const options = { dt: num("dt") || 0.01 };
  if (num("duration")) options.duration = num("duration");
  if (backend === $("backend").value) Object.assign(options, backendOptions());
  return {
    robot: $("robotfile").files[0] ? robot : $("robot").value,
    stance: { support },
    goal: {
      euler: [num("yaw") * RAD, num("pitch") * RAD, num("roll") * RAD],
      position: [num("dx") / 1000, num("dy") / 1000, h + num("dz") / 1000],
    },
    backend,
    options,
    output: "columns",
    geometry: true,
  };
}

function backendOptions() {
  const out = {};
  for (const el of $("options").querySelectorAll("[data-option]")) {
    if (el.value === "") continue;
    const kind = el.dataset.kind;
    out[el.dataset.option] = kind === "bool" ? el.value === "true" : ["int", "float"].includes(kind) ? Number(el.value) : el.value;
  }
  return out;
}

function renderOptions() {
  const info = state.backends.find((b) => b.name === $("backend").value);
  const box = $("options");
  box.textContent = "";
  for (const o of (info && info.options) || []) {
    const label = document.createElement("label");
    label.textContent = `${o.name} `;
    let el;
    if (o.choices && o.choices.length) {
      el = document.createElement("select");
      for (const c of ["", ...o.choices.map(String)]) el.add(new Option(c || "(default)", c));
    } else if (o.kind === "bool") {
      el = document.createElement("select");
      for (const c of ["", "true", "false"]) el.add(new Option(c || "(default)", c));
    } else {
      el = document.createElement("input");
      el.type = "number";
      el.step = "any";
      el.placeholder = o.default === null || o.default === undefined ? "auto" : String(o.default);
    }
    el.dataset.option = o.name;
    el.dataset.kind = o.kind;
    label.appendChild(el);
    box.appendChild(label);
  }
}

// ---- the answer ------------------------------------------------------------------------------

function failing(report) {
  const failed = (report && report.checks.filter((c) => c.status === "failed")) || [];
  failed.sort((a, b) => (a.first_failure_time ?? 0) - (b.first_failure_time ?? 0));
  return failed[0] || null;
}

function binding(report) {
  let best = null;
  for (const c of (report && report.checks) || []) {
    if (c.worst && c.worst.ratio !== null && (!best || c.worst.ratio > best.worst.ratio)) best = c;
  }
  return best;
}

function sceneTraces(plan, k) {
  const g = plan.geometry;
  const bad = plan.fail && plan.fail.worst ? plan.fail.worst.leg : null;
  const ring = (pts) => [...pts, pts[0]];
  const outline = ring(g.body_outline[k]);
  const support = ring(g.support_polygon);
  const com = g.com[k];
  const traces = [
    { type: "scatter3d", mode: "lines", name: "body", line: { color: "#444", width: 6 },
      x: outline.map((p) => p[0]), y: outline.map((p) => p[1]), z: outline.map((p) => p[2]) },
    { type: "scatter3d", mode: "lines", name: "support polygon", line: { color: "#2a2", width: 3 },
      x: support.map((p) => p[0]), y: support.map((p) => p[1]), z: support.map(() => 0) },
    { type: "scatter3d", mode: "markers", name: `CoM (margin ${(g.stability_margin[k] * 1000).toFixed(1)} mm)`,
      marker: { size: 5, color: g.stability_margin[k] >= 0 ? "#2a2" : "#d00" },
      x: [com[0]], y: [com[1]], z: [0] },
  ];
  g.legs.forEach((leg, i) => {
    const pts = g.points[k][i];
    traces.push({
      type: "scatter3d", mode: "lines+markers", name: leg === bad ? `${leg} (fails)` : leg,
      line: { color: leg === bad ? "#d00" : COLORS[i], width: leg === bad ? 9 : 5 },
      marker: { size: [3, 3, 3, 6], color: leg === bad ? "#d00" : COLORS[i] },
      x: pts.map((p) => p && p[0]), y: pts.map((p) => p && p[1]), z: pts.map((p) => p && p[2]),
    });
  });
  return traces;
}

function drawScene() {
  const plan = state.plan;
  const layout = {
    margin: { l: 0, r: 0, t: 30, b: 0 }, title: { text: `${plan.backend}: ${plan.status}` },
    uirevision: "keep", showlegend: true,
    scene: { aspectmode: "data", camera: { eye: { x: 1.3, y: -2.1, z: 1.2 } }, xaxis: { title: { text: "X (m)" } }, yaxis: { title: { text: "Y (m)" } }, zaxis: { title: { text: "Z (m)" } } },
  };
  Plotly.react($("scene"), sceneTraces(plan, state.k), layout);
}

function limitsOf(robot, leg, joint) {
  const spec = robot.legs.find((l) => l.name === leg)[joint];
  const act = robot.actuators[joint];
  return { q: [spec.min, spec.max], qd: act.velocity_max, qdd: act.acceleration_max, tau: act.torque_max };
}

function drawJoints() {
  const plan = state.plan;
  const leg = $("leg").value;
  const traj = plan.trajectory;
  const names = traj.joint_names;
  const t = traj.times;
  const traces = [];
  const shapes = [];
  const rows = [["positions", "q (rad)", "q"], ["velocities", "q̇ (rad/s)", "qd"], ["accelerations", "q̈ (rad/s²)", "qdd"], ["torques", "τ (N·m)", "tau"]];
  const runs = [{ name: plan.backend, traj, torques: plan.geometry.joint_torques, dash: "solid" }, ...state.overlays];
  rows.forEach(([field, title, key], r) => {
    const axis = r === 0 ? "" : String(r + 1);
    JOINTS.forEach((joint, j) => {
      const col = names.indexOf(`${leg}.${joint}`);
      if (col < 0) return;
      runs.forEach((run, n) => {
        const values = field === "torques" ? run.torques : run.traj[field];
        if (!values) return;
        traces.push({
          type: "scatter", mode: "lines", x: run.traj.times, y: values.map((row) => row[col]),
          name: runs.length > 1 ? `${run.name} ${joint}` : joint, legendgroup: run.name,
          showlegend: r === 0, xaxis: `x${axis}`, yaxis: `y${axis}`,
          line: { color: COLORS[j], dash: ["solid", "dot", "dash", "dashdot"][n % 4] },
        });
      });
      const lim = limitsOf(plan.robot, leg, joint)[key];
      for (const v of Array.isArray(lim) ? lim : [lim, -lim]) {
        shapes.push({ type: "line", xref: `x${axis}`, yref: `y${axis}`, x0: t[0], x1: t[t.length - 1], y0: v, y1: v,
          line: { color: COLORS[j], width: 1, dash: "dot" } });
      }
    });
  });
  const layout = {
    grid: { rows: 4, columns: 1, pattern: "independent" }, margin: { l: 60, r: 10, t: 30, b: 30 },
    title: { text: `${leg}: joints against their limits (dotted)` }, showlegend: true, shapes,
  };
  rows.forEach(([, title], r) => { layout[`yaxis${r === 0 ? "" : r + 1}`] = { title: { text: title } }; });
  const mark = plan.fail || plan.binding;
  const t_mark = mark && (mark.first_failure_time ?? (mark.worst && mark.worst.time));
  state.baseShapes = shapes;
  if (t_mark !== null && t_mark !== undefined) {
    for (let r = 0; r < 4; r++) {
      const axis = r === 0 ? "" : String(r + 1);
      shapes.push({ type: "line", xref: `x${axis}`, yref: `y${axis} domain`, x0: t_mark, x1: t_mark, y0: 0, y1: 1,
        line: { color: "#d00", width: 2, dash: "dash" }, name: "binding" });
    }
  }
  Plotly.react($("joints"), traces, layout);
  moveCursor();
}

function moveCursor() {
  const plan = state.plan;
  if (!plan || !plan.trajectory) return;
  const t = plan.trajectory.times[state.k];
  const cursor = [];
  for (let r = 0; r < 4; r++) {
    const axis = r === 0 ? "" : String(r + 1);
    cursor.push({ type: "line", xref: `x${axis}`, yref: `y${axis} domain`, x0: t, x1: t, y0: 0, y1: 1, line: { color: "#000", width: 1 } });
  }
  Plotly.relayout($("joints"), { shapes: [...state.baseShapes, ...cursor] });
}

function fmt(v) {
  return v === null || v === undefined ? "—" : Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(3) : v.toFixed(4);
}

function drawReport(report) {
  const table = $("report");
  table.textContent = "";
  const head = table.insertRow();
  for (const h of ["check", "status", "worst at", "t (s)", "value", "limit", "margin", "ratio"]) {
    const th = document.createElement("th");
    th.textContent = h;
    head.appendChild(th);
  }
  for (const c of (report && report.checks) || []) {
    const row = table.insertRow();
    row.className = c.status;
    const w = c.worst || {};
    for (const v of [c.name, c.status, w.joint || w.leg || "", fmt(w.time), fmt(w.value), fmt(w.limit), fmt(w.margin), fmt(w.ratio)]) {
      row.insertCell().textContent = v;
    }
  }
}

function setFrame(k) {
  const plan = state.plan;
  if (!plan || !plan.geometry) return;
  state.k = Math.max(0, Math.min(k, plan.geometry.times.length - 1));
  $("slider").value = String(state.k);
  $("time").textContent = `t = ${plan.geometry.times[state.k].toFixed(3)} s`;
  Plotly.react($("scene"), sceneTraces(plan, state.k), $("scene").layout);
  moveCursor();
}

let last = null;
function tick(now) {
  if (!state.playing || !state.plan) return;
  const times = state.plan.geometry.times;
  if (last !== null) {
    let t = times[state.k] + ((now - last) / 1000) * Number($("speed").value);
    if (t > times[times.length - 1]) t = 0;
    let k = state.k;
    while (k + 1 < times.length && times[k + 1] <= t) k++;
    if (t < times[state.k]) k = 0;
    setFrame(k);
  }
  last = now;
  requestAnimationFrame(tick);
}

function play(on) {
  state.playing = on;
  $("play").textContent = on ? "pause" : "play";
  last = null;
  if (on) requestAnimationFrame(tick);
}

async function doPlan(event) {
  if (event) event.preventDefault();
  play(false);
  status("planning…");
  try {
    const req = await request($("backend").value);
    const resp = await api("POST", "/v1/plan", req);
    resp.robot = await robotDescription();
    resp.fail = failing(resp.report);
    resp.binding = binding(resp.report);
    state.plan = resp;
    state.overlays = [];
    show(resp);
    status(`planned in ${(resp.compute_time_s * 1000).toFixed(0)} ms`);
  } catch (e) {
    status(String(e.message || e), true);
  }
}

function show(resp) {
  const msg = $("message");
  const fail = resp.fail;
  msg.textContent = `${resp.backend}: ${resp.status}` + (resp.message ? ` — ${resp.message}` : "") +
    (fail && fail.worst ? ` | fails: ${fail.name} at ${fail.worst.joint || fail.worst.leg || "-"}, t = ${fail.worst.time.toFixed(3)} s` : "");
  msg.className = resp.status === "ok" ? "" : "bad";
  drawReport(resp.report);
  const g = resp.geometry;
  if (!g) {
    Plotly.purge($("scene"));
    Plotly.purge($("joints"));
    return;
  }
  const legSel = $("leg");
  legSel.textContent = "";
  for (const l of g.legs) legSel.add(new Option(l, l));
  if (fail && fail.worst && fail.worst.leg) legSel.value = fail.worst.leg;
  $("slider").max = String(g.times.length - 1);
  state.k = 0;
  drawScene();
  drawJoints();
  const at = fail && fail.worst ? fail.worst.time : 0;
  setFrame(g.times.findIndex((t) => t >= at - 1e-12));
}

async function doCompare() {
  status("comparing…");
  try {
    const names = [...$("compareset").querySelectorAll("input:checked")].map((el) => el.value);
    const base = await request(names[0]);
    const cmp = await api("POST", "/v1/plan/compare", { ...base, backends: names, geometry: false });
    drawCompare(cmp.rows);
    const runs = await Promise.all(names.map((b) => request(b).then((r) => api("POST", "/v1/plan", r).then((p) => ({ b, p })))));
    const main = runs.find((r) => r.p.trajectory) || runs[0];
    main.p.robot = await robotDescription();
    main.p.fail = failing(main.p.report);
    main.p.binding = binding(main.p.report);
    state.plan = main.p;
    show(main.p);
    state.overlays = runs.filter((r) => r !== main && r.p.trajectory).map((r, n) => ({
      name: r.b, traj: r.p.trajectory, torques: r.p.geometry && r.p.geometry.joint_torques, dash: n,
    }));
    drawJoints();
    status(`compared ${names.join(", ")}`);
  } catch (e) {
    status(String(e.message || e), true);
  }
}

function drawCompare(rows) {
  const table = $("comparetable");
  table.textContent = "";
  const cols = ["backend", "status", "duration_s", "peak_velocity_ratio", "rms_jerk", "energy_j", "min_stability_margin_m", "compute_time_s"];
  const head = table.insertRow();
  for (const c of cols) {
    const th = document.createElement("th");
    th.textContent = c;
    head.appendChild(th);
  }
  for (const r of rows) {
    const row = table.insertRow();
    row.className = r.status === "ok" ? "" : "failed";
    for (const c of cols) row.insertCell().textContent = typeof r[c] === "number" ? fmt(r[c]) : String(r[c] ?? "—");
  }
}

// ---- the workspace slice ---------------------------------------------------------------------

function bits(b64, n) {
  const raw = atob(b64);
  const out = new Uint8Array(n);
  for (let i = 0; i < n; i++) out[i] = (raw.charCodeAt(i >> 3) >> (7 - (i & 7))) & 1;
  return out;
}

async function doWorkspace() {
  status("mapping the workspace…");
  try {
    const ax = $("wsx").value;
    const ay = $("wsy").value;
    if (ax === ay) throw new Error("choose two different axes");
    const span = num("wsrange") * RAD;
    const n = 41;
    const goal = { yaw: num("yaw") * RAD, pitch: num("pitch") * RAD, roll: num("roll") * RAD };
    const grid = {};
    for (const a of ["yaw", "pitch", "roll"]) {
      grid[a] = a === ax || a === ay ? { min: -span, max: span, num: n } : { min: goal[a], max: goal[a], num: 1 };
    }
    for (const [a, id] of [["dx", "dx"], ["dy", "dy"], ["dz", "dz"]]) {
      const v = num(id) / 1000;
      grid[a] = { min: v, max: v, num: 1 };
    }
    const base = await request($("backend").value);
    const ws = await api("POST", "/v1/workspace", { robot: base.robot, stance: base.stance, grid, mask: true });
    const cells = bits(ws.mask_bits_base64, n * n);
    const values = [...Array(n).keys()].map((i) => (-span + (2 * span * i) / (n - 1)) / RAD);
    // mask order (yaw, pitch, roll): z[row = y axis][column = x axis]
    const order = ["yaw", "pitch", "roll"].filter((a) => a === ax || a === ay);
    const z = values.map((_, yi) => values.map((_, xi) => {
      const idx = order[0] === ax ? xi * n + yi : yi * n + xi;
      return cells[idx];
    }));
    const traces = [
      { type: "heatmap", x: values, y: values, z, zmin: 0, zmax: 1, showscale: false,
        colorscale: [[0, "#f4cccc"], [1, "#c9e7c9"]], hovertemplate: `${ax} %{x:.1f}°, ${ay} %{y:.1f}°<extra></extra>` },
      { type: "scatter", mode: "markers", name: "goal", x: [goal[ax] / RAD], y: [goal[ay] / RAD],
        marker: { size: 12, symbol: "x", color: "#000" } },
    ];
    const layout = { title: { text: `feasible (green) at the goal's other axes; ${(ws.feasible_fraction * 100).toFixed(0)} %` },
      xaxis: { title: { text: `${ax} (°)` } }, yaxis: { title: { text: `${ay} (°)` } }, margin: { l: 60, r: 10, t: 40, b: 50 } };
    await Plotly.react($("ws"), traces, layout);
    $("ws").removeAllListeners && $("ws").removeAllListeners("plotly_click");
    $("ws").on("plotly_click", (ev) => {
      const p = ev.points[0];
      $(ax).value = p.x.toFixed(2);
      $(ay).value = p.y.toFixed(2);
      Plotly.restyle($("ws"), { x: [[p.x]], y: [[p.y]] }, [1]);
      status(`goal set: ${ax} ${p.x.toFixed(2)}°, ${ay} ${p.y.toFixed(2)}°`);
    });
    status("workspace mapped");
  } catch (e) {
    status(String(e.message || e), true);
  }
}

// ---- start -----------------------------------------------------------------------------------

async function start() {
  $("apikey").value = sessionStorage.getItem("hexapose-key") || "";
  $("apikey").addEventListener("change", () => { sessionStorage.setItem("hexapose-key", $("apikey").value); load(); });
  for (const l of LEGS) {
    const label = document.createElement("label");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.id = `leg-${l}`;
    box.checked = true;
    label.append(box, ` ${l}`);
    $("legs").appendChild(label);
  }
  $("form").addEventListener("submit", doPlan);
  $("compare").addEventListener("click", doCompare);
  $("wsmap").addEventListener("click", doWorkspace);
  $("backend").addEventListener("change", renderOptions);
  $("play").addEventListener("click", () => play(!state.playing));
  $("slider").addEventListener("input", () => setFrame(Number($("slider").value)));
  $("leg").addEventListener("change", drawJoints);
  await load();
}

async function load() {
  try {
    const [robots, backends] = await Promise.all([api("GET", "/v1/robots"), api("GET", "/v1/backends")]);
    const sel = $("robot");
    sel.textContent = "";
    for (const r of robots) sel.add(new Option(`${r.name} — ${r.description}`.slice(0, 60), r.name));
    state.backends = backends;
    const bsel = $("backend");
    bsel.textContent = "";
    for (const b of backends) bsel.add(new Option(b.name, b.name));
    bsel.value = "quintic";
    renderOptions();
    const set = $("compareset");
    set.textContent = "";
    for (const b of backends) {
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.value = b.name;
      box.checked = ["quintic", "toppra", "ruckig"].includes(b.name);
      label.append(box, ` ${b.name}`);
      set.appendChild(label);
    }
    status("ready");
  } catch (e) {
    status(`${e.message || e}${String(e.message).startsWith("401") ? " — enter the API key above" : ""}`, true);
  }
}

start();
