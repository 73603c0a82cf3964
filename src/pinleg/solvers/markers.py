"""Marker inverse kinematics, as OpenSim's inverse kinematics does it: weighted least squares over several markers.

Each frame k of a trial is solved on its own for the joint angles q (nq,) rad inside the joint limits,

    minimise  C(q) = sum_i w_i |x_i(q) - m_i,k|^2     subject to  lower <= q <= upper,

where m_i,k is the measured position of marker i (m, in R0: relative to the hip, (2,) in the sagittal plane of a
planar chain or (3,) for any chain), x_i(q) the position of the leg frame that carries it (forward kinematics)
and w_i >= 0 its weight (default 1). This is the cost OpenSim's ``InverseKinematicsTool`` minimises for marker
tasks (its IK ``accuracy`` is a convergence tolerance, not a limit on the residual).

The solver is a bounded Levenberg-Marquardt on the residual r = sqrt(w_i) (x_i(q) - m_i) (stacked, (d M,)):
the step solves (J_f^T J_f + lambda diag(J_f^T J_f)) dq_f = -J_f^T r over the free joints f (a joint at a limit
whose gradient pushes outwards is held there), then q <- clip(q + dq); a step that lowers C is kept and lambda
shrinks, otherwise lambda grows. Frame k starts from frame k-1's answer (frame 0 from ``q0``, default the comfort
centre). A frame converged when the projected gradient |P J^T r| falls below ``gtol`` (m^2 per rad) or a kept
step moves q by less than ``xtol`` rad. On a planar chain (the compiled loop, :mod:`pinleg.kernels.markers`) the
matrix becomes the exact Hessian of C / 2 (J^T W J plus the residual term) once a step is shorter than
:data:`pinleg.kernels.markers.NEWTON_BELOW`: with real markers the residual stays large and Gauss-Newton alone
converges only linearly (15-22 steps a frame on the recorded trials, 4 with the Hessian), to the same minimum.
Success means converged: the residual is *reported* (``marker_errors``, ``error``), never judged against a
tolerance, since real markers never sit exactly on a model.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .._checks import is_count
from ..errors import ConfigurationError, OptionError, TargetError
from ..kernels import markers as kernel
from ..model.leg import Leg, check_leg
from ..model.reach import chain_reach
from .base import StopReason, TrajectoryResult

#: The method name results carry.
METHOD = "markers"
#: Reasons a frame's fit stopped (members of :class:`~pinleg.solvers.base.StopReason`).
CONVERGED_GRADIENT = StopReason.FIT_CONVERGED_GRADIENT
CONVERGED_STEP = StopReason.FIT_CONVERGED_STEP
ITERATION_LIMIT = StopReason.FIT_ITERATION_LIMIT
#: A marker farther from the hip than this many times the leg's reach is refused as a unit mistake.
UNIT_FACTOR = 10.0
#: Frames fitted between two progress reports.
PROGRESS_CHUNK = 50


@dataclass
class MarkerResult(TrajectoryResult):
    """A :class:`~pinleg.solvers.TrajectoryResult` of marker IK. ``q`` (N, nq) rad; ``error`` (N,) m: the RMS
    over markers of the distance between each marker and its frame; ``success`` (N,): the fit converged;
    ``marker_errors``: frame name -> (N,) distances in m; ``weights``: frame name -> weight used."""

    marker_errors: dict = field(default_factory=dict)
    weights: dict = field(default_factory=dict)


def _check_markers(leg: Leg, markers) -> tuple[list[str], np.ndarray]:
    """Names and measured positions (M, N, d) from the dict, or a :class:`TargetError` naming the problem."""
    if not isinstance(markers, Mapping) or not markers:
        raise TargetError("markers must be a non-empty dict from frame names of the leg to (N, 2) arrays in R0 (m)")
    unknown = [n for n in markers if not isinstance(n, str) or not leg.model.existFrame(n)]
    if unknown:
        raise TargetError(f"marker frame(s) {unknown} are not in the leg; its frames are: {', '.join(leg.frames)}")
    names = list(markers)
    arrays = []
    for name in names:
        try:
            arr = np.asarray(markers[name], dtype=float)
        except (TypeError, ValueError):
            raise TargetError(f"marker {name!r} must be an array of numbers of shape (N, 2), m") from None
        if arr.ndim != 2 or arr.shape[1] not in (2, 3) or arr.shape[0] < 1:
            hint = (f"; it looks transposed: pass its .T, shape ({arr.shape[1]}, {arr.shape[0]})"
                    if arr.ndim == 2 and arr.shape[0] in (2, 3) and arr.shape[1] > 3 else "")
            raise TargetError(f"marker {name!r} must have shape (N, 2) (or (N, 3) for 3-D), got {arr.shape}{hint}")
        arrays.append(arr)
    shapes = {a.shape for a in arrays}
    if len(shapes) != 1:
        raise TargetError("every marker must have the same shape (N, d); got "
                          + ", ".join(f"{n} {a.shape}" for n, a in zip(names, arrays)))
    data = np.stack(arrays)
    bad = ~np.all(np.isfinite(data), axis=2)
    if bad.any():
        detail = "; ".join(f"{n} at frames {np.flatnonzero(b)[:10].tolist()}" for n, b in zip(names, bad) if b.any())
        raise TargetError(f"markers have NaN or infinite values ({detail}): fill or cut the gaps first")
    if data.shape[2] == 2 and leg.plane is None:
        raise TargetError("this chain is not planar: give 3-D markers, (N, 3) in the world frame (m)")
    _check_scale(leg, names, data)
    return names, data


def _check_scale(leg: Leg, names: list[str], data: np.ndarray) -> None:
    """A :class:`TargetError` for a marker more than :data:`UNIT_FACTOR` times the leg's reach from the hip:
    almost always millimetres read as metres."""
    reach = chain_reach(leg, data.shape[2])
    dist = np.linalg.norm(data - np.asarray(reach.origin), axis=2)  # (M, N)
    i, k = np.unravel_index(int(np.argmax(dist)), dist.shape)
    if dist[i, k] > UNIT_FACTOR * reach.max_m:
        raise TargetError(f"marker {names[i]!r} at frame {k} is {dist[i, k]:.4g} m from the hip, "
                          f"{dist[i, k] / reach.max_m:.0f} times the leg's reach ({reach.max_m:.3f} m): markers are "
                          f"in metres; are these millimetres?")


def _check_weights(names: list[str], weights) -> np.ndarray:
    if weights is None:
        return np.ones(len(names))
    if not isinstance(weights, Mapping):
        raise OptionError(f"weights must be a dict from marker frame names to numbers >= 0, got {weights!r}")
    unknown = sorted(set(weights) - set(names))
    if unknown:
        raise OptionError(f"weights name frame(s) {unknown} that carry no marker; markers are: {names}")
    out = np.ones(len(names))
    for i, name in enumerate(names):
        if name in weights:
            try:
                w = float(weights[name])
            except (TypeError, ValueError):
                raise OptionError(f"weight of {name!r} must be a number >= 0, got {weights[name]!r}") from None
            if not np.isfinite(w) or w < 0:
                raise OptionError(f"weight of {name!r} must be a finite number >= 0, got {weights[name]!r}")
            out[i] = w
    if not np.any(out > 0):
        raise OptionError("at least one marker needs a weight > 0")
    return out


class _Kinematics:
    """Positions (M, d) and Jacobians (M, d, nq) of the marker frames, from Pinocchio on the leg's model."""

    def __init__(self, leg: Leg, names: list[str], dim: int):
        self.model, self.data = leg.model, leg.data
        self.ids = [leg.model.getFrameId(n) for n in names]
        self.axes = list(leg.plane) if dim == 2 else [0, 1, 2]

    def __call__(self, q: np.ndarray, jacobian: bool = True):
        m, d, ax = self.model, self.data, self.axes
        if jacobian:
            pin.computeJointJacobians(m, d, q)
        else:
            pin.forwardKinematics(m, d, q)
        pin.updateFramePlacements(m, d)
        x = np.array([d.oMf[f].translation[ax] for f in self.ids])
        if not jacobian:
            return x, None
        jac = np.array([pin.getFrameJacobian(m, d, f, pin.LOCAL_WORLD_ALIGNED)[ax] for f in self.ids])
        return x, jac


def _fit_frame(kin: _Kinematics, target: np.ndarray, sw: np.ndarray, q: np.ndarray, lower: np.ndarray,
               upper: np.ndarray, gtol: float, xtol: float, max_iterations: int):
    """Bounded LM for one frame from q: returns (q, iterations, reason)."""
    x, jac = kin(q)
    r = ((x - target) * sw[:, None]).ravel()
    jw = (jac * sw[:, None, None]).reshape(len(r), -1)
    cost = r @ r
    lam = 1e-3
    for it in range(1, max_iterations + 1):
        g = jw.T @ r
        free = ~(((q <= lower) & (g > 0)) | ((q >= upper) & (g < 0)))
        if np.max(np.abs(g[free]), initial=0.0) < gtol:
            return q, it - 1, CONVERGED_GRADIENT
        a = jw[:, free].T @ jw[:, free]
        diag = np.diag(a).copy()
        diag[diag < 1e-12] = 1e-12
        while True:
            dq = np.zeros_like(q)
            try:
                dq[free] = np.linalg.solve(a + lam * np.diag(diag), -g[free])
            except np.linalg.LinAlgError:
                lam *= 10.0
                continue
            q_new = np.clip(q + dq, lower, upper)
            x_new, _ = kin(q_new, jacobian=False)
            r_new = ((x_new - target) * sw[:, None]).ravel()
            cost_new = r_new @ r_new
            if cost_new <= cost or lam > 1e12:
                break
            lam *= 4.0
        step = np.max(np.abs(q_new - q))
        if cost_new > cost:  # no step lowers the cost: q is a minimum to working precision
            return q, it, CONVERGED_STEP
        q, cost = q_new, cost_new
        lam = max(lam / 3.0, 1e-12)
        if step < xtol:
            return q, it, CONVERGED_STEP
        x, jac = kin(q)
        r = ((x - target) * sw[:, None]).ravel()
        jw = (jac * sw[:, None, None]).reshape(len(r), -1)
    return q, max_iterations, ITERATION_LIMIT


def solve_markers(leg: Leg, markers: Mapping[str, np.ndarray], weights: Mapping[str, float] | None = None,
                  q0=None, gtol: float = 1e-10, xtol: float = 1e-10, max_iterations: int = 100,
                  progress: Callable[[int, int], None] | None = None) -> MarkerResult:
    """Joint angles that best fit markers on the leg's frames, frame by frame (module docstring for the maths).

    markers: frame name of the leg (e.g. ``hip``, ``knee``, ``ankle``, ``heel``, ``toe``) -> (N, 2) positions in
    R0 [m] (the sagittal plane of a planar leg, relative to the hip) or (N, 3) for any chain; weights: frame name
    -> w_i >= 0 (default 1 for each); q0: (nq,) rad start of the first frame (default the comfort centre, clipped
    into the limits); gtol: projected-gradient tolerance [m^2/rad]; xtol: step tolerance [rad];
    max_iterations: per frame; progress: called as ``progress(done, total)`` after each frame.

    Returns a :class:`MarkerResult`: ``q`` (N, nq) rad inside the limits, ``marker_errors`` name -> (N,) m,
    ``error`` (N,) m the RMS marker distance, ``success`` (N,) the fit converged, ``reasons`` (N
    :class:`~pinleg.solvers.base.StopReason`: ``FIT_CONVERGED_GRADIENT``, ``FIT_CONVERGED_STEP`` or
    ``FIT_ITERATION_LIMIT``), ``messages`` (N strings, "" where converged), ``iterations`` (N,).
    """
    check_leg(leg)
    names, data = _check_markers(leg, markers)
    w = _check_weights(names, weights)
    _check_options(gtol, xtol, max_iterations, progress)
    q = _start(leg, q0)
    kin = _Kinematics(leg, names, data.shape[2])
    planar = _planar_frames(leg, names) if data.shape[2] == 2 else None
    start = time.perf_counter()
    if planar is not None:
        out, iterations, reasons = _fit_planar(planar, data, np.sqrt(w), q, leg, gtol, xtol, max_iterations,
                                               progress)
    else:
        out, iterations, reasons = _fit_frames(kin, data, np.sqrt(w), q, leg, gtol, xtol, max_iterations, progress)
    elapsed = time.perf_counter() - start
    model_x = _positions_planar(leg, planar, out) if planar is not None else _positions(kin, out)
    dist = np.linalg.norm(model_x - data, axis=2)  # (M, N)
    rms = np.sqrt(np.mean(dist**2, axis=0))
    success = np.array([r != ITERATION_LIMIT for r in reasons])
    messages = [f"not converged after max_iterations={max_iterations}" if r == ITERATION_LIMIT else ""
                for r in reasons]
    return MarkerResult(q=out, error=rms, success=success, iterations=iterations, reasons=reasons, time_s=elapsed,
                        method=METHOD, messages=messages, marker_errors={nm: dist[i] for i, nm in enumerate(names)},
                        weights={nm: float(w[i]) for i, nm in enumerate(names)})


def _check_options(gtol, xtol, max_iterations, progress) -> None:
    for key, value in (("gtol", gtol), ("xtol", xtol)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not value > 0:
            raise OptionError(f"{key} must be a number > 0, got {value!r}")
    if not is_count(max_iterations, 1):
        raise OptionError(f"max_iterations must be an integer >= 1, got {max_iterations!r}")
    if progress is not None and not callable(progress):
        raise OptionError(f"progress must be a callable progress(done, total), got {progress!r}")


def _start(leg: Leg, q0) -> np.ndarray:
    """The first frame's start (nq,) rad inside the limits: q0, or the comfort centre."""
    if q0 is None:
        return np.clip(leg.comfort_centre, leg.lower, leg.upper)
    q = leg.check_q(q0, "q0")
    if q.ndim != 1:
        raise ConfigurationError(f"q0 must have shape ({leg.nq},), got {q.shape}")
    return np.clip(q, leg.lower, leg.upper)


def _fit_frames(kin, data, sw, q, leg, gtol, xtol, max_iterations, progress):
    """Frame after frame with Pinocchio's kinematics (any chain, 2-D or 3-D markers)."""
    n = data.shape[1]
    out = np.empty((n, leg.nq))
    iterations = np.empty(n, dtype=int)
    reasons = []
    for k in range(n):
        q, its, reason = _fit_frame(kin, data[:, k], sw, q, leg.lower, leg.upper, float(gtol), float(xtol),
                                    int(max_iterations))
        out[k], iterations[k] = q, its
        reasons.append(reason)
        if progress is not None:
            progress(k + 1, n)
    return out, iterations, reasons


def _planar_frames(leg: Leg, names: list[str]):
    """The marker frames of a planar chain for the compiled loop (:mod:`pinleg.kernels.markers`), compiled (or
    loaded from numba's cache) here, outside the timed solve; None where the chain has no planar form."""
    chain = leg.planar_chain
    if chain is None:
        return None
    e1, e2 = np.eye(3)[leg.plane[0]], np.eye(3)[leg.plane[1]]
    frames = [leg.model.frames[leg.model.getFrameId(n)] for n in names]
    joint = np.array([f.parentJoint - 1 for f in frames], dtype=np.int64)
    offset = np.array([[f.placement.translation @ e1, f.placement.translation @ e2] for f in frames])
    marker = kernel.marker_frames(chain, joint, offset)
    kernel.warmup(chain, marker, leg.lower, leg.upper)
    return marker


def _fit_planar(frames, data, sw, q, leg, gtol, xtol, max_iterations, progress):
    """The frames in compiled calls (the algorithm of :func:`_fit_frame`): all at once, or in chunks of
    :data:`PROGRESS_CHUNK` frames when ``progress`` reports."""
    n = data.shape[1]
    out = np.empty((n, leg.nq))
    iterations = np.empty(n, dtype=np.int64)
    codes = np.empty(n, dtype=np.int64)
    targets = np.ascontiguousarray(data.transpose(1, 0, 2))
    settings = kernel.FitSettings(np.ascontiguousarray(sw, dtype=float), np.ascontiguousarray(leg.lower, dtype=float),
                                  np.ascontiguousarray(leg.upper, dtype=float), float(gtol), float(xtol),
                                  int(max_iterations))
    step = n if progress is None else PROGRESS_CHUNK
    for a in range(0, n, step):
        b = min(a + step, n)
        kernel.fit_sequence(leg.planar_chain, frames, settings, targets[a:b], q.copy(),
                            (out[a:b], iterations[a:b], codes[a:b]))
        q = out[b - 1]
        if progress is not None:
            progress(b, n)
    names = {kernel.GRADIENT: CONVERGED_GRADIENT, kernel.STEP: CONVERGED_STEP, kernel.LIMIT: ITERATION_LIMIT}
    return out, iterations.astype(int), [names[int(code)] for code in codes]


def _positions_planar(leg: Leg, frames, q: np.ndarray) -> np.ndarray:
    """Marker-frame positions (M, N, 2) for q (N, nq), by the compiled planar kinematics."""
    out = np.empty((q.shape[0], len(frames.joint), 2))
    kernel.positions(leg.planar_chain, frames, np.ascontiguousarray(q), out)
    return out.transpose(1, 0, 2)


def _positions(kin: _Kinematics, q: np.ndarray) -> np.ndarray:
    """Marker-frame positions (M, N, d) for q (N, nq)."""
    return np.stack([kin(qi, jacobian=False)[0] for qi in q], axis=1)
