"""benchmarks.replan's loop on a clock of its own: when it takes the robot's steps and where it
splices each answer, against a session that answers each request after a scripted latency.

The plans are real (ruckig's, from the worker in process); the session and the clock are not:
the clock moves only while the loop waits on the session, so the test does not depend on the
machine's speed. The loop must splice an answer at the first servo step at or after its
arrival, take no step while a request is outstanding but to catch up to an arrival or a tick,
and give the motion of a robot stepped one servo step at a time with the same splices.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

import benchmarks.replan.loop as loop_module
from api.body import validate_body
from api.plan.request import plan_job
from api.plan.worker import solve_and_render
from api.schemas import PlanRequest
from api.settings import Settings
from benchmarks.replan.task import TICK, target_walk
from planner.model.mechanism import TABLE1
from planner.mujoco.replay import DEFAULT_GAINS
from planner.mujoco.simulation import Simulation

SECONDS = 0.6  # [s] simulated: 12 ticks
# [s] each tick's answer after its request (ticks 0-11): within the tick; one arriving after the
# next tick's request and overtaken by that tick's answer (tick 1); one at the tick's last step,
# one within a step; then two outstanding answered in order (ticks 7 and 8: the first must not
# take the steps ahead while the second is due)
LATENCIES = (
    0.012, 0.0615, 0.0031, 0.0495, 0.020, 0.0004,
    0.012, 0.0615, 0.0151, 0.0495, 0.020, 0.0004,
)  # fmt: skip


@dataclass
class ScriptedSession:
    """A ``/v1/stream`` session on the loop's clock: each request answered with its plan (the
    worker's, in process) LATENCIES after it was sent, in the order they are due."""

    clock: list[float]  # [s] the time now, one element, shared with the loop's perf_counter
    due: list[tuple[float, str]] = field(default_factory=list)  # (arrival, frame)
    plans: dict[int, dict[str, Any]] = field(default_factory=dict)  # each tick's plan body
    sent: int = 0
    steps_at_send: list[int] = field(default_factory=list)  # servo steps taken at each send
    loop: Any = None

    def send(self, text: str) -> None:
        request = json.loads(text)
        frame_id = request.pop("id")
        job = plan_job(validate_body(PlanRequest, request), Settings(), "json")
        _, rendered = solve_and_render(job)
        plan = self.plans[frame_id] = json.loads(rendered.body)
        frame = json.dumps({"id": frame_id, "status": 200, "plan": plan})
        latency = LATENCIES[self.sent % len(LATENCIES)]
        self.due.append((self.clock[0] + latency, frame))
        self.due.sort()
        self.sent += 1
        self.steps_at_send.append(self.loop.next_step)

    def recv(self, timeout: float) -> str:
        if self.due and self.due[0][0] <= self.clock[0] + timeout:
            arrival, frame = self.due.pop(0)
            self.clock[0] = max(self.clock[0], arrival)
            return frame
        self.clock[0] += timeout
        raise TimeoutError


@pytest.fixture(scope="module")
def ran() -> tuple[Any, ScriptedSession]:
    clock = [1000.0]
    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setattr(loop_module, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    try:
        sim = Simulation(TABLE1)
        steps = round(SECONDS / sim.options.timestep)
        ticks = -(-steps // round(TICK / sim.options.timestep))
        loop = loop_module._Loop("ruckig", sim, steps, target_walk(7, ticks), DEFAULT_GAINS)
        session = ScriptedSession(clock, loop=loop)
        loop.run(session)  # type: ignore[arg-type]
        loop.drain(session)  # type: ignore[arg-type]
    finally:
        monkeypatch.undo()
    return loop, session


def test_each_answer_is_spliced_at_the_first_step_after_its_arrival(
    ran: tuple[Any, ScriptedSession],
) -> None:
    loop, _ = ran
    updates = loop.record.updates
    assert len(updates) == round(SECONDS / TICK)
    dt = loop.dt
    overtaken = 0
    for update in updates:
        assert update.status == 200
        assert update.answered - update.sent == pytest.approx(
            LATENCIES[update.tick % len(LATENCIES)], abs=1e-12
        )
        arrival = (update.answered - loop.started) / dt
        later = [u for u in updates if u.tick > update.tick and u.answered < update.answered]
        if later:  # overtaken by a later tick's plan: older than the one followed, not spliced
            assert update.switched is None
            overtaken += 1
            continue
        assert update.switched == pytest.approx(math.ceil(arrival - 1e-9) * dt, abs=1e-12)
    assert overtaken == 1  # tick 1's 61.5 ms answer


def test_no_step_is_taken_ahead_while_a_request_is_outstanding(
    ran: tuple[Any, ScriptedSession],
) -> None:
    loop, session = ran
    per_tick = loop.per_tick
    # every request leaves at its tick, with the steps before it taken and none after
    assert session.steps_at_send == [k * per_tick for k in range(len(session.steps_at_send))]
    assert loop.record.lag_max == 0.0  # the clock does not move while the loop computes


def test_the_motion_is_a_robot_stepped_one_step_at_a_time_with_the_same_splices(
    ran: tuple[Any, ScriptedSession],
) -> None:
    loop, session = ran
    sim = Simulation(TABLE1)
    record = loop.record
    paced = loop_module._Loop("ruckig", sim, len(record.time), record.targets, DEFAULT_GAINS)
    answers = {u.tick: u for u in record.updates if u.switched is not None}
    for k in range(len(record.time)):
        t = k * loop.dt
        for tick, update in answers.items():
            if abs(update.switched - t) < 1e-12:
                paced.splice(copy.copy(update), session.plans[tick], t)
        sim.step(paced.control(k, t))
    np.testing.assert_array_equal(paced.record.theta, record.theta)
    np.testing.assert_array_equal(paced.record.torque, record.torque)
    assert len(answers) == len(record.updates) - 1  # all but the one overtaken
