"""The URDF generated from config/boom.yaml (boom_core.robot.urdf) against independent readers.

yourdfpy (a URDF library from PyPI, its own XML parser and forward kinematics) parses the URDF;
its FK with the chain angles theta = g(q) must equal boom_core's pinocchio FK at random
configurations; the linkage joint limits are checked against the inverse linkage map and finite
differences; pinocchio's own URDF parser must rebuild the masses and inertias of
boom_core.robot.kinematics.build_pinocchio_model.
"""
import io

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from boom_core.robot.kinematics import Kinematics, build_pinocchio_model
from boom_core.robot.linkage import displacement, joint_angle
from boom_core.robot.model import JOINT_NAMES, LINKAGE_NAMES
from boom_core.robot.urdf import (
    ROOT_LINK,
    TCP_LINK,
    cylinder_rpy,
    urdf_from_model,
    urdf_joint_names,
)
from scipy.spatial.transform import Rotation


@pytest.fixture(scope='module')
def urdf_text(model):
    return urdf_from_model(model)


@pytest.fixture(scope='module')
def robot(urdf_text):
    return yourdfpy.URDF.load(io.StringIO(urdf_text), load_meshes=False, build_collision_scene_graph=False)


def _random_configurations(model, n, seed=7):
    rng = np.random.default_rng(seed)
    return rng.uniform(model.q_min, model.q_max, size=(n, len(JOINT_NAMES)))


def test_the_urdf_parses_and_has_one_actuated_joint_per_chain_coordinate(model, robot):
    assert robot.validate(), robot.errors
    assert robot.base_link == ROOT_LINK
    assert list(robot.actuated_joint_names) == list(urdf_joint_names(model))
    assert set(robot.link_map) == {ROOT_LINK, TCP_LINK, *model.link_names}
    kinds = {j.name: j.type for j in robot.robot.joints}
    for joint, name in zip(model.chain, urdf_joint_names(model)):
        assert kinds[name] == joint.kind
        assert name == (f'theta{joint.coordinate[1]}' if joint.coordinate in LINKAGE_NAMES else joint.coordinate)


def test_urdf_forward_kinematics_equals_boom_core_at_random_configurations(model, robot):
    kin = Kinematics(model)
    names = urdf_joint_names(model)
    for q in _random_configurations(model, 25):
        theta = kin.joint_angles(q)
        robot.update_cfg(dict(zip(names, theta)))
        kin.update(q)
        for k, link in enumerate(model.link_names):
            np.testing.assert_allclose(robot.get_transform(link, ROOT_LINK), kin.data.oMi[k + 1].homogeneous,
                                       atol=1e-9, err_msg=f'{link} at q={q}')
        tcp = robot.get_transform(TCP_LINK, ROOT_LINK)
        np.testing.assert_allclose(tcp[:3, 3], kin.tcp_position(), atol=1e-9)
        np.testing.assert_allclose(tcp[:3, :3], kin.tcp_rotation(), atol=1e-9)


def test_luffing_joint_limits_are_the_linkage_angles_at_the_stroke_limits(model, robot):
    lk = model.linkages
    limits = {j.name: j.limit for j in robot.robot.joints if j.limit is not None}
    for k, s_name in enumerate(LINKAGE_NAMES):
        lim = limits[f'theta{k + 1}']
        i = JOINT_NAMES.index(s_name)
        # the inverse linkage map takes the URDF limits back to the stroke limits
        th = np.array(model.q_home[:5])
        for bound, s_bound in ((lim.lower, model.q_min[i]), (lim.upper, model.q_max[i])):
            th_vec = joint_angle(lk, model.q_home[:5])
            th_vec[k] = bound
            assert displacement(lk, th_vec)[k] == pytest.approx(s_bound, abs=1e-7)
        # velocity: s_max_dot * max dtheta/ds, dtheta/ds by central differences on a fine grid
        h = 1e-6
        s = np.linspace(model.q_min[i], model.q_max[i], 2001)
        theta_at = [np.array([joint_angle(lk, np.where(np.arange(5) == k, v, th))[k] for v in s + d])
                    for d in (h, -h)]
        slope = np.max((theta_at[0] - theta_at[1]) / (2 * h))
        assert lim.velocity == pytest.approx(model.qd_max[i] * slope, rel=1e-3)
    for joint in model.chain:
        if joint.coordinate not in LINKAGE_NAMES:
            i = JOINT_NAMES.index(joint.coordinate)
            lim = limits[joint.coordinate]
            assert (lim.lower, lim.upper, lim.velocity) == pytest.approx(
                (model.q_min[i], model.q_max[i], model.qd_max[i]))


def test_links_carry_their_capsule_as_a_cylinder_and_two_spheres(model, robot):
    for joint in model.chain:
        link = robot.link_map[joint.link]
        for elements in (link.visuals, link.collisions):
            cyl = [e for e in elements if e.geometry.cylinder is not None]
            sph = [e for e in elements if e.geometry.sphere is not None]
            assert len(cyl) == 1 and len(sph) == 2, joint.link
            axis = joint.capsule_to - joint.capsule_from
            assert cyl[0].geometry.cylinder.length == pytest.approx(np.linalg.norm(axis))
            assert cyl[0].geometry.cylinder.radius == pytest.approx(joint.radius)
            # the cylinder's z axis lies along the capsule, its centre midway
            np.testing.assert_allclose(cyl[0].origin[:3, 2], axis / np.linalg.norm(axis), atol=1e-9)
            np.testing.assert_allclose(cyl[0].origin[:3, 3], 0.5 * (joint.capsule_from + joint.capsule_to))
            centres = sorted(tuple(e.origin[:3, 3]) for e in sph)
            assert centres == sorted([tuple(joint.capsule_from), tuple(joint.capsule_to)])


def test_cylinder_rpy_turns_z_onto_any_direction():
    rng = np.random.default_rng(3)
    for d in [*np.eye(3), -np.eye(3)[2], *rng.normal(size=(20, 3))]:
        d = d / np.linalg.norm(d)
        rot = Rotation.from_euler('xyz', cylinder_rpy(d))      # extrinsic x, y, z = URDF rpy
        np.testing.assert_allclose(rot.apply([0.0, 0.0, 1.0]), d, atol=1e-12)


def test_pinocchio_reads_the_same_masses_and_inertias_from_the_urdf(model, urdf_text):
    from_urdf = pin.buildModelFromXML(urdf_text)
    ours = build_pinocchio_model(model)
    assert list(from_urdf.names)[1:] == list(urdf_joint_names(model))
    for a, b in zip(from_urdf.inertias[1:], ours.inertias[1:]):
        assert a.mass == pytest.approx(b.mass)
        np.testing.assert_allclose(a.lever, b.lever, atol=1e-12)
        np.testing.assert_allclose(a.inertia, b.inertia, atol=1e-9)
