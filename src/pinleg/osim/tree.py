"""The kinematic tree of an OpenSim model: bodies in topological order from ground, each placed by a list of
operations (fixed transforms and function-driven axes), packed into the arrays of
:class:`pinleg.kernels.osim.OsimKinematics`."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import ModelError
from ..kernels.osim import FIXED, ROTATE, TRANSLATE, OsimKinematics
from .bodies import Body
from .constraints import Coupler
from .frames import IDENTITY, OffsetFrame, Transform, axis_rotation
from .functions import Piecewise
from .joints import Joint

GROUND = "/ground"


class Op(NamedTuple):
    """One operation: ``kind`` FIXED/TRANSLATE/ROTATE, ``transform`` (FIXED), ``axis``, ``coordinate``
    index and ``function`` (moving)."""

    kind: int
    transform: Transform
    axis: np.ndarray
    coordinate: int
    function: Piecewise | None


class TreeBody(NamedTuple):
    """A body of the tree: its ``path``, ``parent`` tree index (-1 ground), the ``joint`` placing it and the
    ``ops`` from the parent body's frame to its own."""

    path: str
    parent: int
    joint: str
    ops: tuple[Op, ...]


class Frames:
    """Every frame of the model by path (ground, bodies, offset frames) and where each sits on a body."""

    def __init__(self, bodies: list[Body], offsets: list[OffsetFrame], label: str) -> None:
        self.label = label
        self.bodies = {b.path for b in bodies} | {GROUND}
        self.offsets = {f.path: f for f in offsets}
        self.by_name = {b.path.rsplit("/", 1)[-1]: b.path for b in bodies} | {"ground": GROUND}

    def resolve(self, path: str, who: str) -> str:
        """The frame at ``path``; an old-style bare body name found by name."""
        if path in self.bodies or path in self.offsets:
            return path
        name = path.rstrip("/").rsplit("/", 1)[-1]
        if name in self.by_name:
            return self.by_name[name]
        raise ModelError(f"{self.label}: {who} names the frame '{path}', which the model does not have")

    def base(self, path: str, who: str) -> tuple[str, Transform]:
        """The body a frame is fixed to and the frame's transform in that body's frame."""
        path = self.resolve(path, who)
        transform = IDENTITY
        seen = set()
        while path not in self.bodies:
            if path in seen:
                raise ModelError(f"{self.label}: the frames around '{path}' are attached to each other in a loop")
            seen.add(path)
            frame = self.offsets[path]
            transform = frame.offset.then(transform)
            path = self.resolve(frame.parent, f"frame '{frame.path}'")
        return path, transform


def build_tree(joints: list[Joint], frames: Frames, coord_index: dict[str, int]) -> list[TreeBody]:
    """The bodies in topological order from ground, each with the operations of its joint. A joint whose child
    is placed before its parent is reversed, as Simbody reverses its mobilizer: the parent body is placed from
    the child through the inverse of the same X_FM(q)."""
    placed = {GROUND: -1}
    tree: list[TreeBody] = []
    pending = list(joints)
    while pending:
        progress = False
        for joint in list(pending):
            parent, x_pf = frames.base(joint.parent, f"joint '{joint.name}'")
            child, x_cm = frames.base(joint.child, f"joint '{joint.name}'")
            if parent in placed and child in placed:
                raise ModelError(f"{frames.label}: joint '{joint.name}' closes a kinematic loop ('{child}' is "
                                 "already placed); pinleg models trees only")
            if parent not in placed and child not in placed:
                continue
            ops = _joint_ops(joint, x_pf, x_cm, coord_index)
            outboard, inboard = (child, parent) if parent in placed else (parent, child)
            if parent not in placed:
                ops = _reversed(ops)
            placed[outboard] = len(tree)
            tree.append(TreeBody(outboard, placed[inboard], joint.name, ops))
            pending.remove(joint)
            progress = True
        if not progress:
            names = ", ".join(j.name for j in pending)
            raise ModelError(f"{frames.label}: joints {names} do not connect to ground")
    loose = sorted(frames.bodies - set(placed))
    if loose:
        raise ModelError(f"{frames.label}: body '{loose[0]}' is attached by no joint")
    return tree


def _reversed(ops: tuple[Op, ...]) -> tuple[Op, ...]:
    """The inverse sequence: the operations in reverse order, each inverted (a fixed transform's inverse, a
    translation or rotation by -f)."""
    inverse = []
    for op in reversed(ops):
        if op.kind == FIXED:
            inverse.append(op._replace(transform=op.transform.inverse()))
        else:
            assert op.function is not None
            inverse.append(op._replace(function=op.function.scaled(-1.0)))
    return tuple(inverse)


def _joint_ops(joint: Joint, x_pf: Transform, x_cm: Transform, coord_index: dict[str, int]) -> tuple[Op, ...]:
    """F in the parent body, the joint's axes, then the body frame from the child frame M."""
    ops = [Op(FIXED, x_pf, np.zeros(3), -1, None)]
    for axis in joint.axes:
        if axis.coordinate is None:
            value = axis.function(0.0)
            if value == 0.0:
                continue
            if axis.kind == "T":
                ops.append(Op(FIXED, Transform(np.eye(3), value * axis.axis), np.zeros(3), -1, None))
            else:
                ops.append(Op(FIXED, Transform(axis_rotation(axis.axis, value), np.zeros(3)), np.zeros(3), -1, None))
            continue
        kind = TRANSLATE if axis.kind == "T" else ROTATE
        ops.append(Op(kind, IDENTITY, axis.axis, coord_index[axis.coordinate], axis.function))
    ops.append(Op(FIXED, x_cm.inverse(), np.zeros(3), -1, None))
    return tuple(_merge_fixed(ops))


def _merge_fixed(ops: list[Op]) -> list[Op]:
    """Consecutive fixed transforms as one; identities dropped."""
    merged: list[Op] = []
    for op in ops:
        if op.kind == FIXED and merged and merged[-1].kind == FIXED:
            merged[-1] = merged[-1]._replace(transform=merged[-1].transform.then(op.transform))
        else:
            merged.append(op)
    return [op for op in merged if not (op.kind == FIXED and _is_identity(op.transform))]


def _is_identity(t: Transform) -> bool:
    return bool(np.array_equal(t.R, np.eye(3)) and not np.any(t.p))


class _Functions:
    """The functions of the model, numbered, packed into flat arrays."""

    def __init__(self) -> None:
        self.items: list[Piecewise] = []

    def add(self, fn: Piecewise) -> int:
        self.items.append(fn)
        return len(self.items) - 1

    def pack(self) -> tuple[np.ndarray, ...]:
        items = self.items or [Piecewise(np.zeros(0), np.zeros(1), np.zeros((1, 1)), "Constant")]
        width = max(fn.coeffs.shape[1] for fn in items)
        coeffs = np.zeros((sum(fn.coeffs.shape[0] for fn in items), width))
        row = 0
        for fn in items:
            coeffs[row:row + fn.coeffs.shape[0], :fn.coeffs.shape[1]] = fn.coeffs
            row += fn.coeffs.shape[0]
        break_ptr = np.cumsum([0] + [fn.breaks.size for fn in items]).astype(np.int64)
        piece_ptr = np.cumsum([0] + [fn.origins.size for fn in items]).astype(np.int64)
        breaks = np.concatenate([fn.breaks for fn in items]).astype(float)
        origins = np.concatenate([fn.origins for fn in items]).astype(float)
        return break_ptr, breaks, piece_ptr, origins, coeffs


def coupling_arrays(names: list[str], couplers: list[Coupler], functions: _Functions, label: str
                    ) -> tuple[np.ndarray, ...]:
    """coord_src, coord_func, coord_root, coord_order of the couplers (a dependent may depend on another)."""
    index = {n: i for i, n in enumerate(names)}
    n = len(names)
    src = np.full(n, -1, dtype=np.int64)
    func = np.full(n, -1, dtype=np.int64)
    for coupler in couplers:
        for name in (coupler.dependent, coupler.independent):
            if name not in index:
                raise ModelError(f"{label}: constraint '{coupler.name}' names the coordinate '{name}', which the "
                                 "model does not have")
        d = index[coupler.dependent]
        if src[d] >= 0:
            raise ModelError(f"{label}: coordinate '{coupler.dependent}' is the dependent of two couplers")
        src[d], func[d] = index[coupler.independent], functions.add(coupler.function)
    root = np.arange(n, dtype=np.int64)
    order: list[int] = []
    for c in range(n):
        _visit(c, src, root, order, set(), names, label)
    return src, func, root, np.array(order, dtype=np.int64)


def _visit(c: int, src: np.ndarray, root: np.ndarray, order: list[int], stack: set[int], names: list[str],
           label: str) -> None:
    """Depth-first: the sources of c before c; root[c] its independent coordinate."""
    if c in order:
        return
    if c in stack:
        raise ModelError(f"{label}: the couplers of coordinate '{names[c]}' depend on each other in a loop")
    if src[c] >= 0:
        stack.add(c)
        _visit(int(src[c]), src, root, order, stack, names, label)
        stack.discard(c)
        root[c] = root[src[c]]
    order.append(c)


def pack(tree: list[TreeBody], names: list[str], couplers: list[Coupler], markers: list[tuple[int, np.ndarray]],
         label: str) -> OsimKinematics:
    """The kernel record of a tree, its coordinates and couplers, and markers (tree index, location)."""
    functions = _Functions()
    src, func, root, order = coupling_arrays(names, couplers, functions, label)
    ops = [op for body in tree for op in body.ops]
    nops = len(ops)
    op_func = np.array([functions.add(op.function) if op.function is not None else -1 for op in ops],
                       dtype=np.int64)
    op_ptr = np.cumsum([0] + [len(b.ops) for b in tree]).astype(np.int64)
    chains: list[list[int]] = []
    for b, body in enumerate(tree):
        own = [k for k in range(op_ptr[b], op_ptr[b + 1]) if ops[k].kind != FIXED]
        chains.append((chains[body.parent] if body.parent >= 0 else []) + own)
    chain_ptr = np.cumsum([0] + [len(c) for c in chains]).astype(np.int64)
    nb, n = len(tree), len(names)
    break_ptr, breaks, piece_ptr, origins, coeffs = functions.pack()
    return OsimKinematics(
        coord_src=src, coord_func=func, coord_root=root, coord_order=order, fn_break_ptr=break_ptr,
        fn_breaks=breaks, fn_piece_ptr=piece_ptr, fn_origins=origins, fn_coeffs=coeffs,
        op_kind=np.array([op.kind for op in ops], dtype=np.int64),
        op_coord=np.array([op.coordinate for op in ops], dtype=np.int64), op_func=op_func,
        op_axis=np.array([op.axis for op in ops], dtype=float).reshape(nops, 3),
        op_R=np.array([op.transform.R for op in ops], dtype=float).reshape(nops, 3, 3),
        op_p=np.array([op.transform.p for op in ops], dtype=float).reshape(nops, 3),
        body_parent=np.array([b.parent for b in tree], dtype=np.int64), body_op_ptr=op_ptr, chain_ptr=chain_ptr,
        chain_ops=np.array([k for c in chains for k in c], dtype=np.int64),
        marker_body=np.array([m[0] for m in markers], dtype=np.int64),
        marker_loc=np.array([m[1] for m in markers], dtype=float).reshape(-1, 3),
        q_full=np.zeros(n), dq=np.ones(n), body_R=np.zeros((nb, 3, 3)), body_p=np.zeros((nb, 3)),
        op_slope=np.zeros(nops), op_wa=np.zeros((nops, 3)), op_wo=np.zeros((nops, 3)), tmp=np.zeros((2, 3, 3)))
