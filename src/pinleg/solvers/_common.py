"""Pieces the IK methods share: clipping into the limits, the per-joint damping of the LMDLS method, the log barrier
and comfort costs with their derivatives, planar 2-D rotations, bounded least squares and seeded restarts."""

from __future__ import annotations

import cmath
import math

import numpy as np

from ..comfort import barrier
from ..errors import ModelError
from ..leg import Leg, cos_sin

TWO_PI = 2.0 * np.pi


# ---------------------------------------------------------------------------------------------- joint space
def clip(leg: Leg, q: np.ndarray) -> np.ndarray:
    """q projected into the box [lower, upper] (eq. 2's range of motion), any leading shape."""
    return np.clip(q, leg.lower, leg.upper)


def normalised_offset(leg: Leg, q: np.ndarray) -> np.ndarray:
    """2 (q - q_c) / (q_max - q_min) per joint, with q_c the comfort centre (eq. 3): 0 at the centre, about
    +-1 at the limits."""
    return 2.0 * (q - leg.comfort_centre) / (leg.upper - leg.lower)


def damping(leg: Leg, q: np.ndarray, a: float, b: float, floor: float) -> np.ndarray:
    """Per-joint damping of the LMDLS method, the diagonal of D(lambda):
    lambda_i = a |2 (q_i - q_c,i) / (q_max,i - q_min,i)|^b + floor.

    The paper's lambda = a (2 (q - q_c) / (q_max - q_min))^b is negative or complex for q < q_c unless b is an
    even integer: the correction (docs/paper-errata.md) takes the magnitude and keeps a floor > 0 so that
    J^T J + D stays invertible for a redundant chain (J^T J is singular for J in R^(2x3))."""
    return a * np.abs(normalised_offset(leg, q)) ** b + floor


def posture_cost(leg: Leg, q: np.ndarray) -> np.ndarray:
    """The analytical method's comfort objective, (...,) for q (..., nq):
    C(q) = b(q) + sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2,
    the log barrier b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) of comfort.py (+inf at or beyond a
    limit) plus the squared distance to the comfort centre (eq. 3) normalised by each joint's range."""
    q = np.asarray(q, dtype=float)
    flat = q.reshape(-1, leg.nq)
    cost = barrier(leg, flat) + np.sum(normalised_offset(leg, flat) ** 2, axis=-1)
    return cost.reshape(q.shape[:-1])


def interior(leg: Leg, q: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """q clipped ``margin`` rad inside the limits, where the log barrier is finite."""
    return np.clip(q, leg.lower + margin, leg.upper - margin)


def log_barrier(leg: Leg, q: np.ndarray) -> np.ndarray:
    """b(q) = -sum_i (log(q_max,i - q_i) + log(q_i - q_min,i)) (the paper's eq. 28, docs/paper-errata.md)."""
    return barrier(leg, q)


def log_barrier_grad(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Gradient of b: 1 / (q_max - q) - 1 / (q - q_min) per joint."""
    q = np.asarray(q, dtype=float)
    return 1.0 / (leg.upper - q) - 1.0 / (q - leg.lower)


def log_barrier_hess(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Hessian of b (diagonal): diag(1 / (q_max - q)^2 + 1 / (q - q_min)^2)."""
    q = np.asarray(q, dtype=float)
    return np.diag(1.0 / (leg.upper - q) ** 2 + 1.0 / (q - leg.lower) ** 2)


def comfort_cost(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Squared range-scaled distance to the comfort centre (eq. 3): sum_i (2 (q_i - q_c,i) / (q_max,i - q_min,i))^2,
    (...,) for q (..., nq). Smooth and bounded on the box."""
    return np.sum(normalised_offset(leg, np.asarray(q, dtype=float)) ** 2, axis=-1)


def comfort_grad(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Gradient of :func:`comfort_cost`: 8 (q - q_c) / (q_max - q_min)^2."""
    return 8.0 * (np.asarray(q, dtype=float) - leg.comfort_centre) / (leg.upper - leg.lower) ** 2


def comfort_hess(leg: Leg, q: np.ndarray) -> np.ndarray:
    """Hessian of :func:`comfort_cost` (constant, diagonal): diag(8 / (q_max - q_min)^2)."""
    return np.diag(8.0 / (leg.upper - leg.lower) ** 2)


def task_hessian_dot(task, q: np.ndarray, v: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """sum_k v_k d^2 f_k / dq^2 at q, (nq, nq): central differences of the analytic (Pinocchio) Jacobian,
    column i = (J(q + h e_i) - J(q - h e_i))^T v / (2 h), symmetrised."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    nq = q.shape[0]
    steps = np.eye(nq) * h
    jp = task.jacobian(q[None, :] + steps)  # (nq, d, nq)
    jm = task.jacobian(q[None, :] - steps)
    cols = np.einsum("idj,d->ji", jp - jm, v) / (2 * h)
    return (cols + cols.T) / 2


def bounded_least_squares(task, target: np.ndarray, q0: np.ndarray) -> tuple[np.ndarray, int]:
    """The closest posture inside the limits: min ||FK(q) - target||^2 s.t. q_min <= q <= q_max by scipy's
    ``least_squares`` (trust-region reflective) with the Pinocchio Jacobian, from q0. Returns (q, nfev)."""
    from scipy.optimize import least_squares  # imported by the methods that use it, not with every solver

    leg = task.leg
    fit = least_squares(lambda q: task.fk(q) - target, clip(leg, q0), jac=lambda q: task.jacobian(q),
                        bounds=(leg.lower, leg.upper), xtol=1e-15, ftol=1e-15, gtol=1e-15, method="trf")
    return clip(leg, fit.x), int(fit.nfev)


def wrap_near(q: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """q + 2 pi k, the representative of each angle closest to ``centre`` (in [centre - pi, centre + pi))."""
    return centre + np.mod(q - centre + np.pi, TWO_PI) - np.pi


# ---------------------------------------------------------------------------------------------- the plane
def perp(u: np.ndarray) -> np.ndarray:
    """u turned by +90 degrees in the plane: (-u_y, u_x); the derivative of R(theta) u."""
    return np.stack([-u[..., 1], u[..., 0]], axis=-1)


def polar(angle: np.ndarray, length=1.0) -> np.ndarray:
    """length (cos angle, sin angle): R(angle) applied to (length, 0), shape (..., 2)."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([length * np.cos(angle), length * np.sin(angle)], axis=-1)


def planar_levers(signs: np.ndarray, jac: np.ndarray) -> np.ndarray:
    """Vectors from each joint to the tip, (N, nq, 2), read off the planar Jacobian (N, 2, nq): for a joint
    turning about s_j n (``signs`` s_j = +-1, :attr:`Leg.planar_parameters`), column j is s_j perp(r_j), so
    r_j = -s_j perp(J_j)."""
    cols = np.swapaxes(jac, 1, 2)  # (N, nq, 2)
    return -signs[None, :, None] * perp(cols)


# ---------------------------------------------------------------------------------------------- fast kernels
class PlanarChain:
    """Kinematics of a serial planar chain (joint j's parent is joint j - 1, the tip on the last joint) read from
    the Pinocchio model's joint placements (:attr:`Leg.planar_parameters`), without Pinocchio in the loop.

    With absolute angles A_j = A_(j-1) + angles_j + s_j q_j (A_0 = 0) and positions p_1 = offsets_1,
    p_j = p_(j-1) + R(A_(j-1)) offsets_j, the tip is t = p_nq + R(A_nq) tip_offset (eq. 1 for the reference leg)
    and column j of the Jacobian is s_j perp(t - p_j), the sagittal rows of ``pin.computeFrameJacobian``
    (LOCAL_WORLD_ALIGNED). :meth:`kin` works on Python floats (one target, ~1 us), :meth:`kin_batch` on numpy
    arrays of shape (nq, N) (joint-major: each joint's row is contiguous). Both are tested equal to Pinocchio.
    """

    def __init__(self, params: dict):
        self.nq = len(params["signs"])
        self.signs = [float(v) for v in params["signs"]]
        self.angles = [float(v) for v in params["angles"]]
        self.offsets = [complex(float(x), float(y)) for x, y in params["offsets"]]
        self.tip_offset = complex(float(params["tip_offset"][0]), float(params["tip_offset"][1]))
        self._s = np.array(self.signs)[:, None]

    @classmethod
    def of(cls, leg: Leg) -> PlanarChain | None:
        """The chain's kernel, or None where it does not apply (not planar, or not a serial chain to the tip)."""
        p = leg.planar_parameters
        if p is None or list(p["parents"]) != list(range(leg.nq)) or p["tip_joint"] != leg.nq:
            return None
        return cls(p)

    def kin(self, q) -> tuple[float, float, list, list]:
        """Tip (x, y) and the Jacobian's rows (jx, jy) (lists of nq floats) for q, a sequence of nq floats."""
        rect = cmath.rect
        offs, angles, signs = self.offsets, self.angles, self.signs
        z = offs[0]
        joints = [z]
        a = angles[0] + signs[0] * q[0]
        for j in range(1, self.nq):
            z = z + rect(1.0, a) * offs[j]
            joints.append(z)
            a = a + angles[j] + signs[j] * q[j]
        tip = z + rect(1.0, a) * self.tip_offset
        jx = [-s * (tip.imag - p.imag) for s, p in zip(signs, joints)]
        jy = [s * (tip.real - p.real) for s, p in zip(signs, joints)]
        return tip.real, tip.imag, jx, jy

    def kin_lines(self, q: list, out: str, indent: str = "    ") -> list:
        """Python source lines computing the joint positions ``{out}x{j}``, ``{out}y{j}`` (j = 0..nq-1) and the tip
        ``{out}x{nq}``, ``{out}y{nq}`` from the variables named ``q``, the model's constants as exact literals; the
        operations of :meth:`kin_batch` in its order (terms that are exactly zero or a factor +-1 are dropped, which
        changes no bit). Used to build unrolled one-target kernels."""
        lit, n, lines = _literal, self.nq, []

        def angle(prev, j):  # prev + angles_j + s_j q_j; x + 0.0 and x + (-y) are exactly x and x - y
            base = " + ".join(([prev] if prev else []) + ([lit(self.angles[j])] if self.angles[j] else []))
            if not base:
                return q[j] if self.signs[j] > 0 else f"(-{q[j]})"
            return f"{base} {'+' if self.signs[j] > 0 else '-'} {q[j]}"

        def rot(c, s, v):
            re = f"{c} * {lit(v.real)}" + (f" - {s} * {lit(v.imag)}" if v.imag else "")
            im = f"{s} * {lit(v.real)}" + (f" + {c} * {lit(v.imag)}" if v.imag else "")
            return (re, im) if v.real else ((f"-{s} * {lit(v.imag)}", f"{c} * {lit(v.imag)}") if v.imag
                                             else ("0.0", "0.0"))

        lines.append(f"{out}x0 = {lit(self.offsets[0].real)}")
        lines.append(f"{out}y0 = {lit(self.offsets[0].imag)}")
        lines.append(f"{out}a = {angle('', 0)}")
        for j in range(1, n + 1):
            re, im = rot(f"{out}c", f"{out}s", self.offsets[j] if j < n else self.tip_offset)
            lines += [f"{out}c = cos({out}a)", f"{out}s = sin({out}a)",
                      f"{out}x{j} = {out}x{j - 1} + ({re})", f"{out}y{j} = {out}y{j - 1} + ({im})"]
            if j < n:
                lines.append(f"{out}a = {angle(out + 'a', j)}")
        return [indent + ln for ln in lines]

    def jac_lines(self, out: str, indent: str = "    ") -> list:
        """Source lines for the Jacobian's rows ``{out}jx{j}``, ``{out}jy{j}`` from :meth:`kin_lines`'s variables."""
        n = self.nq
        lines = []
        for j in range(n):
            sx, sy = ("-", "") if self.signs[j] > 0 else ("", "-")
            lines.append(f"{indent}{out}jx{j} = {sx}({out}y{n} - {out}y{j})")
            lines.append(f"{indent}{out}jy{j} = {sy}({out}x{n} - {out}x{j})")
        return lines

    def compile_kin(self):
        """``kin(q) -> (x, y, jx, jy)`` built from :meth:`kin_lines` (tip and Jacobian rows as tuples)."""
        n = self.nq
        qs = [f"q{j}" for j in range(n)]
        src = [f"def kin(q):\n    {', '.join(qs)}, = q"] + self.kin_lines(qs, "") + self.jac_lines("")
        src.append(f"    return x{n}, y{n}, ({', '.join(f'jx{j}' for j in range(n))},), "
                   f"({', '.join(f'jy{j}' for j in range(n))},)")
        return compile_source("\n".join(src), "kin")

    def kin_batch(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tips (2, N) and Jacobians (2, nq, N) for q of shape (nq, N) (the operations of :meth:`kin_lines`)."""
        n, nq = q.shape[1], self.nq
        pos = np.empty((2, nq, n))                 # joint positions, then overwritten by the Jacobian
        tip = np.empty((2, n))
        pos[0, 0], pos[1, 0] = self.offsets[0].real, self.offsets[0].imag
        a = self.angles[0] + self.signs[0] * q[0]
        for j in range(1, nq + 1):
            c, s = cos_sin(a)
            o = self.offsets[j] if j < nq else self.tip_offset
            x, y = (pos[0, j], pos[1, j]) if j < nq else (tip[0], tip[1])
            np.add(pos[0, j - 1], c * o.real - s * o.imag, out=x)
            np.add(pos[1, j - 1], s * o.real + c * o.imag, out=y)
            if j < nq:
                a = a + self.angles[j] + self.signs[j] * q[j]
        # column j: s_j perp(tip - p_j) = s_j (-(ty - y_j), tx - x_j)
        np.subtract(tip[1], pos[1], out=pos[1])
        np.subtract(tip[0], pos[0], out=pos[0])
        jac = pos[::-1]
        jac[0] *= -self._s
        jac[1] *= self._s
        return tip, np.ascontiguousarray(jac)


def _literal(x) -> str:
    """A float as Python source that reads back bit for bit (or a ModelError for a value that is not finite)."""
    x = float(x)
    if not math.isfinite(x):
        raise ModelError(f"planar kernel: non-finite model constant {x}")
    return repr(x)


def compile_source(source: str, name: str, **scope):
    """The function ``name`` defined by generated ``source`` (pinleg's own unrolled kernels, built from model
    constants by :class:`PlanarChain`; never user text), with math's cos, sin and sqrt in scope."""
    env = {"cos": math.cos, "sin": math.sin, "sqrt": math.sqrt, **scope}
    exec(compile(source + "\n", f"<pinleg kernel {name}>", "exec"), env)  # noqa: S102
    return env[name]


def dls_step(jac: np.ndarray, w: np.ndarray, e: np.ndarray) -> np.ndarray:
    """The damped least-squares step dq = (J^T J + D)^-1 J^T e in its task-space form
    dq = W J^T (J W J^T + I)^-1 e, W = D^-1 (push-through identity: (J^T J + D) W J^T = J^T (J W J^T + I)); a frozen
    joint has W_jj = 0 (its column drops out, dq_j = 0). Joint-major arrays: jac (d, nq, N), w (nq, N), e (d, N);
    returns dq (nq, N). For d = 2 the 2x2 system is solved in closed form."""
    if jac.shape[0] == 2:
        jx, jy = jac[0], jac[1]
        wx, wy = w * jx, w * jy
        a11 = 1.0 + np.einsum("ij,ij->j", wx, jx)       # sums over the joints in order, without temporaries
        a12 = np.einsum("ij,ij->j", wx, jy)
        a22 = 1.0 + np.einsum("ij,ij->j", wy, jy)
        det = a11 * a22 - a12 * a12
        v1 = (a22 * e[0] - a12 * e[1]) / det
        v2 = (a11 * e[1] - a12 * e[0]) / det
        return wx * v1 + wy * v2
    jw = jac * w[None]
    a = np.einsum("inm,jnm->mij", jw, jac) + np.eye(jac.shape[0])
    v = np.linalg.solve(a, e.T[..., None])[..., 0]
    return np.einsum("inm,mi->nm", jw, v)


def dls_step_1(jx: list, jy: list, w: list, ex: float, ey: float) -> list:
    """:func:`dls_step` for one 2-D target on Python floats (the same operations in the same order)."""
    wx = [a * b for a, b in zip(w, jx)]
    wy = [a * b for a, b in zip(w, jy)]
    a11 = 1.0 + sum([a * b for a, b in zip(wx, jx)])
    a12 = sum([a * b for a, b in zip(wx, jy)])
    a22 = 1.0 + sum([a * b for a, b in zip(wy, jy)])
    det = a11 * a22 - a12 * a12
    v1 = (a22 * ex - a12 * ey) / det
    v2 = (a11 * ey - a12 * ex) / det
    return [a * v1 + b * v2 for a, b in zip(wx, wy)]


# ---------------------------------------------------------------------------------------------- restarts
class Restarts:
    """Deterministic seeded restarts for iterative methods stepping a batch: the k-th restart of every target
    starts from the k-th of ``count`` configurations drawn uniformly inside the limits (eq. 2) with ``seed``, so a
    target gets the same restarts alone or in a batch. Keeps the best (lowest-error) posture seen per target."""

    def __init__(self, leg: Leg, q: np.ndarray, error: np.ndarray, count: int, seed: int):
        self.starts = leg.random_configurations(count, seed=seed) if count else np.empty((0, leg.nq))
        self.used = np.zeros(len(q), dtype=int)
        self.best_q, self.best_error = q.copy(), error.copy()

    def record(self, idx: np.ndarray, q: np.ndarray, error: np.ndarray) -> None:
        """Remember q (len(idx), nq) of targets idx where it beats their best error."""
        better = error < self.best_error[idx]
        self.best_q[idx[better]], self.best_error[idx[better]] = q[better], error[better]

    def take(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Of the targets idx, those with a restart left, and their new starts (consumes one restart each)."""
        left = idx[self.used[idx] < len(self.starts)]
        starts = self.starts[self.used[left]]
        self.used[left] += 1
        return left, starts
