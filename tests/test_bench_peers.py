"""The benchmark's peers (scripts/_peers.py) solve pinleg's problem: their answers, read through pinleg's own FK,
hit the same 2-D targets inside the same joint limits."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import pinleg

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _load(name: str):
    """Import scripts/NAME.py by path, whatever the working directory and sys.path."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


peers = _load("_peers")


@pytest.fixture(scope="module")
def targets(leg):
    return leg.fk(leg.random_configurations(20, seed=7))


def test_hip_offset_is_the_urdf_hip_origin(leg):
    # the hip joint sits at z = b in the URDF and every joint turns about z
    assert peers.hip_offset(leg) == pytest.approx(leg.model.jointPlacements[1].translation[2], abs=1e-15)
    assert peers.hip_offset(leg) > 0.1


@pytest.mark.parametrize("warm", [False, True])
def test_rtb_ik_lm_hits_the_targets_within_limits(leg, targets, warm):
    q, seconds, info = peers.rtb_ik_lm(targets, warm=warm, tol=1e-9, details=True)
    assert q.shape == (20, leg.nq)
    assert seconds > 0
    assert info["success"].all()
    err = np.linalg.norm(leg.fk(q) - targets, axis=1)
    assert err.max() <= 1e-9
    assert leg.within_limits(q).all()


def test_rtb_ik_lm_tolerance_is_a_tip_distance(leg, targets):
    # tol enters as E = ||e||^2 / 2 < tol^2 / 2: a looser tol must give looser (but bounded) answers
    q, _ = peers.rtb_ik_lm(targets, tol=1e-4)
    err = np.linalg.norm(leg.fk(q) - targets, axis=1)
    assert err.max() <= 1e-4


def test_ikpy_hits_most_targets_within_limits(leg, targets):
    # ikpy has no restarts: from the comfort centre about 5 % of random targets end in a local minimum on a
    # joint bound (the benchmark reports that share); the others meet scipy least_squares' default tolerances
    q, seconds = peers.ikpy_ik(targets)
    assert q.shape == (20, leg.nq) and seconds > 0
    err = np.linalg.norm(leg.fk(q) - targets, axis=1)
    assert np.mean(err <= 1e-6) >= 0.75
    assert leg.within_limits(q).all()
    # where it misses, ikpy's own FK misses by the same distance: the same problem, not a frame mix-up
    chain = peers.ikpy_chain()
    full = np.zeros((20, len(chain.links)))
    full[:, 1:4] = q
    own = np.array([chain.forward_kinematics(f)[:2, 3] for f in full])
    assert np.allclose(np.linalg.norm(own - targets, axis=1), err, atol=1e-12)


def test_peers_follow_the_paper_trajectory_warm_started(leg):
    path = pinleg.paper_trajectory(samples=41).position
    for solve, tol in ((peers.rtb_ik_lm, 1e-9), (peers.ikpy_ik, 1e-6)):
        q, _ = solve(path, warm=True)
        assert np.linalg.norm(leg.fk(q) - path, axis=1).max() <= tol
        assert leg.within_limits(q).all()


def test_peer_joint_order_matches_pinleg(leg):
    # the peers' FK of pinleg's q is pinleg's FK: same joints, same order, same frame
    robot, ets = peers.rtb_chain()
    chain = peers.ikpy_chain()
    q = leg.random_configurations(5, seed=3)
    for qi in q:
        want = leg.position(qi)
        assert np.allclose(ets.fkine(qi).A[:3, 3], want, atol=1e-12)
        full = np.zeros(len(chain.links))
        full[[1, 2, 3]] = qi
        assert np.allclose(chain.forward_kinematics(full)[:3, 3], want, atol=1e-12)
    assert np.allclose(robot.qlim, np.vstack([leg.lower, leg.upper]))


def test_bad_targets_are_refused():
    with pytest.raises(ValueError, match="shape"):
        peers.rtb_ik_lm(np.zeros((3, 3)))
