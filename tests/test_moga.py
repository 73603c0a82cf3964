"""NSGA-II on the tip error and the log barrier (sec. 3.2.4): the compiled kernel (2-D, planar chains) and pymoo
(3-D)."""

from __future__ import annotations

import numpy as np
import pytest

import pinleg
from pinleg.analysis.comfort import barrier
from pinleg.errors import OptionError
from pinleg.kernels import nsga2
from pinleg.solvers.moga import MOGASolver


def test_paper_path_at_the_papers_accuracy_inside_the_limits(leg):
    res = pinleg.solve_trajectory(leg, pinleg.paper_trajectory().position, "moga")
    assert res.rmse <= 1.34e-4                       # the paper's MOOGA RMSE
    assert res.success.all() and np.all(res.error <= 1e-4)
    assert leg.within_limits(res.q).all()
    coarse = pinleg.solve_trajectory(leg, pinleg.paper_trajectory(101).position, "moga")   # 5 ms steps
    assert coarse.success.mean() >= 0.99 and leg.within_limits(coarse.q).all()


def test_trajectory_kernel_equals_one_target_solves(leg):
    path = pinleg.paper_trajectory().position[:40:8]
    res = pinleg.solve_trajectory(leg, path, "moga")
    q = None
    for i, target in enumerate(path):
        one = pinleg.solve(leg, target, "moga", q0=q)
        np.testing.assert_array_equal(one.q, res.q[i])
        assert one.iterations == res.iterations[i]
        q = one.q
    many = pinleg.solve_many(leg, path, "moga")
    np.testing.assert_array_equal(many.q[2], pinleg.solve(leg, path[2], "moga").q)


def _dominates(f, a, b):
    return np.all(f[a] <= f[b]) and np.any(f[a] < f[b])


def survive(objectives, n, n_survive, keep, rank, crowd, rng):
    """NSGA-II survival (kernels.nsga2.survive_into) with its scratch allocated and no member known sorted."""
    ints, floats = np.empty((nsga2.INT_ROWS, n + 1), dtype=np.int64), np.empty((2, max(n, 1)))
    return nsga2.survive_into(objectives, n, n_survive, 0, keep, rank, crowd, rng, ints, floats)


def test_kernel_survival_is_nsga2s_rank_and_crowding():
    """Survival against a plain reference: fronts by pairwise dominance (infeasible last, by violation), the
    splitting front by crowding distance."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        n, keep_n = 30, 12
        f = np.round(rng.standard_normal((n, 2)), 1)            # rounded: ties and duplicates happen
        cv = np.where(rng.random(n) < 0.2, rng.random(n), 0.0)
        keep, rank, crowd = np.empty(keep_n, dtype=np.int64), np.full(n, -1), np.zeros(n)
        survive((f[:, 0].copy(), f[:, 1].copy(), cv), n, keep_n, keep, rank, crowd, nsga2.seeded(1))
        feasible = [i for i in range(n) if cv[i] <= 0]
        left, level, ref = list(feasible), 0, {}
        while left:                                             # reference fronts
            front = [i for i in left if not any(_dominates(f, j, i) for j in left if j != i)]
            for i in front:
                ref[i] = level
            left = [i for i in left if i not in front]
            level += 1
        kept = set(keep.tolist())
        for i in kept:
            if cv[i] > 0:
                assert len(feasible) < keep_n                   # infeasible only when the feasible run out
            else:
                assert rank[i] == ref[i]
                # every feasible member of a better front survives
                assert all(j in kept for j in feasible if ref[j] < ref[i])
        if len(feasible) >= keep_n:
            assert kept <= set(feasible)
        else:
            worse = [i for i in range(n) if cv[i] > 0 and i not in kept]
            assert all(cv[i] >= max(cv[j] for j in kept if cv[j] > 0) for i in worse)


def test_kernel_sort_is_numpys_stable_lexicographic_argsort():
    """The survival's merge sort against numpy: (k1, k2) lexicographic, ties kept in input order, both signs."""
    rng = np.random.default_rng(11)
    for n in (0, 1, 2, 7, 8, 9, 16, 33, 80, 161):
        k1 = np.round(rng.standard_normal(n), 1)                  # rounded: many ties
        k1[rng.random(n) < 0.1] = np.inf
        k2 = np.round(rng.standard_normal(n), 1)
        idx = rng.permutation(n + 3)[:n].astype(np.int64) % max(n, 1)
        for sign in (1.0, -1.0):
            got = idx.copy()
            nsga2.sort_indices(got, n, k1, k2, sign, np.empty(n, dtype=np.int64))
            by_k2 = idx[np.argsort(k2[idx], kind="stable")]
            want = by_k2[np.argsort(sign * k1[by_k2], kind="stable")]
            np.testing.assert_array_equal(got, want)


def test_kernel_survival_of_presorted_parents_equals_a_full_sort():
    """Survivors come out feasible first in increasing (f1, f2); given as the first members of the next survival
    (presorted) they give the same survivors, ranks and crowding as sorting everything."""
    rng = np.random.default_rng(5)
    for _ in range(30):
        n, keep_n = 40, 20
        f = np.round(rng.standard_normal((n, 2)), 1)
        cv = np.where(rng.random(n) < 0.2, rng.random(n), 0.0)
        keep = np.empty(keep_n, dtype=np.int64)
        survive((f[:, 0].copy(), f[:, 1].copy(), cv), n, keep_n, keep, np.zeros(n, dtype=np.int64), np.zeros(n),
                nsga2.seeded(2))
        fk, cvk = f[keep], cv[keep]
        p = int(np.sum(cvk <= 0))
        assert np.all(cvk[:p] <= 0) and np.all(cvk[p:] > 0)
        assert np.all(np.diff(cvk[p:]) >= 0)
        lex = np.lexsort((fk[:p, 1], fk[:p, 0]))
        np.testing.assert_array_equal(lex, np.arange(p))       # increasing (f1, f2)
        g = np.vstack([fk, np.round(rng.standard_normal((keep_n, 2)), 1)])       # parents, then children
        gcv = np.concatenate([cvk, np.where(rng.random(keep_n) < 0.2, rng.random(keep_n), 0.0)])
        out = []
        for presorted in (0, p):
            ints, floats = np.empty((nsga2.INT_ROWS, 2 * keep_n + 1), dtype=np.int64), np.empty((2, 2 * keep_n))
            k2, r2, c2 = np.empty(keep_n, dtype=np.int64), np.zeros(2 * keep_n, dtype=np.int64), np.zeros(2 * keep_n)
            nsga2.survive_into((g[:, 0].copy(), g[:, 1].copy(), gcv), 2 * keep_n, keep_n, presorted, k2, r2, c2,
                               nsga2.seeded(4), ints, floats)
            out.append((k2, r2[k2], c2[k2]))
        for a, b in zip(*out):
            np.testing.assert_array_equal(a, b)


def test_kernel_kth_smallest_is_the_sorted_value():
    rng = np.random.default_rng(9)
    for n in (1, 2, 3, 5, 17, 80):
        v = np.round(rng.standard_normal(n), 1)
        v[rng.random(n) < 0.1] = np.inf
        for k in range(n):
            assert nsga2.kth_smallest(v.copy(), n, k) == np.sort(v)[k]


def test_kernel_split_front_keeps_the_largest_crowding_and_draws_among_ties():
    crowd = np.array([np.inf, 0.5, 0.2, 0.5, 0.5, np.inf, 0.1])
    members = np.arange(7, dtype=np.int64)
    counts = np.zeros(7)
    for seed in range(300):
        chosen = np.full(7, -1, dtype=np.int64)
        nsga2.choose_by_crowding(members, 7, 3, crowd, chosen, np.empty(7), nsga2.seeded(seed))
        assert chosen.sum() == 3 and chosen[0] == chosen[5] == 1 and chosen[[2, 6]].sum() == 0
        counts += chosen
    assert counts[[1, 3, 4]].sum() == 300 and counts[[1, 3, 4]].min() > 60     # one of the three ties, at random


def test_kernel_operators_stay_in_the_box_and_are_seeded(leg):
    lower, upper = leg.lower.copy(), leg.upper.copy()
    x = np.vstack([leg.random_configurations(2, seed=1), np.empty((2, 3))])   # parents 0, 1; children 2, 3
    rng = nsga2.seeded(5)
    for _ in range(200):
        nsga2.sbx(x, 0, 1, 2, 3, lower, upper, 5.0, rng)
        assert leg.within_limits(x[2:]).all()
        nsga2.sbx(x, 0, 1, 2, 3, lower, upper, 1e4, rng)          # a huge eta: the children are the parents' values
        for child in x[2:]:
            near = np.minimum(np.abs(child - x[0]), np.abs(child - x[1]))
            assert np.all(near <= 1e-3 * np.abs(x[0] - x[1]))
        x[2] = x[0]
        nsga2.polynomial_mutation(x, 2, lower, upper, 20.0, rng)
        assert leg.within_limits(x[2])
    draws = np.array([nsga2.uniform(rng) for _ in range(20000)])
    assert draws.min() >= 0 and draws.max() < 1 and abs(draws.mean() - 0.5) < 0.01
    again, other = nsga2.seeded(5), nsga2.seeded(6)
    assert nsga2.uniform(again) == nsga2.uniform(nsga2.seeded(5)) != nsga2.uniform(other)
    assert nsga2.power(1.7, 6.0) == pytest.approx(1.7**6, rel=1e-15)
    assert nsga2.power(0.3, 2.5) == pytest.approx(0.3**2.5, rel=1e-15)
    for x in (0.0, 1e-300, 1e-9, 0.37, 1.0, 1.9, 1e6):      # the operators' roots x ** (1 / (eta + 1))
        for r in (1.0 / 6.0, 1.0 / 21.0, 1.0):
            rel = 4.5e-16 * (1.0 + abs(r * np.log(x))) if x > 0 else 0.0
            assert nsga2.root(x, r) == pytest.approx(x**r, rel=rel, abs=0.0)


def test_random_reachable_targets_from_a_uniform_population(leg):
    q = leg.random_configurations(10, seed=8)
    res = pinleg.solve_many(leg, leg.fk(q), "moga")
    assert res.success.mean() >= 0.9
    assert leg.within_limits(res.q).all()


def test_same_seed_same_numbers_and_another_seed_differs(leg):
    target = leg.fk(np.radians([30.0, 40.0, 95.0]))
    a = MOGASolver(leg, seed=3).solve(target)
    b = MOGASolver(leg, seed=3).solve(target)
    c = MOGASolver(leg, seed=4).solve(target)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.iterations == b.iterations
    assert not np.array_equal(a.q, c.q)


def test_front_on_request_and_the_answer_is_its_least_barrier_member_within_tolerance(leg):
    target = leg.fk(np.radians([50.0, 70.0, 90.0]))
    s = MOGASolver(leg, return_front=True)
    r = s.solve(target)
    front = r.extra["front"]
    assert front["q"].shape == (len(front["error"]), leg.nq)
    np.testing.assert_allclose(front["error"], np.linalg.norm(leg.fk(front["q"]) - target, axis=1))
    within = front["error"] <= s.tol
    assert r.success and within.any()
    assert barrier(leg, r.q) == pytest.approx(front["barrier"][within].min(), rel=1e-9)
    # non-dominated: no member is better in both objectives than another
    e, b = front["error"], front["barrier"]
    dominated = (e[:, None] <= e[None]) & (b[:, None] <= b[None]) & ((e[:, None] < e[None]) | (b[:, None] < b[None]))
    assert not dominated.any()
    assert "front" not in MOGASolver(leg).solve(target).extra


def test_polish_is_reported(leg):
    target = leg.fk(np.radians([20.0, 30.0, 100.0]))
    r = MOGASolver(leg, polish=True).solve(target)
    assert r.extra["polished"] and r.error < 1e-9 and r.success


def test_unreachable_target(leg):
    r = MOGASolver(leg, max_iterations=60).solve([2.0, 0.0])
    assert not r.success
    assert np.all(np.isfinite(r.q)) and leg.within_limits(r.q)
    assert 0.9 < r.error < 1.0


def test_human_model_chain(human_leg):
    q = human_leg.random_configurations(4, seed=12)
    res = pinleg.solve_many(human_leg, human_leg.fk(q), "moga")
    assert res.success.mean() >= 0.75
    assert human_leg.within_limits(res.q).all()
    assert np.median(res.error) <= 5e-4


def test_bad_options(leg):
    for bad in ({"pop_size": 2}, {"sigma": 0}, {"error_cap": -1.0}, {"seed": -1}, {"generations": 3}):
        with pytest.raises(OptionError):
            MOGASolver(leg, **bad)


def test_3d_targets_of_a_chain_that_is_not_planar(human_leg_3d):
    """pymoo's NSGA2 on 3-D targets of five joints, at half a millimetre (the 2-D default 1e-4 m takes it past the
    generation cap on some targets)."""
    q = human_leg_3d.random_configurations(2, seed=6, margin=0.1)
    res = pinleg.solve_many(human_leg_3d, human_leg_3d.position(q), "moga", tol=5e-4)
    assert res.success.all()
    assert human_leg_3d.within_limits(res.q).all()
