// spm-planner playground: a planned motion between its samples, for the animation and for the
// live mode's start state. A plan body samples the motion every sample_period from 0 and at its
// end: `time` (N) [s] and `actuators.position/velocity/acceleration` (N, 2) in its angle_unit.
"use strict";

export function sampleIndex(time, t) {
  // k with time[k] <= t <= time[k + 1], 0 <= k <= N - 2 (N >= 2), by bisection.
  let lo = 0;
  let hi = time.length - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (time[mid] <= t) lo = mid;
    else hi = mid;
  }
  return lo;
}

function where(time, t) {
  // [k, s, h]: t lies a fraction s of the way from sample k to k + 1, h apart [s]; clamped.
  const n = time.length;
  if (n < 2 || t <= time[0]) return [0, 0, 1];
  if (t >= time[n - 1]) return [n - 2, 1, time[n - 1] - time[n - 2] || 1];
  const k = sampleIndex(time, t);
  const h = time[k + 1] - time[k];
  return [k, h > 0 ? (t - time[k]) / h : 0, h || 1];
}

function hermite(p0, m0, p1, m1, h, s) {
  // The cubic with values p0, p1 and slopes m0, m1 at the ends of an interval h long.
  const s2 = s * s;
  const s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0 + (3 * s2 - 2 * s3) * p1 + (s3 - s2) * h * m1;
}

export function stateAt(plan, t) {
  // The actuators' state at time t [s] of the plan, in its angle_unit: the position by the
  // cubic through the neighbouring samples' positions and velocities; velocity and acceleration
  // linear between them, so that neither exceeds what the (verified) samples reach.
  const a = plan.actuators;
  if (plan.time.length < 2) {
    return { position: [...a.position[0]], velocity: [...a.velocity[0]], acceleration: [...a.acceleration[0]] };
  }
  const [k, s, h] = where(plan.time, t);
  const lerp = (x) => [0, 1].map((i) => x[k][i] + s * (x[k + 1][i] - x[k][i]));
  return {
    position: [0, 1].map((i) => hermite(a.position[k][i], a.velocity[k][i], a.position[k + 1][i], a.velocity[k + 1][i], h, s)),
    velocity: lerp(a.velocity),
    acceleration: lerp(a.acceleration),
  };
}

export function orientationAt(plan, t) {
  // The platform's (phi_y, phi_x) at time t [s], by the cubic through the samples' orientations
  // and rates, in the plan's angle_unit.
  const p = plan.platform;
  if (plan.time.length < 2) return [...p.orientation[0]];
  const [k, s, h] = where(plan.time, t);
  return [0, 1].map((i) => hermite(p.orientation[k][i], p.velocity[k][i], p.orientation[k + 1][i], p.velocity[k + 1][i], h, s));
}

function unit(v) {
  const n = Math.hypot(v[0], v[1], v[2]) || 1;
  return [v[0] / n, v[1] / n, v[2] / n];
}

export function frameAt(links, t) {
  // The mechanism at time t [s] from a /v1/linkage body at the times links.time: each unit
  // vector interpolated between the two neighbouring poses and normalised again.
  const [k, s] = where(links.time, t);
  const next = Math.min(k + 1, links.time.length - 1);
  const mix = (a, b) => unit([0, 1, 2].map((i) => a[i] + s * (b[i] - a[i])));
  return {
    axes: links.actuator_axes,
    joints: links.joints[k].map((v, i) => mix(v, links.joints[next][i])),
    platform: links.platform[k].map((v, i) => mix(v, links.platform[next][i])),
  };
}
