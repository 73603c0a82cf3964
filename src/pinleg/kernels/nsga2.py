"""Compiled NSGA-II on the MOGA method's problem (``solvers/moga.py``) for a serial planar chain.

For a target p_d (2,) m the population of postures q (nq,) rad in the joint box [q_min, q_max] is ranked on two
objectives and one constraint (the definitions of ``solvers/moga.py``):

    F1 = log(||FK(q) - p_d|| + 1e-15),    F2 = b(q) evaluated 1e-6 rad inside the box (eq. 28),
    G  = ||FK(q) - p_d|| - error_cap <= 0.

NSGA-II (Deb, Pratap, Agarwal and Meyarivan 2002) with the operators pymoo's ``NSGA2`` uses in the method:

- constrained binary tournament: a feasible member (G <= 0) beats an infeasible one, of two infeasible members the
  smaller violation wins; of two feasible ones the dominating one, else the larger crowding distance; ties at
  random. Two random permutations of the population give pop_size pairs, whose pop_size winners pair up
  into pop_size / 2 matings of two children each;
- SBX crossover (probability 0.9 per mating, 0.5 per variable, distribution index eta_c), children clamped into
  the box; polynomial mutation (probability 0.9 per child, 1/nq per variable, eta_m);
- survival from parents + children: the feasible members by non-dominated fronts, the splitting front by crowding
  distance (largest first, ties at random), then the infeasible ones by increasing violation.

How, for speed: no array crosses a call per member (numba reference-counts each array argument of a call that
is not inlined, an atomic operation: the tip errors, objectives and tournaments run in loops over the rows);
survival allocates nothing and keeps its survivors in increasing (F1, F2), so that the next generation's
non-dominated sort sorts only the children and merges them in; the splitting front's cut is found by
quickselect. The order of a population's rows does not change the algorithm (the tournaments pair members by
random permutations).

Random numbers come from a xorshift128+ generator (:func:`uniform`) seeded with ``seed`` at the start of each
target's solve, so a target gets the same numbers alone or in a sequence (not pymoo's stream: the same algorithm,
other draws).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .planar import PlanarChain, bound, copy_into, sincos

#: Generations run at least before the stop on reaching the tolerance is checked.
MIN_GENERATIONS = 5

#: SBX: crossover probability per mating and per variable; polynomial mutation: probability per child.
P_CROSS, P_CROSS_VAR, P_MUTATE = 0.9, 0.5, 0.9

#: Margin (rad) inside the box where the barrier objective is evaluated.
MARGIN = 1e-6


@njit(cache=True, error_model="numpy")
def seeded(seed):
    """The state (2,) uint64 of the xorshift128+ generator (Vigna 2014) for an integer seed >= 0, both words drawn
    by splitmix64 from the seed (so that nearby seeds give unrelated streams)."""
    state = np.empty(2, dtype=np.uint64)
    z = np.uint64(seed)
    for k in range(2):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        w = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        w = (w ^ (w >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        state[k] = w ^ (w >> np.uint64(31))
    if state[0] == 0 and state[1] == 0:
        state[0] = np.uint64(1)
    return state


@njit(cache=True, error_model="numpy")
def uniform(state):
    """A uniform draw in [0, 1) from the xorshift128+ state (2,) uint64 (advanced in place): the top 53 bits."""
    s1, s0 = state[0], state[1]
    state[0] = s0
    s1 ^= s1 << np.uint64(23)
    state[1] = s1 ^ s0 ^ (s1 >> np.uint64(17)) ^ (s0 >> np.uint64(26))
    return float((state[1] + s0) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, error_model="numpy")
def normal(state):
    """A standard normal draw (Box-Muller) from the state (2,) uint64."""
    u = 1.0 - uniform(state)                    # in (0, 1]: log(u) is finite
    return math.sqrt(-2.0 * math.log(u)) * math.cos(2.0 * math.pi * uniform(state))


@njit(cache=True, error_model="numpy")
def _tip_errors(chain, target, x, start, stop, error):
    """||FK(x[i]) - target|| (m) into error[i] for rows start .. stop - 1 of x (n, nq) rad, for a serial planar
    chain (joint j's parent j - 1, the tip on the last joint): the tip alone, t = p_(nq-1) + R(A_(nq-1)) tip_offset
    with p_0 = offsets_0, p_j = p_(j-1) + R(A_(j-1)) offsets_j and A_j = A_(j-1) + angles_j + s_j x_j, the recursion
    of :func:`~pinleg.kernels.planar.fk_jacobian_into` without the Jacobian (the GA needs no derivative). One loop
    over the rows: no array crosses a call per member (each would be reference-counted)."""
    offsets, angles, signs, tip = chain.offsets, chain.angles, chain.signs, chain.tip_offset
    for i in range(start, stop):
        px, py = offsets[0, 0], offsets[0, 1]
        a = angles[0] + signs[0] * x[i, 0]
        for j in range(1, x.shape[1]):
            s, c = sincos(a)
            px += c * offsets[j, 0] - s * offsets[j, 1]
            py += s * offsets[j, 0] + c * offsets[j, 1]
            a += angles[j] + signs[j] * x[i, j]
        s, c = sincos(a)
        px += c * tip[0] - s * tip[1]
        py += s * tip[0] + c * tip[1]
        dx, dy = px - target[0], py - target[1]
        error[i] = math.sqrt(dx * dx + dy * dy)


@njit(cache=True, error_model="numpy")
def _objectives(lower, upper, cap, x, start, stop, error, f1, f2, cv):
    """For rows start .. stop - 1 of x (n, nq) rad with their tip errors in ``error``: f1 = log(error + 1e-15),
    f2 = the barrier 1e-6 rad inside the box (minus the log of one product of distances) and the constraint
    violation cv = max(0, error - cap) (m)."""
    for i in range(start, stop):
        prod = 1.0
        for j in range(x.shape[1]):
            v = min(max(x[i, j], lower[j] + MARGIN), upper[j] - MARGIN)
            prod *= (upper[j] - v) * (v - lower[j])
        f1[i] = math.log(error[i] + 1e-15)
        f2[i] = -math.log(prod)
        cv[i] = max(0.0, error[i] - cap)


@njit(cache=True, error_model="numpy")
def _dominates(a1, a2, b1, b2):
    """True when objectives (a1, a2) dominate (b1, b2) (both minimised)."""
    return a1 <= b1 and a2 <= b2 and (a1 < b1 or a2 < b2)


@njit(cache=True, error_model="numpy")
def crowding(f1, f2, members, count, out):
    """Crowding distances of the front ``members[:count]`` (ordered by increasing f1, so by decreasing f2: a front
    of two objectives is a staircase) into ``out[members]``: the two ends infinite, an inner member the gap between
    its neighbours on each objective normalised by the front's span, summed over the two objectives."""
    if count <= 2:
        for k in range(count):
            out[members[k]] = math.inf
        return
    lo1, hi1, lo2, hi2 = math.inf, -math.inf, math.inf, -math.inf
    for k in range(count):
        i = members[k]
        lo1, hi1 = min(lo1, f1[i]), max(hi1, f1[i])
        lo2, hi2 = min(lo2, f2[i]), max(hi2, f2[i])
    out[members[0]] = math.inf
    out[members[count - 1]] = math.inf
    for k in range(1, count - 1):
        i, prev, nxt = members[k], members[k - 1], members[k + 1]
        d = 0.0
        if hi1 > lo1:
            d += (f1[nxt] - f1[prev]) / (hi1 - lo1)
        if hi2 > lo2:
            d += abs(f2[prev] - f2[nxt]) / (hi2 - lo2)
        out[i] = d


@njit(cache=True, error_model="numpy")
def shuffled(n, out, rng):
    """A random permutation of 0 .. n-1 into ``out[:n]`` (Fisher-Yates, draws from ``rng``)."""
    for i in range(n):
        out[i] = i
    for i in range(n - 1, 0, -1):
        j = int(uniform(rng) * (i + 1))
        out[i], out[j] = out[j], out[i]


@njit(cache=True, error_model="numpy")
def _before(a1, a2, b1, b2):
    """True when the key (a1, a2) sorts before (b1, b2): lexicographic, strictly."""
    return a1 < b1 or (a1 == b1 and a2 < b2)


@njit(cache=True, error_model="numpy")
def sort_indices(idx, count, k1, k2, sign, buf):
    """Sorts idx[:count] stably by the key (sign * k1[i], k2[i]) (sign +-1; finite or infinite keys, no NaN), with
    ``buf`` (>= count,) int64 as scratch: insertion sort of runs of 8, then bottom-up merges (O(n log n)). The order
    of numpy's stable argsort on k2 followed by a stable argsort on sign * k1."""
    run = 8
    for lo in range(0, count, run):
        for i in range(lo + 1, min(lo + run, count)):
            v, j = idx[i], i
            while j > lo and _before(sign * k1[v], k2[v], sign * k1[idx[j - 1]], k2[idx[j - 1]]):
                idx[j] = idx[j - 1]
                j -= 1
            idx[j] = v
    src, dst, in_buf = idx, buf, False
    width = run
    while width < count:
        for lo in range(0, count, 2 * width):
            mid, hi = min(lo + width, count), min(lo + 2 * width, count)
            i, j = lo, mid
            for k in range(lo, hi):     # the right run's member first only when it sorts strictly before
                if j < hi and (i >= mid or _before(sign * k1[src[j]], k2[src[j]], sign * k1[src[i]], k2[src[i]])):
                    dst[k] = src[j]
                    j += 1
                else:
                    dst[k] = src[i]
                    i += 1
        src, dst, in_buf = dst, src, not in_buf
        width *= 2
    if in_buf:
        for j in range(count):
            idx[j] = buf[j]


#: Rows of the survival's int64 scratch (:func:`survive_into`): the feasible members sorted by (f1, f2), the new
#: feasible members (then merged in), the infeasible ones, the feasible ones grouped by front, the sort's buffer,
#: the fronts' starts, the splitting front's chosen members.
_ORDER, _FRESH, _INFEASIBLE, _BY_FRONT, _BUFFER, _STARTS, _CHOSEN, INT_ROWS = 0, 1, 2, 3, 4, 5, 6, 7


@njit(cache=True, error_model="numpy")
def survive_into(objectives, n, n_survive, presorted, keep, rank, crowd, rng, ints, floats):
    """NSGA-II survival of the n members (``objectives`` = (f1, f2, cv): the objectives and the violation): the indices
    of the n_survive survivors into ``keep``, the feasible ones first in increasing (f1, f2), then the infeasible ones
    by increasing violation; ``rank`` (front number, 0 first; n for infeasible members) and ``crowd`` (crowding
    distance within the front) for the members ranked. Members 0 .. presorted - 1 are feasible and already in
    increasing (f1, f2) (the survivors of the previous generation, in this order): only the others are sorted, then
    merged in. ``ints`` (7, >= n + 1) int64 and ``floats`` (2, >= n) are scratch. Returns the number of feasible
    survivors. Non-dominated sorting of two objectives by one sweep: the feasible members in increasing (f1, f2) (ties
    by index); each joins the first front none of whose members dominates it, which is the first front whose least f2
    so far is above its f2 (or equal, from a duplicate of the same f1)."""
    f1, f2, cv = objectives
    order, fresh, infeasible = ints[_ORDER], ints[_FRESH], ints[_INFEASIBLE]
    n_fresh, ni = 0, 0
    for i in range(n):                          # the others in increasing index, feasible and infeasible apart
        if i < presorted:
            order[i] = i
        elif cv[i] <= 0.0:
            fresh[n_fresh] = i
            n_fresh += 1
        else:
            infeasible[ni] = i
            ni += 1
    sort_indices(fresh, n_fresh, f1, f2, 1.0, ints[_BUFFER])
    nf = _merge(order, presorted, fresh, n_fresh, f1, f2, ints[_BUFFER])
    n_fronts = _rank_fronts(f1, f2, order, nf, rank, floats[0], floats[1])
    kept = _keep_fronts((f1, f2), order, nf, (rank, crowd, n_fronts), n_survive, keep, rng, ints, floats[0])
    feasible_kept = kept
    if kept < n_survive:                        # the infeasible ones by increasing violation
        sort_indices(infeasible, ni, cv, cv, 1.0, ints[_BUFFER])
        for k in range(ni):
            i = infeasible[k]
            rank[i] = n
            crowd[i] = 0.0
            if kept < n_survive:
                keep[kept] = i
                kept += 1
    return feasible_kept


@njit(cache=True, error_model="numpy")
def _merge(order, n_order, fresh, n_fresh, f1, f2, buf):
    """order[:n_order] and fresh[:n_fresh], each in increasing (f1, f2) and every index of ``order`` below those of
    ``fresh``, merged into order[:n_order + n_fresh] (on ties order's first: a stable merge). Returns the count."""
    i, j = 0, 0
    for k in range(n_order + n_fresh):
        if j < n_fresh and (i >= n_order or _before(f1[fresh[j]], f2[fresh[j]], f1[order[i]], f2[order[i]])):
            buf[k] = fresh[j]
            j += 1
        else:
            buf[k] = order[i]
            i += 1
    for k in range(n_order + n_fresh):
        order[k] = buf[k]
    return n_order + n_fresh


@njit(cache=True, error_model="numpy")
def _rank_fronts(f1, f2, order, nf, rank, min_f2, min_f1):
    """The front of each member of ``order[:nf]`` (sorted by (f1, f2)) into ``rank``: the first front whose least
    f2 so far is above its f2 (or equal with a smaller f1); ``min_f2``, ``min_f1`` (>= nf,) scratch. Returns the
    number of fronts."""
    n_fronts = 0
    for m in range(nf):
        i = order[m]
        k = 0
        while k < n_fronts and (min_f2[k] < f2[i] or (min_f2[k] == f2[i] and min_f1[k] < f1[i])):
            k += 1
        if k == n_fronts:
            n_fronts += 1
        min_f2[k], min_f1[k] = f2[i], f1[i]
        rank[i] = k
    return n_fronts


@njit(cache=True, error_model="numpy")
def _group_fronts(order, nf, rank, n_fronts, by_front, starts):
    """``order[:nf]`` grouped by front into ``by_front`` (a stable counting sort: each front in increasing f1),
    front k in by_front[starts[k]:starts[k + 1]]."""
    starts[:n_fronts + 1] = 0
    for m in range(nf):
        starts[rank[order[m]] + 1] += 1
    for k in range(n_fronts):
        starts[k + 1] += starts[k]
    for m in range(nf):                         # starts[k] walks to the end of front k, then is set back
        i = order[m]
        by_front[starts[rank[i]]] = i
        starts[rank[i]] += 1
    for k in range(n_fronts, 0, -1):
        starts[k] = starts[k - 1]
    starts[0] = 0


@njit(cache=True, error_model="numpy")
def _keep_fronts(objectives, order, nf, fronts, n_survive, keep, rng, ints, values):
    """Into ``keep`` in the order of ``order[:nf]``: the members of whole fronts, best first, while they fit in
    n_survive, and of the front that does not fit its members of largest crowding distance (:func:`choose_by_crowding`).
    Sets ``crowd`` of the fronts looked at; ``values`` (>= nf,) scratch. Returns how many kept. ``objectives`` =
    (f1, f2), ``fronts`` = (rank, crowd, the number of fronts)."""
    f1, f2 = objectives
    rank, crowd, n_fronts = fronts
    by_front, starts, chosen = ints[_BY_FRONT], ints[_STARTS], ints[_CHOSEN]
    _group_fronts(order, nf, rank, n_fronts, by_front, starts)
    # the fronts below ``split`` are kept whole; of front ``split``, when ``partial``, its chosen members
    kept, split, partial = 0, n_fronts, False
    for level in range(n_fronts):
        first, size = starts[level], starts[level + 1] - starts[level]
        members = by_front[first:first + size]                 # the front in increasing f1
        crowding(f1, f2, members, size, crowd)
        if kept + size > n_survive:
            choose_by_crowding(members, size, n_survive - kept, crowd, chosen, values, rng)
            split, partial = level, True
            break
        kept += size
        if kept == n_survive:
            split = level + 1
            break
    kept = 0
    for m in range(nf):
        i = order[m]
        if rank[i] < split or (partial and rank[i] == split and chosen[i]):
            keep[kept] = i
            kept += 1
    return kept


@njit(cache=True, error_model="numpy")
def choose_by_crowding(members, size, count, crowd, chosen, values, rng):
    """chosen[i] = 1 for the ``count`` members of ``members[:size]`` with the largest crowding distances, 0 for the
    others; of the members tied at the cut, a uniformly random subset (selection sampling, one draw per tied member
    while the choice is open). ``values`` (>= size,) scratch."""
    for k in range(size):
        values[k] = crowd[members[k]]
    cut = kth_smallest(values, size, size - count)          # the count-th largest
    above, tied = 0, 0
    for k in range(size):
        above += crowd[members[k]] > cut
        tied += crowd[members[k]] == cut
    need = count - above                        # of the tied members
    for k in range(size):
        i = members[k]
        chosen[i] = crowd[i] > cut
        if crowd[i] == cut:
            if 0 < need < tied:
                chosen[i] = uniform(rng) * tied < need
            else:
                chosen[i] = need > 0
            need -= chosen[i]
            tied -= 1


@njit(cache=True, error_model="numpy")
def kth_smallest(values, count, k):
    """The k-th smallest (0-based) of values[:count] (no NaN), reordering them: quickselect, the pivot the median of
    the first, middle and last values."""
    lo, hi = 0, count - 1
    while lo < hi:
        mid = (lo + hi) // 2
        a, b, c = values[lo], values[mid], values[hi]
        pivot = max(min(a, b), min(max(a, b), c))
        i, j = lo, hi
        while i <= j:                           # Hoare partition: values[lo:i] <= pivot <= values[j + 1:hi + 1]
            while values[i] < pivot:
                i += 1
            while values[j] > pivot:
                j -= 1
            if i <= j:
                values[i], values[j] = values[j], values[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return values[k]
    return values[k]


@njit(cache=True, error_model="numpy")
def _tournament(a1, a2, a_cv, a_crowd, b1, b2, b_cv, b_crowd):
    """The binary tournament between members a and b (objectives, violation, crowding distance; see the module
    docstring): -1 when a wins, 1 when b wins, 0 for a tie (decided at random by the caller)."""
    if a_cv > 0.0 or b_cv > 0.0:
        if a_cv < b_cv:
            return -1
        if b_cv < a_cv:
            return 1
        return 0
    if _dominates(a1, a2, b1, b2):
        return -1
    if _dominates(b1, b2, a1, a2):
        return 1
    if a_crowd > b_crowd:
        return -1
    if b_crowd > a_crowd:
        return 1
    return 0


@njit(cache=True, error_model="numpy")
def _tournaments(f1, f2, cv, crowd, perm, winners, rng):
    """winners[t] = the winner of the tournament between members perm[2 t] and perm[2 t + 1], for each t."""
    for t in range(winners.shape[0]):
        a, b = perm[2 * t], perm[2 * t + 1]
        result = _tournament(f1[a], f2[a], cv[a], crowd[a], f1[b], f2[b], cv[b], crowd[b])
        if result == 0:
            result = -1 if uniform(rng) < 0.5 else 1
        winners[t] = a if result < 0 else b


@njit(cache=True, error_model="numpy")
def power(x, e):
    """x ** e for x >= 0, by multiplications when e is a whole number below 64 (the distribution indices
    eta + 1 usually are), else by pow."""
    if e == math.floor(e) and 0.0 <= e < 64.0:
        n, result, base = int(e), 1.0, x
        while n:
            if n & 1:
                result *= base
            base *= base
            n >>= 1
        return result
    return x ** e


@njit(cache=True, error_model="numpy")
def root(x, r):
    """x ** r for x >= 0 and 0 < r <= 1 (the operators' 1 / (eta + 1)) as exp(r log x), 0 for x = 0: relative error
    about (1 + |r ln x|) 2^-52 (tested), a little cheaper than pow (12.8 against 14.5 ns a call: medians of 11
    loops of 1e6 calls, load 1.3-1.8)."""
    return math.exp(r * math.log(x))


@njit(cache=True, error_model="numpy")
def _sbx_beta(beta, u, eta):
    """The SBX spread factor for the bound-aware beta and the uniform draw u."""
    alpha = 2.0 - 1.0 / power(beta, eta + 1.0)
    if u <= 1.0 / alpha:
        return root(u * alpha, 1.0 / (eta + 1.0))
    return root(1.0 / (2.0 - u * alpha), 1.0 / (eta + 1.0))


@njit(cache=True, error_model="numpy")
def sbx(x, p1, p2, c1, c2, lower, upper, eta, rng):
    """Simulated binary crossover (bounded form, as pymoo's) of parents x[p1], x[p2] (rows of x (n, nq), rad) into
    children x[c1], x[c2]; each variable crossed with probability 0.5, the children clamped into the box."""
    for j in range(x.shape[1]):
        a, b = x[p1, j], x[p2, j]
        x[c1, j], x[c2, j] = a, b
        if uniform(rng) >= P_CROSS_VAR or abs(a - b) <= 1e-14 or lower[j] == upper[j]:
            continue
        y1, y2 = min(a, b), max(a, b)
        delta = y2 - y1
        u = uniform(rng)
        lo_child = 0.5 * ((y1 + y2) - _sbx_beta(1.0 + 2.0 * (y1 - lower[j]) / delta, u, eta) * delta)
        hi_child = 0.5 * ((y1 + y2) + _sbx_beta(1.0 + 2.0 * (upper[j] - y2) / delta, u, eta) * delta)
        if uniform(rng) < 0.5:
            lo_child, hi_child = hi_child, lo_child
        x[c1, j] = min(max(lo_child, lower[j]), upper[j])
        x[c2, j] = min(max(hi_child, lower[j]), upper[j])


@njit(cache=True, error_model="numpy")
def polynomial_mutation(x, i, lower, upper, eta, rng):
    """Polynomial mutation (as pymoo's) of row i of x (n, nq) rad in place, each variable with probability 1/nq."""
    n = x.shape[1]
    for j in range(n):
        if uniform(rng) >= 1.0 / n or lower[j] == upper[j]:
            continue
        span = upper[j] - lower[j]
        d1, d2 = (x[i, j] - lower[j]) / span, (upper[j] - x[i, j]) / span
        u = uniform(rng)
        r = 1.0 / (eta + 1.0)
        if u <= 0.5:
            dq = root(2.0 * u + (1.0 - 2.0 * u) * power(1.0 - d1, eta + 1.0), r) - 1.0
        else:
            dq = 1.0 - root(2.0 * (1.0 - u) + 2.0 * (u - 0.5) * power(1.0 - d2, eta + 1.0), r)
        x[i, j] = min(max(x[i, j] + dq * span, lower[j]), upper[j])


class GASettings(NamedTuple):
    """The method's constants, built once per solver: the box ``lower``, ``upper`` (nq,) rad, ``pop_size``, the
    first population's spread ``sigma`` (a share of each joint's range), the error ``cap`` (m) of the log
    objective, ``tol`` (m), ``max_generations``, the distribution indices ``eta_c`` (SBX) and ``eta_m`` (the
    polynomial mutation), and the ``seed``."""

    lower: np.ndarray
    upper: np.ndarray
    pop_size: int
    sigma: float
    cap: float
    tol: float
    max_generations: int
    eta_c: float
    eta_m: float
    seed: int


class GAPath(NamedTuple):
    """One call's targets (N, 2) m and starts ``q0`` (1 or N, nq) rad, its answers filled in (``q`` (N, nq) rad,
    ``generations`` (N,) int64, ``converged`` (N,) bool, ``barriers`` (N,)); ``warm``: each first population
    around its start (else uniform in the box), ``sequence``: a trajectory, each target's population around the
    previous answer."""

    targets: np.ndarray
    q0: np.ndarray
    q: np.ndarray
    generations: np.ndarray
    converged: np.ndarray
    barriers: np.ndarray
    warm: bool
    sequence: bool


def new_path(targets: np.ndarray, q0: np.ndarray, warm: bool, sequence: bool) -> GAPath:
    """A :class:`GAPath` of targets (N, 2) from q0 (1 or N, nq), its answer arrays allocated."""
    n, nq = len(targets), q0.shape[-1]
    return GAPath(np.ascontiguousarray(targets, dtype=np.float64), np.ascontiguousarray(q0, dtype=np.float64),
                  np.empty((n, nq)), np.empty(n, np.int64), np.empty(n, np.bool_), np.empty(n), bool(warm),
                  bool(sequence))


@njit(cache=True, error_model="numpy")
def solve_one(chain, s, target, q0, warm, pop):
    """NSGA-II for one target (2,) m. ``warm`` True: the first population is q0 (nq,) and Gaussian draws of
    standard deviation ``sigma`` times each joint's range around it (clipped); False: uniform in the box. Stops
    when a member is within ``tol`` (m) after at least MIN_GENERATIONS generations, or after ``max_generations``
    (the first is the initial population). ``pop`` (pop_size, nq) receives the final population.
    Returns (index of the answer in pop, generations, converged, errors (pop_size,), barriers (pop_size,),
    ranks (pop_size,)): the answer is the least-barrier member within tol, else the least-error member. The
    constants are those of the :class:`GASettings` ``s``."""
    lower, upper, pop_size, sigma, cap, tol = s.lower, s.upper, s.pop_size, s.sigma, s.cap, s.tol
    rng = seeded(s.seed)
    nq = q0.shape[0]
    n2 = 2 * pop_size
    x = np.empty((n2 + 1, nq))                  # the last row: scratch for an odd population's extra child
    error, f1, f2, cv = np.empty(n2), np.empty(n2), np.empty(n2), np.empty(n2)
    rank, crowd = np.empty(n2, dtype=np.int64), np.empty(n2)
    keep = np.empty(pop_size, dtype=np.int64)
    x_new, scratch = np.empty((pop_size, nq)), np.empty(pop_size)
    perm, winners = np.empty(2 * pop_size, dtype=np.int64), np.empty(pop_size, dtype=np.int64)
    ints, floats = np.empty((INT_ROWS, n2 + 1), dtype=np.int64), np.empty((2, n2))     # survival's scratch
    _initial_population(x, pop_size, q0, warm, sigma, lower, upper, rng)
    # rows first .. count - 1 are new: the first pass ranks the initial population alone, the later ones add the
    # children. np.int64(0), not 0: numba compiles a function called with a literal 0 once more, for that literal
    first, count, presorted = np.int64(0), pop_size, np.int64(0)
    generations = 0
    converged = False
    while True:
        _tip_errors(chain, target, x, first, count, error)
        _objectives(lower, upper, cap, x, first, count, error, f1, f2, cv)
        presorted = survive_into((f1, f2, cv), count, pop_size, presorted, keep, rank, crowd, rng, ints, floats)
        generations += 1
        # the survivors become rows 0 .. pop_size - 1
        _gather_rows(x, keep, x_new)
        for values in (error, f1, f2, cv, crowd):
            _gather(values, keep, scratch)
        if generations >= MIN_GENERATIONS and _least(error, pop_size) <= tol:
            converged = True
            break
        if generations >= s.max_generations:
            break
        _offspring(x, (f1, f2, cv, crowd), (perm, winners), s, rng)
        first, count = pop_size, n2
    for r in range(pop_size):
        copy_into(pop[r], x[r])
    best = _answer(error, f2, pop_size, tol)
    ranks = np.empty(pop_size, dtype=np.int64)  # the survivors' fronts (the generations need none)
    for k in range(pop_size):
        ranks[k] = rank[keep[k]]
    return best, generations, converged, error[:pop_size].copy(), f2[:pop_size].copy(), ranks


@njit(cache=True, error_model="numpy")
def _initial_population(x, pop_size, q0, warm, sigma, lower, upper, rng):
    """The first pop_size rows of x: q0 and Gaussian draws around it (``warm``), or uniform in the box; clipped."""
    for i in range(pop_size):
        for j in range(q0.shape[0]):
            if warm:
                v = q0[j] if i == 0 else q0[j] + sigma * (upper[j] - lower[j]) * normal(rng)
            else:
                v = lower[j] + uniform(rng) * (upper[j] - lower[j])
            x[i, j] = min(max(v, lower[j]), upper[j])


@njit(cache=True, error_model="numpy")
def _gather(values, keep, scratch):
    """values[:len(keep)] = values[keep] for a 1-D array, through ``scratch``."""
    for k in range(keep.shape[0]):
        scratch[k] = values[keep[k]]
    for k in range(keep.shape[0]):
        values[k] = scratch[k]


@njit(cache=True, error_model="numpy")
def _gather_rows(values, keep, scratch):
    """values[:len(keep)] = values[keep] for the rows of a 2-D array, through ``scratch``, element by element
    (a row assignment compiles numpy's shape check and its error message)."""
    for k in range(keep.shape[0]):
        for j in range(values.shape[1]):
            scratch[k, j] = values[keep[k], j]
    for k in range(keep.shape[0]):
        for j in range(values.shape[1]):
            values[k, j] = scratch[k, j]


@njit(cache=True, error_model="numpy")
def _least(values, count):
    """The least of values[:count]."""
    least = math.inf
    for i in range(count):
        least = min(least, values[i])
    return least


@njit(cache=True, error_model="numpy")
def _offspring(x, members, scratch, s, rng):
    """Rows pop_size .. 2 pop_size - 1 of x: children of binary-tournament winners among the first pop_size rows
    (two permutations give pop_size tournaments, whose winners pair up into pop_size / 2 matings: SBX with
    probability P_CROSS, else copies), each then mutated with probability P_MUTATE. ``members`` = (f1, f2, cv,
    crowd) of the rows, ``scratch`` = (perm, winners), the constants those of the :class:`GASettings` ``s``."""
    f1, f2, cv, crowd = members
    perm, winners = scratch
    pop_size, lower, upper, eta_c, eta_m = s.pop_size, s.lower, s.upper, s.eta_c, s.eta_m
    nq = x.shape[1]
    n2 = 2 * pop_size
    shuffled(pop_size, perm, rng)
    shuffled(pop_size, perm[pop_size:], rng)
    _tournaments(f1, f2, cv, crowd, perm, winners, rng)
    child = pop_size
    for mate in range(pop_size // 2):
        a, b = winners[2 * mate], winners[2 * mate + 1]
        if uniform(rng) < P_CROSS:
            sbx(x, a, b, child, child + 1, lower, upper, eta_c, rng)
        else:
            for j in range(nq):
                x[child, j], x[child + 1, j] = x[a, j], x[b, j]
        child += 2
    if pop_size % 2:                            # an odd population: one more mating, its first child kept
        a, b = winners[0], winners[pop_size - 1]
        sbx(x, a, b, child, n2, lower, upper, eta_c, rng)        # row n2: scratch for the second child
    for i in range(pop_size, n2):
        if uniform(rng) < P_MUTATE:
            polynomial_mutation(x, i, lower, upper, eta_m, rng)


@njit(cache=True, error_model="numpy")
def _answer(error, f2, pop_size, tol):
    """The index of the least-barrier (f2) member within tol among the first pop_size, else the least-error one."""
    best = -1
    for i in range(pop_size):
        if error[i] <= tol and (best < 0 or f2[i] < f2[best]):
            best = i
    if best < 0:
        best = 0
        for i in range(1, pop_size):
            if error[i] < error[best]:
                best = i
    return best


@njit(cache=True, error_model="numpy")
def solve_path(chain, s, path):
    """:func:`solve_one` for each target of the :class:`GAPath` (its answers filled in), with the
    :class:`GASettings` ``s``: a trajectory (``path.sequence``), each target's population around the previous
    answer (the first around q0[0], or uniform when not ``path.warm``), or independent targets, each around q0[i]
    (``path.warm``) or uniform."""
    q_out = path.q
    nq = q_out.shape[1]
    pop = np.empty((s.pop_size, nq))
    start = np.empty(nq)
    for i in range(path.targets.shape[0]):
        if path.sequence:
            copy_into(start, path.q0[0] if i == 0 else q_out[i - 1])
            here_warm = path.warm or i > 0
        else:
            copy_into(start, path.q0[i])
            here_warm = path.warm
        best, path.generations[i], path.converged[i], _, bar, _ = solve_one(chain, s, path.targets[i], start,
                                                                            here_warm, pop)
        copy_into(q_out[i], pop[best])
        path.barriers[i] = bar[best]


def warmup(chain: PlanarChain, s: GASettings):
    """Compile (or load from numba's disk cache) the NSGA-II kernels for these types, outside any timed call; the
    trajectory and batch call :func:`solve_path` bound to the records' types (:func:`~.planar.bound`)."""
    nq = len(chain.signs)
    t = np.zeros((1, 2))
    q0 = np.ascontiguousarray(s.lower, dtype=float).copy()
    small = s._replace(pop_size=4, max_generations=1)
    solve_one(chain, small, t[0], q0, True, np.empty((4, nq)))
    path = new_path(t, q0[None], True, True)
    solve_path(chain, small, path)
    return bound(solve_path, chain, s, path)
