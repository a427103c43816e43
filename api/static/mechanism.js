// spm-planner playground: the mechanism drawn on a canvas, an orthographic view of the unit
// sphere about the spherical centre. Every point is a unit vector of POST /v1/linkage (the
// library's kinematics): the actuators' axes A_i, the legs' joints T_i, the platform's axes
// R e_x = P_1, R e_y = P_2 and R e_z. Links are great-circle arcs: a lower link from A_i to T_i
// (alpha1 long), an upper link from T_i to P_i (alpha2 long); the platform is the disk
// spanned by P_1 and P_2, its normal drawn as a short arrow.
"use strict";

const VIEW = { azimuth: 45, elevation: 28 }; // [deg] the direction the mechanism is seen from
const EXTENT = 1.45; // [-] half the canvas's width in sphere radii
const SHAFT = 1.3; // [-] the motors' shafts reach out to this radius along A_i
const NORMAL = 0.6; // [-] length of the platform's normal arrow
const ARC_POINTS = 24; // points of each drawn link
const RIM_POINTS = 72; // points of each drawn circle
const COLOURS = ["#1f77b4", "#ff7f0e"]; // actuator 1, 2: as in the plots
const PLATFORM = "#1f3b57";

const rad = (deg) => (deg * Math.PI) / 180;
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const scale = (v, k) => [v[0] * k, v[1] * k, v[2] * k];

function camera() {
  // Screen axes (right, up) of the view direction.
  const az = rad(VIEW.azimuth);
  const el = rad(VIEW.elevation);
  return {
    right: [-Math.sin(az), Math.cos(az), 0],
    up: [-Math.sin(el) * Math.cos(az), -Math.sin(el) * Math.sin(az), Math.cos(el)],
  };
}

function arc(a, b) {
  // Points of the great-circle arc from unit vector a to unit vector b.
  const w = Math.acos(Math.min(1, Math.max(-1, dot(a, b))));
  if (w < 1e-9) return [a, b];
  const out = [];
  for (let k = 0; k <= ARC_POINTS; k++) {
    const s = k / ARC_POINTS;
    const p = Math.sin((1 - s) * w) / Math.sin(w);
    const q = Math.sin(s * w) / Math.sin(w);
    out.push([0, 1, 2].map((i) => p * a[i] + q * b[i]));
  }
  return out;
}

function circle(u, v, centre) {
  // Points of centre + cos(t) u + sin(t) v over a full turn.
  const out = [];
  for (let k = 0; k <= RIM_POINTS; k++) {
    const t = (2 * Math.PI * k) / RIM_POINTS;
    out.push([0, 1, 2].map((i) => centre[i] + Math.cos(t) * u[i] + Math.sin(t) * v[i]));
  }
  return out;
}

export function drawMechanism(canvas, frame) {
  // Draw one frame ({axes (2, 3), joints (2, 3), platform (3, 3)}, unit vectors) on canvas.
  const ctx = canvas.getContext("2d");
  const { width, height } = canvas;
  const { right, up } = camera();
  const px = Math.min(width, height) / (2 * EXTENT); // [px] per sphere radius
  const at = (v) => [width / 2 + px * dot(v, right), height / 2 - px * dot(v, up)];
  const line = (points, style, lineWidth, fill) => {
    ctx.beginPath();
    points.forEach((p, k) => (k ? ctx.lineTo(...at(p)) : ctx.moveTo(...at(p))));
    if (fill) {
      ctx.fillStyle = fill;
      ctx.fill();
    }
    ctx.strokeStyle = style;
    ctx.lineWidth = lineWidth;
    ctx.stroke();
  };
  const dotAt = (v, r, colour) => {
    ctx.beginPath();
    ctx.arc(...at(v), r, 0, 2 * Math.PI);
    ctx.fillStyle = colour;
    ctx.fill();
  };
  ctx.clearRect(0, 0, width, height);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, width, height);
  ctx.lineCap = "round";
  // the sphere's outline, and the base: the circle through both actuators' axes
  ctx.setLineDash([3, 4]);
  ctx.beginPath();
  ctx.arc(width / 2, height / 2, px, 0, 2 * Math.PI);
  ctx.strokeStyle = "#bbb";
  ctx.lineWidth = 1;
  ctx.stroke();
  ctx.setLineDash([]);
  const z = frame.axes[0][2];
  const r = Math.sqrt(Math.max(0, 1 - z * z));
  line(circle([r, 0, 0], [0, r, 0], [0, 0, z]), "#888", 1.5, "rgba(120, 120, 120, 0.15)");
  // the platform: the disk through P_1 and P_2, and its normal
  const [p1, p2, normal] = frame.platform;
  line(circle(p1, p2, [0, 0, 0]), PLATFORM, 1.5, "rgba(31, 59, 87, 0.15)");
  line([[0, 0, 0], p1], PLATFORM, 1, null);
  line([[0, 0, 0], p2], PLATFORM, 1, null);
  line([[0, 0, 0], scale(normal, NORMAL)], PLATFORM, 2.5, null);
  dotAt(scale(normal, NORMAL), 3.5, PLATFORM);
  // each leg: its motor's shaft along A_i, the lower link A_i -> T_i, the upper T_i -> P_i
  frame.axes.forEach((axis, i) => {
    const joint = frame.joints[i];
    const tip = frame.platform[i];
    line([[0, 0, 0], axis], "#ccc", 1, null);
    line([axis, scale(axis, SHAFT)], "#555", 7, null);
    line(arc(axis, joint), COLOURS[i], 5, null);
    line(arc(joint, tip), COLOURS[i], 2.5, null);
    dotAt(axis, 4.5, "#333");
    dotAt(joint, 4, COLOURS[i]);
    dotAt(tip, 4, PLATFORM);
    ctx.fillStyle = "#333";
    ctx.font = "11px system-ui, sans-serif";
    const [x, y] = at(scale(axis, SHAFT + 0.08));
    ctx.fillText(`A${i + 1}`, x - 6, y + 4);
  });
  dotAt([0, 0, 0], 2.5, "#333");
}
