// spm-planner playground: the live mode. Each move of the target re-plans over the WebSocket
// /v1/stream of this service (docs/api.md, "Streaming: /v1/stream"), from the state of the
// shown motion at the moment the request is sent, so the platform goes on from where it is.
//
// One frame is in flight at a time. A move made meanwhile waits here (a later move replaces
// it: counted "coalesced") and is sent when the answer is shown, its start then taken from the
// motion that answer began: every plan starts from the motion on screen when it arrives.
// (The stream's own latest-wins, "superseded", would drop a waiting frame at the service;
// with one frame in flight it has none to drop, but such answers are counted apart.)
// A start the method declines (a 422 naming start.velocity or another start.* field) is
// tried again RETRY_MS later from the motion's new state, until it is taken or MAX_RETRIES.
"use strict";
import { streamProtocols } from "/static/token.js";

export const RETRY_MS = 120; // [ms] a declined start is tried again this much later
export const MAX_RETRIES = 25; // tries of one move's declined start before it is given up
const DEMO_INTERVAL_MS = 300; // [ms] between the scripted moves, once the last is answered
// The scripted drag of /?live=demo: the plan from rest, then the target's moves [deg]
export const DEMO = {
  waypoints: [[-10, -8], [6, 4]],
  moves: [[8, 6], [9, 8], [8, 10], [5, 12], [2, 12], [0, 10], [-2, 8], [-4, 6]],
};

export function streamUrl(location) {
  // The service's /v1/stream on the page's own host: wss:// under https, else ws://.
  return `${location.protocol === "https:" ? "wss:" : "ws:"}//${location.host}/v1/stream`;
}

export class Live {
  // hooks: frame() -> {request, ...} or {skip: why}; show(plan, frame) -> Promise
  // (the answer drawn and playing); problem(answer, frame, note); report(live).
  constructor(url, hooks) {
    this.url = url;
    this.hooks = hooks;
    this.counts = { sent: 0, replans: 0, superseded: 0, declined: 0, fallbacks: 0, errors: 0, coalesced: 0 };
    this.latency = null; // [ms] from the last frame's send to its answer
    this.note = "";
    this.socket = null;
    this.opening = null; // the socket's opening, a Promise
    this.inFlight = null; // the frame sent and not yet answered
    this.wanted = false; // a move waits to be sent
    this.retries = 0;
    this.retryTimer = null;
    this.nextId = 1;
    this.last = null; // the last frame sent: {id, request, sentAt, ...hooks.frame()'s}
    this.waiters = [];
  }

  open() {
    if (!this.opening) {
      this.opening = new Promise((resolve, reject) => {
        const socket = new WebSocket(this.url, streamProtocols()); // the token, if any (token.js)
        socket.addEventListener("open", () => resolve(socket));
        socket.addEventListener("message", (event) => this.receive(event.data));
        socket.addEventListener("close", (event) => this.closed(socket, event));
        socket.addEventListener("error", () => reject(new Error(`no connection to ${this.url}`)));
        this.socket = socket;
      });
      this.opening.catch(() => {});
    }
    return this.opening;
  }

  close() {
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    this.wanted = false;
    if (this.socket) this.socket.close(1000, "live mode off");
    this.socket = null;
    this.opening = null;
    this.inFlight = null;
    this.settle();
  }

  move() {
    // The target (or a waypoint) moved: re-plan, now or when the frame in flight is answered.
    if (this.wanted) this.counts.coalesced += 1;
    this.wanted = true;
    this.retries = 0;
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    this.pump();
  }

  async pump() {
    // Send the waiting move, unless a frame is in flight.
    if (this.inFlight || !this.wanted) return;
    try {
      const socket = await this.open();
      if (this.inFlight || !this.wanted) return;
      if (socket.readyState !== WebSocket.OPEN) throw new Error("the stream closed; the next move reconnects");
      this.wanted = false;
      const frame = this.hooks.frame();
      if (frame.skip) {
        this.tell(`nothing to re-plan: ${frame.skip}`);
        return;
      }
      frame.id = this.nextId++;
      frame.sentAt = performance.now();
      this.inFlight = frame;
      this.last = frame;
      socket.send(JSON.stringify({ id: frame.id, ...frame.request }));
      this.counts.sent += 1;
      this.hooks.report(this);
    } catch (err) {
      this.wanted = false;
      this.counts.errors += 1;
      this.tell(String(err.message || err));
    } finally {
      this.settle();
    }
  }

  async receive(text) {
    const answer = JSON.parse(text);
    const frame = this.inFlight && this.inFlight.id === answer.id ? this.inFlight : null;
    if (frame) this.latency = performance.now() - frame.sentAt;
    try {
      await this.answered(answer, frame);
    } catch (err) {
      this.counts.errors += 1;
      this.tell(`the answer could not be shown: ${err.message || err}`);
    }
    if (frame && this.inFlight === frame) this.inFlight = null;
    this.hooks.report(this);
    this.pump();
    this.settle();
  }

  async answered(answer, frame) {
    if (answer.status === 200) {
      this.counts.replans += 1;
      const fallback = answer.plan.fallback;
      if (fallback) {
        this.counts.fallbacks += 1;
        this.note = `request ${answer.id}: fallback, ${fallback.returned} returned (${fallback.reason})`;
      }
      if (frame) await this.hooks.show(answer.plan, frame);
      return;
    }
    if (answer.status === "superseded") {
      this.counts.superseded += 1;
      if (frame) this.wanted = true; // its move is still to be planned
      return;
    }
    const problem = answer.problem || {};
    const declined = answer.status === 422 && String(problem.field || "").startsWith("start.");
    if (declined) {
      this.counts.declined += 1;
      this.note = `request ${answer.id}: declined start (${problem.field}): ${problem.detail}`;
      if (!this.wanted && this.retries < MAX_RETRIES) {
        this.retries += 1;
        this.retryTimer = setTimeout(() => {
          this.retryTimer = null;
          this.wanted = true;
          this.pump();
        }, RETRY_MS);
      }
    } else {
      this.counts.errors += 1;
      this.note = `request ${answer.id}: ${answer.status} ${problem.title || ""}: ${problem.detail || ""}`;
    }
    this.hooks.problem(answer, frame, this.note);
  }

  closed(socket, event) {
    if (socket !== this.socket) return;
    this.socket = null;
    this.opening = null;
    if (this.inFlight) {
      this.inFlight = null; // unanswered: the next move plans from the motion shown then
      this.counts.errors += 1;
    }
    this.wanted = false;
    if (event.code !== 1000) this.tell(`the stream closed (${event.code} ${event.reason}); the next move reconnects`);
    this.settle();
  }

  tell(note) {
    this.note = note;
    this.hooks.report(this);
  }

  get busy() {
    return Boolean(this.inFlight || this.retryTimer || this.wanted);
  }

  settle() {
    if (this.busy) return;
    for (const resolve of this.waiters.splice(0)) resolve();
  }

  settled() {
    // Resolves once no frame is in flight, none waits and no declined start is to be retried.
    return new Promise((resolve) => {
      this.waiters.push(resolve);
      this.settle();
    });
  }
}

export async function runDemo(page) {
  // /?live=demo: DEMO's plan from rest, then each of its moves re-planned over the stream,
  // the next made DEMO_INTERVAL_MS after the last is answered. page: setWaypoints(list),
  // moveTarget(pose), plan() -> whether it planned, live(on) -> the Live, setState(name, text).
  page.setWaypoints(DEMO.waypoints);
  if (!(await page.plan())) return;
  const live = page.live(true);
  page.setState("streaming", "streaming: scripted drag");
  for (const pose of DEMO.moves) {
    await new Promise((resolve) => setTimeout(resolve, DEMO_INTERVAL_MS));
    page.moveTarget(pose);
    await live.settled();
  }
  document.body.dataset.moves = String(DEMO.moves.length);
  page.setState("streamed", `streamed: ${live.counts.replans} re-plans`);
}
