"""The mechanism as a MuJoCo model (MJCF text), generated from a ``Mechanism``.

No MuJoCo import is needed to write it. The model follows the paper's geometry (mechanism.py):

- ``yoke`` turns about the base Y axis (joint ``phi_y``) and ``platform`` about the yoke's X axis
  (joint ``phi_x``), so the platform's frame is ``R = Ry(phi_y) Rx(phi_x)``. The platform is a
  thin disk of mass m and radius r, its centre of gravity at ``h`` on its normal: inertia
  ``diag(m r^2/4, m r^2/4, m r^2/2)`` about the centre of gravity.
- Leg 1: ``proximal1`` turns about ``Ry(beta) e_x`` (joint ``theta1``, the actuator); its frame
  is ``Ry(beta) Rx(theta1)``. ``distal1`` turns on it about ``T1 = Ry(beta) Rx(theta1)
  Ry(-alpha1) e_x`` (joint ``psi1``). Leg 2 in the same way: ``Rx(-beta) Ry(-theta2)``, joint
  ``theta2`` about ``-e_y`` of the ``Rx(-beta)`` frame, ``T2 = Rx(-beta) Ry(-theta2) Rx(alpha1)
  e_y``, joint ``psi2``. Every hinge axis passes through the centre.
- Each loop is closed on the platform's joint axis ``P_i = R e_i``: an equality ``connect``
  makes the site ``distal<i>_tip`` (on the distal link, at distance ``r`` along its end axis)
  coincide with the site ``platform_axis<i>`` (at ``r P_i``). Both points lie on the sphere of
  radius r, so each connect's 3 rows hold 2 independent conditions (MuJoCo's regularised solver
  takes redundant rows).
- Motors ``motor1``, ``motor2`` apply the actuator torques [N m] to ``theta1``, ``theta2``
  (gear 1, control unlimited; with ``MjcfOptions.force_range``, the force is clamped to it).
  Gravity ``g0`` along -Z. Contacts are disabled.
- With ``MjcfOptions.drive`` (planner.model.drive, per actuator, reflected to the joint), each
  actuator joint ``theta<i>`` carries ``armature`` = inertia_i (added to the joint's diagonal of
  the mass matrix), ``damping`` = viscous_i (the passive force ``-viscous_i theta_dot_i``) and
  ``frictionloss`` = coulomb_i: MuJoCo's dry friction, a constraint whose force is bounded by
  coulomb_i and makes the joint's velocity decay with ``solreffriction``'s time constant; it
  equals ``-coulomb_i sign(theta_dot_i)`` wherever it is at its bound (docs/simulation.md).

Every joint's ``ref`` is its value at the home pose ``phi = 0`` of the working mode, so the
model's reference configuration ``qpos0`` is assembled, and ``qpos`` of ``theta_i`` and
``phi_y, phi_x`` are the library's angles [rad].

Solver settings (docs/simulation.md): ``solimp = (0.9999, 0.9999, ...)``, the largest
impedance MuJoCo allows (``mjMAXIMP``), so the soft constraint force reaches 99.99 % of the rigid
one; ``solref = (10 timestep, 1)``, a critically damped reference whose 10 ms time constant the
RK4 integrator resolves (at MuJoCo's minimum, 2 time steps, the stabilisation acceleration it
adds is 100 times larger and the loops drift 3 times more). MuJoCo sizes the regulariser by the
bodies' inverse inertia, which for massless links is huge:
``planner.mujoco.simulation.stiffen_loops``
rescales it after compiling (a model field, not an MJCF attribute).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import InvalidInput
from planner.model.drive import NO_DRIVE, Drive
from planner.model.kinematics import inverse_kinematics
from planner.model.mechanism import DEFAULT_WORKING_MODE, TABLE1, Mechanism, WorkingMode
from planner.model.rotations import AXIS_X, AXIS_Y, axis_rotation

__all__ = [
    "ACTUATOR_JOINTS",
    "DEFAULT_TIMESTEP",
    "LINK_BODIES",
    "LINK_MASS_NEGLIGIBLE",
    "LOOP_SITES",
    "PASSIVE_JOINTS",
    "PLATFORM_JOINTS",
    "MjcfOptions",
    "mjcf",
]

FloatArray = NDArray[np.float64]

DEFAULT_TIMESTEP = 1e-3  # [s] simulation step: 1 kHz, the rate of a typical servo loop
LINK_MASS_NEGLIGIBLE = 1e-6  # [kg] of each link and of the yoke when the model's massless links
LINK_GYRATION = 1e-2  # [m] radius of gyration of a link's (point-like) mass about its centre
IMPEDANCE = 0.9999  # [-] solimp dmin = dmax: MuJoCo's largest (mjMAXIMP)
IMPEDANCE_WIDTH = 1e-3  # [m] solimp width (irrelevant when dmin = dmax)
REFERENCE_STEPS = 10.0  # solref time constant in time steps (MuJoCo's minimum is 2)
FRICTION_STEPS = 2.0  # solreffriction time constant in time steps: MuJoCo's minimum, the
# narrowest velocity band where its dry friction is below its bound (docs/simulation.md)
DAMPING_RATIO = 1.0  # solref damping ratio: critically damped
PLATFORM_JOINTS = ("phi_y", "phi_x")  # qpos of these = phi [rad]
ACTUATOR_JOINTS = ("theta1", "theta2")  # qpos of these = theta [rad]
PASSIVE_JOINTS = ("psi1", "psi2")  # the distal links' hinges, on the proximal links
LINK_BODIES = ("proximal1", "distal1", "proximal2", "distal2")
LOOP_SITES = (("distal1_tip", "platform_axis1"), ("distal2_tip", "platform_axis2"))

_E = np.eye(3)


@dataclass(frozen=True)
class MjcfOptions:
    """What the model adds to the mechanism's parameters.

    ``link_mass`` [kg] of each of the four links, a point-like mass at the middle of its arc at
    radius r (0: negligible, ``LINK_MASS_NEGLIGIBLE``, as the library's model assumes);
    ``timestep`` [s]; ``integrator``: a MuJoCo integrator name (``RK4``, ``Euler``,
    ``implicitfast``, ``implicit``); ``drive``: each actuator joint's armature, damping and
    frictionloss (module docstring); ``force_range`` [N m] per actuator: each motor's force
    clamped to +-it (None: unlimited).
    """

    link_mass: float = 0.0
    timestep: float = DEFAULT_TIMESTEP
    integrator: str = "RK4"
    drive: Drive = NO_DRIVE
    force_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.link_mass) and self.link_mass >= 0):
            raise InvalidInput(
                f"link_mass must be finite and >= 0 kg, got {self.link_mass!r}", field="link_mass"
            )
        if not (math.isfinite(self.timestep) and 0 < self.timestep <= 0.1):
            raise InvalidInput(
                f"timestep must be in (0, 0.1] s, got {self.timestep!r}", field="timestep"
            )
        if self.integrator not in ("RK4", "Euler", "implicitfast", "implicit"):
            raise InvalidInput(
                f"integrator must be RK4, Euler, implicitfast or implicit, got {self.integrator!r}",
                field="integrator",
            )
        if not isinstance(self.drive, Drive):
            raise InvalidInput(
                f"drive must be a planner.model.drive.Drive, got {self.drive!r}", field="drive"
            )
        if self.force_range is not None:
            pair = tuple(self.force_range)
            if len(pair) != 2:
                raise InvalidInput(
                    f"force_range must be a pair (actuator 1, actuator 2), got {list(pair)}",
                    field="force_range",
                )
            for i, v in enumerate(pair):
                if isinstance(v, bool) or not (
                    isinstance(v, int | float) and math.isfinite(v) and v > 0
                ):
                    raise InvalidInput(
                        f"force_range[{i}] (actuator {i + 1}) must be finite and > 0 N m, "
                        f"got {v!r}",
                        field="force_range",
                        index=i,
                    )
            object.__setattr__(self, "force_range", (float(pair[0]), float(pair[1])))


def _vec(v: FloatArray) -> str:
    return " ".join(f"{x:.17g}" for x in np.asarray(v, dtype=float))


def _quat(rot: FloatArray) -> str:
    """MuJoCo's (w, x, y, z) of a rotation matrix (3, 3)."""
    w = math.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2.0
    if w > 1e-6:
        x = (rot[2, 1] - rot[1, 2]) / (4 * w)
        y = (rot[0, 2] - rot[2, 0]) / (4 * w)
        z = (rot[1, 0] - rot[0, 1]) / (4 * w)
    else:  # a half turn: the axis from the largest diagonal entry
        k = int(np.argmax(np.diag(rot)))
        i, j = (k + 1) % 3, (k + 2) % 3
        s = math.sqrt(max(0.0, 1.0 + rot[k, k] - rot[i, i] - rot[j, j])) * 2.0
        q = np.zeros(4)
        q[1 + k] = s / 4
        q[0] = (rot[j, i] - rot[i, j]) / s
        q[1 + i] = (rot[i, k] + rot[k, i]) / s
        q[1 + j] = (rot[j, k] + rot[k, j]) / s
        w, x, y, z = q
    return _vec(np.array([w, x, y, z]))


def _unit(v: FloatArray) -> FloatArray:
    return np.asarray(v / np.linalg.norm(v), dtype=float)


def _link_inertial(mass: float, direction: FloatArray, radius: float) -> str:
    inertia = mass * LINK_GYRATION**2
    return (
        f'<inertial pos="{_vec(radius * _unit(direction))}" mass="{mass:.17g}" '
        f'diaginertia="{_vec(np.full(3, inertia))}"/>'
    )


def _leg(
    index: int,
    frame: FloatArray,
    actuator_axis: FloatArray,
    theta_home: float,
    distal_axis: FloatArray,
    tip_home: FloatArray,
    mech: Mechanism,
    link_mass: float,
    drive: str,
) -> str:
    """One leg's bodies; vectors in the proximal link's frame, ``frame`` its rotation at home;
    ``drive`` the actuator joint's drive attributes (``_drive_attributes``)."""
    r = mech.radius
    mass = link_mass if link_mass > 0 else LINK_MASS_NEGLIGIBLE
    tip = r * tip_home
    return f"""
    <body name="proximal{index}" quat="{_quat(frame)}">
      <joint name="theta{index}" type="hinge" axis="{_vec(actuator_axis)}"
             ref="{theta_home:.17g}"{drive}/>
      {_link_inertial(mass, actuator_axis + distal_axis, r)}
      <geom type="capsule" fromto="{_vec(0.8 * r * actuator_axis)} {_vec(0.8 * r * distal_axis)}"
            size="{0.03 * r:.6g}" rgba="0.2 0.4 0.8 1"/>
      <body name="distal{index}">
        <joint name="psi{index}" type="hinge" axis="{_vec(distal_axis)}" ref="0"/>
        {_link_inertial(mass, distal_axis + tip_home, r)}
        <geom type="capsule" fromto="{_vec(0.9 * r * distal_axis)} {_vec(0.9 * tip)}"
              size="{0.03 * r:.6g}" rgba="0.8 0.4 0.2 1"/>
        <site name="distal{index}_tip" pos="{_vec(tip)}" size="{0.02 * r:.6g}"/>
      </body>
    </body>"""


def _drive_attributes(options: MjcfOptions, index: int) -> str:
    """Actuator ``index``'s (0 or 1) joint attributes of ``options.drive`` (none when 0)."""
    inertia, viscous, coulomb = (float(a[index]) for a in options.drive.as_arrays())
    if inertia == viscous == coulomb == 0.0:
        return ""
    attributes = f' armature="{inertia:.17g}" damping="{viscous:.17g}"'
    if coulomb > 0.0:
        solref = f"{FRICTION_STEPS * options.timestep:.17g} {DAMPING_RATIO:g}"
        solimp = f"{IMPEDANCE:g} {IMPEDANCE:g} {IMPEDANCE_WIDTH:g} 0.5 2"
        attributes += (
            f'\n             frictionloss="{coulomb:.17g}" solreffriction="{solref}" '
            f'solimpfriction="{solimp}"'
        )
    return attributes


def _motor(options: MjcfOptions, index: int) -> str:
    """Motor ``index`` (0 or 1) on its actuator joint, force-limited with a force range."""
    name, joint = f"motor{index + 1}", ACTUATOR_JOINTS[index]
    limit = ""
    if options.force_range is not None:
        peak = options.force_range[index]
        limit = f' forcelimited="true" forcerange="{-peak:.17g} {peak:.17g}"'
    return f'    <motor name="{name}" joint="{joint}" gear="1"{limit}/>'


def mjcf(
    mech: Mechanism = TABLE1,
    mode: WorkingMode = DEFAULT_WORKING_MODE,
    options: MjcfOptions = MjcfOptions(),
) -> str:
    """The MJCF text of ``mech`` assembled at the home pose of working mode ``mode``."""
    theta_home = inverse_kinematics(np.zeros((1, 2)), mech, mode)[0]
    m, r, h = mech.mass, mech.radius, mech.cog_height
    # Leg 1: frame Ry(beta) Rx(theta1); the distal axis Ry(-alpha1) e_x in it.
    frame1 = axis_rotation(AXIS_Y, mech.beta) @ axis_rotation(AXIS_X, theta_home[0])
    axis1 = axis_rotation(AXIS_Y, -mech.alpha1) @ _E[0]
    # Leg 2: frame Rx(-beta) Ry(-theta2); the distal axis Rx(alpha1) e_y in it.
    frame2 = axis_rotation(AXIS_X, -mech.beta) @ axis_rotation(AXIS_Y, -theta_home[1])
    axis2 = axis_rotation(AXIS_X, mech.alpha1) @ _E[1]
    link = options.link_mass
    legs = _leg(
        1, frame1, _E[0], theta_home[0], axis1, frame1.T @ _E[0], mech, link,
        _drive_attributes(options, 0),
    ) + _leg(
        2, frame2, -_E[1], theta_home[1], axis2, frame2.T @ _E[1], mech, link,
        _drive_attributes(options, 1),
    )  # fmt: skip
    small = LINK_MASS_NEGLIGIBLE
    tiny = _vec(np.full(3, small * LINK_GYRATION**2))
    disk = _vec(np.array([m * r**2 / 4, m * r**2 / 4, m * r**2 / 2]))
    solref = f"{REFERENCE_STEPS * options.timestep:.17g} {DAMPING_RATIO:g}"
    solimp = f"{IMPEDANCE:g} {IMPEDANCE:g} {IMPEDANCE_WIDTH:g} 0.5 2"
    eq = "\n".join(
        f'    <connect name="loop{i + 1}" site1="{a}" site2="{b}" solref="{solref}" '
        f'solimp="{solimp}"/>'
        for i, (a, b) in enumerate(LOOP_SITES)
    )
    params = ", ".join(f"{k}={v:.17g}" for k, v in mech.as_dict().items())
    motors = "\n".join(_motor(options, i) for i in range(2))
    drive = options.drive
    extras = ""
    if not drive.is_zero:
        extras = (
            f", drive inertia {list(drive.inertia)} kg m^2, viscous {list(drive.viscous)}"
            f" N m s/rad, coulomb {list(drive.coulomb)} N m"
        )
    if options.force_range is not None:
        extras += f", force range {list(options.force_range)} N m"
    return f"""<mujoco model="spm_2dof">
  <!-- Generated by planner.mujoco.mjcf from Mechanism({params}), working mode
       ({mode.leg1:+d}, {mode.leg2:+d}), link mass {options.link_mass:g} kg{extras}.
       SI units, radians. -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{options.timestep:.17g}" integrator="{options.integrator}"
          gravity="0 0 {-mech.gravity:.17g}" jacobian="dense">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <joint damping="0" armature="0"/>
  </default>
  <worldbody>
    <body name="yoke">
      <joint name="phi_y" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="{small:g}" diaginertia="{tiny}"/>
      <body name="platform">
        <joint name="phi_x" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 {h:.17g}" mass="{m:.17g}" diaginertia="{disk}"/>
        <geom type="cylinder" pos="0 0 {h:.17g}" size="{r:.17g} {0.01 * r:.6g}"
              rgba="0.7 0.7 0.7 1"/>
        <site name="platform_axis1" pos="{r:.17g} 0 0" size="{0.02 * r:.6g}"/>
        <site name="platform_axis2" pos="0 {r:.17g} 0" size="{0.02 * r:.6g}"/>
      </body>
    </body>{legs}
  </worldbody>
  <equality>
{eq}
  </equality>
  <actuator>
{motors}
  </actuator>
</mujoco>
"""
