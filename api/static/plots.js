// spm-planner playground: SVG elements, axis ticks and the time plots (no charting library).
"use strict";

const SVG_NS = document.querySelector("svg").namespaceURI; // without writing the URI out
const SCALES = new WeakMap(); // each drawn plot's time axis: { X: t -> x [px], t0, t1 } [s]

export function svg(name, attrs, text) {
  const el = document.createElementNS(SVG_NS, name);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, String(v));
  if (text !== undefined) el.textContent = text;
  return el;
}

export function ticks(lo, hi, count) {
  const span = hi - lo;
  if (!(span > 0)) return [lo];
  const raw = span / count;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw) || raw;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}

export function plot(id, time, values, limits, binding) {
  // values: (N, 2); limits: [l1, l2] or null; binding: actuator index of the binding limit or -1
  const el = document.getElementById(id);
  el.replaceChildren();
  const W = 560, H = 200, L = 48, R = 10, T = 10, B = 34;
  const ys = values.flat();
  if (limits) ys.push(...limits, ...limits.map((v) => -v));
  let lo = Math.min(...ys);
  let hi = Math.max(...ys);
  if (hi - lo < 1e-12) { lo -= 1; hi += 1; }
  const padding = 0.05 * (hi - lo);
  lo -= padding;
  hi += padding;
  const t0 = time[0];
  const t1 = time[time.length - 1] > t0 ? time[time.length - 1] : t0 + 1;
  const X = (t) => L + ((t - t0) / (t1 - t0)) * (W - L - R);
  const Y = (v) => T + (1 - (v - lo) / (hi - lo)) * (H - T - B);
  for (const v of ticks(lo, hi, 5)) {
    el.append(svg("line", { x1: L, x2: W - R, y1: Y(v), y2: Y(v), class: "grid" }));
    el.append(svg("text", { x: L - 4, y: Y(v) + 3, "text-anchor": "end" }, `${v}`));
  }
  for (const t of ticks(t0, t1, 8)) {
    el.append(svg("text", { x: X(t), y: H - B + 12, "text-anchor": "middle" }, `${t}`));
  }
  el.append(svg("text", { x: W - R, y: H - 3, "text-anchor": "end" }, "t [s]"));
  el.append(svg("line", { x1: L, x2: L, y1: T, y2: H - B, class: "axis" }));
  el.append(svg("line", { x1: L, x2: W - R, y1: H - B, y2: H - B, class: "axis" }));
  if (limits) {
    limits.forEach((limit, i) => {
      for (const sign of [1, -1]) {
        const cls = `limit series${i + 1}` + (i === binding ? " binding" : "");
        el.append(svg("line", { x1: L, x2: W - R, y1: Y(sign * limit), y2: Y(sign * limit), class: cls, fill: "none" }));
      }
    });
    if (binding >= 0) {
      el.append(svg("text", { x: L + 6, y: Y(limits[binding]) - 4, class: "binding-label" }, `binding: actuator ${binding + 1}`));
    }
  }
  [0, 1].forEach((i) => {
    const points = values.map((v, k) => `${X(time[k]).toFixed(2)},${Y(v[i]).toFixed(2)}`).join(" ");
    el.append(svg("polyline", { points, class: `series series${i + 1}`, fill: "none", "stroke-width": 1.6 }));
    const colour = i ? "#ff7f0e" : "#1f77b4";
    el.append(svg("line", { x1: L + 90 * i, x2: L + 90 * i + 18, y1: H - 6, y2: H - 6, stroke: colour, "stroke-width": 2 }));
    el.append(svg("text", { x: L + 90 * i + 22, y: H - 3 }, `actuator ${i + 1}`));
  });
  el.append(svg("line", { x1: L, x2: L, y1: T, y2: H - B, class: "cursor" }));
  SCALES.set(el, { X, t0, t1 });
  el.dataset.samples = String(time.length);
}

export function moveCursor(id, t) {
  // The time cursor of plot ``id`` to time t [s] (clamped to the plot's time axis).
  const el = document.getElementById(id);
  const scale = SCALES.get(el);
  const line = el.querySelector("line.cursor");
  if (!scale || !line) return;
  const x = scale.X(Math.min(Math.max(t, scale.t0), scale.t1)).toFixed(2);
  line.setAttribute("x1", x);
  line.setAttribute("x2", x);
}

export function bindingLimit(verification) {
  // The limit used most: [quantity, actuator index, ratio].
  let best = ["", -1, -Infinity];
  for (const quantity of ["torque", "velocity", "acceleration", "jerk"]) {
    const ratios = verification[`max_${quantity}_ratio`];
    if (!ratios) continue;
    ratios.forEach((r, i) => { if (r > best[2]) best = [quantity, i, r]; });
  }
  return best;
}
