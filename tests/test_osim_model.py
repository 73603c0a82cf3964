"""pinleg.osim.read_model against OpenSim itself (the `opensim` package as the oracle): marker and body
positions at random in-range coordinates, Jacobians against finite differences, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import opensim
import pytest

from pinleg.errors import ModelError
from pinleg.kernels.osim import marker_fk_jac
from pinleg.osim import read_model
from pinleg.osim.functions import simm_spline

opensim.Logger.removeFileSink()  # OpenSim would write opensim.log beside the models it loads

DATA = Path(__file__).resolve().parents[1] / "examples" / "data" / "opensim_gait2392"
SUBJECT = DATA / "subject01_simbody.osim"
GENERIC = DATA / "gait2392_simbody.osim"
MOTION = {1: "rotational", 2: "translational", 3: "coupled"}


def opensim_positions(model_file, configurations):
    """OpenSim's coordinate and body names, motion types, and per configuration its markers' and bodies' positions
    (every coordinate unlocked, so that it takes the value given) and the largest constraint error."""
    model = opensim.Model(str(model_file))
    state = model.initSystem()
    constraints = model.getConstraintSet()
    coords, markers, bodies = model.getCoordinateSet(), model.getMarkerSet(), model.getBodySet()
    names = tuple(coords.get(i).getName() for i in range(coords.getSize()))
    body_names = tuple(bodies.get(i).getName() for i in range(bodies.getSize()))
    motions = tuple(MOTION[int(coords.get(i).getMotionType())] for i in range(coords.getSize()))
    marker_xyz, body_xyz, worst = [], [], 0.0
    for q in configurations:
        for i in range(coords.getSize()):
            coords.get(i).setLocked(state, False)
            coords.get(i).setValue(state, float(q[i]), False)
        model.realizePosition(state)
        if constraints.getSize():
            worst = max(worst, np.abs(state.getQErr().to_numpy()).max())
        marker_xyz.append([markers.get(i).getLocationInGround(state).to_numpy() for i in range(markers.getSize())])
        body_xyz.append([bodies.get(i).getPositionInGround(state).to_numpy() for i in range(bodies.getSize())])
    marker_xyz = np.array(marker_xyz).reshape(len(configurations), -1, 3)
    return names, body_names, motions, marker_xyz, np.array(body_xyz), worst


def random_configurations(model, count, seed):
    """Coordinates drawn uniformly in their ranges, coupled ones completed."""
    rng = np.random.default_rng(seed)
    lo = np.array([c.range[0] for c in model.coordinates])
    hi = np.array([c.range[1] for c in model.coordinates])
    return [model.complete(rng.uniform(lo, hi)) for _ in range(count)]


def finite_difference_jacobian(model, q, h=1e-6):
    """Central differences of the marker positions over the independent coordinates."""
    jac = np.zeros((len(model.markers), 3, q.size))
    for j, coord in enumerate(model.coordinates):
        if coord.dependent:
            continue
        step = np.zeros(q.size)
        step[j] = h
        jac[:, :, j] = (model.marker_positions(q + step) - model.marker_positions(q - step)) / (2 * h)
    return jac


@pytest.mark.parametrize("path", [SUBJECT, GENERIC], ids=["subject01", "gait2392"])
def test_positions_equal_opensim(path):
    model = read_model(path)
    qs = random_configurations(model, 20, seed=1)
    names, body_names, motions, markers, bodies, _ = opensim_positions(path, qs)
    assert model.coordinate_names == names and model.body_names == body_names
    assert tuple(c.motion for c in model.coordinates) == motions
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.body_origins(q), bodies[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.marker_positions(q).reshape(-1, 3), markers[k], rtol=0, atol=1e-9)


def test_subject01_reads_every_marker_and_lists_the_muscles():
    model = read_model(SUBJECT)
    assert len(model.markers) == 39 and len(model.coordinates) == 23 and len(model.bodies) == 12
    assert any(line.startswith("ForceSet: 92") for line in model.ignored)
    knee = model.coordinates[model.coordinate_names.index("knee_angle_r")]
    assert knee.joint == "knee_r" and knee.range == pytest.approx((-2.0943951, 0.17453293))
    assert not knee.clamped and not knee.locked and not knee.dependent
    assert len(model.meshes) == 20 and all((DATA / "Geometry" / mesh.file).is_file() for mesh in model.meshes)
    bodies = {b.path for b in model.bodies} | {"/ground"}  # the treadmill is on ground
    assert all(model.frame_placement(mesh.frame)[0] in bodies for mesh in model.meshes)


def test_jacobian_equals_finite_differences_and_the_kernel():
    model = read_model(SUBJECT)
    for q in random_configurations(model, 3, seed=2):
        jac = model.marker_jacobian(q)
        np.testing.assert_allclose(jac, finite_difference_jacobian(model, q), rtol=0, atol=1e-7)
        pos = np.empty((len(model.markers), 3))
        flat = np.empty((3 * len(model.markers), len(model.coordinates)))
        marker_fk_jac(model.kinematics, q, pos, flat)
        np.testing.assert_array_equal(pos, model.marker_positions(q))
        np.testing.assert_array_equal(flat.reshape(jac.shape), jac)


def test_fresh_kinematics_share_the_model_but_not_the_scratch():
    model = read_model(SUBJECT)
    a, b = model.kinematics, model.fresh_kinematics()
    assert a.op_R is b.op_R and a.body_R is not b.body_R and a.op_wa is not b.op_wa
    q1, q2 = random_configurations(model, 2, seed=10)
    pos_a, pos_b = np.empty((39, 3)), np.empty((39, 3))
    jac_a, jac_b = np.empty((117, 23)), np.empty((117, 23))
    marker_fk_jac(a, q1, pos_a, jac_a)
    marker_fk_jac(b, q2, pos_b, jac_b)
    np.testing.assert_array_equal(pos_a, model.marker_positions(q1))
    np.testing.assert_array_equal(pos_b, model.marker_positions(q2))
    import pickle

    again = pickle.loads(pickle.dumps(model))  # for worker processes
    np.testing.assert_array_equal(again.marker_positions(q1), pos_a)


def test_missing_file_is_a_model_error(tmp_path):
    with pytest.raises(ModelError, match="no such model file"):
        read_model(tmp_path / "absent.osim")


def test_malformed_xml_names_the_file(tmp_path):
    bad = tmp_path / "bad.osim"
    bad.write_text("<OpenSimDocument><Model name='m'><BodySet></Model>")
    with pytest.raises(ModelError, match=r"bad\.osim: malformed XML"):
        read_model(bad)


def test_unknown_joint_type_names_the_element():
    text = SUBJECT.read_text().replace("<CustomJoint name=\"knee_r\">", "<HingeJoint name=\"knee_r\">", 1)
    text = text.replace("</CustomJoint>\n\t\t\t\t<CustomJoint name=\"ankle_r\">",
                        "</HingeJoint>\n\t\t\t\t<CustomJoint name=\"ankle_r\">", 1)
    with pytest.raises(ModelError, match="HingeJoint 'knee_r'.*joint type 'HingeJoint' is not supported"):
        read_model(text)


@pytest.mark.parametrize("which", ["subject01", "every_joint"])
def test_pinocchio_model_places_the_markers_and_bodies_the_same(which, tmp_path):
    import pinocchio as pin

    path = SUBJECT
    if which == "every_joint":
        path = tmp_path / "every_joint.osim"
        path.write_text(every_joint_model_text())
    model = read_model(path)
    pm = model.pin_model
    data = pm.createData()
    assert pin.computeTotalMass(pm) == pytest.approx(sum(b.mass for b in model.bodies))
    for q in random_configurations(model, 3, seed=3):
        qp = model.pin_configuration(q)
        pin.computeJointJacobians(pm, data, qp)
        pin.framesForwardKinematics(pm, data, qp)
        ids = [pm.getFrameId(name) for name in model.marker_names]
        np.testing.assert_allclose([data.oMf[i].translation for i in ids], model.marker_positions(q), atol=1e-12)
        bodies = [data.oMf[pm.getFrameId(name)].translation for name in model.body_names]
        np.testing.assert_allclose(bodies, model.body_origins(q), atol=1e-12)
        dqp = np.zeros((pm.nq, q.size))  # d q_pin / d q by central differences of the axis functions
        for j in range(q.size):
            step = np.zeros(q.size)
            step[j] = 1e-6
            dqp[:, j] = (model.pin_configuration(q + step) - model.pin_configuration(q - step)) / 2e-6
        jac = model.marker_jacobian(q)
        for m, i in enumerate(ids):
            frame_jac = pin.getFrameJacobian(pm, data, i, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
            np.testing.assert_allclose(frame_jac @ dqp, jac[m], atol=1e-7)


# --- a model written here with every supported joint and every function type ---------------------------------

SPLINE = "<x>-1.2 -0.5 0 0.4 0.8 1.2</x><y>0.1 -0.05 0.02 0.06 0.01 -0.03</y>"


def coordinate(name, lo=-1.2, hi=1.2, locked=False):
    return (f'<Coordinate name="{name}"><default_value>0.1</default_value><range>{lo} {hi}</range>'
            f"<clamped>true</clamped><locked>{str(locked).lower()}</locked></Coordinate>")


def offset_frame(name, parent, translation, orientation):
    return (f'<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent>'
            f"<translation>{translation}</translation><orientation>{orientation}</orientation></PhysicalOffsetFrame>")


def joint(kind, name, parent, child, coords, spatial=""):
    """A joint between two offset frames (translated and turned) of its parent and child bodies."""
    frames = (offset_frame(f"{name}_p", parent, "0.05 -0.2 0.03", "0.3 -0.2 0.5")
              + offset_frame(f"{name}_c", child, "-0.02 0.1 0.01", "-0.1 0.4 0.2"))
    return (f'<{kind} name="{name}"><socket_parent_frame>{name}_p</socket_parent_frame>'
            f'<socket_child_frame>{name}_c</socket_child_frame><coordinates>{"".join(coords)}</coordinates>'
            f"<frames>{frames}</frames>{spatial}</{kind}>")


def transform_axis(name, coords, vector, function):
    return (f'<TransformAxis name="{name}"><coordinates>{coords}</coordinates><axis>{vector}</axis>{function}'
            "</TransformAxis>")


SPATIAL = "<SpatialTransform>" + "".join([
    transform_axis("rotation1", "cj_a", "0 0 2", '<LinearFunction name="function"><coefficients>1 0</coefficients>'
                   "</LinearFunction>"),
    transform_axis("rotation2", "cj_b", "1 0.2 0", f'<SimmSpline name="function">{SPLINE}</SimmSpline>'),
    transform_axis("rotation3", "", "0.1 1 0.3", '<Constant name="function"><value>0.3</value></Constant>'),
    transform_axis("translation1", "cj_a", "1 0 0", '<PolynomialFunction name="function"><coefficients>0.02 -0.01 '
                   "0.03 0.01</coefficients></PolynomialFunction>"),
    transform_axis("translation2", "cj_c", "0.2 1 0", '<MultiplierFunction name="function"><function>'
                   f"<PiecewiseLinearFunction>{SPLINE}</PiecewiseLinearFunction></function><scale>1.7</scale>"
                   "</MultiplierFunction>"),
    transform_axis("translation3", "cj_b", "0 0.3 3", '<GCVSpline name="function"><half_order>2</half_order>'
                   f"<error_variance>0</error_variance>{SPLINE}</GCVSpline>"),
]) + "</SpatialTransform>"

JOINTS = [  # the custom joint first: the JointSet need not list the joints in tree order
    joint("CustomJoint", "custom", "/bodyset/b8", "/bodyset/b9", [coordinate(n) for n in ("cj_c", "cj_b", "cj_a")],
          SPATIAL),
    joint("FreeJoint", "free", "/ground", "/bodyset/b1",
          [coordinate(f"free_{k}", -1, 1) for k in ("rx", "ry", "rz", "tx", "ty", "tz")]),
    joint("BallJoint", "ball", "/bodyset/b1", "/bodyset/b2", [coordinate(f"ball_{k}") for k in ("rx", "ry", "rz")]),
    joint("GimbalJoint", "gimbal", "/bodyset/b2", "/bodyset/b3",
          [coordinate(f"gimbal_{k}") for k in ("rx", "ry", "rz")]),
    joint("UniversalJoint", "universal", "/bodyset/b3", "/bodyset/b4", [coordinate(f"universal_{k}") for k in "xy"]),
    joint("PinJoint", "pin", "/bodyset/b4", "/bodyset/b5", [coordinate("pin_rz", locked=True)]),
    joint("SliderJoint", "slider", "/bodyset/b5", "/bodyset/b6", [coordinate("slider_tx", -0.3, 0.4)]),
    joint("PlanarJoint", "planar", "/bodyset/b6", "/bodyset/b7",
          [coordinate("planar_rz"), coordinate("planar_tx", -0.2, 0.2), coordinate("planar_ty", -0.2, 0.2)]),
    joint("WeldJoint", "weld", "/bodyset/b7", "/bodyset/b8", []),
]
COUPLER = ('<CoordinateCouplerConstraint name="couple"><isEnforced>true</isEnforced><coupled_coordinates_function>'
           f"<SimmSpline>{SPLINE}</SimmSpline></coupled_coordinates_function>"
           "<independent_coordinate_names>cj_a</independent_coordinate_names>"
           "<dependent_coordinate_name>gimbal_ry</dependent_coordinate_name><scale_factor>2.5</scale_factor>"
           "</CoordinateCouplerConstraint>")


def body(name):
    frames = ("<components>" + offset_frame("f1", "..", "0.1 0.2 0.3", "0.4 0.5 0.6") + "</components>"
              if name == "b9" else "")
    return (f'<Body name="{name}"><mass>1.3</mass><mass_center>0.01 -0.1 0.02</mass_center>'
            f"<inertia>0.02 0.03 0.025 0.001 -0.002 0.0015</inertia>{frames}</Body>")


def marker(name, frame, location="0.03 -0.04 0.05"):
    return (f'<Marker name="{name}"><socket_parent_frame>{frame}</socket_parent_frame><location>{location}'
            "</location><fixed>false</fixed></Marker>")


def every_joint_model_text(joints=JOINTS, constraints=COUPLER):
    """The model as .osim text: bodies b1..b9, one marker on each, one on ground, two on nested frames."""
    bodies = "".join(body(f"b{i}") for i in range(1, 10))
    markers = "".join(marker(f"m{i}", f"/bodyset/b{i}") for i in range(1, 10))
    markers += marker("on_ground", "/ground") + marker("on_f1", "/bodyset/b9/f1") + marker("on_f2", "/f2")
    markers += marker("on_joint_frame", "/jointset/custom/custom_c", "0.2 0 0")
    nested = offset_frame("f2", "/bodyset/b9/f1", "-0.05 0.02 0.1", "0.2 -0.3 0.1")
    return ('<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="40000"><Model name="every_joint">'
            '<Ground name="ground" /><gravity>0 -9.8066 0</gravity>'
            f"<BodySet><objects>{bodies}</objects></BodySet><JointSet><objects>{''.join(joints)}</objects></JointSet>"
            f"<ConstraintSet><objects>{constraints}</objects></ConstraintSet>"
            f"<MarkerSet><objects>{markers}</objects></MarkerSet><components>{nested}</components>"
            "</Model></OpenSimDocument>")


@pytest.fixture(scope="module")
def every_joint_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("osim") / "every_joint.osim"
    path.write_text(every_joint_model_text())
    return path


def test_every_joint_and_function_equals_opensim(every_joint_file):
    model = read_model(every_joint_file)
    qs = random_configurations(model, 25, seed=4)
    names, body_names, motions, markers, bodies, constraint_error = opensim_positions(every_joint_file, qs)
    assert model.coordinate_names == names and model.body_names == body_names
    assert tuple(c.motion for c in model.coordinates) == motions
    assert constraint_error < 1e-12  # the coupled coordinate completed as OpenSim's constraint wants it
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.body_origins(q), bodies[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)


def test_an_unnamed_function_element_is_read_as_opensim_reads_it(tmp_path):
    path = tmp_path / "unnamed.osim"
    path.write_text(replace_once(every_joint_model_text(), '<SimmSpline name="function">', "<SimmSpline>"))
    model = read_model(path)
    qs = random_configurations(model, 3, seed=11)
    markers = opensim_positions(path, qs)[3]
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)


def test_every_joint_model_reads_its_coordinates_and_coupler(every_joint_file):
    model = read_model(every_joint_file)
    by_name = {c.name: c for c in model.coordinates}
    assert by_name["gimbal_ry"].dependent and not by_name["cj_a"].dependent
    assert by_name["pin_rz"].locked and by_name["slider_tx"].clamped
    assert by_name["slider_tx"].range == (-0.3, 0.4) and by_name["slider_tx"].motion == "translational"
    assert model.coordinate_names[:3] == ("cj_a", "cj_b", "cj_c")  # a CustomJoint's: in the order its axes use them
    q = model.default_q
    q[model.coordinate_names.index("gimbal_ry")] = 5.0  # not read: the coupler sets it
    spline = simm_spline(np.array([-1.2, -0.5, 0, 0.4, 0.8, 1.2]), np.array([0.1, -0.05, 0.02, 0.06, 0.01, -0.03]))
    assert model.complete(q)[model.coordinate_names.index("gimbal_ry")] == pytest.approx(2.5 * spline(0.1), abs=1e-15)


def test_every_joint_jacobian_equals_finite_differences(every_joint_file):
    model = read_model(every_joint_file)
    dependent = model.coordinate_names.index("gimbal_ry")
    for q in random_configurations(model, 3, seed=5):
        jac = model.marker_jacobian(q)
        np.testing.assert_allclose(jac, finite_difference_jacobian(model, q), rtol=0, atol=1e-7)
        assert not np.any(jac[:, :, dependent])


# --- an OpenSim 3 file (joints inside bodies) -------------------------------------------------------------------

def v3_body(name, joint_xml=""):
    return (f'<Body name="{name}"><mass>2.1</mass><mass_center>0 -0.15 0</mass_center><inertia_xx>0.03</inertia_xx>'
            "<inertia_yy>0.01</inertia_yy><inertia_zz>0.03</inertia_zz><inertia_xy>0</inertia_xy>"
            f"<inertia_xz>0</inertia_xz><inertia_yz>0</inertia_yz><Joint>{joint_xml}</Joint></Body>")


def v3_joint(kind, name, parent, coords, spatial=""):
    """Offsets with many digits: OpenSim 4 converts them through 6-digit text, and so must pinleg."""
    return (f'<{kind} name="{name}"><parent_body>{parent}</parent_body>'
            "<location_in_parent>0.0123456789 -0.398765432 0.0556677889</location_in_parent>"
            "<orientation_in_parent>0.1234567891 0 -0.0987654321</orientation_in_parent>"
            "<location>0.00111222333 0.0444555666 0</location><orientation>0 0.0333444555 0</orientation>"
            f"<CoordinateSet><objects>{''.join(coords)}</objects></CoordinateSet><reverse>false</reverse>"
            f"{spatial}</{kind}>")


V3_SPATIAL = "<SpatialTransform>" + "".join(
    transform_axis(f"rotation{i}", "knee" if i == 3 else "", axis, "<function><LinearFunction><coefficients>1 0"
                   "</coefficients></LinearFunction></function>" if i == 3 else "<function><Constant><value>0"
                   "</value></Constant></function>")
    for i, axis in ((1, "1 0 0"), (2, "0 1 0"), (3, "0 0 1"))) + "".join(
    transform_axis(f"translation{i}", "knee" if i < 3 else "", axis, f"<function><NaturalCubicSpline>{SPLINE}"
                   "</NaturalCubicSpline></function>" if i < 3 else "<function><Constant><value>0</value>"
                   "</Constant></function>")
    for i, axis in ((1, "1 0 0"), (2, "0 1 0"), (3, "0 0 1"))) + "</SpatialTransform>"


def v3_model_text():
    bodies = ('<Body name="ground"><mass>0</mass><Joint /></Body>'
              + v3_body("thigh", v3_joint("PinJoint", "hip", "ground", [coordinate("hip_flexion")]))
              + v3_body("shank", v3_joint("CustomJoint", "knee", "thigh", [coordinate("knee")], V3_SPATIAL))
              + v3_body("foot", v3_joint("WeldJoint", "ankle", "shank", [])))
    markers = "".join(f'<Marker name="{n}"><body>{b}</body><location>0.01 -0.02 0.03</location><fixed>false</fixed>'
                      "</Marker>" for n, b in (("T", "thigh"), ("S", "shank"), ("F", "foot")))
    return ('<?xml version="1.0" encoding="UTF-8" ?><OpenSimDocument Version="30000"><Model name="v3">'
            f"<BodySet><objects>{bodies}</objects></BodySet><ConstraintSet><objects /></ConstraintSet>"
            f"<MarkerSet><objects>{markers}</objects></MarkerSet></Model></OpenSimDocument>")


def test_opensim3_file_equals_opensim(tmp_path):
    path = tmp_path / "v3.osim"
    path.write_text(v3_model_text())
    model = read_model(path)
    qs = random_configurations(model, 10, seed=6)
    names, body_names, motions, markers, bodies, _ = opensim_positions(path, qs)
    assert model.coordinate_names == names == ("hip_flexion", "knee")
    assert model.body_names == body_names == ("thigh", "shank", "foot")
    assert tuple(c.motion for c in model.coordinates) == motions
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.body_origins(q), bodies[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)


# --- what pinleg cannot represent ---------------------------------------------------------------------------------

def replace_once(text, old, new):
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("edit, message", [
    (lambda t: replace_once(t, "<PinJoint name=\"pin\">", "<EllipsoidJoint name=\"pin\">").replace(
        "</PinJoint>", "</EllipsoidJoint>"), "EllipsoidJoint 'pin': EllipsoidJoint is not supported"),
    (lambda t: replace_once(t, "<socket_parent>/bodyset/b4</socket_parent>", "<socket_parent>/bodyset/b44"
                            "</socket_parent>"), "names the frame '/bodyset/b44'"),
    (lambda t: t.replace("<JointSet><objects>", "<JointSet><objects>" + joint("PinJoint", "extra", "/bodyset/b2",
                                                                              "/bodyset/b5", [coordinate("extra")])),
     "joint 'extra' closes a kinematic loop"),
    (lambda t: replace_once(t, "<dependent_coordinate_name>gimbal_ry", "<dependent_coordinate_name>nothing"),
     "constraint 'couple' names the coordinate 'nothing'"),
    (lambda t: replace_once(t, '<CoordinateCouplerConstraint name="couple"><isEnforced>true</isEnforced>',
                            '<PointOnLineConstraint name="line"><isEnforced>true</isEnforced>').replace(
        "</CoordinateCouplerConstraint>", "</PointOnLineConstraint>"), "PointOnLineConstraint is not supported"),
    (lambda t: replace_once(t, '<SimmSpline name="function">', '<Sine name="function">').replace(
        "</SimmSpline></TransformAxis>", "</Sine></TransformAxis>"), "TransformAxis 'rotation2'.*'Sine' is not"),
    (lambda t: replace_once(t, "<axis>1 0.2 0</axis>", "<axis>0 0 1</axis>"), "rotation axes 1 and 2 are collinear"),
    (lambda t: replace_once(t, "<Model name", "<Mode name").replace("</Model>", "</Mode>"), "not an OpenSim model"),
])
def test_what_pinleg_cannot_represent_is_a_model_error(edit, message, tmp_path):
    path = tmp_path / "edited.osim"
    path.write_text(edit(every_joint_model_text()))
    with pytest.raises(ModelError, match=message) as info:
        read_model(path)
    assert str(info.value).startswith(str(path))  # the file is named first


def test_a_constraint_not_enforced_is_ignored_and_listed():
    text = every_joint_model_text().replace('<CoordinateCouplerConstraint name="couple"><isEnforced>true',
                                            '<CoordinateCouplerConstraint name="couple"><isEnforced>false')
    model = read_model(text)
    assert not any(c.dependent for c in model.coordinates) and not model.couplers
    assert "CoordinateCouplerConstraint 'couple' (not enforced)" in model.ignored


def test_joints_and_bodies_among_the_model_components_equal_opensim(tmp_path):
    """OpenSim 4 lets a model hold joints and bodies in its <components>: their coordinates come first."""
    free, pin = JOINTS[1], JOINTS[5]
    text = every_joint_model_text([j for j in JOINTS if j not in (free, pin)]).replace(body("b5"), "", 1)
    head, tail = text.rsplit("<components>", 1)
    path = tmp_path / "components.osim"
    path.write_text((head + "<components>" + body("b5") + pin + free + tail).replace("/bodyset/b5", "/b5"))
    model = read_model(path)
    qs = random_configurations(model, 5, seed=7)
    names, body_names, _, markers, bodies, _ = opensim_positions(path, qs)
    assert model.coordinate_names == names and model.coordinate_names[:2] == ("pin_rz", "free_rx")
    assert model.body_names == (*body_names, "b5")  # OpenSim's BodySet leaves out the bodies of components
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.body_origins(q)[:-1], bodies[k], rtol=0, atol=1e-9)


def test_check_script_finds_the_example_models_agree_and_a_broken_one_refused(tmp_path, capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("check_osim_models", DATA.parents[2] / "scripts" /
                                                  "check_osim_models.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    (tmp_path / "broken.osim").write_text("<OpenSimDocument><Model name='m'>")
    assert script.main([str(SUBJECT), str(tmp_path), "--configurations", "2"]) == 0
    rows = capsys.readouterr().out.splitlines()
    assert rows[2].startswith("| subject01_simbody.osim | agrees | 23 | 39 |")
    assert rows[3].startswith("| broken.osim | pinleg refuses |") and "malformed XML" in rows[3]


def station(name, frame, location):
    return (f'<Station name="{name}"><socket_parent_frame>{frame}</socket_parent_frame><location>{location}'
            "</location></Station>")


def test_station_defined_frames_equal_opensim(tmp_path):
    """A StationDefinedFrame (OpenSim 4.5) on four stations of b4, one station on an offset frame, with axes
    other than the defaults: the pin joint hangs from it and a marker sits on it."""
    stations = (station("sa", "/bodyset/b4", "0.1 0.02 -0.03") + station("sb", "/bodyset/b4", "-0.05 0.2 0.04")
                + station("sc", "/f3", "0.03 -0.1 0.15") + station("so", "/bodyset/b4", "0.01 0.01 0.02"))
    sdf = ('<StationDefinedFrame name="sdf"><ab_axis>-y</ab_axis><ab_x_ac_axis>+x</ab_x_ac_axis>'
           "<socket_point_a>/sa</socket_point_a><socket_point_b>/sb</socket_point_b>"
           "<socket_point_c>/sc</socket_point_c><socket_origin_point>/so</socket_origin_point></StationDefinedFrame>")
    text = every_joint_model_text()
    head, tail = text.rsplit("<components>", 1)
    text = head + "<components>" + offset_frame("f3", "/bodyset/b4", "0.2 0 0", "0 0.3 0") + stations + sdf + tail
    text = replace_once(text, "<socket_parent_frame>pin_p</socket_parent_frame>",
                        "<socket_parent_frame>/sdf</socket_parent_frame>")
    text = replace_once(text, "</objects></MarkerSet>",
                        marker("on_sdf", "/sdf", "0.05 0.1 -0.2") + "</objects></MarkerSet>")
    path = tmp_path / "stations.osim"
    path.write_text(text)
    model = read_model(path)
    qs = random_configurations(model, 5, seed=8)
    _, _, _, markers, bodies, _ = opensim_positions(path, qs)
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.body_origins(q), bodies[k], rtol=0, atol=1e-9)


def test_a_reversed_joint_equals_opensim(tmp_path):
    """The ball joint's frames swapped: its child (on b1) is placed first, so the joint runs from child to
    parent, as Simbody reverses the mobilizer."""
    path = tmp_path / "reversed.osim"
    path.write_text(replace_once(every_joint_model_text(), "<socket_parent_frame>ball_p</socket_parent_frame>"
                                 "<socket_child_frame>ball_c</socket_child_frame>", "<socket_parent_frame>ball_c"
                                 "</socket_parent_frame><socket_child_frame>ball_p</socket_child_frame>"))
    model = read_model(path)
    qs = random_configurations(model, 5, seed=9)
    names, _, _, markers, bodies, _ = opensim_positions(path, qs)
    assert model.coordinate_names == names
    for k, q in enumerate(qs):
        np.testing.assert_allclose(model.marker_positions(q), markers[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(model.body_origins(q), bodies[k], rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.marker_jacobian(qs[0]), finite_difference_jacobian(model, qs[0]), atol=1e-7)
