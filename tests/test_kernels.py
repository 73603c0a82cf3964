"""The compiled kernels equal Pinocchio (planar FK and Jacobian to 1e-12) and their reference paths."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from pinleg.kernels import planar_chain, planar_fk, planar_fk_batch, planar_fk_jacobian, planar_fk_jacobian_batch


@pytest.fixture(scope="module", params=["reference", "human"])
def chain_leg(request, leg, human_leg):
    return leg if request.param == "reference" else human_leg


def _pinocchio(leg, q):
    """Tip in the plane, sagittal rows of pin.computeFrameJacobian (LOCAL_WORLD_ALIGNED) and tip angle, by hand."""
    rows = list(leg.plane)
    data = leg.model.createData()
    jac = pin.computeFrameJacobian(leg.model, data, q, leg.tip_id, pin.LOCAL_WORLD_ALIGNED)
    pin.framesForwardKinematics(leg.model, data, q)
    m = data.oMf[leg.tip_id]
    e1, e2 = np.eye(3)[rows[0]], np.eye(3)[rows[1]]
    phi = np.arctan2((m.rotation @ e1) @ e2, (m.rotation @ e1) @ e1)
    return m.translation[rows], jac[:3][rows], phi


def test_planar_kinematics_equal_pinocchio(chain_leg):
    leg = chain_leg
    chain = planar_chain(leg)
    assert chain is not None and chain.serial and chain.nq == leg.nq
    q = np.vstack([leg.random_configurations(200, seed=4), leg.lower, leg.upper,
                   leg.random_configurations(20, seed=5) * 7.0])          # beyond the limits: still the same maths
    want = [_pinocchio(leg, qi) for qi in q]
    tips, jacs = planar_fk_jacobian_batch(chain, q)
    tips2, phis = planar_fk_batch(chain, q)
    for i, (tip, jac, phi) in enumerate(want):
        np.testing.assert_allclose(tips[i], tip, rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacs[i], jac, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tips2[i], tip, rtol=0, atol=1e-12)
        assert abs(np.angle(np.exp(1j * (phis[i] - phi)))) <= 1e-12
        one_tip, one_jac = planar_fk_jacobian(chain, q[i])
        np.testing.assert_array_equal(one_tip, tips[i])
        np.testing.assert_array_equal(one_jac, jacs[i])
        np.testing.assert_array_equal(planar_fk(chain, q[i]), tips[i])


def test_a_joint_off_the_tip_path_has_a_zero_column(leg):
    """A tree (a joint that does not carry the tip): its Jacobian column is zero, as Pinocchio's."""
    chain = planar_chain(leg)
    # the reference leg with its toe carried by the knee (joint 1) instead of the ankle: the ankle is off the path
    tree = chain._replace(tip_joint=1, levers=np.where(np.arange(3) <= 1, chain.signs, 0.0))
    q = leg.random_configurations(5, seed=1)
    tips, jacs = planar_fk_jacobian_batch(tree, q)
    assert np.all(jacs[:, :, 2] == 0.0)
    # x = P_1 + R(A_1) o_tip, the reference leg's offsets lying along each frame's x axis
    a1 = chain.angles[0] + chain.signs[0] * q[:, 0] + chain.angles[1] + chain.signs[1] * q[:, 1]
    p1 = chain.offsets[0] + np.stack([np.cos(chain.signs[0] * q[:, 0]), np.sin(chain.signs[0] * q[:, 0])], 1) \
        * chain.offsets[1][0]
    want = p1 + np.stack([np.cos(a1), np.sin(a1)], 1) * chain.tip_offset[0]
    np.testing.assert_allclose(tips, want, atol=1e-12)


def test_a_non_planar_chain_has_no_planar_kernel(human_leg_3d):
    assert planar_chain(human_leg_3d) is None


def test_sincos_equals_the_library():
    """The kinematics' sin and cos (a Cody-Waite reduction and fdlibm's polynomials) are within 2 ulp of the
    library's up to 1e5 rad, and are the library's beyond it and for inf and NaN."""
    from pinleg.kernels.planar import SINCOS_REDUCED_MAX, sincos

    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-20, 20, 20000), rng.uniform(-1e5, 1e5, 2000), np.arange(-64, 65) * np.pi / 4,
                        [0.0, -0.0, 1e-300, SINCOS_REDUCED_MAX, -SINCOS_REDUCED_MAX]])
    got = np.array([sincos(v) for v in x])
    np.testing.assert_allclose(got[:, 0], np.sin(x), rtol=0, atol=4.5e-16)
    np.testing.assert_allclose(got[:, 1], np.cos(x), rtol=0, atol=4.5e-16)
    for v in (2e5, -3.7e8, 1e300):
        assert sincos(v) == (np.sin(v), np.cos(v))
    for v in (np.inf, -np.inf, np.nan):
        assert np.isnan(sincos(v)).all()


def test_tip_errors_are_the_distances_and_the_limits(leg):
    """The verdict's compiled pass: |FK(q) - target| as Pinocchio's FK gives it, the limit check of
    Leg.within_limits, and a non-finite row flagged (NaN error, not inside) and counted."""
    from pinleg.kernels.planar import Bounds, new_checks, tip_errors_into

    chain = planar_chain(leg)
    q = np.vstack([leg.random_configurations(50, seed=2), leg.lower - 1e-3, leg.upper + 1e-3, leg.lower])
    q[7, 1] = np.nan
    targets = leg.fk(leg.random_configurations(len(q), seed=3))
    out = new_checks(len(q))
    bounds = Bounds(leg.lower - 1e-9, leg.upper + 1e-9, 0.0, True)
    assert tip_errors_into(chain, q, targets, bounds, out)[0] == 1
    error, inside, ok = out
    good = np.isfinite(q).all(axis=1)
    want = np.linalg.norm(leg.fk(q[good], fast=False) - targets[good], axis=1)
    np.testing.assert_allclose(error[good], want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(inside[good], leg.within_limits(q[good]))
    assert np.isnan(error[7]) and not inside[7]
    assert not inside[50] and not inside[51] and inside[52]
    # the success flags: within the tolerance and, where the limits count, inside them
    targets[:7], targets[8:20] = leg.fk(q[:7]), leg.fk(q[8:20])            # reached (row 7 is not finite)
    for limits in (True, False):
        bad, failed = tip_errors_into(chain, q, targets, bounds._replace(tol=1e-9, limits=limits), out)
        want_ok = (error <= 1e-9) & (inside | (not limits))
        np.testing.assert_array_equal(ok, want_ok)
        assert bad == 1 and failed == int((~want_ok).sum()) and ok[:7].all() and not ok[7]
