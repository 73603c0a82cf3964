"""The benchmark's peers (benchmarks/peers.py) solve pinleg's problem: their answers, read through pinleg's own
FK, hit the same 2-D targets inside the same joint limits. And the harness's own pieces: alternated timing keeps
the first call apart, the report does not round a share to 100 %, ``--docs`` writes only its marked region."""

from __future__ import annotations

import numpy as np
import pytest
from benchmarks import peers, registry, report, runner

import pinleg


@pytest.fixture(scope="module")
def targets(leg):
    return leg.fk(leg.random_configurations(20, seed=7))


def test_hip_offset_is_the_urdf_hip_origin(leg):
    # the hip joint sits at z = b in the URDF and every joint turns about z
    assert peers.hip_offset(leg) == pytest.approx(leg.model.jointPlacements[1].translation[2], abs=1e-15)
    assert peers.hip_offset(leg) > 0.1


@pytest.mark.parametrize("warm", [False, True])
def test_rtb_ik_lm_hits_the_targets_within_limits(leg, targets, warm):
    run = peers.rtb_ik_lm(targets, warm=warm, tol=1e-9)
    assert run.q.shape == (20, leg.nq) and run.seconds > 0
    assert run.success.all() and (run.iterations > 0).all()
    assert np.linalg.norm(leg.fk(run.q) - targets, axis=1).max() <= 1e-9
    assert leg.within_limits(run.q).all()


def test_rtb_ik_lm_tolerance_is_a_tip_distance(leg, targets):
    # tol enters as E = ||e||^2 / 2 < tol^2 / 2: a looser tol must give looser (but bounded) answers
    q = peers.rtb_ik_lm(targets, tol=1e-4).q
    assert np.linalg.norm(leg.fk(q) - targets, axis=1).max() <= 1e-4


def test_one_target_calls_agree_with_the_batch_adapters(leg, targets):
    q = np.array([peers.rtb_one(t, tol=1e-9) for t in targets])
    assert np.linalg.norm(leg.fk(q) - targets, axis=1).max() <= 1e-9
    assert leg.within_limits(q).all()
    # pink one target per call: the batch adapter's answers from the same start, step for step
    q = np.array([peers.pink_one(t, tol=1e-9) for t in targets])
    np.testing.assert_allclose(q, peers.pink_ik(targets, tol=1e-9).q, atol=1e-12)


@pytest.mark.parametrize("warm", [False, True])
def test_pink_hits_the_targets_within_limits(leg, targets, warm):
    run = peers.pink_ik(targets, warm=warm, tol=1e-9)
    err = np.linalg.norm(leg.fk(run.q) - targets, axis=1)
    # pink's own verdict is the tip distance read through pinleg's FK: the same leg, the same frame
    np.testing.assert_array_equal(run.success, err < 1e-9)
    assert run.success.mean() >= 0.9
    assert leg.within_limits(run.q).all()


def test_ikpy_hits_most_targets_within_limits(leg, targets):
    # ikpy has no restarts: from the comfort centre some random targets end in a local minimum on a joint bound;
    # the others meet scipy least_squares' default tolerances
    run = peers.ikpy_ik(targets)
    assert run.q.shape == (20, leg.nq) and run.seconds > 0
    err = np.linalg.norm(leg.fk(run.q) - targets, axis=1)
    assert np.mean(err <= 1e-6) >= 0.75
    assert leg.within_limits(run.q).all()
    # where it misses, ikpy's own FK misses by the same distance: the same problem, not a frame mix-up
    chain = peers.ikpy_chain()
    full = np.zeros((20, len(chain.links)))
    full[:, 1:4] = run.q
    own = np.array([chain.forward_kinematics(f)[:2, 3] for f in full])
    assert np.allclose(np.linalg.norm(own - targets, axis=1), err, atol=1e-12)


def test_peers_follow_the_paper_trajectory_warm_started(leg):
    path = pinleg.paper_trajectory(samples=41).position
    for solve, tol in ((peers.rtb_ik_lm, 1e-9), (peers.pink_ik, 1e-9), (peers.ikpy_ik, 1e-6)):
        q = solve(path, warm=True).q
        assert np.linalg.norm(leg.fk(q) - path, axis=1).max() <= tol
        assert leg.within_limits(q).all()


def test_peer_joint_order_matches_pinleg(leg):
    # the peers' FK of pinleg's q is pinleg's FK: same joints, same order, same frame
    robot, ets = peers.rtb_chain()
    chain = peers.ikpy_chain()
    for qi in leg.random_configurations(5, seed=3):
        want = leg.position(qi)
        assert np.allclose(ets.fkine(qi).A[:3, 3], want, atol=1e-12)
        full = np.zeros(len(chain.links))
        full[[1, 2, 3]] = qi
        assert np.allclose(chain.forward_kinematics(full)[:3, 3], want, atol=1e-12)
    assert np.allclose(robot.qlim, np.vstack([leg.lower, leg.upper]))


def test_bad_targets_are_refused():
    with pytest.raises(ValueError, match="shape"):
        peers.rtb_ik_lm(np.zeros((3, 3)))


def test_alternate_keeps_the_first_call_out_of_the_timed_runs():
    calls = []
    timings = runner.alternate({"a": lambda: calls.append("a") or len(calls),
                                "b": lambda: calls.append("b") or len(calls)}, repeats=3, budget_s=1e9,
                               log=lambda _: None)
    # one warm-up each, then rounds in turn: a b | a b | a b | a b
    assert calls == ["a", "b"] + ["a", "b"] * 3
    assert [len(t.times_s) for t in timings.values()] == [3, 3]
    assert timings["a"].last == 7 and timings["b"].last == 8


def test_shares_are_not_rounded_to_whole_percent():
    assert report.fmt_share(1.0) == "100 %" and report.fmt_share(0.0) == "0 %"
    assert report.fmt_share(499 / 501) == "99.6 %"
    assert report.fmt_share(0.99996) == "100.0 %"     # not exactly all: one decimal says so


def test_docs_writes_only_the_marked_region(tmp_path):
    doc = tmp_path / "benchmarks.md"
    doc.write_text("# Benchmarks\nprose\n<!-- BEGIN benchmarks (python -m benchmarks --docs) -->\nold\n"
                   "<!-- END benchmarks -->\nmore prose\n")
    section = registry.Section("T", "what was run", [registry.Table(["a", "b"], [["1", "2"]])],
                               [registry.Goal("g", "m", True)])
    report.write_docs(report.render({"CPU": "x"}, "python -m benchmarks", [section], 1.5), doc)
    text = doc.read_text()
    assert text.startswith("# Benchmarks\nprose\n<!-- BEGIN benchmarks") and text.endswith("more prose\n")
    assert "old" not in text and "| 1 | 2 |" in text and "| g | m | yes |" in text
    doc.write_text("no markers\n")
    with pytest.raises(pinleg.errors.OptionError, match="BEGIN benchmarks"):
        report.write_docs("x", doc)


def test_the_benchmarks_doc_holds_its_region_once():
    text = report.DOCS.read_text()
    assert text.count(f"<!-- BEGIN {report.REGION}") == 1 and text.count(f"<!-- END {report.REGION} -->") == 1
