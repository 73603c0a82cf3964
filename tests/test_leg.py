"""pinleg.Leg: Pinocchio kinematics of the reference leg checked against eq. 1, finite differences, yourdfpy and a
hand-written centre of mass; the same calls on example-robot-data's human model."""

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import pinleg
from pinleg import anthropometry as anth
from pinleg.leg import REFERENCE_URDF

L1, L2, L3 = (s.length for s in anth.segments())


def eq1(q):
    t1, t2, t3 = np.asarray(q).T
    return np.stack([L1 * np.cos(t1) + L2 * np.cos(t1 - t2) + L3 * np.cos(t1 - t2 + t3),
                     L1 * np.sin(t1) + L2 * np.sin(t1 - t2) + L3 * np.sin(t1 - t2 + t3)], axis=-1)


def test_reference_leg_joints_and_limits(leg):
    assert leg.joint_names == ["hip", "knee", "ankle"]
    assert leg.nq == 3 and leg.tip == "toe" and leg.plane == (0, 1) and leg.planar
    np.testing.assert_allclose(np.degrees(leg.lower), [-20, 0, 50], atol=1e-12)
    np.testing.assert_allclose(np.degrees(leg.upper), [120, 118, 126], atol=1e-12)
    np.testing.assert_allclose(np.degrees(leg.comfort_lower), [15.75, 0, 77.75], atol=1e-12)
    np.testing.assert_allclose(np.degrees(leg.comfort_upper), [39.55, 39.55, 103.3], atol=1e-12)
    np.testing.assert_allclose(leg.comfort_centre, (leg.comfort_lower + leg.comfort_upper) / 2)


def test_standing_posture_points_down_and_foot_forward(leg):
    q = np.radians([0, 0, 90])
    np.testing.assert_allclose(leg.fk(q), [L1 + L2, L3], atol=1e-12)
    np.testing.assert_allclose(leg.position(q)[2], anth.hip_offset(), atol=1e-12)  # the hip at (0, 0, b)
    np.testing.assert_allclose(leg.foot_angle(q), np.pi / 2, atol=1e-12)


@pytest.mark.parametrize("fast", [False, True])
def test_fk_equals_eq1(leg, fast):
    q = leg.random_configurations(500, seed=3)
    np.testing.assert_allclose(leg.fk(q, fast=fast), eq1(q), atol=1e-12, rtol=0)
    for qi in q[:20]:
        np.testing.assert_allclose(leg.fk(qi, fast=fast), eq1(qi), atol=1e-12, rtol=0)


def test_foot_angle_is_t1_minus_t2_plus_t3(leg):
    q = leg.random_configurations(50, seed=4)
    np.testing.assert_allclose(leg.foot_angle(q), q[:, 0] - q[:, 1] + q[:, 2], atol=1e-12)


@pytest.mark.parametrize("fast", [False, True])
def test_jacobian_equals_central_differences(leg, fast):
    h = 1e-6
    for q in leg.random_configurations(30, seed=5):
        jac = leg.jacobian(q, fast=fast)
        fd = np.column_stack([(leg.fk(q + h * e) - leg.fk(q - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_jacobian_is_pinocchio_frame_jacobian_rows(leg):
    q = leg.random_configurations(5, seed=6)
    for qi, ji in zip(q, leg.jacobian(q)):
        full = pin.computeFrameJacobian(leg.model, leg.data, qi, leg.tip_id, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(ji, full[:2], atol=1e-14)


def test_yourdfpy_forward_kinematics_equals_pinocchio(leg):
    robot = yourdfpy.URDF.load(str(REFERENCE_URDF), build_scene_graph=True, load_meshes=False)
    for q in leg.random_configurations(20, seed=7):
        robot.update_cfg(dict(zip(leg.joint_names, q)))
        np.testing.assert_allclose(robot.get_transform("toe", "pelvis"), leg.placement(q).homogeneous, atol=1e-12)


def test_com_equals_mass_weighted_sum(leg):
    segs = anth.segments()
    b = anth.hip_offset()
    for q in leg.random_configurations(20, seed=8):
        t1, t2, t3 = q
        knee = L1 * np.array([np.cos(t1), np.sin(t1)])
        ankle = knee + L2 * np.array([np.cos(t1 - t2), np.sin(t1 - t2)])
        dirs = [np.array([np.cos(a), np.sin(a)]) for a in (t1, t1 - t2, t1 - t2 + t3)]
        starts = [np.zeros(2), knee, ankle]
        points = [s + seg.com * d for s, seg, d in zip(starts, segs, dirs)]
        masses = np.array([s.mass for s in segs])
        com2 = (masses[:, None] * np.array(points)).sum(0) / masses.sum()
        np.testing.assert_allclose(leg.com(q), [*com2, b], atol=1e-12)
        np.testing.assert_allclose(leg.d_com(q), np.linalg.norm([*com2, b]), atol=1e-12)
    assert leg.total_mass == pytest.approx(sum(s.mass for s in segs))


def test_batched_calls_have_batched_shapes(leg):
    q = leg.random_configurations(7, seed=9)
    assert leg.fk(q).shape == (7, 2) and leg.jacobian(q).shape == (7, 2, 3)
    assert leg.position(q).shape == (7, 3) and leg.jacobian3(q).shape == (7, 3, 3)
    assert leg.com(q).shape == (7, 3) and leg.d_com(q).shape == (7,)


def test_human_model_sagittal_chain(human_leg):
    leg = human_leg
    assert leg.joint_names == ["left_hip_Z", "left_knee_Z", "left_ankle_Z"] and leg.nq == 3
    assert leg.planar and leg.plane == (0, 1)
    h = 1e-6
    q = leg.random_configurations(10, seed=10)
    np.testing.assert_allclose(leg.fk(q, fast=True), leg.fk(q, fast=False), atol=1e-12)
    np.testing.assert_allclose(leg.jacobian(q, fast=True), leg.jacobian(q, fast=False), atol=1e-12)
    for qi in q:
        fd = np.column_stack([(leg.fk(qi + h * e) - leg.fk(qi - h * e)) / (2 * h) for e in np.eye(3)])
        np.testing.assert_allclose(leg.jacobian(qi), fd, atol=1e-8)
    assert leg.com(q[0]).shape == (3,) and np.isfinite(leg.d_com(q[0]))
    assert leg.visual_model is not None and leg.visual_model.ngeoms > 0  # meshes resolved for the viewer


def test_non_planar_chain_has_3d_placement_only(human_leg):
    from conftest import HUMAN_JOINTS, human_urdf_path

    leg = pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", joints=HUMAN_JOINTS + ["left_hip_X"])
    assert not leg.planar and leg.plane is None and leg.nq == 4
    q = leg.random_configurations(3, seed=11)
    assert leg.position(q).shape == (3, 3) and leg.jacobian3(q).shape == (3, 3, 4)
    assert isinstance(leg.placement(q[0]), pin.SE3)
    with pytest.raises(pinleg.ConfigurationError):
        leg.fk(q[0])


def test_reference_model_matches_builder():
    """models/leg.urdf is build_leg_urdf's output for the reference subject."""
    assert REFERENCE_URDF.read_text() == pinleg.build_leg_urdf(anth.REFERENCE_HEIGHT_M, anth.REFERENCE_MASS_KG)


def test_builder_scales_with_subject(tmp_path):
    path = tmp_path / "tall.urdf"
    path.write_text(pinleg.build_leg_urdf(1.90, 90.0, side="left"))
    tall = pinleg.Leg.from_urdf(path, comfort_share=0.35)
    np.testing.assert_allclose(tall.fk(np.radians([0, 0, 90])), [(0.245 + 0.246) * 1.9, 0.152 * 1.9], atol=1e-12)
    assert tall.position(np.radians([0, 0, 90]))[2] == pytest.approx(-0.191 * 1.9 / 2)
    assert tall.total_mass == pytest.approx((0.100 + 0.0465 + 0.0145) * 90.0)


def test_comfort_35_percent_rule(leg):
    other = pinleg.Leg.from_urdf(comfort_share=0.35)
    np.testing.assert_allclose(other.comfort_upper - other.comfort_lower, 0.35 * (leg.upper - leg.lower))


@pytest.mark.parametrize("kwargs, match", [
    (dict(path="/nonexistent/leg.urdf"), "not found"),
    (dict(tip="nose"), "tip frame 'nose'"),
    (dict(joints=["hip", "elbow"]), "elbow"),
    (dict(joints=[]), "empty"),
])
def test_bad_models_raise_model_error(kwargs, match):
    with pytest.raises(pinleg.ModelError, match=match):
        pinleg.Leg.from_urdf(**kwargs)


def test_malformed_urdf_raises_model_error(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(pinleg.ModelError, match="cannot read URDF"):
        pinleg.Leg.from_urdf(bad)


def test_bad_q_raises_configuration_error(leg):
    for q in ([0.1, 0.2], [[0.1, 0.2, np.nan]], "abc"):
        with pytest.raises(pinleg.ConfigurationError):
            leg.fk(q)


def test_installed_package_ships_the_model():
    from pinleg.leg import MODELS_DIR

    assert (MODELS_DIR / "leg.urdf").is_file() and (MODELS_DIR / "leg.comfort.json").is_file()
