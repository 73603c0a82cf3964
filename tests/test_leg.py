"""pinleg.Leg: Pinocchio kinematics of the reference leg checked against eq. 1, finite differences, yourdfpy and a
hand-written centre of mass; the same calls on example-robot-data's human model."""

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import pinleg
from pinleg.model import anthropometry as anth
from pinleg.model.leg import REFERENCE_URDF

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

    leg = pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", joints=HUMAN_JOINTS + ["left_hip_X"],
                               tip_offset=(0.2, -0.07, 0.0))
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
    stand = np.radians([0, 0, 90])
    np.testing.assert_allclose(tall.fk(stand), [(0.245 + 0.246) * 1.9, 0.152 * 1.9], atol=1e-12)
    np.testing.assert_allclose(tall.frame_fk("heel", stand), [(0.245 + 0.246) * 1.9, -0.2 * 0.152 * 1.9], atol=1e-12)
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
    from pinleg.model.leg import MODELS_DIR

    assert (MODELS_DIR / "leg.urdf").is_file() and (MODELS_DIR / "leg.comfort.json").is_file()


def test_reference_model_is_pretty_printed_xml():
    lines = REFERENCE_URDF.read_text().splitlines()
    assert len(lines) > 50 and max(len(ln) for ln in lines) < 200
    assert any(ln.startswith("    <") for ln in lines)  # indented children


# ------------------------------------------------------------------ frames for markers
def test_marker_frames_of_the_reference_leg(leg):
    assert leg.frames == ["hip", "knee", "ankle", "heel", "toe"]
    q = leg.random_configurations(20, seed=12)
    p = leg.frame_positions(leg.frames, q)  # (N, 5, 3)
    assert p.shape == (20, 5, 3)
    np.testing.assert_allclose(p[:, 0, :2], 0, atol=1e-12)  # the hip is R0's origin in the plane
    t1 = q[:, 0]
    np.testing.assert_allclose(p[:, 1, :2], L1 * np.stack([np.cos(t1), np.sin(t1)], -1), atol=1e-12)
    np.testing.assert_allclose(p[:, 4, :2], leg.fk(q), atol=1e-12)
    # the heel: on the ankle-toe line, heel_distance behind the ankle
    ankle, heel, toe = p[:, 2], p[:, 3], p[:, 4]
    axis = (toe - ankle) / L3
    np.testing.assert_allclose(heel, ankle - anth.heel_distance() * axis, atol=1e-12)
    assert anth.heel_distance() == pytest.approx(0.2 * L3)
    np.testing.assert_allclose(leg.frame_fk("heel", q), heel[:, :2], atol=1e-15)
    np.testing.assert_allclose(leg.frame_position("toe", q[0]), leg.position(q[0]), atol=1e-15)


def test_frame_jacobians_equal_central_differences(leg):
    h = 1e-6
    for q in leg.random_configurations(5, seed=13):
        for name in leg.frames:
            fd = np.column_stack([(leg.frame_fk(name, q + h * e) - leg.frame_fk(name, q - h * e)) / (2 * h)
                                  for e in np.eye(3)])
            np.testing.assert_allclose(leg.frame_jacobian(name, q), fd, atol=1e-8)
    q = leg.random_configurations(4, seed=14)
    np.testing.assert_allclose(leg.frame_jacobian("toe", q), leg.jacobian(q), atol=1e-14)
    assert leg.frame_jacobians(leg.frames, q).shape == (4, 5, 3, 3)
    assert leg.frame_jacobian3("heel", q[0]).shape == (3, 3)
    assert leg.frame_positions(["heel"], np.empty((0, 3))).shape == (0, 1, 3)


def test_unknown_frame_names_the_marker_frames(leg):
    with pytest.raises(pinleg.ModelError, match="'nose'.*hip, knee, ankle, heel, toe"):
        leg.frame_position("nose", leg.neutral)
    with pytest.raises(pinleg.ModelError, match="list of names"):
        leg.frame_positions("heel", leg.neutral)


# ------------------------------------------------------------------ URDF text, tip offsets, joints that do not move
def test_from_urdf_takes_urdf_text(leg):
    text = pinleg.build_leg_urdf()
    from_text = pinleg.Leg.from_urdf(text)
    assert from_text.urdf_path is None and from_text.frames == leg.frames
    q = leg.random_configurations(5, seed=15)
    np.testing.assert_allclose(from_text.fk(q), leg.fk(q), atol=1e-15)
    assert from_text.visual_model is not None and from_text.visual_model.ngeoms == leg.visual_model.ngeoms


@pytest.mark.parametrize("arg, match", [
    ("leg.urdf-that-is-not-here", "not found.*or the URDF text itself"),
    (b"<robot name='x'><link name='a'>", "cannot read URDF the URDF text"),
])
def test_from_urdf_text_or_path_errors_say_how(arg, match):
    with pytest.raises(pinleg.ModelError, match=match):
        pinleg.Leg.from_urdf(arg)


def test_tip_offset_adds_an_operational_frame(leg):
    q = leg.random_configurations(10, seed=16)
    offset = (0.03, 0.01, 0.0)
    moved = pinleg.Leg.from_urdf(tip="toe", tip_offset=offset)
    assert moved.tip == "toe_tip" and "toe_tip" in moved.frames
    phi = leg.foot_angle(q)  # the toe frame's x axis is the foot's direction in the plane
    want = leg.fk(q) + offset[0] * np.stack([np.cos(phi), np.sin(phi)], -1) \
        + offset[1] * np.stack([-np.sin(phi), np.cos(phi)], -1)
    np.testing.assert_allclose(moved.fk(q), want, atol=1e-12)
    np.testing.assert_allclose(moved.fk(q, fast=True), moved.fk(q, fast=False), atol=1e-12)
    named = pinleg.Leg.from_urdf(tip="ankle", tip_offset=(0.1, 0, 0), tip_name="midfoot",
                                 points={"shin": ("knee", (0.2, 0.05, 0))})
    assert named.tip == "midfoot" and named.frames == ["hip", "knee", "ankle", "shin", "heel", "toe", "midfoot"]
    ankle = leg.frame_fk("ankle", q)
    np.testing.assert_allclose(named.frame_fk("midfoot", q), ankle + 0.1 / L3 * (leg.fk(q) - ankle), atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(tip_offset=(1, 2)), r"tip offset must be \(x, y, z\)"),
    (dict(tip_offset=(0, np.nan, 0)), "tip offset must be finite"),
    (dict(tip_offset=(0, 0, 0), tip_name="heel"), "tip name 'heel' must be a new frame name"),
    (dict(points={"mid": ("shin", (0, 0, 0))}), "point 'mid': frame 'shin' is not in the model"),
    (dict(points={"mid": "foot"}), r"point 'mid' must be \(frame, \(x, y, z\)\)"),
    (dict(points=["mid"]), "points must map new frame names"),
])
def test_bad_tip_offsets(kwargs, match):
    with pytest.raises(pinleg.ModelError, match=match):
        pinleg.Leg.from_urdf(**kwargs)


def test_a_joint_that_cannot_move_the_tip_is_refused():
    from conftest import HUMAN_JOINTS, human_urdf_path

    refused = r"\['left_ankle_Z'\] do not move the tip frame 'left_foot'.*tip_offset"
    with pytest.raises(pinleg.ModelError, match=refused):
        pinleg.Leg.from_urdf(human_urdf_path(), tip="left_foot", joints=HUMAN_JOINTS)
    with pytest.raises(pinleg.ModelError, match=r"\['ankle'\] do not move the tip frame 'ankle'"):
        pinleg.Leg.from_urdf(tip="ankle")


def test_human_leg_in_one_call_moves_the_toe_with_the_ankle():
    for side in ("left", "right"):
        leg = pinleg.Leg.human(side=side)
        assert leg.joint_names == [f"{side}_{j}" for j in ("hip_Z", "knee_Z", "ankle_Z")]
        assert leg.tip == f"{side}_toe" and leg.planar
        jac = leg.jacobian(leg.random_configurations(20, seed=17))
        assert np.all(np.linalg.norm(jac[:, :, 2], axis=1) > 0.1)  # the ankle column: the toe is 0.22 m away
        foot = leg.frame_position(f"{side}_foot", leg.neutral)
        assert np.linalg.norm(leg.position(leg.neutral) - foot) == pytest.approx(np.hypot(0.207, 0.077))
        assert leg.frames == leg.joint_names + [f"{side}_heel", f"{side}_toe"]
        heel, toe = leg.frame_fk(f"{side}_heel", leg.neutral), leg.fk(leg.neutral)
        assert np.linalg.norm(toe - heel) == pytest.approx(0.207 + 0.064)  # heel and toe on the sole
    target = leg.fk(leg.comfort_centre + np.array([0.3, 0.4, -0.2]))
    result = pinleg.solve(leg, target, method="lmdls")
    assert result.success and np.linalg.norm(leg.fk(result.q) - target) < 1e-9
    with pytest.raises(pinleg.ModelError, match="side must be"):
        pinleg.Leg.human(side="middle")


def test_a_leg_built_without_warm_up_gives_the_same_kinematics():
    """``warm=False`` only defers compiling the planar kinematics to their first use: same FK and Jacobian."""
    cold, warm = pinleg.Leg.from_urdf(warm=False), pinleg.Leg.from_urdf()
    q = warm.random_configurations(5, seed=3)
    np.testing.assert_array_equal(cold.fk(q), warm.fk(q))
    np.testing.assert_array_equal(cold.jacobian(q), warm.jacobian(q))
