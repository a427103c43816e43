"""planner.mujoco.mjcf: the MuJoCo model is written from the Mechanism and assembled at the home
pose."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from planner import InvalidInput, Mechanism, WorkingMode, inverse_kinematics
from planner.mujoco.mjcf import (
    ACTUATOR_JOINTS,
    DEFAULT_TIMESTEP,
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
