"""Forward kinematics and Jacobian of a planar chain, compiled with numba.

A chain whose joints all turn about one world axis n (:attr:`pinleg.Leg.planar`) moves in the plane spanned by
the two other world axes (:attr:`pinleg.Leg.plane`). Read once from the Pinocchio model's joint placements
(:func:`planar_chain`): for joint j (0-based) its parent p(j) (-1: the world), its placement offset o_j (m) and
angle alpha_j (rad) in the parent's frame, and the sign s_j = +-1 of its axis along n. With absolute angles
A_j = A_p(j) + alpha_j + s_j q_j (A_-1 = 0) and joint positions P_j = P_p(j) + R(A_p(j)) o_j (P_-1 = 0), the tip on
joint t is

    x(q) = P_t + R(A_t) o_tip,        phi(q) = A_t + alpha_tip (the tip frame's angle),

with R(a) the 2-D rotation by a; for the reference leg this is eq. 1. The tip's velocity from joint j is
s_j perp(x - P_j) (perp(u) = (-u_y, u_x), u turned by +90 deg) if j lies on the path from the world to the tip
and 0 otherwise, so column j of the 2 x nq Jacobian is s_j [-(x_y - P_j,y), x_x - P_j,x]: the rows of
``pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)`` along the plane's axes. One pass over the joints gives the
tip and the Jacobian: one cos/sin pair per joint not on the world, and O(nq) flops. The functions below are
``@njit(cache=True)`` (with numpy's error model: a division by zero gives inf, no Python exception check):
compiled on first use and cached on disk; :func:`warmup` compiles them ahead of any timed call.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .jit import NO_REFCOUNTS, njit


class PlanarChain(NamedTuple):
    """The planar chain's constants, float64/int64 arrays built once from a Leg (:func:`planar_chain`).

    ``parents`` (nq,) int: parent joint of each joint, -1 for the world; parents come before their children.
    ``signs`` (nq,): +-1, each joint axis along the plane normal. ``offsets`` (nq, 2) m and ``angles`` (nq,) rad:
    each joint's placement in its parent's frame. ``levers`` (nq,): s_j where joint j moves the tip, 0 where not
    (the Jacobian's column factors). ``tip_joint``: the joint carrying the tip (0-based). ``tip_offset`` (2,) m and
    ``tip_angle`` rad: the tip frame's placement in that joint's frame."""

    parents: np.ndarray
    signs: np.ndarray
    offsets: np.ndarray
    angles: np.ndarray
    levers: np.ndarray
    tip_joint: int
    tip_offset: np.ndarray
    tip_angle: float

    @property
    def nq(self) -> int:
        return len(self.signs)

    @property
    def serial(self) -> bool:
        """True for a serial chain to the tip (joint j's parent is j - 1, the tip on the last joint)."""
        n = len(self.signs)
        return bool(np.array_equal(self.parents, np.arange(-1, n - 1)) and self.tip_joint == n - 1)


def planar_chain(leg) -> PlanarChain | None:
    """The :class:`PlanarChain` of a Leg (from :attr:`pinleg.Leg.planar_parameters`), or None for a chain that is not
    planar. Joint indices are 0-based (Pinocchio's joint j + 1)."""
    p = leg.planar_parameters
    if p is None:
        return None
    parents = np.asarray(p["parents"], dtype=np.int64) - 1
    tip_joint = int(p["tip_joint"]) - 1
    moves_tip = np.zeros(len(parents), dtype=bool)
    j = tip_joint
    while j >= 0:
        moves_tip[j] = True
        j = int(parents[j])
    signs = np.ascontiguousarray(p["signs"], dtype=np.float64)
    return PlanarChain(parents=np.ascontiguousarray(parents), signs=signs,
                       offsets=np.ascontiguousarray(p["offsets"], dtype=np.float64),
                       angles=np.ascontiguousarray(p["angles"], dtype=np.float64),
                       levers=np.where(moves_tip, signs, 0.0), tip_joint=tip_joint,
                       tip_offset=np.ascontiguousarray(p["tip_offset"], dtype=np.float64),
                       tip_angle=float(p["tip_angle"]))


# sin and cos on [-pi/4, pi/4] (fdlibm's __kernel_sin and __kernel_cos, error below 1 ulp there), and pi/2 split in
# a 33-bit head and its tail (fdlibm's pio2_1, pio2_1t) for the reduction x = k pi/2 + r
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
_PIO2_HEAD, _PIO2_TAIL = 1.57079632673412561417e+00, 6.07710050650619224932e-11
_TWO_OVER_PI = 6.36619772367581382433e-01
#: Beyond this |x| (rad) :func:`sincos` calls the library's sin and cos (the two-part reduction loses digits).
SINCOS_REDUCED_MAX = 1e5


@njit(cache=True, error_model="numpy", inline="always")
def sincos(x):
    """(sin x, cos x), to within 2 ulp of the library's for |x| <= :data:`SINCOS_REDUCED_MAX` (tested), at about
    half its cost: x = k pi/2 + r with |r| <= pi/4 (Cody-Waite), the two fdlibm polynomials in r, and the quadrant
    k mod 4 choosing and signing them. The library's own sin and cos beyond."""
    if not abs(x) <= SINCOS_REDUCED_MAX:
        return math.sin(x), math.cos(x)
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    r = (x - k * _PIO2_HEAD) - k * _PIO2_TAIL
    z = r * r
    s = r + r * z * (_S[0] + z * (_S[1] + z * (_S[2] + z * (_S[3] + z * (_S[4] + z * _S[5])))))
    c = 1.0 - 0.5 * z + z * z * (_C[0] + z * (_C[1] + z * (_C[2] + z * (_C[3] + z * (_C[4] + z * _C[5])))))
    quadrant = int(k) & 3
    if quadrant & 1:
        s, c = c, -s
    if quadrant & 2:
        s, c = -s, -c
    return s, c


@njit(cache=True, error_model="numpy", inline="always")
def fk_jacobian_into(chain, q, frames, tip, jac):
    """The tip x(q) into ``tip`` (2,) m and the Jacobian into ``jac`` (2, nq) m/rad for one q (nq,) rad;
    ``frames`` (nq, 3) is scratch, left holding each joint's position P_j (m) and absolute angle A_j (rad).
    Returns the tip angle phi (rad). No allocation: the building block of the solvers' kernels, inlined into each
    caller; the frame of joint j - 1 is carried in registers for the next joint (a serial chain reads no frame
    back)."""
    parents, offsets, angles, signs, levers = chain.parents, chain.offsets, chain.angles, chain.signs, chain.levers
    n = q.shape[0]
    px, py, pa = 0.0, 0.0, 0.0                        # joint j - 1's position and absolute angle
    for j in range(n):
        p = parents[j]
        ox, oy = offsets[j, 0], offsets[j, 1]
        if p < 0:                                     # on the world: A_-1 = 0, R(0) o_j = o_j
            x, y, base = ox, oy, 0.0
        else:
            if p == j - 1:
                bx, by, base = px, py, pa
            else:
                bx, by, base = frames[p, 0], frames[p, 1], frames[p, 2]
            s, c = sincos(base)
            x = bx + (c * ox - s * oy)
            y = by + (s * ox + c * oy)
        px, py, pa = x, y, base + angles[j] + signs[j] * q[j]
        frames[j, 0], frames[j, 1], frames[j, 2] = px, py, pa
    if chain.tip_joint != n - 1:
        t = chain.tip_joint
        px, py, pa = frames[t, 0], frames[t, 1], frames[t, 2]
    s, c = sincos(pa)
    ox, oy = chain.tip_offset[0], chain.tip_offset[1]
    tx = px + (c * ox - s * oy)
    ty = py + (s * ox + c * oy)
    tip[0], tip[1] = tx, ty
    for j in range(n):
        lever = levers[j]
        jac[0, j] = -lever * (ty - frames[j, 1])
        jac[1, j] = lever * (tx - frames[j, 0])
    return pa + chain.tip_angle


@njit(cache=True)
def copy_into(dst, src):
    """dst[:] = src for two 1-D arrays of one length, as a loop. A slice assignment of an array compiles numpy's
    shape check with its error message (string formatting: seconds of compile in each process that compiles it,
    none of it cached), the loop a fraction of that; the kernels copy rows with this instead."""
    for j in range(dst.shape[0]):
        dst[j] = src[j]


@njit(cache=True, error_model="numpy")
def planar_fk(chain, q):
    """Tip position x(q) (2,) m in the plane for one configuration q (nq,) rad."""
    n = q.shape[0]
    frames = np.empty((n, 3))
    tip = np.empty(2)
    jac = np.empty((2, n))
    fk_jacobian_into(chain, q, frames, tip, jac)
    return tip


@njit(cache=True, error_model="numpy")
def planar_fk_jacobian(chain, q):
    """Tip x(q) (2,) m and Jacobian dx/dq (2, nq) m/rad for one configuration q (nq,) rad."""
    n = q.shape[0]
    frames = np.empty((n, 3))
    tip = np.empty(2)
    jac = np.empty((2, n))
    fk_jacobian_into(chain, q, frames, tip, jac)
    return tip, jac


@njit(cache=True, error_model="numpy")
def planar_fk_batch(chain, q):
    """Tips (N, 2) m and tip angles phi (N,) rad for configurations q (N, nq) rad."""
    m, n = q.shape
    frames = np.empty((n, 3))
    jac = np.empty((2, n))
    tips = np.empty((m, 2))
    phi = np.empty(m)
    for i in range(m):
        phi[i] = fk_jacobian_into(chain, q[i], frames, tips[i], jac)
    return tips, phi


@njit(cache=True, error_model="numpy")
def planar_fk_jacobian_batch(chain, q):
    """Tips (N, 2) m and Jacobians (N, 2, nq) m/rad for configurations q (N, nq) rad."""
    m, n = q.shape
    frames = np.empty((n, 3))
    tips = np.empty((m, 2))
    jacs = np.empty((m, 2, n))
    for i in range(m):
        fk_jacobian_into(chain, q[i], frames, tips[i], jacs[i])
    return tips, jacs


@njit(cache=True)
def path_start_into(q, path, i):
    """q = the start of target i of a path record (:class:`Path`, or a kernel's own with the fields ``q0``, ``q``
    and ``warm``): the previous answer ``q[i - 1]`` on a trajectory (``q0[0]`` for the first), else ``q0[i]``."""
    if path.warm:
        copy_into(q, path.q0[0] if i == 0 else path.q[i - 1])
    else:
        copy_into(q, path.q0[i])


class Path(NamedTuple):
    """One call's targets (N, 2) m and starts ``q0`` (1 or N, nq) rad, its answers filled in (``q`` (N, nq) rad,
    ``iterations``, ``status`` (N,) int64), and ``warm``: a trajectory, each target from the previous answer (the
    first from q0[0]); else independent targets, target i from q0[i]."""

    targets: np.ndarray
    q0: np.ndarray
    q: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    warm: bool


def new_path(targets: np.ndarray, q0: np.ndarray, warm: bool) -> Path:
    """A :class:`Path` of targets (N, 2) from q0 (1 or N, nq), its answer arrays allocated."""
    n, nq = len(targets), q0.shape[-1]
    return Path(np.ascontiguousarray(targets, dtype=np.float64), np.ascontiguousarray(q0, dtype=np.float64),
                np.empty((n, nq)), np.empty(n, np.int64), np.empty(n, np.int64), bool(warm))


class Bounds(NamedTuple):
    """What the verdict checks answers against: the limits ``lower``, ``upper`` (nq,) rad, the tolerance ``tol``
    (m), and ``limits`` (whether success needs the answer inside the limits)."""

    lower: np.ndarray
    upper: np.ndarray
    tol: float
    limits: bool


class Checks(NamedTuple):
    """The verdict's numbers of N answers, filled by :func:`tip_errors_into`: ``error`` (N,) m, ``inside`` (N,)
    bool, ``ok`` (N,) bool."""

    error: np.ndarray
    inside: np.ndarray
    ok: np.ndarray


def new_checks(n: int) -> Checks:
    """A :class:`Checks` of n answers, allocated."""
    return Checks(np.empty(n), np.empty(n, dtype=np.bool_), np.empty(n, dtype=np.bool_))


@njit(cache=True, error_model="numpy")
def tip_errors_into(chain, q, targets, bounds, out):
    """The verdict's numbers for answers q (N, nq) rad to targets (N, 2) m in one pass, into the :class:`Checks`
    ``out``: the tip distance |x(q_i) - target_i| (m), whether lower <= q_i <= upper (every joint), and the success
    error <= tol and, where ``bounds.limits``, inside. A row with a non-finite angle gets error NaN, inside and ok
    False. Returns (rows with a non-finite angle, answers not ok). The scratch is allocated here for
    :func:`tip_errors_loop`."""
    n = q.shape[1]
    return tip_errors_loop(chain, q, targets, bounds, out, (np.empty((n, 3)), np.empty(2), np.empty((2, n)),
                                                            np.empty(n)))


@njit(cache=True, error_model="numpy", **NO_REFCOUNTS)
def tip_errors_loop(chain, q, targets, bounds, out, scratch):
    """:func:`tip_errors_into` with its scratch (frames (nq, 3), tip (2,), Jacobian (2, nq), a row (nq,)) given;
    without reference counts (it allocates nothing), so the records cost nothing to read per answer."""
    frames, tip, jac, qi = scratch
    lower, upper, tol, limits = bounds.lower, bounds.upper, bounds.tol, bounds.limits
    error, inside, ok = out.error, out.inside, out.ok
    m, n = q.shape
    bad, failed = 0, 0
    for i in range(m):
        finite, within = True, True
        for j in range(n):
            v = qi[j] = q[i, j]
            finite = finite and math.isfinite(v)
            within = within and lower[j] <= v <= upper[j]
        if not finite:
            error[i], inside[i], ok[i] = math.nan, False, False
            bad += 1
            failed += 1
            continue
        fk_jacobian_into(chain, qi, frames, tip, jac)
        dx, dy = tip[0] - targets[i, 0], tip[1] - targets[i, 1]
        error[i] = e = math.sqrt(dx * dx + dy * dy)
        inside[i] = within
        ok[i] = e <= tol and (within or not limits)
        failed += not ok[i]
    return bad, failed


@njit(cache=True, error_model="numpy", inline="always")
def tip_verdict(chain, q, tx, ty, lower, upper):
    """The verdict's numbers of :func:`tip_errors_into` for one answer q (nq,) rad and the target (tx, ty) m, in
    the same operations (so the same values): (the tip error (m), NaN where q has a non-finite angle; whether
    lower <= q <= upper)."""
    n = q.shape[0]
    within = True
    for j in range(n):
        v = q[j]
        if not math.isfinite(v):
            return math.nan, False
        within = within and lower[j] <= v <= upper[j]
    frames = np.empty((n, 3))
    jac = np.empty((2, n))
    tip = np.empty(2)
    fk_jacobian_into(chain, q, frames, tip, jac)
    dx, dy = tip[0] - tx, tip[1] - ty
    return math.sqrt(dx * dx + dy * dy), within


def packed_floats(parts) -> np.ndarray:
    """Numbers, arrays and tuples of them, flattened in order into one float64 array (the packed constants of the
    one-target calls)."""
    return np.concatenate([np.ravel(np.asarray(v, dtype=np.float64)) for v in parts])


def verdict_constants(chain: PlanarChain) -> tuple[np.ndarray, np.ndarray]:
    """What :func:`tip_verdict_packed` takes of the chain: its ints (parents, then the tip joint) and its floats
    (offsets, angles, signs, levers, tip offset, tip angle) as one array each."""
    parts = (chain.offsets, chain.angles, chain.signs, chain.levers, chain.tip_offset, (chain.tip_angle,))
    return np.concatenate([chain.parents, (chain.tip_joint,)]).astype(np.int64), packed_floats(parts)


@njit(cache=True, error_model="numpy")
def tip_verdict_packed(ints, floats, q, tx, ty, lower, upper):
    """:func:`tip_verdict` on the chain as :func:`verdict_constants` packed it: seven arguments cross the call,
    arrays that numba types at C speed (a :class:`PlanarChain` takes microseconds)."""
    n = ints.shape[0] - 1
    chain = PlanarChain(ints[:n], floats[3 * n:4 * n], floats[:2 * n].reshape((n, 2)), floats[2 * n:3 * n],
                        floats[4 * n:5 * n], ints[n], floats[5 * n:5 * n + 2], floats[5 * n + 2])
    return tip_verdict(chain, q, tx, ty, lower, upper)


def bound(dispatcher, *args):
    """``dispatcher`` (a numba ``njit`` function) compiled, or loaded from its disk cache, for the types of
    ``args``, and its compiled entry point for those types: a call that skips numba's typing of the arguments at
    each call (microseconds for a named tuple of arrays, against tens of nanoseconds for an array). For records
    made once and calls made often: the arguments of a call must have the types of ``args`` (C-contiguous arrays
    of the same dtypes and dimensions), which the caller guarantees. Where the numba release has no such entry
    point, or when numba runs the kernels as Python (``NUMBA_DISABLE_JIT``: ``njit`` then gives the function
    itself), the dispatcher itself (the same answers)."""
    if not hasattr(dispatcher, "compile"):
        return dispatcher
    from numba import typeof

    signature = tuple(typeof(a) for a in args)
    dispatcher.compile(signature)
    result = getattr(dispatcher, "overloads", {}).get(signature)
    return getattr(result, "entry_point", None) or dispatcher


def warmup(chain: PlanarChain) -> None:
    """Compile (or load from numba's disk cache) the kinematics that the leg and the solvers' verdicts call for
    this chain's types, outside any timed call. :func:`planar_fk_jacobian` (one configuration, called by no solver)
    compiles on its first use instead: about 1.4 s less in a cold start."""
    q = np.zeros((1, len(chain.signs)))
    planar_fk(chain, q[0])
    planar_fk_batch(chain, q)
    planar_fk_jacobian_batch(chain, q)
    tip_errors_into(chain, q, np.zeros((1, 2)), Bounds(q[0], q[0], 1e-10, True), new_checks(1))
    tip_verdict_packed(*verdict_constants(chain), q[0], 0.0, 0.0, q[0], q[0])
