"""Compiled forward kinematics of an OpenSim model (numba): marker and body positions and the marker
Jacobians over the model's coordinates, with coupled coordinates and function-driven axes exact.

The model is a tree of bodies in topological order (parent -1: ground); body b's frame is its parent's times
a list of operations (``op_kind``): FIXED (a rigid transform R, p), TRANSLATE by s = f(q_c) along the unit
axis u of the current frame, ROTATE by theta = f(q_c) about u. f is a piecewise polynomial
(:mod:`pinleg.osim.functions`) of coordinate c; a coupled coordinate q_c = g(q_r) is completed from its
independent coordinate first (``coord_src``, ``coord_func``), so the Jacobian column of a moving operation k is
that of the independent coordinate r = ``coord_root[c]``, scaled by f'(q_c) dq_c/dq_r (the chain rule):
translation: f' a_k, rotation: f' a_k x (x - o_k), with a_k the axis and o_k the origin in ground.

Every entry point writes into arrays it is given and the record's scratch arrays: none allocates, and one
record serves one thread at a time.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

FIXED, TRANSLATE, ROTATE = 0, 1, 2


class OsimKinematics(NamedTuple):
    """The kinematics of one OpenSim model as arrays (n coordinates, F functions, O operations, B bodies in
    tree order, M markers), with the scratch arrays the kernels write."""

    coord_src: np.ndarray  # (n,) int: the coordinate a coupled one is a function of; -1 independent
    coord_func: np.ndarray  # (n,) int: that function; -1
    coord_root: np.ndarray  # (n,) int: the independent coordinate each one reduces to
    coord_order: np.ndarray  # (n,) int: an order in which every source comes before its dependents
    fn_break_ptr: np.ndarray  # (F+1,) int: function f's breaks are fn_breaks[ptr[f]:ptr[f+1]]
    fn_breaks: np.ndarray  # float
    fn_piece_ptr: np.ndarray  # (F+1,) int: its pieces are rows ptr[f]:ptr[f+1] of origins and coeffs
    fn_origins: np.ndarray  # (P,)
    fn_coeffs: np.ndarray  # (P, D+1) ascending powers of (x - origin)
    op_kind: np.ndarray  # (O,) int: FIXED, TRANSLATE, ROTATE
    op_coord: np.ndarray  # (O,) int: the coordinate moving it (-1 for FIXED)
    op_func: np.ndarray  # (O,) int: its function (-1 for FIXED)
    op_axis: np.ndarray  # (O, 3) unit axis in the current frame
    op_R: np.ndarray  # (O, 3, 3) FIXED rotation
    op_p: np.ndarray  # (O, 3) FIXED translation
    body_parent: np.ndarray  # (B,) int, tree order, -1 ground
    body_op_ptr: np.ndarray  # (B+1,) int: body b's operations are op_ptr[b]:op_ptr[b+1]
    chain_ptr: np.ndarray  # (B+1,) int: the moving operations that move body b are
    chain_ops: np.ndarray  # chain_ops[chain_ptr[b]:chain_ptr[b+1]]
    marker_body: np.ndarray  # (M,) int: tree index of the body, -1 ground
    marker_loc: np.ndarray  # (M, 3) m in that body's frame
    q_full: np.ndarray  # scratch (n,): the coordinates, coupled ones completed
    dq: np.ndarray  # scratch (n,): d q_c / d q_root(c)
    body_R: np.ndarray  # scratch (B, 3, 3) body orientations in ground
    body_p: np.ndarray  # scratch (B, 3) body origins in ground
    op_slope: np.ndarray  # scratch (O,): f'(q_c) of each moving operation
    op_wa: np.ndarray  # scratch (O, 3): its axis in ground
    op_wo: np.ndarray  # scratch (O, 3): its origin in ground
    tmp: np.ndarray  # scratch (2, 3, 3)


@njit(cache=True)
def feval(rec, f, x):
    """(f(x), f'(x)) of function f: its piece found by bisection, Horner in (x - origin)."""
    lo, hi = rec.fn_break_ptr[f], rec.fn_break_ptr[f + 1]
    base = lo
    while lo < hi:  # first break >= x
        mid = (lo + hi) // 2
        if rec.fn_breaks[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    piece = rec.fn_piece_ptr[f] + lo - base
    h = x - rec.fn_origins[piece]
    value, slope = 0.0, 0.0
    for k in range(rec.fn_coeffs.shape[1] - 1, -1, -1):
        slope = slope * h + value
        value = value * h + rec.fn_coeffs[piece, k]
    return value, slope


@njit(cache=True)
def complete_into(rec, q, out):
    """out = q with every coupled coordinate set from its independent one (out may be q); rec.dq their
    derivatives."""
    for i in range(rec.coord_order.shape[0]):
        c = rec.coord_order[i]
        src = rec.coord_src[c]
        if src < 0:
            out[c] = q[c]
            rec.dq[c] = 1.0
        else:
            value, slope = feval(rec, rec.coord_func[c], out[src])
            out[c] = value
            rec.dq[c] = slope * rec.dq[src]


@njit(cache=True)
def _rotate_into(R, u, theta, out):
    """out = R Rot(u, theta)."""
    c, s = math.cos(theta), math.sin(theta)
    t = 1.0 - c
    x, y, z = u[0], u[1], u[2]
    m00, m01, m02 = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    m10, m11, m12 = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    m20, m21, m22 = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    for i in range(3):
        a, b, d = R[i, 0], R[i, 1], R[i, 2]
        out[i, 0] = a * m00 + b * m10 + d * m20
        out[i, 1] = a * m01 + b * m11 + d * m21
        out[i, 2] = a * m02 + b * m12 + d * m22


@njit(cache=True)
def _fixed(rec, k, R, p):
    """p += R op_p[k]; R = R op_R[k] (in place)."""
    tmp = rec.tmp[0]
    for i in range(3):
        p[i] += R[i, 0] * rec.op_p[k, 0] + R[i, 1] * rec.op_p[k, 1] + R[i, 2] * rec.op_p[k, 2]
    for i in range(3):
        for j in range(3):
            tmp[i, j] = R[i, 0] * rec.op_R[k, 0, j] + R[i, 1] * rec.op_R[k, 1, j] + R[i, 2] * rec.op_R[k, 2, j]
    R[:, :] = tmp


@njit(cache=True)
def _moving(rec, k, R, p):
    """A TRANSLATE or ROTATE operation k in place on (R, p), its ground axis, origin and slope kept."""
    value, slope = feval(rec, rec.op_func[k], rec.q_full[rec.op_coord[k]])
    rec.op_slope[k] = slope
    u = rec.op_axis[k]
    for i in range(3):
        rec.op_wa[k, i] = R[i, 0] * u[0] + R[i, 1] * u[1] + R[i, 2] * u[2]
    if rec.op_kind[k] == TRANSLATE:
        for i in range(3):
            p[i] += value * rec.op_wa[k, i]
        return
    for i in range(3):
        rec.op_wo[k, i] = p[i]
    tmp = rec.tmp[1]
    _rotate_into(R, u, value, tmp)
    R[:, :] = tmp


@njit(cache=True)
def forward(rec, q):
    """Complete q and place every body: rec.body_R, rec.body_p (tree order)."""
    complete_into(rec, q, rec.q_full)
    for b in range(rec.body_parent.shape[0]):
        R, p = rec.body_R[b], rec.body_p[b]
        parent = rec.body_parent[b]
        if parent < 0:
            R[:, :] = 0.0
            R[0, 0] = R[1, 1] = R[2, 2] = 1.0
            p[:] = 0.0
        else:
            R[:, :] = rec.body_R[parent]
            p[:] = rec.body_p[parent]
        for k in range(rec.body_op_ptr[b], rec.body_op_ptr[b + 1]):
            if rec.op_kind[k] == FIXED:
                _fixed(rec, k, R, p)
            else:
                _moving(rec, k, R, p)


@njit(cache=True)
def _marker_position(rec, m, x):
    """x = marker m's position in ground (after :func:`forward`)."""
    b = rec.marker_body[m]
    loc = rec.marker_loc[m]
    if b < 0:
        x[:] = loc
        return
    R, p = rec.body_R[b], rec.body_p[b]
    for i in range(3):
        x[i] = p[i] + R[i, 0] * loc[0] + R[i, 1] * loc[1] + R[i, 2] * loc[2]


@njit(cache=True)
def marker_positions_into(rec, q, pos_out):
    """pos_out (M, 3) = the markers' positions in ground at q."""
    forward(rec, q)
    for m in range(rec.marker_body.shape[0]):
        _marker_position(rec, m, pos_out[m])


@njit(cache=True)
def _marker_jacobian(rec, m, x, jac_out):
    """Rows 3m..3m+2 of jac_out += d x / d q (columns of independent coordinates)."""
    b = rec.marker_body[m]
    if b < 0:
        return
    r = 3 * m
    for j in range(rec.chain_ptr[b], rec.chain_ptr[b + 1]):
        k = rec.chain_ops[j]
        c = rec.op_coord[k]
        g = rec.op_slope[k] * rec.dq[c]
        col = rec.coord_root[c]
        ax, ay, az = rec.op_wa[k, 0], rec.op_wa[k, 1], rec.op_wa[k, 2]
        if rec.op_kind[k] == TRANSLATE:
            jac_out[r, col] += g * ax
            jac_out[r + 1, col] += g * ay
            jac_out[r + 2, col] += g * az
        else:
            dx, dy, dz = x[0] - rec.op_wo[k, 0], x[1] - rec.op_wo[k, 1], x[2] - rec.op_wo[k, 2]
            jac_out[r, col] += g * (ay * dz - az * dy)
            jac_out[r + 1, col] += g * (az * dx - ax * dz)
            jac_out[r + 2, col] += g * (ax * dy - ay * dx)


@njit(cache=True)
def marker_fk_jac(rec, q, pos_out, jac_out):
    """pos_out (M, 3) = marker positions in ground (m) and jac_out (3M, n) = their Jacobian over the model's
    coordinates (row 3m + i: axis i of marker m); the columns of coupled coordinates are zero (their motion is
    in their independent coordinates' columns). The coupled entries of q are not read."""
    forward(rec, q)
    jac_out[:, :] = 0.0
    for m in range(rec.marker_body.shape[0]):
        _marker_position(rec, m, pos_out[m])
        _marker_jacobian(rec, m, pos_out[m], jac_out)


@njit(cache=True)
def body_origins_into(rec, q, order, out):
    """out (B, 3) = the origins in ground of the bodies at tree indices ``order``."""
    forward(rec, q)
    for i in range(order.shape[0]):
        out[i, :] = rec.body_p[order[i]]
