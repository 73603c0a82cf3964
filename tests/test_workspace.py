"""The Monte Carlo workspace of eq. 2 and reachability."""

import numpy as np
import pytest

import pinleg
from pinleg.analysis.workspace import PAPER_WORKSPACE_SAMPLES, sample_workspace
from pinleg.motion.trajectory import paper_trajectory


def test_paper_sample_count_inside_limits_and_seeded(leg):
    ws = sample_workspace(leg)
    assert ws.q.shape == (PAPER_WORKSPACE_SAMPLES, 3) and ws.points.shape == (PAPER_WORKSPACE_SAMPLES, 2)
    assert np.all(leg.within_limits(ws.q))
    np.testing.assert_array_equal(ws.q, sample_workspace(leg, seed=0).q)
    assert not np.array_equal(ws.q, sample_workspace(leg, seed=1).q)
    np.testing.assert_allclose(ws.points[:100], leg.fk(ws.q[:100], fast=False), atol=1e-12)


def test_paper_trajectory_is_reachable(leg):
    tr = paper_trajectory(51)
    assert all(pinleg.is_reachable(leg, p) for p in tr.position)
    ws = sample_workspace(leg)
    assert max(ws.nearest(p)[0] for p in tr.position) < 5e-3


def test_far_target_is_not_reachable(leg):
    assert not pinleg.is_reachable(leg, [2.0, 0.0])
    assert not pinleg.is_reachable(leg, [-0.5, 0.0])  # above the hip: the leg cannot fold up there


def test_bad_target(leg):
    for bad in ([np.nan, 0], [1, 2, 3, 4], "x"):
        with pytest.raises(pinleg.TargetError):
            sample_workspace(leg, 10).nearest(bad)
