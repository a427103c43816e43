"""The fuzz's cases kept as data (``benchmarks.fuzz.run``): requests at the edge of the limit
guarantee, appended to every run, seeded draws that once broke it, and re-plans from moving
starts that each reach one guard of a start from a valid plan, planned by the tests
(tests/planner/test_limit_guarantee.py)."""

from __future__ import annotations

import math
from typing import Any

__all__ = ["EDGE_REQUESTS", "EDGE_WAYPOINTS", "REGRESSION_REQUESTS", "START_REGRESSION_REQUESTS"]


# Three cases (five requests) at the edge of the limit guarantee, appended to every run and
# planned by the tests; each case says what it guards.
EDGE_WAYPOINTS = [  # [deg] of the first request (and of the rounded-limit ones)
    [-3.198, -3.964],
    [7.18, 0.516],
    [-4.996, 3.781],
    [-10.271, 9.499],
    [9.16, -11.116],
]


def _time_optimal(
    method: str, model: str, waypoints: list[list[float]], torque: float, velocity: float
) -> dict[str, Any]:
    """A time-optimal request in degrees: ``torque`` [N m] and ``velocity`` [rad/s] limits."""
    return {
        "waypoints": waypoints,
        "angle_unit": "deg",
        "method": method,
        "objective": "time",
        "model": model,
        "sample_period": 0.002,
        "limits": {"torque": [torque] * 2, "velocity": [math.degrees(velocity)] * 2},
    }


EDGE_REQUESTS: list[dict[str, Any]] = [
    # 1: the returned samples (every 0.002 s) keep the limits wherever the verification says so
    _time_optimal("toppra", "rigid_body", EDGE_WAYPOINTS, 3.913342122364414, 3.644272582848976),
    _time_optimal(
        "socp",
        "paper",
        [[-9.148, -1.942], [1.143, 6.31], [-1.869, -7.31], [6.122, -10.205], [-0.953, 1.203]],
        1.3831484248852082,
        3.214002293789769,
    ),
    # 2: the first with its limits rounded: still feasible, so both methods plan it, not refuse it
    _time_optimal("toppra", "rigid_body", EDGE_WAYPOINTS, 3.91, 3.64),
    _time_optimal("socp", "rigid_body", EDGE_WAYPOINTS, 3.91, 3.64),
    # 3: ruckig where the platform-space line between the waypoints leaves the workspace: its
    # motion does not follow that line, so it is planned, not refused
    {
        "waypoints": [[12, -44], [-6, -34]],
        "angle_unit": "deg",
        "method": "ruckig",
        "mechanism": {
            "alpha1": 30,
            "alpha2": 35,
            "beta": 40,
            "mass": 5,
            "radius": 0.15,
            "cog_height": 0.01,
        },
        "limits": {
            "torque": [0.8, 0.8],
            "velocity": [171.887, 171.887],
            "acceleration": [2000, 2000],
            "jerk": [50000, 50000],
        },
    },
]

# Seeded draws that each reach one guard of the limit guarantee: the dense check's one-sided
# values at a waypoint (the first, below); socp's fallback to the verified toppra plan where
# Clarabel stops with InsufficientProgress (the next three); ruckig's stop chain where its
# pass-through chain would exceed a static-torque limit (the last).
REGRESSION_REQUESTS: list[dict[str, Any]] = [
    # socp with a drive, the torque limits 1.02-1.05 times the route's static torque: the
    # viscous term's bound must leave room to accelerate where the static torque is largest
    # (``GridData.max_x``), or no timing is found
    {
        "waypoints": [[-2.068, 11.471], [-10.968, 5.848]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "paper",
        "path": "linear",
        "limits": {
            "torque": [0.625911029523129, 0.6436328036445198],
            "velocity": [232.6538596965843, 232.6538596965843],
        },
        "drive": {
            "inertia": [0.003825096981431204, 0.010456956634806613],
            "viscous": [0.08674633039634891, 0.033425361706744275],
            "coulomb": [0.03241497596982046, 0.024999244905210997],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
    },
    # socp on a linear path: just after a waypoint the samples are 1 + 1.6e-6 of the torque limit
    # unless the dense check takes each one-sided value there from its own piece
    {
        "waypoints": [
            [-3.61, -5.221],
            [-10.112, -4.538],
            [1.596, -11.787],
            [-5.952, -9.63],
            [-5.42, -10.781],
        ],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "rigid_body",
        "path": "linear",
        "limits": {
            "torque": [1.0588128809344417, 1.078528948382991],
            "velocity": [118.16139920732317, 118.16139920732317],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
    },
    {
        "waypoints": [[1.05, -6.622], [-6.673, -10.463], [2.532, 3.397], [-4.954, 7.268]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "paper",
        "path": "linear",
        "limits": {
            "torque": [1.0957567204826542, 1.0677940958155476],
            "velocity": [66.68889026287907, 66.68889026287907],
        },
        "sample_period": 0.005,
        "time_limit": 60.0,
    },
    {
        "waypoints": [[3.35, 5.903], [-5.014, 4.782]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "paper",
        "path": "linear",
        "limits": {
            "torque": [0.3673451627766385, 0.37338475774449653],
            "velocity": [248.95712752503613, 248.95712752503613],
        },
        "sample_period": 0.001,
        "time_limit": 60.0,
    },
    {
        "waypoints": [[-3.33, 4.283], [-1.493, -3.59]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "rigid_body",
        "path": "linear",
        "limits": {
            "torque": [0.3708994411259365, 0.37176786070686085],
            "velocity": [218.1745082003537, 218.1745082003537],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
    },
    {
        "waypoints": [[-6.213, -4.828], [9.458, -4.04], [-11.994, -8.11], [1.355, 2.458]],
        "angle_unit": "deg",
        "method": "ruckig",
        "objective": "time",
        "model": "paper",
        "path": "linear",
        "limits": {
            "torque": [0.9723853236502322, 0.9681908476014409],
            "velocity": [204.89660069735407, 204.89660069735407],
            "acceleration": [3962.7113183179863, 3962.7113183179863],
            "jerk": [80073.63908334507, 80073.63908334507],
        },
        "sample_period": 0.001,
        "time_limit": 60.0,
    },
    # socp over a payload box (and a drive), the torque limits 1.02 times the route's static
    # torque: the box's worst torque at a lower mass and cog height is above the upper corner's
    # while braking, and tightening the limit by that excess left no timing; the path methods
    # now impose the box's own rows (``ActuatorPath.box_coefficients``)
    {
        "waypoints": [[8.593, 7.891], [-8.645, 0.651], [-5.805, -0.197]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "rigid_body",
        "path": "linear",
        "limits": {
            "torque": [0.7284727457824239, 0.7080239494221979],
            "velocity": [144.9534310991309, 144.9534310991309],
            "acceleration": [512.3534288370703, 512.3534288370703],
        },
        "sample_period": 0.005,
        "drive": {
            "inertia": [0.0015572995872059803, 0.002452817424631415],
            "viscous": [0.04632711939889464, 0.0015182470193116804],
            "coulomb": [0.04905229832566181, 0.04881706208020919],
        },
        "mechanism": {
            "mass": [21.409747125951725, 27.0],
            "radius": [0.2804319082257796, 0.3],
            "cog_height": [0.010492578483817284, 0.026],
        },
        "time_limit": 60.0,
    },
]


# Re-plans from moving starts (benchmarks.fuzz --starts) that each reach one guard of a start
# from a valid plan; each comment says which.
START_REGRESSION_REQUESTS: list[dict[str, Any]] = [
    # collocation, seed 2033 of --starts: gravity above the torque limits on the spline from the
    # start (0.83 N m against 0.76), so the toppra guide had no timing and the start was braked,
    # which the torque limits cannot either: refused; the guide is now timed under relaxed
    # torque limits, a starting point only (collocation.guess._guide), and the free path takes
    # the start. The first is jerk-limited, the second not.
    {
        "waypoints": [[10.371, 11.238], [-7.846, 9.88]],
        "angle_unit": "deg",
        "method": "collocation",
        "objective": "time",
        "model": "rigid_body",
        "path": "spline",
        "limits": {
            "torque": [0.7625807522896804, 0.7933415335454366],
            "velocity": [146.8189519167642, 146.8189519167642],
            "acceleration": [942.0425287594011, 942.0425287594011],
            "jerk": [137112.86614878976, 137112.86614878976],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
        "start": {
            "position": [66.71827981756184, 70.65031423863299],
            "velocity": [24.020656207695428, -10.918948171367111],
            "acceleration": [-90.5001629482288, -113.5961943922919],
        },
    },
    {
        "waypoints": [[10.763, 5.84], [-4.369, 8.663]],
        "angle_unit": "deg",
        "method": "collocation",
        "objective": "time",
        "model": "paper",
        "path": "spline",
        "limits": {
            "torque": [0.8456620407579781, 0.8606605025085107],
            "velocity": [183.33401636978272, 183.33401636978272],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
        "start": {
            "position": [51.30123741202047, 50.13483544654912],
            "velocity": [63.141470781635476, -53.090180648780354],
            "acceleration": [88.98962732165595, -193.68138873701153],
        },
    },
    # socp, linear path, a slow start braking hard: Clarabel's speeds were 0 (to its
    # tolerance) at both ends of an interval, a timing of infinite duration that crashed the
    # dense check (now SolverFailed in PathTiming, which the fallback answers)
    {
        "waypoints": [[5.021, 8.842], [3.685, 8.682]],
        "angle_unit": "deg",
        "method": "socp",
        "objective": "time",
        "model": "rigid_body",
        "path": "linear",
        "limits": {
            "torque": [2.085123242071779, 2.024153393065135],
            "velocity": [159.29465914186528, 159.29465914186528],
            "acceleration": [1685.847391142963, 1685.847391142963],
        },
        "sample_period": 0.001,
        "time_limit": 60.0,
        "start": {
            "position": [64.45375131724698, 38.56040220281307],
            "velocity": [0.21297000645949335, -0.058587669619734176],
            "acceleration": [-381.67414918005755, 104.99784992048738],
        },
    },
    # toppra, 0.04 s in 22 samples from a fast start: the audit's trapezoid rule on the samples
    # was 7% off the exact RMS where the torque switches between its limits within a period
    # (the audit now allows the rule's own error, estimated on every other sample)
    {
        "waypoints": [[7.543, 2.32]],
        "angle_unit": "deg",
        "method": "toppra",
        "objective": "time",
        "model": "rigid_body",
        "path": "spline",
        "limits": {
            "torque": [2.1977607603257767, 2.2652473411486995],
            "velocity": [190.40097899243713, 190.40097899243713],
        },
        "sample_period": 0.002,
        "time_limit": 60.0,
        "start": {
            "position": [68.63939924247242, 51.07891282427091],
            "velocity": [-6.742011635764149, 33.32192467043432],
            "acceleration": [162.0535720631345, -812.7327130689602],
        },
    },
    # toppra, linear path: the 0.02 rad grid's controllable set cut the start's speed off by
    # 0.6% (the grid near the start is refined until it takes it)
    {
        "waypoints": [[0.737, -5.428], [-9.265, 9.548]],
        "angle_unit": "deg",
        "method": "toppra",
        "objective": "time",
        "model": "rigid_body",
        "path": "linear",
        "limits": {
            "torque": [1.103911016939861, 1.1390671121037843],
            "velocity": [237.47682573541624, 237.47682573541624],
            "acceleration": [3370.1872689635197, 3370.1872689635197],
        },
        "sample_period": 0.001,
        "time_limit": 60.0,
        "start": {
            "position": [54.533372526616525, 57.38086417461935],
            "velocity": [22.371996460745564, 58.70865031453461],
            "acceleration": [-106.75880349179107, -269.3494929954184],
        },
    },
    # toppra, spline: the spline with an extra breakpoint turned too soon for the start's
    # speed, by 2.4% (a lead spline takes it)
    {
        "waypoints": [[7.399, 11.439], [3.44, 6.712]],
        "angle_unit": "deg",
        "method": "toppra",
        "objective": "time",
        "model": "rigid_body",
        "path": "spline",
        "limits": {
            "torque": [3.025982006728072, 3.042545739031129],
            "velocity": [214.45738983203273, 214.45738983203273],
            "acceleration": [3566.565137211909, 3566.565137211909],
        },
        "sample_period": 0.01,
        "time_limit": 60.0,
        "start": {
            "position": [73.05405490901664, 42.631685929888754],
            "velocity": [-23.147560799422223, -154.65315057795925],
            "acceleration": [-71.6555367903079, 801.401572917563],
        },
    },
    # toppra from a near-cusp of its source's spline (|phi'| 0.007, curvature 8e4 1/rad):
    # only a lead of 0.007 stays in the workspace
    {
        "waypoints": [[2.299, 0.521]],
        "angle_unit": "deg",
        "method": "toppra",
        "objective": "time",
        "model": "rigid_body",
        "path": "spline",
        "limits": {
            "torque": [2.696802065729765, 2.6523764775142973],
            "velocity": [140.30841472098462, 140.30841472098462],
            "acceleration": [1544.3870538727183, 1544.3870538727183],
        },
        "sample_period": 0.005,
        "time_limit": 60.0,
        "start": {
            "position": [53.81833736084296, 74.75565981696118],
            "velocity": [0.013945281516924807, 0.36946229308053713],
            "acceleration": [117.66514617751093, -326.0166672530956],
        },
    },
    # ruckig from a plan played at scale 0.01 under torque limits barely above gravity:
    # only a head with its jerk limit paced follows it
    {
        "waypoints": [[-3.251, 0.296]],
        "angle_unit": "deg",
        "method": "ruckig",
        "objective": "time",
        "model": "paper",
        "path": "spline",
        "limits": {
            "torque": [0.2522174711794315, 0.242757521699748],
            "velocity": [117.53874545751981, 117.53874545751981],
            "acceleration": [3435.274402439656, 3435.274402439656],
            "jerk": [37225.77169174753, 37225.77169174753],
        },
        "sample_period": 0.005,
        "time_limit": 60.0,
        "start": {
            "position": [51.16366916114143, 56.185630562369475],
            "velocity": [-3.6485647318932455, -1.7476478995088105],
            "acceleration": [12.788591875889724, -1.2424041724466862e-17],
        },
    },
]
