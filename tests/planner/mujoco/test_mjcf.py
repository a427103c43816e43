"""planner.mujoco.mjcf: the MuJoCo model is written from the Mechanism and assembled at the home
pose."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from planner import InvalidInput, Mechanism, WorkingMode, inverse_kinematics
from planner.model.drive import Drive
from planner.mujoco.mjcf import (
    ACTUATOR_JOINTS,
    DEFAULT_TIMESTEP,
    FRICTION_STEPS,
    LOOP_SITES,
    MjcfOptions,
    mjcf,
)

OTHER = Mechanism(
    alpha1=math.radians(30.0), alpha2=math.radians(35.0), beta=math.radians(40.0),
    mass=5.0, radius=0.2, cog_height=0.05, gravity=9.81,
)  # fmt: skip


def test_the_text_is_mjcf_with_the_loops_motors_and_solver_settings() -> None:
    root = ET.fromstring(mjcf())
    assert root.tag == "mujoco"
    joints = {j.get("name"): j for j in root.iter("joint")}
    assert set(joints) >= {"phi_y", "phi_x", "theta1", "psi1", "theta2", "psi2"}
    connects = list(root.iter("connect"))
    assert [(c.get("site1"), c.get("site2")) for c in connects] == list(LOOP_SITES)
    for c in connects:
        timeconst, ratio = (float(x) for x in (c.get("solref") or "").split())
        assert timeconst == pytest.approx(10 * DEFAULT_TIMESTEP) and ratio == 1.0
        assert [float(x) for x in (c.get("solimp") or "").split()][:2] == [0.9999, 0.9999]
    motors = [m.get("joint") for m in root.iter("motor")]
    assert motors == list(ACTUATOR_JOINTS)
    option = root.find("option")
    assert option is not None and float(option.get("gravity", "").split()[2]) == -9.8
    # each actuator's ref is its IK angle at the home pose, so qpos0 is assembled
    home = inverse_kinematics(np.zeros((1, 2)))[0]
    assert [float(joints[n].get("ref", "nan")) for n in ACTUATOR_JOINTS] == pytest.approx(home)


def test_options_are_validated_by_name() -> None:
    with pytest.raises(InvalidInput) as info:
        MjcfOptions(link_mass=-1.0)
    assert info.value.field == "link_mass"
    with pytest.raises(InvalidInput) as info:
        MjcfOptions(timestep=0.0)
    assert info.value.field == "timestep"
    with pytest.raises(InvalidInput) as info:
        MjcfOptions(integrator="leapfrog")
    assert info.value.field == "integrator"


@pytest.mark.parametrize(
    ("mech", "mode"),
    [
        (Mechanism(), WorkingMode(1, 1)),
        (OTHER, WorkingMode(1, 1)),
        (Mechanism(), WorkingMode(-1, -1)),
    ],
)
def test_mujoco_compiles_it_assembled_at_home_with_the_platform_inertia(
    mech: Mechanism, mode: WorkingMode
) -> None:
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(mjcf(mech, mode))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for a, b in LOOP_SITES:
        gap = data.site(a).xpos - data.site(b).xpos
        assert np.abs(gap).max() < 1e-14
    home = inverse_kinematics(np.zeros((1, 2)), mech, mode)[0]
    assert [data.joint(n).qpos[0] for n in ACTUATOR_JOINTS] == pytest.approx(home, abs=1e-15)
    platform = model.body("platform")
    m, r, h = mech.mass, mech.radius, mech.cog_height
    assert platform.mass[0] == pytest.approx(m)
    assert platform.ipos == pytest.approx([0.0, 0.0, h])
    assert sorted(platform.inertia) == pytest.approx(
        sorted([m * r**2 / 4, m * r**2 / 4, m * r**2 / 2])
    )
    assert model.opt.gravity[2] == pytest.approx(-mech.gravity)
    # links of negligible mass by default, real ones on request
    assert model.body("distal1").mass[0] < 1e-5
    heavy = mujoco.MjModel.from_xml_string(mjcf(mech, mode, MjcfOptions(link_mass=0.3)))
    assert heavy.body("distal1").mass[0] == pytest.approx(0.3)


DRIVES = [  # (drive, force range [N m]): one drive on both actuators, a pair, friction alone
    (Drive(inertia=0.05, viscous=0.5, coulomb=0.2), (5.0, 5.0)),
    (Drive(inertia=(0.01, 0.02), viscous=(0.1, 0.3), coulomb=(0.05, 0.0)), (4.0, 6.5)),
    (Drive(coulomb=(0.0, 0.1)), None),
]


@pytest.mark.parametrize(("drive", "force_range"), DRIVES)
def test_the_drive_and_force_range_are_the_actuator_joints_and_motors_attributes(
    drive: Drive, force_range: tuple[float, float] | None
) -> None:
    options = MjcfOptions(drive=drive, force_range=force_range)
    root = ET.fromstring(mjcf(options=options))
    joints = {j.get("name"): j for j in root.iter("joint")}
    inertia, viscous, coulomb = drive.as_arrays()
    for i, name in enumerate(ACTUATOR_JOINTS):
        joint = joints[name]
        assert float(joint.get("armature", "0")) == inertia[i]
        assert float(joint.get("damping", "0")) == viscous[i]
        assert float(joint.get("frictionloss", "0")) == coulomb[i]
        if coulomb[i] > 0:  # MuJoCo's minimum time constant, the loops' impedance
            timeconst, _ = (float(x) for x in (joint.get("solreffriction") or "").split())
            assert timeconst == pytest.approx(FRICTION_STEPS * DEFAULT_TIMESTEP)
            assert float((joint.get("solimpfriction") or "").split()[0]) == 0.9999
    for name in ("phi_y", "phi_x", "psi1", "psi2"):  # the passive joints carry no drive
        assert all(joints[name].get(a) is None for a in ("armature", "damping", "frictionloss"))
    for i, motor in enumerate(root.iter("motor")):
        if force_range is None:
            assert motor.get("forcerange") is None and motor.get("forcelimited") is None
        else:
            assert motor.get("forcelimited") == "true"
            assert [float(x) for x in (motor.get("forcerange") or "").split()] == [
                -force_range[i],
                force_range[i],
            ]
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(mjcf(options=options))
    dofs = [int(model.joint(n).dofadr[0]) for n in ACTUATOR_JOINTS]
    assert model.dof_armature[dofs] == pytest.approx(inertia, abs=0)
    assert model.dof_damping[dofs] == pytest.approx(viscous, abs=0)
    assert model.dof_frictionloss[dofs] == pytest.approx(coulomb, abs=0)
    limited = [bool(model.actuator_forcelimited[i]) for i in range(2)]
    assert limited == [force_range is not None] * 2
    if force_range is not None:
        assert model.actuator_forcerange[:, 1] == pytest.approx(force_range, abs=0)


@pytest.mark.parametrize(
    ("force_range", "index"), [((5.0, 0.0), 1), ((math.inf, 5.0), 0), ((-1.0, 5.0), 0)]
)
def test_a_force_range_must_be_finite_and_positive(
    force_range: tuple[float, float], index: int
) -> None:
    with pytest.raises(InvalidInput) as info:
        MjcfOptions(force_range=force_range)
    assert info.value.field == "force_range" and info.value.index == index
