"""build_leg_urdf: subjects built by pinleg keep Table 2's comfort zones, in the URDF text itself, wherever it goes."""

import json
import math

import numpy as np
import pytest
import yourdfpy

import pinleg
from pinleg.model import anthropometry as anth
from pinleg.model.leg import COMFORT_SHARE, REFERENCE_URDF
from pinleg.motion.trajectory import paper_trajectory

TABLE2_LOWER = [15.75, 0.0, 77.75]
TABLE2_UPPER = [39.55, 39.55, 103.3]


def paper_like_index(leg, height=anth.REFERENCE_HEIGHT_M):
    """The comfort index of LMDLS (started at the comfort centre, its null space pulled there) on the paper's path
    scaled to the subject's stature: the zones choose the postures, so they change the index."""
    path = paper_trajectory(51)
    result = pinleg.solve_trajectory(leg, path.position * height / anth.REFERENCE_HEIGHT_M, method="lmdls")
    assert result.success.all()
    return pinleg.comfort_index(leg, result.q, path.t).value


@pytest.mark.parametrize("height, mass", [(1.60, 55.0), (1.90, 90.0)])
def test_same_subject_same_zones_from_text_file_and_reference(tmp_path, leg, height, mass):
    text = pinleg.build_leg_urdf(height, mass)
    path = tmp_path / "subject.urdf"  # a bare .urdf: no comfort.json beside it
    path.write_text(text)
    legs = [pinleg.Leg.from_urdf(text), pinleg.Leg.from_urdf(path), leg]
    for other in legs:
        np.testing.assert_allclose(np.degrees(other.comfort_lower), TABLE2_LOWER, atol=1e-12)
        np.testing.assert_allclose(np.degrees(other.comfort_upper), TABLE2_UPPER, atol=1e-12)
    from_text, from_file, _ = legs
    assert paper_like_index(from_text, height) == paper_like_index(from_file, height)
    # the reference subject's file and text agree exactly (another size moves only D_CoM)
    ref_text = pinleg.Leg.from_urdf(pinleg.build_leg_urdf())
    assert paper_like_index(ref_text) == paper_like_index(leg)
    np.testing.assert_array_equal(ref_text.comfort_centre, leg.comfort_centre)


def test_the_35_percent_rule_differs_so_the_test_above_can_fail(leg):
    rule = pinleg.Leg.from_urdf(comfort_share=COMFORT_SHARE)
    assert not np.allclose(rule.comfort_lower, leg.comfort_lower)
    assert paper_like_index(rule) != paper_like_index(leg)


def test_callers_zones_travel_in_the_text(tmp_path):
    knee = (0.1, 0.8)
    text = pinleg.build_leg_urdf(1.7, 70, comfort={"knee": knee})
    path = tmp_path / "mine.urdf"
    path.write_text(text)
    leg = pinleg.Leg.from_urdf(path)
    np.testing.assert_allclose([leg.comfort_lower[1], leg.comfort_upper[1]], knee)
    np.testing.assert_allclose(np.degrees(leg.comfort_lower[[0, 2]]), [15.75, 77.75], atol=1e-12)  # the rest: Table 2
    # the caller's zones at load time come first
    loaded = pinleg.Leg.from_urdf(path, comfort={"knee": (0.2, 0.3)})
    assert loaded.comfort_lower[1] == 0.2 and loaded.comfort_upper[1] == 0.3


def test_comfort_elements_are_read_before_the_sidecar_file(tmp_path):
    path = tmp_path / "leg.urdf"
    path.write_text(pinleg.build_leg_urdf())
    (tmp_path / "leg.comfort.json").write_text(json.dumps({"comfort_zones_rad": {"hip": [0.0, 0.1]}}))
    assert pinleg.Leg.from_urdf(path).comfort_lower[0] == pytest.approx(math.radians(15.75))


def test_sidecar_file_then_the_35_percent_rule_where_the_urdf_has_no_element(tmp_path, leg):
    text = REFERENCE_URDF.read_text()
    bare = "\n".join(ln for ln in text.splitlines() if "pinleg:comfort" not in ln)
    path = tmp_path / "old.urdf"
    path.write_text(bare)
    rule = pinleg.Leg.from_urdf(path)
    np.testing.assert_allclose(rule.comfort_upper - rule.comfort_lower, COMFORT_SHARE * (leg.upper - leg.lower))
    (tmp_path / "old.comfort.json").write_text(json.dumps({"comfort_zones_rad": {"hip": [0.0, 0.1]}}))
    sidecar = pinleg.Leg.from_urdf(path)
    assert (sidecar.comfort_lower[0], sidecar.comfort_upper[0]) == (0.0, 0.1)
    np.testing.assert_allclose(sidecar.comfort_lower[1:], rule.comfort_lower[1:])  # joints it does not name: the rule


def test_models_without_the_element_still_load(human_leg):
    lo, hi = human_leg.comfort_lower, human_leg.comfort_upper
    np.testing.assert_allclose(hi - lo, COMFORT_SHARE * (human_leg.upper - human_leg.lower))


def test_other_urdf_readers_accept_the_comfort_element_and_the_heel(leg):
    robot = yourdfpy.URDF.load(str(REFERENCE_URDF), build_scene_graph=True, load_meshes=False)
    assert robot.validate()
    for q in leg.random_configurations(5, seed=1):
        robot.update_cfg(dict(zip(leg.joint_names, q)))
        for frame in ("heel", "toe"):
            np.testing.assert_allclose(robot.get_transform(frame, "pelvis")[:3, 3], leg.frame_position(frame, q),
                                       atol=1e-12)


@pytest.mark.parametrize("comfort, match", [
    ({"elbow": (0, 1)}, r"not in the leg: \['elbow'\]"),
    ({"knee": (0.5, 0.1)}, "comfort zone of 'knee'.*not inside its limits"),
    ({"knee": (-0.1, 0.5)}, "comfort zone of 'knee'.*not inside its limits"),
    ({"knee": "ab"}, "comfort zone of 'knee' must be"),
    ("hip", "comfort must map joint names"),
])
def test_bad_comfort_zones_for_the_builder(comfort, match):
    with pytest.raises(pinleg.ModelError, match=match):
        pinleg.build_leg_urdf(comfort=comfort)


def test_bad_comfort_element_in_a_urdf(tmp_path):
    text = pinleg.build_leg_urdf().replace('<pinleg:comfort lower="0.0"', '<pinleg:comfort lower="flexed"', 1)
    with pytest.raises(pinleg.ModelError, match="comfort element of joint 'knee' needs numeric lower and upper"):
        pinleg.Leg.from_urdf(text)


def test_heel_distance_scales_with_stature():
    assert anth.heel_distance(1.75) == pytest.approx(0.2 * 0.152 * 1.75)
    assert anth.heel_distance(1.90) / anth.heel_distance(1.60) == pytest.approx(1.90 / 1.60)
    with pytest.raises(pinleg.ModelError, match="height_m"):
        anth.heel_distance(17.5)
