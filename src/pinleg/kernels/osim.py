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
record serves one thread at a time. The helpers index the record's arrays rather than take views of them (a
view costs a reference count, more than the arithmetic of a 3x3 product).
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
def _piece(break_ptr, breaks, piece_ptr, f, x):
    """The row of function f's piece that holds x (bisection on its breaks)."""
    lo, hi = break_ptr[f], break_ptr[f + 1]
    base = lo
    while lo < hi:  # first break >= x
        mid = (lo + hi) // 2
        if breaks[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return piece_ptr[f] + lo - base


@njit(cache=True)
def _horner(origins, coeffs, piece, x):
    """(value, slope) of one piece at x."""
    h = x - origins[piece]
    value, slope = 0.0, 0.0
    for k in range(coeffs.shape[1] - 1, -1, -1):
        slope = slope * h + value
        value = value * h + coeffs[piece, k]
    return value, slope


@njit(cache=True)
def complete_into(rec, q, out):
    """out = q with every coupled coordinate set from its independent one (out may be q); rec.dq their
    derivatives."""
    order, src, func, dq = rec.coord_order, rec.coord_src, rec.coord_func, rec.dq
    for i in range(order.shape[0]):
        c = order[i]
        if src[c] < 0:
            out[c] = q[c]
            dq[c] = 1.0
        else:
            piece = _piece(rec.fn_break_ptr, rec.fn_breaks, rec.fn_piece_ptr, func[c], out[src[c]])
            value, slope = _horner(rec.fn_origins, rec.fn_coeffs, piece, out[src[c]])
            out[c] = value
            dq[c] = slope * dq[src[c]]


@njit(cache=True)
def _rotate(body_R, b, u, theta, tmp):
    """body_R[b] = body_R[b] Rot(u, theta) (tmp 3x3 scratch)."""
    c, s = math.cos(theta), math.sin(theta)
    t = 1.0 - c
    x, y, z = u[0], u[1], u[2]
    m00, m01, m02 = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    m10, m11, m12 = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    m20, m21, m22 = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    for i in range(3):
        a, e, d = body_R[b, i, 0], body_R[b, i, 1], body_R[b, i, 2]
        tmp[i, 0] = a * m00 + e * m10 + d * m20
        tmp[i, 1] = a * m01 + e * m11 + d * m21
        tmp[i, 2] = a * m02 + e * m12 + d * m22
    for i in range(3):
        for j in range(3):
            body_R[b, i, j] = tmp[i, j]


@njit(cache=True)
def _fixed(op_R, op_p, k, body_R, body_p, b, tmp):
    """Body b's frame times operation k's fixed transform, in place (tmp 3x3 scratch). Indices, not views:
    a view costs a reference count, more than the arithmetic here."""
    for i in range(3):
        body_p[b, i] += body_R[b, i, 0] * op_p[k, 0] + body_R[b, i, 1] * op_p[k, 1] + body_R[b, i, 2] * op_p[k, 2]
    for i in range(3):
        for j in range(3):
            tmp[i, j] = (body_R[b, i, 0] * op_R[k, 0, j] + body_R[b, i, 1] * op_R[k, 1, j]
                         + body_R[b, i, 2] * op_R[k, 2, j])
    for i in range(3):
        for j in range(3):
            body_R[b, i, j] = tmp[i, j]


@njit(cache=True)
def _moving(translate, u, value, body_R, body_p, b, wa, wo, k, tmp):
    """Translate body b's frame by value along the unit axis u, or rotate it by value about u; the axis and
    its origin in ground kept in wa[k], wo[k]."""
    for i in range(3):
        wa[k, i] = body_R[b, i, 0] * u[0] + body_R[b, i, 1] * u[1] + body_R[b, i, 2] * u[2]
    if translate:
        for i in range(3):
            body_p[b, i] += value * wa[k, i]
        return
    for i in range(3):
        wo[k, i] = body_p[b, i]
    _rotate(body_R, b, u, value, tmp)


@njit(cache=True)
def _start(body_parent, body_R, body_p, b):
    """Body b's frame = its parent's, or ground's."""
    parent = body_parent[b]
    for i in range(3):
        for j in range(3):
            body_R[b, i, j] = (1.0 if i == j else 0.0) if parent < 0 else body_R[parent, i, j]
        body_p[b, i] = 0.0 if parent < 0 else body_p[parent, i]


@njit(cache=True)
def forward(rec, q):
    """Complete q and place every body: rec.body_R, rec.body_p (tree order)."""
    complete_into(rec, q, rec.q_full)
    kind, qf, tmp = rec.op_kind, rec.q_full, rec.tmp[0]
    for b in range(rec.body_parent.shape[0]):
        _start(rec.body_parent, rec.body_R, rec.body_p, b)
        for k in range(rec.body_op_ptr[b], rec.body_op_ptr[b + 1]):
            if kind[k] == FIXED:
                _fixed(rec.op_R, rec.op_p, k, rec.body_R, rec.body_p, b, tmp)
                continue
            x = qf[rec.op_coord[k]]
            piece = _piece(rec.fn_break_ptr, rec.fn_breaks, rec.fn_piece_ptr, rec.op_func[k], x)
            value, slope = _horner(rec.fn_origins, rec.fn_coeffs, piece, x)
            rec.op_slope[k] = slope
            _moving(kind[k] == TRANSLATE, rec.op_axis[k], value, rec.body_R, rec.body_p, b, rec.op_wa, rec.op_wo,
                    k, tmp)


@njit(cache=True)
def _place(marker_body, loc, body_R, body_p, m, pos_out):
    """pos_out[m] = marker m in ground."""
    b = marker_body[m]
    for i in range(3):
        if b < 0:
            pos_out[m, i] = loc[m, i]
        else:
            pos_out[m, i] = (body_p[b, i] + body_R[b, i, 0] * loc[m, 0] + body_R[b, i, 1] * loc[m, 1]
                             + body_R[b, i, 2] * loc[m, 2])


@njit(cache=True)
def marker_positions_into(rec, q, pos_out):
    """pos_out (M, 3) = the markers' positions in ground at q."""
    forward(rec, q)
    for m in range(rec.marker_body.shape[0]):
        _place(rec.marker_body, rec.marker_loc, rec.body_R, rec.body_p, m, pos_out)


@njit(cache=True)
def marker_fk_jac(rec, q, pos_out, jac_out):
    """pos_out (M, 3) = marker positions in ground (m) and jac_out (3M, n) = their Jacobian over the model's
    coordinates (row 3m + i: axis i of marker m); the columns of coupled coordinates are zero (their motion is
    in their independent coordinates' columns). The coupled entries of q are not read.

    Per moving operation k that moves marker m: g wa_k (translation) or g wa_k x (x - wo_k) (rotation) in the
    column of its independent coordinate, g = f'(q_c) dq_c/dq_root. One loop, no call per marker (a call that
    passes the record passes its 29 arrays)."""
    forward(rec, q)
    jac_out[:, :] = 0.0
    wa, wo, kind, slope, dq, coord, root = rec.op_wa, rec.op_wo, rec.op_kind, rec.op_slope, rec.dq, rec.op_coord, \
        rec.coord_root
    chain_ptr, chain_ops = rec.chain_ptr, rec.chain_ops
    for m in range(rec.marker_body.shape[0]):
        _place(rec.marker_body, rec.marker_loc, rec.body_R, rec.body_p, m, pos_out)
        b = rec.marker_body[m]
        if b < 0:
            continue
        r = 3 * m
        x0, x1, x2 = pos_out[m, 0], pos_out[m, 1], pos_out[m, 2]
        for j in range(chain_ptr[b], chain_ptr[b + 1]):
            k = chain_ops[j]
            g = slope[k] * dq[coord[k]]
            col = root[coord[k]]
            ax, ay, az = g * wa[k, 0], g * wa[k, 1], g * wa[k, 2]
            if kind[k] == TRANSLATE:
                jac_out[r, col] += ax
                jac_out[r + 1, col] += ay
                jac_out[r + 2, col] += az
            else:
                dx, dy, dz = x0 - wo[k, 0], x1 - wo[k, 1], x2 - wo[k, 2]
                jac_out[r, col] += ay * dz - az * dy
                jac_out[r + 1, col] += az * dx - ax * dz
                jac_out[r + 2, col] += ax * dy - ay * dx


@njit(cache=True)
def body_origins_into(rec, q, order, out):
    """out (B, 3) = the origins in ground of the bodies at tree indices ``order``."""
    forward(rec, q)
    for i in range(order.shape[0]):
        for j in range(3):
            out[i, j] = rec.body_p[order[i], j]
