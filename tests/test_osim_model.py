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

DATA = Path(__file__).resolve().parents[1] / "examples" / "data" / "opensim_gait2392"
SUBJECT = DATA / "subject01_simbody.osim"
GENERIC = DATA / "gait2392_simbody.osim"
MOTION = {1: "rotational", 2: "translational", 3: "coupled"}


def opensim_positions(model_file, configurations):
    """OpenSim's coordinate and body names, motion types, and per configuration its markers' and bodies' positions."""
    model = opensim.Model(str(model_file))
    state = model.initSystem()
    coords, markers, bodies = model.getCoordinateSet(), model.getMarkerSet(), model.getBodySet()
    names = tuple(coords.get(i).getName() for i in range(coords.getSize()))
    body_names = tuple(bodies.get(i).getName() for i in range(bodies.getSize()))
    motions = tuple(MOTION[int(coords.get(i).getMotionType())] for i in range(coords.getSize()))
    marker_xyz, body_xyz = [], []
    for q in configurations:
        for i in range(coords.getSize()):
            coords.get(i).setValue(state, float(q[i]), False)
        model.realizePosition(state)
        marker_xyz.append([markers.get(i).getLocationInGround(state).to_numpy() for i in range(markers.getSize())])
        body_xyz.append([bodies.get(i).getPositionInGround(state).to_numpy() for i in range(bodies.getSize())])
    return names, body_names, motions, np.array(marker_xyz).reshape(len(configurations), -1, 3), np.array(body_xyz)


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
    names, body_names, motions, markers, bodies = opensim_positions(path, qs)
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


def test_pinocchio_model_places_the_markers_and_bodies_the_same():
    import pinocchio as pin

    model = read_model(SUBJECT)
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
