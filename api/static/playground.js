// spm-planner playground: the workspace map (POST /v1/workspace), waypoints, the plan request
// (POST /v1/plan) and its plots, in plain SVG and canvas, the mechanism animated along the plan
// (animation.js) and the live mode (live.js). Everything comes from this service.
import { fetchLinkage, Player } from "/static/animation.js";
import { DEMO, Live, runDemo, streamUrl } from "/static/live.js";
import { bindingLimit, plot, svg, ticks } from "/static/plots.js";
import { authorization, setToken, token } from "/static/token.js";

{
  const $ = (id) => document.getElementById(id);
  const TABLE1 = { alpha1: 25, alpha2: 30, beta: 36.87 }; // [deg] the paper's mechanism
  const FALLBACK_METHODS = ["toppra", "socp", "collocation", "ruckig"];
  const FALLBACK_OBJECTIVES = ["time", "time_effort", "peak_torque", "effort"];
  const COND_MAX = 100; // the colour scale saturates at this condition number
  const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  const UNREACHABLE_COLOURS = {
    closure1: [205, 205, 205],
    closure2: [185, 185, 185],
    closures: [160, 160, 160],
    assembly_mode: [240, 170, 170],
    singular: [110, 110, 110],
  };
  const BINDING_RATIO = 0.99; // a limit used to at least this ratio is shown as binding
  const MANY_WAYPOINTS = 20; // beyond this many, waypoints are drawn small and unlabelled

  const SAME_POSE = 1e-6; // [deg] a target this close to the platform at rest is reached
  // motion: the shown plan's waypoints as indices of state.waypoints (with `timesOffset`, 1
  // when its waypoint_times begin with its start's pose); next: the first waypoint not passed
  const state = { waypoints: [], map: null, plan: null, request: null, drag: null, motion: null, next: 0, live: null, states: [] };
  let player = null; // the animation (animation.js), made at start

  // ---------------------------------------------------------------- page state and problems

  function setState(name, text) {
    state.states.push(name);
    document.body.dataset.state = name;
    $("status").textContent = text || name;
  }

  function clearErrors() {
    for (const el of document.querySelectorAll(".field-error")) el.textContent = "";
    for (const el of document.querySelectorAll(".has-error")) el.classList.remove("has-error");
    for (const el of document.querySelectorAll("#waypoints tr.bad")) el.classList.remove("bad");
    const box = $("problem");
    box.hidden = true;
    box.textContent = "";
    renderMarkers(new Set());
  }

  function fieldOf(pointer) {
    // "/limits/velocity/0" -> ["limits.velocity", 0]; "/waypoints/3/1" -> ["waypoints", 3]
    const parts = pointer.split("/").slice(1);
    const names = parts.filter((p) => !/^\d+$/.test(p));
    const index = parts.find((p) => /^\d+$/.test(p));
    return [names.join("."), index === undefined ? null : Number(index)];
  }

  function markField(field, index, message) {
    // The message goes next to the field the problem names (or its closest named parent).
    let name = field || "";
    let slot = null;
    while (name && !(slot = document.querySelector(`[data-error-for="${name}"]`))) {
      name = name.includes(".") ? name.slice(0, name.lastIndexOf(".")) : "";
    }
    if (!slot) return false;
    const shown = index === null || index === undefined ? message : `[${index}] ${message}`;
    slot.textContent = slot.textContent ? `${slot.textContent}; ${shown}` : shown;
    const owner = slot.closest("[data-field]");
    if (owner) owner.classList.add("has-error");
    if (name === "waypoints" && index !== null && index !== undefined) {
      const row = document.querySelectorAll("#waypoints tbody tr")[index];
      if (row) row.classList.add("bad");
      renderMarkers(new Set([...document.querySelectorAll("#waypoints tbody tr.bad")].map((r) => Number(r.dataset.index))));
    }
    return true;
  }

  function showProblem(problem) {
    const box = $("problem");
    const where = problem.field
      ? ` (field ${problem.field}${problem.index === null || problem.index === undefined ? "" : `, index ${problem.index}`})`
      : "";
    box.textContent = `${problem.status || ""} ${problem.title || "Error"}: ${problem.detail || ""}${where}`;
    box.hidden = false;
    box.dataset.field = problem.field || "";
    const issues = problem.errors || [];
    if (issues.length) {
      for (const issue of issues) {
        const [field, index] = fieldOf(issue.pointer || "");
        markField(field, index, issue.msg);
      }
    } else {
      markField(problem.field, problem.index, problem.detail || problem.title);
    }
    if (problem.status === 401) {
      markField("token", null, token() ? "not the service's token" : "this service needs its API token: type it here");
    }
  }

  // ---------------------------------------------------------------------- the request

  function num(id) {
    const value = $(id).value.trim();
    return value === "" ? null : Number(value);
  }

  function pair(a, b) {
    const x = num(a);
    const y = num(b);
    return x === null && y === null ? null : [x, y];
  }

  function mechanism() {
    const out = {};
    for (const name of Object.keys(TABLE1)) {
      const value = num(name);
      if (value !== TABLE1[name]) out[name] = value;
    }
    return Object.keys(out).length ? out : null;
  }

  function buildRequest() {
    const request = {
      waypoints: state.waypoints.map((w) => [w[0], w[1]]),
      angle_unit: "deg",
      method: $("method").value,
      objective: $("objective").value,
      model: $("model").value,
      path: $("path").value,
      limits: { torque: pair("torque1", "torque2"), velocity: pair("velocity1", "velocity2") },
      sample_period: num("sample_period"),
      gravity: $("gravity").checked,
      working_mode: $("working_mode").value,
    };
    const acceleration = pair("acceleration1", "acceleration2");
    if (acceleration) request.limits.acceleration = acceleration;
    const duration = num("duration");
    if (duration !== null) request.duration = duration;
    const mech = mechanism();
    if (mech) request.mechanism = mech;
    return request;
  }

  function setSelect(id, value) {
    const select = $(id);
    if (![...select.options].some((o) => o.value === value)) {
      select.add(new Option(value, value));
    }
    select.value = value;
  }

  function applyRequest(request) {
    // Fill the form from a plan request in deg (an example, or a downloaded request).
    state.waypoints = request.waypoints.map((w) => [w[0], w[1]]);
    for (const key of ["method", "objective", "model", "path", "working_mode"]) {
      if (request[key] !== undefined) setSelect(key, request[key]);
    }
    const limits = request.limits || {};
    for (const [name, ids] of Object.entries({
      torque: ["torque1", "torque2"],
      velocity: ["velocity1", "velocity2"],
      acceleration: ["acceleration1", "acceleration2"],
    })) {
      const values = limits[name] || ["", ""];
      $(ids[0]).value = values[0];
      $(ids[1]).value = values[1];
    }
    $("duration").value = request.duration ?? "";
    $("sample_period").value = request.sample_period ?? 0.001;
    $("gravity").checked = request.gravity ?? true;
    const mech = request.mechanism || {};
    for (const name of Object.keys(TABLE1)) $(name).value = mech[name] ?? TABLE1[name];
    renderWaypoints(null);
  }

  async function post(path, body, accept) {
    const response = await fetch(path, {
      method: "POST",
      headers: { "Content-Type": "application/json", Accept: accept || "application/json", ...authorization() },
      body: JSON.stringify(body),
    });
    return response;
  }

  // ---------------------------------------------------------------------- the map

  function mapExtent() {
    const m = state.map;
    const step = m.phi_y.length > 1 ? m.phi_y[1] - m.phi_y[0] : 1;
    return {
      y0: m.phi_y[0] - step / 2,
      y1: m.phi_y[m.phi_y.length - 1] + step / 2,
      x0: m.phi_x[0] - step / 2,
      x1: m.phi_x[m.phi_x.length - 1] + step / 2,
    };
  }

  function toPx(pose) {
    const e = mapExtent();
    const size = $("map-svg").viewBox.baseVal;
    return [
      ((pose[0] - e.y0) / (e.y1 - e.y0)) * size.width,
      size.height - ((pose[1] - e.x0) / (e.x1 - e.x0)) * size.height,
    ];
  }

  function fromPx(px, py) {
    const e = mapExtent();
    const size = $("map-svg").viewBox.baseVal;
    return [e.y0 + (px / size.width) * (e.y1 - e.y0), e.x0 + ((size.height - py) / size.height) * (e.x1 - e.x0)];
  }

  function colour(cond) {
    const t = Math.min(1, Math.max(0, Math.log10(cond) / Math.log10(COND_MAX)));
    const k = Math.min(VIRIDIS.length - 2, Math.floor(t * (VIRIDIS.length - 1)));
    const f = t * (VIRIDIS.length - 1) - k;
    return VIRIDIS[k].map((c, i) => Math.round(c + f * (VIRIDIS[k + 1][i] - c)));
  }

  function drawMap() {
    const m = state.map;
    const canvas = $("map-canvas");
    const cols = m.phi_y.length;
    const rows = m.phi_x.length;
    canvas.width = cols;
    canvas.height = rows;
    canvas.style.width = "440px";
    canvas.style.height = "440px";
    const ctx = canvas.getContext("2d");
    const image = ctx.createImageData(cols, rows);
    for (let j = 0; j < rows; j++) {
      for (let i = 0; i < cols; i++) {
        const reason = m.reason[j][i];
        const rgb = reason ? UNREACHABLE_COLOURS[reason] || [128, 128, 128] : colour(m.condition_number[j][i]);
        const k = ((rows - 1 - j) * cols + i) * 4;
        image.data.set([rgb[0], rgb[1], rgb[2], 255], k);
      }
    }
    ctx.putImageData(image, 0, 0);
    const d = m.boundary
      .map((ring) => "M" + ring.map((p) => toPx(p).map((v) => v.toFixed(1)).join(",")).join("L") + "Z")
      .join(" ");
    $("map-boundary").setAttribute("d", d);
    $("map-boundary").setAttribute("fill-rule", "evenodd");
    drawAxes();
    drawLegend();
    renderWaypoints(null);
    drawPath();
  }

  function drawAxes() {
    const g = $("map-axes");
    g.replaceChildren();
    const e = mapExtent();
    const [cx, cy] = toPx([0, 0]);
    if (e.y0 < 0 && e.y1 > 0) g.append(svg("line", { x1: cx, x2: cx, y1: 0, y2: 440, stroke: "#fff", "stroke-opacity": 0.6 }));
    if (e.x0 < 0 && e.x1 > 0) g.append(svg("line", { x1: 0, x2: 440, y1: cy, y2: cy, stroke: "#fff", "stroke-opacity": 0.6 }));
    for (const v of ticks(e.y0, e.y1, 5)) {
      const [px] = toPx([v, 0]);
      g.append(svg("text", { x: px + 2, y: 436, "font-size": 10, fill: "#fff" }, `${v}`));
    }
    for (const v of ticks(e.x0, e.x1, 5)) {
      const [, py] = toPx([0, v]);
      g.append(svg("text", { x: 2, y: py - 2, "font-size": 10, fill: "#fff" }, `${v}`));
    }
  }

  function drawLegend() {
    const m = state.map;
    const stops = VIRIDIS.map((c) => `rgb(${c.join(",")})`).join(",");
    const range = m.condition_range ? `cond(J) ${m.condition_range[0].toFixed(2)}–${m.condition_range[1].toFixed(1)}` : "";
    const reasons = Object.entries(UNREACHABLE_COLOURS)
      .map(([name, c]) => `<span class="swatch" style="background: rgb(${c.join(",")})" title="${m.reasons[name] || name}"></span>${name}`)
      .join(" ");
    $("map-legend").innerHTML =
      `<span>1</span><span class="bar" style="background: linear-gradient(to right, ${stops})"></span>` +
      `<span>≥${COND_MAX}</span> <span>${range}; reachable ${(100 * m.reachable_fraction).toFixed(1)} %</span>`;
    $("map-legend").insertAdjacentHTML("beforeend", `<div>unreachable: ${reasons}</div>`);
  }

  async function loadMap() {
    const half = num("map_half") || 25;
    const step = num("map_step") || 0.5;
    const body = {
      angle_unit: "deg",
      working_mode: $("working_mode").value,
      phi_y: [-half, half],
      phi_x: [-half, half],
      step,
    };
    const mech = mechanism();
    if (mech) body.mechanism = mech;
    $("map-error").textContent = "";
    try {
      const response = await post("/v1/workspace", body);
      const data = await response.json();
      if (!response.ok) {
        clearErrors();
        showProblem(data);
        setState("error", "map failed");
        return false;
      }
      state.map = data;
      drawMap();
      return true;
    } catch (err) {
      $("map-error").textContent = `the map could not be loaded: ${err}`;
      return false;
    }
  }

  function cellAt(pose) {
    const m = state.map;
    if (!m) return null;
    const step = m.phi_y.length > 1 ? m.phi_y[1] - m.phi_y[0] : 1;
    const i = Math.round((pose[0] - m.phi_y[0]) / step);
    const j = Math.round((pose[1] - m.phi_x[0]) / step);
    if (i < 0 || j < 0 || i >= m.phi_y.length || j >= m.phi_x.length) return null;
    return { cond: m.condition_number[j][i], reason: m.reason[j][i] };
  }

  function svgPoint(event) {
    const el = $("map-svg");
    const rect = el.getBoundingClientRect();
    const size = el.viewBox.baseVal;
    return [((event.clientX - rect.left) / rect.width) * size.width, ((event.clientY - rect.top) / rect.height) * size.height];
  }

  const round2 = (v) => Math.round(v * 100) / 100;

  function renderWaypoints(badIndex) {
    // The table and the map's markers; badIndex: a row to mark, null to clear the marks.
    const body = document.querySelector("#waypoints tbody");
    const badRows = new Set([...body.querySelectorAll("tr.bad")].map((r) => Number(r.dataset.index)));
    if (badIndex !== null && badIndex !== undefined) badRows.add(badIndex);
    if (badIndex === null) badRows.clear();
    renderTable(body, badRows);
    renderMarkers(badRows);
  }

  function renderTable(body, badRows) {
    body.replaceChildren();
    state.waypoints.forEach((w, k) => {
      const row = document.createElement("tr");
      row.dataset.index = String(k);
      if (badRows.has(k)) row.classList.add("bad");
      row.innerHTML = `<td>${k}</td><td><input type="number" step="any" data-axis="0"></td>` +
        `<td><input type="number" step="any" data-axis="1"></td><td><button type="button" title="remove">✕</button></td>`;
      const inputs = row.querySelectorAll("input");
      inputs[0].value = w[0] === null ? "" : Number(w[0].toPrecision(7));
      inputs[1].value = w[1] === null ? "" : Number(w[1].toPrecision(7));
      for (const input of inputs) {
        input.addEventListener("change", () => {
          const value = input.value.trim() === "" ? null : Number(input.value);
          state.waypoints[k][Number(input.dataset.axis)] = value;
          renderMarkers(new Set([...body.querySelectorAll("tr.bad")].map((r) => Number(r.dataset.index))));
          retarget();
        });
      }
      row.querySelector("button").addEventListener("click", () => {
        state.waypoints.splice(k, 1);
        renderWaypoints(null);
        retarget();
      });
      body.append(row);
    });
  }

  function renderMarkers(badRows) {
    const g = $("map-waypoints");
    g.replaceChildren();
    if (!state.map) return;
    state.waypoints.forEach((w, k) => {
      if (w[0] === null || w[1] === null) return;
      const [px, py] = toPx(w);
      const many = state.waypoints.length > MANY_WAYPOINTS;
      const target = state.live && k === state.waypoints.length - 1 ? " target" : "";
      const circle = svg("circle", { cx: px, cy: py, r: many ? 3 : 6, class: (badRows.has(k) ? "waypoint bad" : "waypoint") + target });
      circle.dataset.index = String(k);
      g.append(circle);
      if (!many || badRows.has(k)) g.append(svg("text", { x: px + 7, y: py - 6, class: "waypoint-label" }, String(k)));
    });
  }

  function setUpMapEvents() {
    // A press on a waypoint drags it (the pointer is captured once it moves) and never adds
    // one; a click elsewhere adds one; a double-click on a waypoint removes it.
    const el = $("map-svg");
    let pressed = null; // index of the waypoint pressed, until the pointer is released
    let lastPressed = null; // ... and of the last one pressed, for a double-click
    let moved = false;
    let suppressClick = false;
    const isWaypoint = (target) => target.classList && target.classList.contains("waypoint");
    el.addEventListener("pointerdown", (event) => {
      if (isWaypoint(event.target)) {
        pressed = Number(event.target.dataset.index);
        lastPressed = pressed;
        moved = false;
        event.preventDefault();
      } else {
        pressed = null;
        lastPressed = null;
      }
    });
    el.addEventListener("pointermove", (event) => {
      if (!state.map) return;
      const pose = fromPx(...svgPoint(event));
      if (pressed !== null && event.buttons & 1) {
        if (!moved) el.setPointerCapture(event.pointerId);
        moved = true;
        state.waypoints[pressed] = [round2(pose[0]), round2(pose[1])];
        renderWaypoints(undefined);
        retarget();
      }
      const cell = cellAt(pose);
      const tip = $("map-tip");
      if (cell) {
        const [px, py] = svgPoint(event);
        tip.hidden = false;
        tip.style.left = `${px + 12}px`;
        tip.style.top = `${py + 12}px`;
        tip.textContent = `(${pose[0].toFixed(2)}, ${pose[1].toFixed(2)}) deg: ` +
          (cell.reason ? `unreachable (${cell.reason})` : `cond ${cell.cond.toFixed(3)}`);
      } else {
        tip.hidden = true;
      }
    });
    el.addEventListener("pointerleave", () => { $("map-tip").hidden = true; });
    el.addEventListener("pointerup", (event) => {
      if (pressed !== null) suppressClick = true;
      if (moved && el.hasPointerCapture(event.pointerId)) el.releasePointerCapture(event.pointerId);
      pressed = null;
      moved = false;
    });
    el.addEventListener("click", (event) => {
      if (suppressClick || isWaypoint(event.target)) {
        suppressClick = false;
        return;
      }
      if (!state.map) return;
      const pose = fromPx(...svgPoint(event));
      state.waypoints.push([round2(pose[0]), round2(pose[1])]);
      renderWaypoints(undefined);
      retarget();
    });
    el.addEventListener("dblclick", () => {
      if (lastPressed !== null && lastPressed < state.waypoints.length) {
        state.waypoints.splice(lastPressed, 1);
        lastPressed = null;
        renderWaypoints(null);
        retarget();
      }
    });
  }

  // ---------------------------------------------------------------------- plots

  function drawPath() {
    const line = $("map-path");
    if (!state.plan || !state.map) {
      line.setAttribute("points", "");
      return;
    }
    const points = state.plan.platform.orientation.map((p) => toPx(p).map((v) => v.toFixed(1)).join(","));
    line.setAttribute("points", points.join(" "));
  }

  function drawPlan(data) {
    const request = state.request;
    const v = data.verification;
    const [quantity, actuator, ratio] = bindingLimit(v);
    const binds = ratio >= BINDING_RATIO;
    plot("plot-position", data.time, data.actuators.position, null, -1);
    plot("plot-velocity", data.time, data.actuators.velocity, request.limits.velocity, binds && quantity === "velocity" ? actuator : -1);
    plot("plot-torque", data.time, data.actuators.torque, request.limits.torque, binds && quantity === "torque" ? actuator : -1);
    drawPath();
    const fmt = (pairValue) => (pairValue ? pairValue.map((x) => x.toFixed(4)).join(", ") : "–");
    const solve = data.stats.solve_time === null || data.stats.solve_time === undefined ? "–" : `${data.stats.solve_time.toFixed(3)} s`;
    $("summary").innerHTML =
      `<table><tr><td>method</td><td>${data.method} (${data.objective}, ${data.model})</td></tr>` +
      `<tr><td>duration</td><td id="summary-duration">${data.duration.toFixed(4)} s</td></tr>` +
      `<tr><td>waypoints</td><td>${data.waypoint_times.length}</td></tr>` +
      `<tr><td>torque / limit</td><td>${fmt(v.max_torque_ratio)}</td></tr>` +
      `<tr><td>velocity / limit</td><td>${fmt(v.max_velocity_ratio)}</td></tr>` +
      `<tr><td>verified</td><td>${v.ok ? "yes" : "no"}</td></tr>` +
      `<tr><td>solve time</td><td>${solve}</td></tr>` +
      `<tr><td>binding</td><td class="binding" id="summary-binding">${binds ? `${quantity}, actuator ${actuator + 1} (${ratio.toFixed(4)})` : "none"}</td></tr></table>`;
  }

  // ---------------------------------------------------------------------- plan, downloads

  async function plan() {
    clearErrors();
    const request = buildRequest();
    setState("loading", "planning…");
    let response;
    let data;
    try {
      response = await post("/v1/plan", request);
      data = await response.json();
    } catch (err) {
      showProblem({ title: "Network error", detail: String(err) });
      setState("error");
      return false;
    }
    if (!response.ok) {
      state.plan = null;
      state.motion = null;
      player.clear();
      drawPath();
      showProblem(data);
      setState("error", `error ${response.status}`);
      return false;
    }
    state.next = 0;
    await showMotion(data, request, { indices: request.waypoints.map((_, k) => k), loop: !state.live });
    $("download-csv").disabled = false;
    $("download-jt").disabled = false;
    if (state.live) setState("streaming", `streaming: planned ${data.duration.toFixed(3)} s`);
    else setState("planned", `planned: ${data.duration.toFixed(3)} s`);
    return true;
  }

  async function showMotion(data, request, { indices, since = null, loop = false }) {
    // Draw a plan and play it: from its start, or (live) from the time passed since `since`
    // [ms, performance.now()], when the state it starts from was taken.
    let links = null;
    $("mechanism-note").textContent = "";
    try {
      links = await fetchLinkage(data, request);
    } catch (err) {
      $("mechanism-note").textContent = `the mechanism could not be placed: ${err.message || err}`;
    }
    state.plan = data;
    state.request = request;
    state.motion = { indices, timesOffset: request.start ? 1 : 0 };
    drawPlan(data);
    const offset = since === null ? 0 : (performance.now() - since) / 1000;
    player.show(data, links, { offset, loop });
  }

  // ---------------------------------------------------------------------- live mode

  function retarget() {
    if (state.live) state.live.move();
  }

  function samePose(a, b) {
    return Math.abs(a[0] - b[0]) <= SAME_POSE && Math.abs(a[1] - b[1]) <= SAME_POSE;
  }

  function liveFrame() {
    // The plan request of a move: the form's, from the shown motion's state now (in deg, as
    // the request) through the waypoints not yet passed to the target; {skip: why} if there
    // is nothing to plan.
    const all = state.waypoints;
    if (all.some((w) => w[0] === null || w[1] === null)) return { skip: "a waypoint is incomplete" };
    const request = buildRequest();
    if (!state.plan || !state.motion) {
      // from rest at the first waypoint
      if (all.length < 2) return { skip: "nothing shown yet: add a start and a target, or plan" };
      return { request, indices: all.map((_, k) => k), time: null, previous: null };
    }
    const t = player.time();
    const times = state.plan.waypoint_times;
    state.motion.indices.forEach((k, j) => {
      if (times[j + state.motion.timesOffset] <= t) state.next = Math.max(state.next, k + 1);
    });
    let first = Math.min(state.next, all.length - 1);
    const here = player.orientation(t);
    const atRest = t >= state.plan.duration;
    while (first < all.length && atRest && samePose(all[first], here)) first += 1; // reached
    if (first >= all.length) return { skip: "the platform is at the target" };
    request.waypoints = all.slice(first).map((w) => [w[0], w[1]]);
    request.start = player.state(t);
    // time and previous: where the start was taken, for scripts that check it
    return { request, indices: all.map((_, k) => k).slice(first), time: t, previous: state.plan };
  }

  async function liveShow(data, frame) {
    clearErrors();
    await showMotion(data, frame.request, { indices: frame.indices, since: frame.sentAt });
    $("download-csv").disabled = false;
    $("download-jt").disabled = false;
  }

  function liveProblem(answer, frame, note) {
    const problem = answer.problem || {};
    if (String(problem.field || "").startsWith("start.")) return; // a declined start: noted
    clearErrors();
    const shift = frame && problem.field === "waypoints" && Number.isInteger(problem.index) ? frame.indices[problem.index] : problem.index;
    showProblem({ ...problem, index: shift });
  }

  function liveReport(live) {
    const c = live.counts;
    const cells = {
      "live-replans": c.replans,
      "live-latency": live.latency === null ? "–" : `${live.latency.toFixed(0)} ms`,
      "live-sent": c.sent,
      "live-superseded": c.superseded,
      "live-coalesced": c.coalesced,
      "live-declined": c.declined,
      "live-fallbacks": c.fallbacks,
      "live-errors": c.errors,
    };
    for (const [id, value] of Object.entries(cells)) $(id).textContent = String(value);
    $("live-note").textContent = live.note;
    for (const [name, value] of Object.entries(c)) document.body.dataset[name] = String(value);
    if (document.body.dataset.state === "streaming") $("status").textContent = `streaming: ${c.replans} re-plans`;
  }

  function setLive(on) {
    // The live mode on or off; returns the Live (or null).
    $("live").checked = on;
    if (on && !state.live) {
      state.live = new Live(streamUrl(window.location), { frame: liveFrame, show: liveShow, problem: liveProblem, report: liveReport });
      player.hold(); // the shown motion plays on to its end and rests there
      liveReport(state.live);
      setState("streaming", "streaming");
    } else if (!on && state.live) {
      state.live.close();
      state.live = null;
      setState(state.plan ? "planned" : "ready", state.plan ? "planned" : "ready");
    }
    renderMarkers(new Set());
    return state.live;
  }

  function moveTarget(pose) {
    state.waypoints[state.waypoints.length - 1] = [pose[0], pose[1]];
    renderWaypoints(undefined);
    retarget();
  }

  function save(blob, name) {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 1000);
  }

  const DOWNLOADS = {
    csv: { name: "plan.csv", accept: "text/csv", format: null },
    jt: { name: "plan.joint_trajectory.json", accept: "application/json", format: "joint_trajectory" },
  };

  async function downloadBlob(kind) {
    // The last plan's request again, as CSV or as a JointTrajectory; null after a problem.
    const spec = DOWNLOADS[kind];
    const request = spec.format ? { ...state.request, format: spec.format } : state.request;
    const response = await post("/v1/plan", request, spec.accept);
    if (!response.ok) {
      showProblem(await response.json());
      return null;
    }
    return response.blob();
  }

  function requestBlob() {
    return new Blob([JSON.stringify(buildRequest(), null, 2) + "\n"], { type: "application/json" });
  }

  async function download(kind) {
    if (!state.request) return;
    const blob = await downloadBlob(kind);
    if (blob) save(blob, DOWNLOADS[kind].name);
  }

  // ---------------------------------------------------------------------- start

  async function loadEnums() {
    let methods = FALLBACK_METHODS;
    let objectives = FALLBACK_OBJECTIVES;
    try {
      const schema = await (await fetch("/openapi.json")).json();
      const components = schema.components.schemas;
      const props = components.PlanRequest.properties;
      // a member's choices are inline, or a named component it refers to ($ref)
      const resolve = (prop) => (prop.$ref ? components[prop.$ref.split("/").pop()] : prop);
      methods = resolve(props.method).enum || methods;
      objectives = resolve(props.objective).enum || objectives;
    } catch (err) {
      // the fallbacks above are the service's names too
    }
    for (const [id, names] of [["method", methods], ["objective", objectives]]) {
      const select = $(id);
      select.replaceChildren(...names.map((n) => new Option(n, n)));
    }
  }

  function setWaypoints(list) {
    state.waypoints = list.map((w) => [w[0], w[1]]);
    renderWaypoints(null);
  }

  function onFrame() {
    // Each animation frame: the platform's pose now, as a marker on the map.
    const dot = $("map-platform");
    const pose = state.map ? player.orientation() : null;
    if (!pose) {
      dot.setAttribute("visibility", "hidden");
      return;
    }
    const [px, py] = toPx(pose);
    dot.setAttribute("cx", px.toFixed(1));
    dot.setAttribute("cy", py.toFixed(1));
    dot.setAttribute("visibility", "visible");
  }

  async function onToken(value) {
    // A token typed (or cleared): kept for this tab, the map loaded again with it; a live
    // session reconnects with it on its next move.
    setToken(value);
    if (state.live) state.live.close(); // its next move opens a session with the new token
    clearErrors();
    if (await loadMap()) setState(state.plan ? "planned" : "ready");
  }

  async function start() {
    player = new Player($("mechanism-canvas"), $("anim-time"), onFrame);
    setUpMapEvents();
    $("api-token").value = token();
    $("api-token").addEventListener("change", (event) => onToken(event.target.value));
    $("live").addEventListener("change", (event) => setLive(event.target.checked));
    $("plan-form").addEventListener("submit", (event) => { event.preventDefault(); plan(); });
    $("update-map").addEventListener("click", () => loadMap());
    $("working_mode").addEventListener("change", () => loadMap());
    $("add-waypoint").addEventListener("click", () => { state.waypoints.push([0, 0]); renderWaypoints(undefined); });
    $("clear-waypoints").addEventListener("click", () => { state.waypoints = []; renderWaypoints(null); });
    $("download-csv").addEventListener("click", () => download("csv"));
    $("download-jt").addEventListener("click", () => download("jt"));
    $("download-request").addEventListener("click", () => save(requestBlob(), "request.json"));
    await loadEnums();
    const query = new URLSearchParams(window.location.search);
    const example = query.get("example");
    let request = null;
    if (example) {
      const response = await fetch(`/playground/examples/${encodeURIComponent(example)}`);
      if (response.ok) {
        request = await response.json();
        applyRequest(request);
      } else {
        showProblem(await response.json());
        setState("error");
        return;
      }
    } else {
      setSelect("method", "toppra");
      setSelect("objective", "time");
    }
    const mapped = await loadMap();
    if (mapped && query.get("live") === "demo") {
      await runDemo({ setWaypoints, moveTarget, plan, live: setLive, setState });
    } else if (request && mapped) {
      await plan();
    } else if (mapped) {
      setState("ready");
    }
  }

  window.spmPlayground = {
    buildRequest, applyRequest, plan, loadMap, downloadBlob, requestBlob, state, setLive, moveTarget, DEMO,
    get player() { return player; },
  };
  start();
}
