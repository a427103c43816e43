"""Seeded random plan requests, each response audited independently of the planner's ``verify``.

``python -m benchmarks.fuzz --out DIR [--seed S] [--count N] [--methods toppra,socp]
[--paths linear] [--starts [--anywhere]] [--drives] [--payloads] [--envelopes]`` draws N
requests per method (waypoints in a +-12 deg square, both models, both path kinds, torque limits
from barely feasible to loose, velocity limits, with and without acceleration and jerk limits,
random sample periods), plans each as the service does (``api.plan.request.plan_job`` then
``api.plan.worker.solve``, in a process pool), and audits the returned samples (``--paths``
keeps only those path kinds of the same draw):

- torques recomputed from the returned platform states by ``planner.model.dynamics.actuator_torque``
  (not through ``Trajectory``) must equal the returned torques and keep the torque limits;
- inverse kinematics of the returned orientations must give the returned actuator angles;
- the returned actuator velocities must agree with differences of the returned positions, and
  keep the velocity limits; accelerations and jerk (differences of accelerations) their limits;
- ``verification`` must cover every returned sample (its ratios at least the samples' own).

With ``--starts`` every drawn request is first planned (the source plan), and the request
audited is a re-plan from the source plan's state at a random time (``start``: its actuator
angles, rates and accelerations) through the waypoints still ahead, under the drawn limits. The
source plan is made with SOURCE_ROOM of the room: its velocity and acceleration limits, and its
torque limits' room above the route's static torque, are 90% of the audited request's.

Such a start is feasible by construction: the rest of the source plan is a motion from it
through the targets within the limits, with room. For ruckig and collocation, which leave any
path, that is the whole argument. A path method must follow the path it builds from the start
(``planner.path.PathStart``), and the source's rest is a witness only if it runs along that
path: so a path method's start is where the source passes an interior waypoint (the one nearest
the drawn time), on a spline of three or more waypoints. From there the source's path is a
spline through the same targets on the same chord knots, natural at its end, leaving along the
start's velocity with its curvature: one of the splines ``planner.path.start_paths`` lists (the
lead that is the source's |phi'| there), which a path method tries in turn. Elsewhere on a
spline its first interval would be what is left of the source's, not the chord from the start,
and the new path only close to the old one: a time-optimal source rides its own path's
boundary, and a state on it can be just outside the new path's (``--anywhere`` draws such
starts; a path method declines them with Infeasible naming ``start.velocity`` and the largest
speed it can take, counted as ``declined``, apart from refusals). On a linear path, and on a
spline of two waypoints, the new path is the old one from any point (a straight line, no
curvature). The audit then also checks that the first returned sample is the start
(START_POSITION_TOL, START_RATE_TOL; the acceleration too for the jerk-limited methods, which
match it).

With ``--drives`` every drawn request is also given, from a generator of its own (the draw of
the rest stays the same), a drive (reflected inertia, viscous and Coulomb friction, the Coulomb
term at most half the room between the route's static torque and the torque limit) and, for
half of them, a duty cycle's dwell and an RMS limit of DRIVE_RMS_ROOM times the route's static
torque plus the Coulomb friction (what a slow-down tends to, so one exists). The audit then
recomputes the torque with the drive's terms, and checks ``stats.rms_torque`` against the RMS
limit and the samples' RMS (``benchmarks.fuzz.rms``: fine samples only).

With ``--envelopes`` every drawn request gets a concave torque-speed envelope
(``benchmarks.fuzz.envelopes``), and the audit checks the samples' torques against its curve.

With ``--payloads`` every drawn request's mass, radius and cog height are ranges below Table 1's
values (the upper corner is Table 1, so the static torque is what the draw made feasible, and
an RMS limit drawn with ``--drives`` stays within reach), and the audit checks the torque limits
on PAYLOAD_POINTS^3 points of the box, and ``stats.rms_torque`` against the largest RMS of the
samples over the same points.

Feasibility is known by construction: every limit but torque can be met by slowing down, and the
torque limits are drawn above FEASIBLE_MARGIN times the largest static (gravity) torque along
the motion's route (the platform path for the path methods; for ruckig every pose its actuators
can pass between two waypoints, a box in actuator space), so a slowed plan always exists. A
request so drawn that is answered with an error is a refusal of a feasible request. The bar is 0
violations and 0 refusals. ``DIR/fuzz.json`` holds the settings, the counts, the worst ratios
and every failure with its request, so that any one can be replayed.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from benchmarks.fuzz.cases import EDGE_REQUESTS
from benchmarks.fuzz.envelopes import envelope_problems, with_envelope
from benchmarks.fuzz.payloads import payload_problems, with_payload
from benchmarks.fuzz.rms import rms_problems
from planner.errors import PlannerError
from planner.model.dynamics import actuator_torque
from planner.model.kinematics import forward_kinematics, inverse_kinematics, reachable
from planner.path import make_path
from planner.planners.path_problem import static_torque
from planner.problem import PlanInput, PlanProblem
from planner.trajectory import LIMIT_TOLERANCE, Limits

__all__ = [
    "audit",
    "audit_drawn",
    "main",
    "random_request",
    "requests_for",
    "run",
    "start_request",
]

FloatArray = NDArray[np.float64]

METHODS = ("toppra", "socp", "collocation", "ruckig")
PATH_KINDS = ("spline", "linear")
BOX_DEG = 12.0  # [deg] waypoints are drawn from this square
FEASIBLE_MARGIN = 1.02  # torque limits are at least this times the route's static torque
LOOSE_FACTOR = 4.0  # and at most this times it (or the dynamic scale below)
RATIO_TOL = 1.0 + LIMIT_TOLERANCE  # the guarantee: |value| / limit <= this
SAME_TORQUE_TOL = 1e-9  # [N m] returned torque vs recomputed from the returned states
IK_TOL = 1e-9  # [rad] returned actuator angles vs IK of the returned orientations
TIME_LIMIT = 60.0  # [s] of one plan (generous: the machine is shared)
DRIVE_RMS_ROOM = (1.3, 3.0)  # an RMS limit is drawn between these times static + Coulomb
START_SHARE = (0.05, 0.95)  # a start is the source plan's state at this share of its duration
# The source plan's velocity limits, and its torque limits' room above the route's static
# torque, are this share of the audited request's (module docstring)
SOURCE_ROOM = 0.9
START_POSITION_TOL = 1e-9  # [rad] the first sample's actuator angles against the start's
START_RATE_TOL = 1e-6  # [rad/s], [rad/s^2] its rates (and, jerk-limited, accelerations)
JERK_MATCHING = ("ruckig", "collocation")  # the methods that match a start's acceleration
PATH_DECLINING = ("toppra", "socp")  # the methods that decline a start their path cannot take


def _route_static_torque(waypoints: FloatArray, method: str, model: str, kind: str) -> float:
    """Largest |static torque| [N m] of either actuator along what ``method`` may pass."""
    if method == "ruckig":
        theta = inverse_kinematics(waypoints)
        poses = []
        for a, b in itertools.pairwise(theta):
            g = np.linspace(0.0, 1.0, 21)
            t1, t2 = np.meshgrid(a[0] + g * (b[0] - a[0]), a[1] + g * (b[1] - a[1]))
            box = np.column_stack([t1.ravel(), t2.ravel()])
            for theta_k in box:  # one at a time: FK raises where a pose is unreachable
                try:
                    poses.append(forward_kinematics(theta_k[None])[0])
                except PlannerError:
                    continue
        phi = np.array(poses)
        phi = phi[reachable(phi)]
    else:
        path = make_path(waypoints, kind)
        phi = np.vstack([p.evaluate(np.linspace(0.0, p.length, 400))[0] for p in path.pieces])
    problem = PlanProblem.of(
        PlanInput(waypoints, Limits((1, 1), (1, 1)), path=kind, method="ruckig", model=model)
    )
    return float(np.abs(static_torque(problem, phi)).max())


def random_request(rng: np.random.Generator, method: str) -> dict[str, Any] | None:
    """A request for ``method`` that is feasible by construction, or None where the drawn
    waypoints leave the workspace (drawn again by the caller)."""
    count = int(rng.integers(2, 6))
    waypoints = np.round(rng.uniform(-BOX_DEG, BOX_DEG, (count, 2)), 3)
    model = str(rng.choice(["rigid_body", "paper"]))
    kind = str(rng.choice(list(PATH_KINDS)))
    try:
        static = _route_static_torque(np.radians(waypoints), method, model, kind)
    except Exception:
        return None
    # barely feasible (log-uniform from FEASIBLE_MARGIN) to loose
    factor = float(np.exp(rng.uniform(math.log(FEASIBLE_MARGIN), math.log(LOOSE_FACTOR))))
    torque = [float(static * factor * rng.uniform(1.0, 1.05)) for _ in range(2)]
    velocity = [float(rng.uniform(60.0, 250.0))] * 2  # [deg/s]
    limits: dict[str, Any] = {"torque": torque, "velocity": velocity}
    jerky = method == "ruckig" or (method == "collocation" and rng.uniform() < 0.5)
    if jerky or rng.uniform() < 0.3:
        limits["acceleration"] = [float(rng.uniform(500.0, 5000.0))] * 2  # [deg/s^2]
    if jerky:
        limits["jerk"] = [float(rng.uniform(2e4, 2e5))] * 2  # [deg/s^3]
    return {
        "waypoints": waypoints.tolist(),
        "angle_unit": "deg",
        "method": method,
        "objective": "time",
        "model": model,
        "path": kind,
        "limits": limits,
        "sample_period": float(rng.choice([0.001, 0.002, 0.005, 0.01])),
        "time_limit": TIME_LIMIT,
    }


def with_drive(request: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """``request`` with a drive and, for half of them, an RMS limit over a duty cycle, feasible
    by construction (module docstring)."""
    waypoints = np.radians(np.asarray(request["waypoints"], dtype=float))
    static = _route_static_torque(waypoints, request["method"], request["model"], request["path"])
    torque = np.asarray(request["limits"]["torque"], dtype=float)
    coulomb = rng.uniform(0.0, 0.5, 2) * np.maximum(torque - static, 0.0)
    drive = {
        "inertia": rng.uniform(0.0, 0.02, 2).tolist(),  # [kg m^2]
        "viscous": rng.uniform(0.0, 0.1, 2).tolist(),  # [N m s/rad]
        "coulomb": coulomb.tolist(),  # [N m]
    }
    out = {**request, "drive": drive}
    if rng.uniform() < 0.5:
        rms = (static + coulomb) * rng.uniform(*DRIVE_RMS_ROOM, 2)
        out["limits"] = {**request["limits"], "rms_torque": rms.tolist()}
        out["duty"] = {"dwell": float(rng.uniform(0.0, 1.0))}
    return out


def _with_envelope(request: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """``request`` with a torque-speed envelope above its route's static torque."""
    waypoints = np.radians(np.asarray(request["waypoints"], dtype=float))
    static = _route_static_torque(waypoints, request["method"], request["model"], request["path"])
    return with_envelope(request, static, rng)


def start_request(
    source: dict[str, Any], share: float, anywhere: bool = False
) -> dict[str, Any] | None:
    """A re-plan of ``source`` from its own plan's state at ``share`` (0 to 1) of its duration
    through the waypoints still ahead (module docstring), or None if the source is refused.
    A path method's spline source of three or more waypoints is re-planned from where it passes
    the interior waypoint nearest that time, unless ``anywhere`` (module docstring)."""
    from api.plan.request import plan_job
    from api.schemas import PlanRequest
    from api.settings import Settings
    from planner.planning import plan

    job = plan_job(PlanRequest.model_validate(source), Settings(max_time_limit=TIME_LIMIT), "json")
    static = _route_static_torque(
        np.radians(source["waypoints"]), source["method"], source["model"], source["path"]
    )
    limits = job.input.limits
    torque = tuple(static + SOURCE_ROOM * (tau - static) for tau in limits.torque)
    velocity = tuple(SOURCE_ROOM * v for v in limits.velocity)
    acceleration = (
        None if limits.acceleration is None else tuple(SOURCE_ROOM * a for a in limits.acceleration)
    )
    room = replace(limits, torque=torque, velocity=velocity, acceleration=acceleration)
    try:
        trajectory = plan(replace(job.input, limits=room))
    except PlannerError:
        return None
    t = share * trajectory.duration
    passes = np.asarray(trajectory.waypoint_times)[1:-1]
    at_pass = source["method"] in PATH_DECLINING and source["path"] == "spline"
    if at_pass and not anywhere and len(passes):
        t = float(passes[np.argmin(np.abs(passes - t))])
    ahead = [
        w
        for w, passed in zip(source["waypoints"], trajectory.waypoint_times, strict=True)
        if passed > t + 1e-9
    ]
    state = trajectory.at([t])

    def deg(values: FloatArray) -> list[float]:
        return np.degrees(values[0]).tolist()

    start = {
        "position": deg(state.theta),
        "velocity": deg(state.theta_dot),
        "acceleration": deg(state.theta_ddot),
    }
    return {**source, "waypoints": ahead, "start": start}


def _start_problems(request: dict[str, Any], s: Any) -> list[str]:
    """Where the first returned sample is not the request's start (module docstring)."""
    start = request.get("start")
    if start is None:
        return []
    problems = []
    checks = [("position", s.theta, START_POSITION_TOL), ("velocity", s.theta_dot, START_RATE_TOL)]
    if request["method"] in JERK_MATCHING and request["limits"].get("jerk") is not None:
        checks.append(("acceleration", s.theta_ddot, START_RATE_TOL))
    for name, values, tol in checks:
        gap = float(np.abs(values[0] - np.radians(start[name])).max())
        if gap > tol:
            problems.append(f"the first sample's {name} is {gap:.3g} from the start's")
    return problems


def audit(request: dict[str, Any]) -> dict[str, Any]:
    """Plan ``request`` as the service does and audit the returned samples (module docstring)."""
    from api.plan.request import plan_job
    from api.plan.worker import solve
    from api.schemas import PlanRequest
    from api.settings import Settings

    body = PlanRequest.model_validate(request)
    settings = Settings(max_time_limit=TIME_LIMIT)
    job = plan_job(body, settings, "json")
    started = time.perf_counter()
    try:
        result = solve(job)
    except PlannerError as error:
        declined = error.field == "start.velocity" and request["method"] in PATH_DECLINING
        return {
            "status": "declined" if declined else "refused",
            "error": f"{type(error).__name__}: {error}",
            "wall": time.perf_counter() - started,
        }
    except Exception as error:
        return {
            "status": "crashed",
            "error": f"{type(error).__name__}: {error}",
            "wall": time.perf_counter() - started,
        }
    wall = time.perf_counter() - started
    s, limits, problems = result.sample, job.input.limits, []
    worst: dict[str, float] = {}

    def keep(name: str, values: FloatArray, bound: Any) -> None:
        if bound is None or len(values) == 0:
            return
        ratio = float((np.abs(values) / np.asarray(bound)).max())
        worst[name] = ratio
        if ratio > RATIO_TOL:
            k = int(np.argmax((np.abs(values) / np.asarray(bound)).max(axis=1)))
            problems.append(f"{name} reaches {ratio:.9g} x its limit at t = {s.time[k]:.6g} s")

    tau = actuator_torque(
        s.phi,
        s.phi_dot,
        s.phi_ddot,
        job.input.model,
        job.input.mech,
        job.input.mode,
        job.input.gravity,
    )
    inertia, viscous, coulomb = job.input.drive.as_arrays()
    tau = tau + inertia * s.theta_ddot + viscous * s.theta_dot + coulomb * np.sign(s.theta_dot)
    problems += rms_problems(job.input, s, result.stats.get("rms_torque"), worst, RATIO_TOL)
    problems += payload_problems(job.input, s, RATIO_TOL)
    found, envelope = envelope_problems(
        job.input, s.theta_dot, tau, result.verification.max_envelope_ratio, RATIO_TOL
    )
    problems += found
    if envelope is not None:
        worst["envelope"] = envelope
    if np.abs(tau - s.torque).max() > SAME_TORQUE_TOL:
        problems.append(
            f"returned torque differs from the states' by {np.abs(tau - s.torque).max():.3g}"
        )
    keep("torque", tau, limits.torque)
    theta = inverse_kinematics(s.phi, job.input.mech, job.input.mode)
    if np.abs(theta - s.theta).max() > IK_TOL:
        problems.append(f"IK of the orientations differs by {np.abs(theta - s.theta).max():.3g}")
    keep("velocity", s.theta_dot, limits.velocity)
    keep("acceleration", s.theta_ddot, limits.acceleration)
    dt = np.diff(s.time)
    if len(dt) > 2 and limits.jerk is not None:
        jerk = np.diff(s.theta_ddot, axis=0) / dt[:, None]
        keep("jerk", jerk, limits.jerk)
    if len(dt) > 2:
        # velocity against differences of positions: the mean velocity over a step differs
        # from the mean of its end velocities by at most the step times the acceleration's
        # oscillation within it. Samples need not see that oscillation (a bang-bang switch, or
        # a phase of a jerk-limited profile shorter than the period), so it is bounded by what
        # is known for the whole motion: the acceleration limit, else twice the largest sampled
        # |acceleration|, plus the jerk limit times the step where there is one
        mean = np.diff(s.theta, axis=0) / dt[:, None]
        ends = 0.5 * (s.theta_dot[:-1] + s.theta_dot[1:])
        bound = (
            np.asarray(limits.acceleration)
            if limits.acceleration is not None
            else 2.0 * np.abs(s.theta_ddot).max(axis=0)
        )
        turn = np.asarray(limits.jerk) * dt[:, None] if limits.jerk is not None else 0.0
        slack = (bound + turn) * dt[:, None] + 1e-9
        if (np.abs(mean - ends) > slack).any():
            problems.append("velocities disagree with differences of positions")
    v = result.verification
    covered = [
        ("torque", v.max_torque_ratio),
        ("velocity", v.max_velocity_ratio),
        ("acceleration", v.max_acceleration_ratio),
    ]
    for name, ratio in covered:
        if ratio is not None and name in worst and worst[name] > max(ratio) * (1 + 1e-9):
            problems.append(
                f"verification reports {max(ratio):.9g} for {name}, samples reach {worst[name]:.9g}"
            )
    if not v.ok:
        problems.append("verification.ok is false")
    problems += _start_problems(request, s)
    return {
        "status": "violation" if problems else "ok",
        "worst": worst,
        "problems": problems,
        "duration": result.duration,
        "wall": wall,
        "fallback": result.stats.get("fallback"),
        "tightenings": result.stats.get("tightenings"),
    }


def requests_for(
    seed: int,
    count: int,
    methods: tuple[str, ...],
    starts: bool = False,
    anywhere: bool = False,
    drives: bool = False,
    payloads: bool = False,
    envelopes: bool = False,
) -> list[dict[str, Any]]:
    """``count`` feasible requests per method, seeded, then those of EDGE_REQUESTS; with
    ``starts``, each drawn with the share of its source plan to start from (``_start_share``;
    ``anywhere``: not at a waypoint pass, ``start_request``), and no edge requests; with
    ``drives``, each with a drive and maybe an RMS limit (``with_drive``), with ``payloads``
    with payload ranges (``with_payload``), with ``envelopes`` with a torque-speed envelope
    (``with_envelope``), each from a generator seeded apart."""
    rng = np.random.default_rng(seed)
    drive_rng, payload_rng = np.random.default_rng([seed, 1]), np.random.default_rng([seed, 2])
    envelope_rng = np.random.default_rng([seed, 3])
    out: list[dict[str, Any]] = []
    for method in methods:
        made = 0
        while made < count:
            request = random_request(rng, method)
            if request is not None:
                if starts:
                    request["_start_share"] = float(rng.uniform(*START_SHARE))
                    if anywhere:
                        request["_start_anywhere"] = True
                if drives:
                    request = with_drive(request, drive_rng)
                if envelopes:
                    request = _with_envelope(request, envelope_rng)
                out.append(with_payload(request, payload_rng) if payloads else request)
                made += 1
    return out if starts else out + [r for r in EDGE_REQUESTS if r["method"] in methods]


def audit_drawn(drawn: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The request audited for ``drawn`` (its start re-plan, if it has a start share) and its
    audit; a source the planner refuses is a refusal of its own."""
    share = drawn.get("_start_share")
    if share is None:
        return drawn, audit(drawn)
    source = {k: v for k, v in drawn.items() if not k.startswith("_start")}
    request = start_request(source, share, bool(drawn.get("_start_anywhere")))
    if request is None:
        return source, {"status": "refused", "error": "the source plan was refused", "wall": 0.0}
    return request, audit(request)


def run(
    seed: int,
    count: int,
    methods: tuple[str, ...],
    workers: int,
    paths: tuple[str, ...] = PATH_KINDS,
    starts: bool = False,
    anywhere: bool = False,
    drives: bool = False,
    payloads: bool = False,
    envelopes: bool = False,
) -> dict[str, Any]:
    """Plan and audit every request whose path kind is in ``paths`` (the same seeded draw,
    filtered: a part of a run can be repeated after a change that only that part can see);
    the report (plain data)."""
    drawn = [
        r
        for r in requests_for(seed, count, methods, starts, anywhere, drives, payloads, envelopes)
        if r.get("path", "spline") in paths
    ]
    started = time.perf_counter()
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            pairs = list(pool.map(audit_drawn, drawn, chunksize=4))
    else:
        pairs = [audit_drawn(r) for r in drawn]
    requests = [request for request, _ in pairs]
    audits = [audited for _, audited in pairs]
    summary: dict[str, Any] = {}
    for method in methods:
        mine = [a for r, a in zip(requests, audits, strict=True) if r["method"] == method]
        worst: dict[str, float] = {}
        for a in mine:
            for name, ratio in a.get("worst", {}).items():
                worst[name] = max(worst.get(name, 0.0), ratio)
        summary[method] = {
            "requests": len(mine),
            "ok": sum(a["status"] == "ok" for a in mine),
            "violations": sum(a["status"] == "violation" for a in mine),
            "refused": sum(a["status"] == "refused" for a in mine),
            "declined": sum(a["status"] == "declined" for a in mine),
            "crashed": sum(a["status"] == "crashed" for a in mine),
            "fallbacks": sum(bool(a.get("fallback")) for a in mine),
            "worst_ratio": worst,
            "median_wall": float(np.median([a["wall"] for a in mine])) if mine else None,
        }
    failures = [
        {"request": r, "audit": a}
        for r, a in zip(requests, audits, strict=True)
        if a["status"] != "ok"
    ]
    return {
        "settings": {
            "seed": seed,
            "count": count,
            "methods": list(methods),
            "paths": list(paths),
            "starts": starts,
            "starts_anywhere": anywhere,
            "drives": drives,
            "payloads": payloads,
            "envelopes": envelopes,
            "box_deg": BOX_DEG,
            "feasible_margin": FEASIBLE_MARGIN,
            "ratio_tol": RATIO_TOL,
        },
        "summary": summary,
        "failures": failures,
        "runtime": time.perf_counter() - started,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=13)
    parser.add_argument("--count", type=int, default=1000, help="requests per method")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--paths", default=",".join(PATH_KINDS), help="only these path kinds")
    parser.add_argument(
        "--starts", action="store_true", help="re-plans from states of the drawn requests' plans"
    )
    parser.add_argument(
        "--anywhere",
        action="store_true",
        help="with --starts: path methods' spline starts at any time, not at a waypoint pass",
    )
    parser.add_argument(
        "--drives", action="store_true", help="each request with a drive, some with RMS limits"
    )
    parser.add_argument(
        "--payloads", action="store_true", help="mass, radius and cog height as ranges"
    )
    parser.add_argument(
        "--envelopes", action="store_true", help="each request with a torque-speed envelope"
    )
    args = parser.parse_args(argv)
    methods = tuple(m for m in args.methods.split(",") if m)
    paths = tuple(k for k in args.paths.split(",") if k)
    names = ("starts", "anywhere", "drives", "payloads", "envelopes")
    flags = {name: getattr(args, name) for name in names}
    report = run(args.seed, args.count, methods, args.workers, paths, **flags)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "fuzz.json").write_text(json.dumps(report, indent=1))
    for method, s in report["summary"].items():
        print(
            f"{method}: {s['requests']} requests, {s['violations']} violations, "
            f"{s['refused']} refused, {s['crashed']} crashed, {s['declined']} declined starts, "
            f"{s['fallbacks']} "
            f"fallbacks, worst {s['worst_ratio']}"
        )
    bad = sum(s["violations"] + s["refused"] + s["crashed"] for s in report["summary"].values())
    return 1 if bad else 0
