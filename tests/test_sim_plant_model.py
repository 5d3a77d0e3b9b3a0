"""Building the MuJoCo model from the URDF: actuators at the URDF efforts, masses as
Pinocchio's, the contact filter, soles on the ground, and one clear error per bad file."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import occtrl as oc
from occtrl.exceptions import DataFileError, InputError
from occtrl.robots import Robot
from occtrl.sim import build_plant_model
from occtrl.sim.plant_model import GROUND, SOLE_THICKNESS, _touching_pairs


@pytest.fixture(scope="module")
def talos():
    return build_plant_model(oc.robots.load("talos"))


def test_talos_sizes_actuators_masses(talos):
    m, robot = talos.model, talos.robot
    assert (m.nq, m.nv, m.nu) == (39, 38, 32) and m.opt.timestep == 1e-3
    assert talos.regularized == ()  # Talos's inertias are the URDF's, untouched
    for j in range(2, robot.model.njoints):
        name = robot.model.names[j]
        a = m.actuator(name)
        assert m.actuator_trnid[a.id, 0] == m.joint(name).id
        e = robot.model.effortLimit[robot.model.joints[j].idx_v]
        np.testing.assert_array_equal(m.actuator_ctrlrange[a.id], [-e, e])
        np.testing.assert_array_equal(m.actuator_forcerange[a.id], [-e, e])
        np.testing.assert_array_equal(m.jnt_actfrcrange[m.joint(name).id], [-e, e])  # MuJoCo's own reading of <limit effort>
    data = robot.model.createData()
    pin.computeSubtreeMasses(robot.model, data)
    for j in range(1, robot.model.njoints):  # subtree masses, joint by joint
        b = m.jnt_bodyid[0 if j == 1 else m.joint(robot.model.names[j]).id]
        assert m.body_subtreemass[b] == pytest.approx(data.mass[j], rel=1e-12)


def test_contact_filter_ground_only(talos):
    m = talos.model
    ground = m.geom(GROUND).id
    robot_geoms = [g for g in range(m.ngeom) if g != ground and (m.geom_contype[g] or m.geom_conaffinity[g])]
    for a in robot_geoms:
        assert m.geom_contype[a] & m.geom_conaffinity[ground] or m.geom_contype[ground] & m.geom_conaffinity[a]
        for b in robot_geoms:
            assert not (m.geom_contype[a] & m.geom_conaffinity[b])
    soles = {g for s in talos.soles for g in s.geoms}
    foot_bodies = {m.geom_bodyid[g] for g in soles}
    assert all(g in soles for g in robot_geoms if m.geom_bodyid[g] in foot_bodies)  # the foot meshes are out of contact


def test_self_collision_excludes_what_touches_at_the_standing_pose():
    sc = build_plant_model(oc.robots.load("talos"), self_collision=True)
    # the fact behind the contact filter: the raw meshes interpenetrate at half_sitting
    assert len(sc.excluded) >= 2
    assert _touching_pairs(sc.model, sc.state_map.q_to_mujoco(sc.q0)) == set()
    m = sc.model
    ground = m.geom(GROUND).id
    assert any(m.geom_contype[a] & m.geom_conaffinity[b] for a in range(m.ngeom) for b in range(m.ngeom) if ground not in (a, b))


def test_soles_flat_on_the_ground(talos):
    robot, low = talos.robot, []
    for s in talos.soles:
        T = robot.frame_placement(talos.q0, s.frame)
        corners = s.corners() @ T.rotation.T + T.translation
        np.testing.assert_allclose(T.rotation[:, 2], [0, 0, 1], atol=1e-6)
        np.testing.assert_allclose(corners[:, 2], 0.0, atol=5e-4)  # half_sitting: the feet within 0.3 mm of each other
        low.append(corners[:, 2].min())
        assert 0.15 < 2 * s.half_size[0] < 0.25 and 0.1 < 2 * s.half_size[1] < 0.15  # a Talos foot, about 21 x 12 cm
    assert min(low) == pytest.approx(0.0, abs=1e-12)
    m, d = talos.model, mujoco.MjData(talos.model)
    d.qpos[:] = talos.state_map.q_to_mujoco(talos.q0)
    mujoco.mj_kinematics(m, d)
    for s in talos.soles:  # the box's bottom face is the sole rectangle
        (g,) = s.geoms
        np.testing.assert_allclose(m.geom_size[g], [*s.half_size, 0.5 * SOLE_THICKNESS])
        bottom = d.geom_xpos[g] - d.geom_xmat[g].reshape(3, 3)[:, 2] * 0.5 * SOLE_THICKNESS
        T = robot.frame_placement(talos.q0, s.frame)
        np.testing.assert_allclose(bottom, T.act(s.center), atol=1e-12)


def test_mesh_contact_uses_the_foot_geometry():
    pm = build_plant_model(oc.robots.load("talos"), contact="mesh")
    m = pm.model
    for s in pm.soles:
        assert all(m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in s.geoms)
    assert not any(m.geom(g).name.endswith("_sole") for g in range(m.ngeom))  # no sole boxes


def test_other_humanoids(talos):
    g1 = build_plant_model(oc.robots.load("g1"))
    assert g1.regularized == () and (g1.model.nq, g1.model.nv) == (36, 35)
    assert g1.soles[0].center[2] == pytest.approx(-0.035, abs=1e-3)  # G1's foot frame is the ankle
    romeo = build_plant_model(oc.robots.load("romeo"))
    assert romeo.model.nu < romeo.model.nv - 6  # zero-effort finger joints are passive
    assert any("Finger" in b for b in romeo.regularized)  # massless fingers got a mass floor
    icub = build_plant_model(oc.robots.load("icub"))  # Collada meshes: vertices from Pinocchio's loader
    assert icub.model.nmesh > 0
    with pytest.raises(InputError, match="no collision geometry"):
        build_plant_model(oc.robots.load("simple_humanoid"))
    with pytest.raises(InputError, match="floating-base"):
        build_plant_model(oc.robots.load("panda"))


URDF = """<robot name="r"><link name="base_link">
<inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
<collision><geometry><mesh filename="{mesh}"/></geometry></collision></link></robot>"""


@pytest.mark.parametrize("mesh", ["missing.stl", "missing.dae"])
def test_unloadable_robot_one_clear_error(tmp_path, mesh):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(URDF.format(mesh=mesh))
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    robot = Robot("r", model, pin.neutral(model), {}, urdf, [str(tmp_path)])
    with pytest.raises(DataFileError, match=rf"{urdf}.*{mesh}"):
        build_plant_model(robot)
    urdf.write_text("<robot name='r'><link name='a'>")
    with pytest.raises(DataFileError, match=str(urdf)):
        build_plant_model(robot)


def test_bad_options():
    robot = oc.robots.load("talos")
    for kw in ({"contact": "capsule"}, {"dt": 0.0}, {"dt": 0.1}, {"friction": -1.0}):
        with pytest.raises(InputError):
            build_plant_model(robot, **kw)
