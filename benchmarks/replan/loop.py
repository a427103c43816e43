"""The closed loop: a simulated robot re-planned over ``/v1/stream`` while it moves.

The robot is planner.mujoco's model of the mechanism (``Simulation``), on the wall clock: step k
is the robot at k dt after the loop's start, so the service's latency acts on the robot as it
would on a real one. Each servo step holds ``tau = tau_ff + kp (theta_ref - theta) + kd
(theta_dot_ref - theta_dot)`` with ``tau_ff`` the mean of the reference torques at the step's
two ends (as planner.mujoco.replay.track does).

The steps are computed when they are needed, not paced one by one: the client waits on the
session until an answer arrives or the next tick is due; an answer that arrives at wall time w
is spliced at the first step at or after w, the steps before it taken with the reference
followed until then; and once no request is outstanding, the steps up to the next tick are
taken at once, while the service has nothing to do. The motion is the one a robot paced at its
servo rate would make (the same steps, the same references, each splice at the step its
answer's arrival gives); what changes is when the client uses the machine's 2 cores, which the
service shares with it, as a robot's controller, on its own hardware, would not. Measured
(2026-12-22, 15-20 s loops, interleaved): a paced client took 10.5-14.6 ms of CPU a tick, 1000
wake-ups a second, running beside every solve; this one 5.8-6.7 ms, between them, and its lag
(``lag_max``: how late a tick's request left) 2-11 ms against 6-17 ms.

Every TICK the target moves (benchmarks.replan.task) and the client sends the robot's measured
state (MuJoCo's actuator angles and rates) and the acceleration of the reference it follows
at that instant, with the waypoints ahead, id = the tick's index. Not the engine's
acceleration: that is the PD's answer to the tracking error, and a jerk-limited plan must
carry an acceleration on for a / j_max before it can change it, so feeding it back closed a
positive loop (measured with MuJoCo's qacc sent, 2026-12-21: ruckig's loop diverged, MuJoCo
unstable after 15.5 s of a 30 s run, and a 60 s run reached 17.8 deg from home with torques 148
times the limit; with the reference's, the same 30 s stayed within 8.1 deg of home, torques
within 1.5 times the limit, tracking within 7e-3 rad). A real controller knows its
reference's acceleration and seldom measures its own; the reference's acceleration is
continuous at a splice, as jerk-limited motion means it to be.

The robot keeps following the plan it has until an answer arrives; a plan is spliced in from
the first step at or after its arrival, its time 0 being the measured state's time (so at time
t the reference is the plan at t - t_meas, the latency included). Not spliced: a plan older
than the one followed, and a plan that arrives more than MAX_PLAN_AGE after its measurement
(stale: the robot is no longer where it starts, and the reference would jump by what the two
plans parted over that time). After the last step the loop waits (at most DRAIN_TIMEOUT) for
the answers still due, which count in the latencies but are not executed.

The client's heap is frozen for the loop (``gc.freeze``, as a real-time controller keeps its
collector off its servo loop): the objects made before it (MuJoCo, numpy, the planner's model:
about 230,000) are left out of every collection. Measured on 2026-12-21 without it, a 30 s
ruckig loop had 4 full collections of up to 162 ms in this process (the simulation fell as far
behind the wall clock), and every answer received during one was stamped that late: the
service's latency, as measured, carried the client's pauses.

A simulation that MuJoCo finds unstable (its bad qpos, qvel or qacc warning) ends the run
there (``LoopRecord.diverged_at``): MuJoCo would reset it and go on from the home pose. So does a
robot whose measured angles assemble no orientation of the working mode (``LoopRecord.lost``:
pushed through a singularity, past the workspace's edge): no request can start from there.
"""

from __future__ import annotations

import gc
import json
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from websockets.sync.client import ClientConnection, connect

from benchmarks.replan.reference import (
    SAMPLE_TOLERANCE,
    Reference,
    from_plan,
    hold,
)
from benchmarks.replan.task import (
    HOME,
    METHODS,
    TICK,
    at_rest,
    method_limits,
    plan_request,
    target_walk,
    waypoints_ahead,
)
from planner.errors import PlannerError
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import inverse_kinematics
from planner.mujoco.replay import DEFAULT_GAINS, PdGains
from planner.mujoco.simulation import Simulation
from planner.start import StartState, platform_start

__all__ = [
    "DRAIN_TIMEOUT",
    "MAX_PLAN_AGE",
    "OPEN_TIMEOUT",
    "LoopRecord",
    "Update",
    "run_loop",
]

FloatArray = NDArray[np.float64]

OPEN_TIMEOUT = 10.0  # [s] to open the WebSocket session
DRAIN_TIMEOUT = 30.0  # [s] after the last step, for the answers still due
MAX_PLAN_AGE = 2 * TICK  # [s] a plan arriving later than this after its measurement is stale
UNSTABLE = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")  # MuJoCo's divergence warnings
REST_MODEL = "rigid_body"  # the dynamics model of the torque that holds a pose at rest
DECLINED_FIELD = "start.velocity"  # the field of a path method's 422 for a start it cannot take


@dataclass
class Update:
    """One tick's request and what became of it (times from time.perf_counter, [s])."""

    tick: int
    t: float  # [s] simulated time of the measured state (the plan's time 0)
    position: FloatArray  # (2,) [rad] measured actuator angles sent
    velocity: FloatArray  # (2,) [rad/s] measured rates sent
    pose: FloatArray  # (2,) [rad] the platform orientation they assemble (phi_y, phi_x)
    acceleration: FloatArray  # (2,) [rad/s^2] the reference's accelerations sent (module doc)
    sent: float = math.nan  # when the frame was sent
    answered: float | None = None  # when its answer was received (None: never)
    status: int | str | None = None  # 200, 4xx, "superseded"; None: unanswered
    problem_field: str | None = None  # a refusal's field
    problem_type: str | None = None  # a refusal's type
    problem_detail: str | None = None  # and its detail
    request: dict[str, Any] | None = None  # the body sent (without its id), to replay it
    position_gap: float | None = None  # [rad] max |first sample - measured| of its plan
    velocity_gap: float | None = None  # [rad/s] the same for the rates
    violations: int = 0  # its plan's samples beyond a torque or velocity limit
    # the measured state could not keep the limits: beyond the velocity limit already, or,
    # under a jerk limit j, accelerating into it too fast to stop in time (|v + a |a| / (2 j)|
    # > the limit), or its acceleration needing more torque than the limit (the plan says so:
    # a torque window in its stats.braking.torque_durations)
    start_over_limit: bool = False
    fallback: bool = False  # its plan was a fallback (the plan body's fallback member)
    solve_time: float | None = None  # [s] its plan's stats.solve_time (the planner's own)
    switched: float | None = None  # [s] simulated time it was spliced in (None: never)
    stale: bool = False  # its plan arrived more than MAX_PLAN_AGE after the measurement
    jump: tuple[float, float] | None = None  # [rad, rad/s] reference change at the splice

    @property
    def declined(self) -> bool:
        """A refusal of the start (a path method's 422 naming start.velocity)."""
        return isinstance(self.status, int) and self.problem_field == DECLINED_FIELD


def _torque_braked(plan: dict[str, Any]) -> bool:
    """Whether ``plan`` (a plan body) excuses a start's torque: a torque window in its
    ``stats.braking.torque_durations`` (docs/ruckig.md, "From a moving start")."""
    braking = plan["stats"].get("braking") or {}
    return any(w > 0.0 for w in braking.get("torque_durations") or ())


@dataclass
class LoopRecord:
    """One method's run: every servo step (rows k at time k dt) and every tick's update."""

    method: str
    dt: float  # [s] servo step
    time: FloatArray  # (n,) [s]
    theta: FloatArray  # (n, 2) [rad] executed actuator angles at the step's start
    theta_dot: FloatArray  # (n, 2) [rad/s] executed rates
    theta_ref: FloatArray  # (n, 2) [rad] the reference followed
    torque: FloatArray  # (n, 2) [N m] applied over the step
    feedforward: FloatArray  # (n, 2) [N m] its feedforward part
    targets: FloatArray  # (ticks, 2) [rad] the target of each tick
    updates: list[Update]
    plans: list[tuple[float, FloatArray]] = field(default_factory=list)  # (t0, phi (N, 2))
    wall_seconds: float = 0.0  # [s] the loop's wall time (drain excluded)
    lag_max: float = 0.0  # [s] how late, at worst, a tick's request left (after its wall time)
    diverged_at: float | None = None  # [s] when MuJoCo found the simulation unstable (run ended)
    # [s] and why, when the measured angles assembled no orientation of the working mode (the
    # robot was pushed out of it: the run ended)
    lost: tuple[float, str] | None = None


class _Loop:
    """The state of one run (module docstring); ``run`` drives it."""

    def __init__(
        self, method: str, sim: Simulation, steps: int, targets: FloatArray, gains: PdGains
    ) -> None:
        self.method, self.sim, self.gains = method, sim, gains
        self.dt = sim.options.timestep
        self.per_tick = round(TICK / self.dt)
        self.act = list(sim.dofs.actuators)
        limits = method_limits(method)
        self.torque_limit = np.asarray(limits["torque"]) * (1 + SAMPLE_TOLERANCE)
        self.velocity_limit = np.asarray(limits["velocity"]) * (1 + SAMPLE_TOLERANCE)
        self.jerk_limit = np.asarray(limits["jerk"]) if "jerk" in limits else None
        phi = np.array([HOME])
        theta0 = inverse_kinematics(phi, sim.mech, sim.mode)[0]
        rest = actuator_torque(phi, 0 * phi, 0 * phi, REST_MODEL, sim.mech, sim.mode)[0]
        sim.set_state(theta0, np.zeros(2))
        self.reference: Reference = hold(theta0, rest, self.dt)
        self.followed = -1  # the tick of the plan followed (-1: the hold)
        self.record = LoopRecord(
            method, self.dt, np.arange(steps) * self.dt,
            *(np.zeros((steps, 2)) for _ in range(5)), targets, [],
        )  # fmt: skip
        self.figure_until = 0.0  # [s] plans measured before this are kept for the figure
        self.running = True
        self.started = 0.0  # time.perf_counter() at step 0
        self.next_step = 0  # the first servo step not taken yet
        self.outstanding = 0  # requests sent and not answered yet
        self.warned = 0  # MuJoCo's warnings of an unstable simulation before the loop

    # -- the servo step and the tick -----------------------------------------------------

    def control(self, k: int, t: float) -> FloatArray:
        """The torque of step ``k`` at time ``t``, recorded with the state it acts on."""
        theta, theta_dot = self.sim.actuator_state
        ref = self.reference
        i, j = ref.index(t), ref.index(t + self.dt)
        ff = (ref.torque[i] + ref.torque[j]) / 2
        kp, kd = np.asarray(self.gains.kp), np.asarray(self.gains.kd)
        tau = ff + kp * (ref.theta[i] - theta) + kd * (ref.theta_dot[i] - theta_dot)
        r = self.record
        r.theta[k], r.theta_dot[k], r.theta_ref[k] = theta, theta_dot, ref.theta[i]
        r.torque[k], r.feedforward[k] = tau, ff
        return np.asarray(tau)

    def send(self, ws: ClientConnection, k: int, t: float) -> None:
        """Measure the state at step ``k`` and send its request (with the reference's
        acceleration at ``t``: the module's docstring says why)."""
        tick = k // self.per_tick
        theta, theta_dot = self.record.theta[k].copy(), self.record.theta_dot[k].copy()
        theta_ddot = self.reference.theta_ddot[self.reference.index(t)].copy()
        try:
            state = StartState(tuple(theta), tuple(at_rest(theta_dot)))
            start = platform_start(state, self.sim.mech, self.sim.mode)
        except PlannerError as error:  # the robot left its working mode: nothing to plan from
            self.record.lost = (t, error.message)
            return
        count = METHODS[self.method].waypoints
        ahead = waypoints_ahead(start.phi, start.phi_dot, self.record.targets[tick], count)
        body = plan_request(self.method, theta, theta_dot, theta_ddot, ahead)
        text = json.dumps({"id": tick, **body})
        update = Update(tick, t, theta, theta_dot, start.phi, theta_ddot, request=body)
        self.record.updates.append(update)
        update.sent = time.perf_counter()
        ws.send(text)

    # -- the answers -----------------------------------------------------------------------

    def await_until(self, ws: ClientConnection, step: int) -> bool:
        """Handle every frame received until the wall clock reaches servo step ``step``, each
        spliced at the first step at or after its arrival (the steps before it taken first),
        and the steps up to ``step`` taken as soon as no request is outstanding (module
        docstring); False if the simulation diverged meanwhile."""
        until = self.started + step * self.dt
        while (remaining := until - time.perf_counter()) > 0:
            try:
                text = ws.recv(timeout=remaining)
            except TimeoutError:
                break
            now = time.perf_counter()
            arrival = math.ceil((now - self.started) / self.dt - 1e-9)
            arrival = min(max(arrival, self.next_step), step)
            if not self.advance(arrival):
                return False
            self.receive(text, now, arrival * self.dt)
            self.outstanding -= 1
            if not self.outstanding and not self.advance(step):
                return False
        return True

    def advance(self, step: int) -> bool:
        """Take the servo steps from the next one up to ``step`` (excluded) under the
        reference followed; False if MuJoCo found the simulation unstable (the record then
        ends at that step)."""
        return all(self.step(k, self.control(k, k * self.dt)) for k in range(self.next_step, step))

    def step(self, k: int, tau: FloatArray) -> bool:
        """Servo step ``k`` under torque ``tau`` (2,) [N m]; False if MuJoCo then found the
        simulation unstable (the record ends at that step)."""
        self.sim.step(tau)
        self.next_step = k + 1
        if self.warnings() > self.warned:
            self.record.diverged_at = k * self.dt
            self.record = _truncated(self.record, k + 1)
            return False
        return True

    def receive(self, text: str | bytes, now: float, t: float) -> None:
        """One answer frame, received at ``now``, at simulated time ``t``."""
        answer = json.loads(text)
        update = self.record.updates[int(answer["id"])]
        update.answered, update.status = now, answer["status"]
        if update.status == 200:
            self.splice(update, answer["plan"], t)
        elif isinstance(update.status, int):
            problem = answer.get("problem", {})
            update.problem_field, update.problem_type = problem.get("field"), problem.get("type")
            update.problem_detail = problem.get("detail")

    def splice(self, update: Update, plan: dict[str, Any], t: float) -> None:
        """Check a plan against the state it was asked from, and follow it from time ``t``."""
        act = plan["actuators"]
        velocity = np.asarray(act["velocity"], dtype=float)
        update.position_gap = float(np.abs(np.asarray(act["position"][0]) - update.position).max())
        update.velocity_gap = float(np.abs(velocity[0] - update.velocity).max())
        torque = np.abs(np.asarray(act["torque"], dtype=float))
        beyond = (torque > self.torque_limit) | (np.abs(velocity) > self.velocity_limit)
        update.violations = int(beyond.any(axis=1).sum()) + (not plan["verification"]["ok"])
        update.start_over_limit = self.over_limit(update) or _torque_braked(plan)
        update.fallback = plan.get("fallback") is not None
        update.solve_time = plan["stats"].get("solve_time")
        if update.t < self.figure_until:
            orientation = np.asarray(plan["platform"]["orientation"], dtype=float)
            self.record.plans.append((update.t, orientation))
        update.stale = self.running and t - update.t > MAX_PLAN_AGE + 1e-9
        if not self.running or update.stale or update.tick <= self.followed:
            return
        new = from_plan(plan, update.t, self.dt, self.rest_torque(plan))
        old, i = self.reference, new.index(t)
        k = old.index(t)
        update.jump = (
            float(np.abs(new.theta[i] - old.theta[k]).max()),
            float(np.abs(new.theta_dot[i] - old.theta_dot[k]).max()),
        )
        self.reference, self.followed, update.switched = new, update.tick, t

    def over_limit(self, update: Update) -> bool:
        """Whether ``update``'s measured state could not keep the velocity limit (Update)."""
        v, a = update.velocity, update.acceleration
        reach = v if self.jerk_limit is None else v + a * np.abs(a) / (2 * self.jerk_limit)
        return bool((np.maximum(np.abs(v), np.abs(reach)) > self.velocity_limit).any())

    def rest_torque(self, plan: dict[str, Any]) -> FloatArray:
        """The torque (2,) [N m] that holds the plan's last pose (the model's gravity torque)."""
        phi = np.asarray(plan["platform"]["orientation"][-1], dtype=float)[None, :]
        zero = np.zeros_like(phi)
        rest = actuator_torque(phi, zero, zero, REST_MODEL, self.sim.mech, self.sim.mode)
        return np.asarray(rest[0])

    def drain(self, ws: ClientConnection) -> None:
        """Wait for the answers still due (at most DRAIN_TIMEOUT)."""
        self.running = False
        deadline = time.perf_counter() + DRAIN_TIMEOUT
        t = float(self.record.time[-1]) + self.dt if len(self.record.time) else 0.0
        while any(u.status is None for u in self.record.updates):
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                return
            try:
                text = ws.recv(timeout=remaining)
            except TimeoutError:
                return
            self.receive(text, time.perf_counter(), t)

    def warnings(self) -> int:
        """How many times MuJoCo has warned of an unstable simulation so far."""
        mj = self.sim.mujoco
        return sum(int(self.sim.data.warning[getattr(mj.mjtWarning, w)].number) for w in UNSTABLE)

    def run(self, ws: ClientConnection) -> None:
        """Every tick's request at its wall time and every answer spliced at its arrival,
        until the end, a divergence or the robot's loss (module docstring)."""
        self.started, self.warned = time.perf_counter(), self.warnings()
        steps = len(self.record.time)
        for k in range(0, steps, self.per_tick):
            if not (self.await_until(ws, k) and self.advance(k)):
                break
            late = time.perf_counter() - (self.started + k * self.dt)
            self.record.lag_max = max(self.record.lag_max, late)
            tau = self.control(k, k * self.dt)
            self.send(ws, k, k * self.dt)
            if self.record.lost is not None:
                self.record = _truncated(self.record, k + 1)
                break
            self.outstanding += 1
            if not self.step(k, tau):
                break
        else:
            if self.await_until(ws, steps):
                self.advance(steps)
        self.record.wall_seconds = time.perf_counter() - self.started


def _truncated(record: LoopRecord, steps: int) -> LoopRecord:
    """``record`` with its first ``steps`` servo steps only."""
    arrays = ("time", "theta", "theta_dot", "theta_ref", "torque", "feedforward")
    return replace(record, **{name: getattr(record, name)[:steps] for name in arrays})


def run_loop(
    url: str,
    method: str,
    seconds: float,
    seed: int,
    sim: Simulation,
    figure_seconds: float = 0.0,
    gains: PdGains = DEFAULT_GAINS,
) -> LoopRecord:
    """``method`` re-planned over the ``/v1/stream`` at ``url`` (ws://...) for ``seconds`` [s] of
    simulated time, the robot starting at rest at HOME, the target walk of ``seed``; the
    platform paths of the plans measured before ``figure_seconds`` are kept."""
    dt = sim.options.timestep
    steps = round(seconds / dt)
    ticks = -(-steps // round(TICK / dt))
    loop = _Loop(method, sim, steps, target_walk(seed, ticks), gains)
    loop.figure_until = figure_seconds
    # no compression: deflating each plan would cost both ends time on every answer
    with connect(url, open_timeout=OPEN_TIMEOUT, max_size=None, compression=None) as ws:
        gc.collect()
        gc.freeze()  # the set-up's objects out of every collection (module docstring)
        try:
            loop.run(ws)
        finally:
            gc.unfreeze()
        loop.drain(ws)
    return loop.record
