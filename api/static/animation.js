// spm-planner playground: the shown motion played in real time: the mechanism drawn at each
// animation frame (its unit vectors from POST /v1/linkage) and a time cursor across the plots.
import { drawMechanism } from "/static/mechanism.js";
import { frameAt, orientationAt, stateAt } from "/static/motion.js";
import { moveCursor } from "/static/plots.js";
import { authorization } from "/static/token.js";

const PLOTS = ["plot-position", "plot-velocity", "plot-torque"];
const LOOP_REST = 0.8; // [s] a replayed plan rests at its end this long before it starts again
const MAX_LINKAGE_POSES = 2000; // poses asked of /v1/linkage per plan (every k-th sample)

export async function fetchLinkage(plan, request) {
  // The mechanism at the plan's samples (every k-th, and the last) as a /v1/linkage body, with
  // their times as `time`; Error with the problem's detail if the service refuses them.
  const n = plan.time.length;
  const stride = Math.max(1, Math.ceil(n / MAX_LINKAGE_POSES));
  const picked = [];
  for (let k = 0; k < n; k += stride) picked.push(k);
  if (picked[picked.length - 1] !== n - 1) picked.push(n - 1);
  const body = {
    orientations: picked.map((k) => plan.platform.orientation[k]),
    angle_unit: plan.angle_unit,
    working_mode: request.working_mode,
  };
  if (request.mechanism) body.mechanism = request.mechanism;
  const response = await fetch("/v1/linkage", {
    method: "POST",
    headers: { "Content-Type": "application/json", Accept: "application/json", ...authorization() },
    body: JSON.stringify(body),
  });
  const data = await response.json();
  if (!response.ok) throw new Error(data.detail || `error ${response.status}`);
  data.time = picked.map((k) => plan.time[k]);
  return data;
}

export class Player {
  // Plays one plan at a time from an origin on the page's clock (performance.now()); at each
  // frame drawn, onFrame(t) [s] after the mechanism and the cursors.
  constructor(canvas, label, onFrame) {
    this.canvas = canvas;
    this.label = label;
    this.onFrame = onFrame || (() => {});
    this.plan = null;
    this.links = null;
    this.loop = false;
    this.origin = 0; // [ms] the page's time at the plan's t = 0
    this.shown = null; // the time last drawn [s]
    this.frames = 0; // frames drawn since the last show()
    this.running = false;
  }

  show(plan, links, { offset = 0, loop = false } = {}) {
    // Play ``plan`` from its time ``offset`` [s] now; ``loop``: again and again, else it rests
    // at its end. ``links``: fetchLinkage's body, or null to draw no mechanism.
    this.plan = plan;
    this.links = links;
    this.loop = loop;
    this.origin = performance.now() - 1000 * offset;
    this.shown = null;
    this.frames = 0;
    if (!this.running) {
      this.running = true;
      requestAnimationFrame(() => this.tick());
    }
  }

  clear() {
    this.plan = null;
    this.links = null;
    this.canvas.getContext("2d").clearRect(0, 0, this.canvas.width, this.canvas.height);
    this.label.textContent = "–";
    this.onFrame(0);
  }

  hold() {
    // Stop replaying: from the time shown now, play on to the end and rest there.
    if (!this.plan || !this.loop) return;
    this.origin = performance.now() - 1000 * this.time();
    this.loop = false;
  }

  time() {
    // The shown plan's time now [s]: in [0, duration].
    if (!this.plan) return 0;
    const elapsed = (performance.now() - this.origin) / 1000;
    const duration = this.plan.duration;
    if (this.loop) return Math.min(elapsed % (duration + LOOP_REST), duration);
    return Math.min(Math.max(elapsed, 0), duration);
  }

  state(t = this.time()) {
    // The actuators' state (position, velocity, acceleration) at t [s], by default now; null
    // without a plan.
    return this.plan ? stateAt(this.plan, t) : null;
  }

  orientation(t = this.time()) {
    // The platform's orientation at t [s], by default now; null without a plan.
    return this.plan ? orientationAt(this.plan, t) : null;
  }

  tick() {
    if (!this.plan) {
      this.running = false;
      return;
    }
    const t = this.time();
    if (t !== this.shown) {
      this.shown = t;
      if (this.links) drawMechanism(this.canvas, frameAt(this.links, t));
      for (const id of PLOTS) moveCursor(id, t);
      this.label.textContent = t.toFixed(2);
      this.canvas.dataset.time = t.toFixed(4);
      this.frames += 1;
      this.onFrame(t);
    }
    requestAnimationFrame(() => this.tick());
  }
}
