"""The neural-network method (paper, sec. 3.3) and pinleg's hybrid ``nn+lmdls``.

The paper's network maps a tip position (x_d, y_d) to q = (theta1, theta2, theta3): a multilayer perceptron with
2 inputs, one hidden layer of 10 sigmoid units and 3 linear outputs,

    q = W2 s(W1 u + b1) + b2,   s(z) = 1 / (1 + exp(-z)),

with u the standardised target and q de-standardised (per-column mean and standard deviation of the training
set). It is trained on the 127,282 Monte Carlo samples of the workspace (eq. 2, :func:`~pinleg.sample_workspace`),
split 70/15/15 into training, validation and test sets by a seeded permutation (sec. 4).

Choices the paper leaves open (see docs/methods-learned.md):

- training set (option ``training``): ``"uniform"`` is the paper's: uniformly drawn angles and their FK. The leg
  is redundant (3 joints, 2 coordinates), so one target is reached by a whole curve of postures and the network
  learns their average, which in general does not reach the target. ``"analytical"`` gives each target one answer:
  the comfort-resolved analytical solution (``make_solver(leg, "analytical").solve_many`` on the workspace
  points), a function the network can fit.
- training algorithm: scikit-learn's ``MLPRegressor(hidden_layer_sizes=(10,), activation="logistic",
  solver="lbfgs")`` (full-batch quasi-Newton, the closest scikit-learn has to the Levenberg-Marquardt training
  usual for such small networks), ``max_iter`` iterations (500), ``random_state=seed``; the validation set is
  reported, not used for early stopping (L-BFGS is full batch).
- outputs are clipped into the joint limits, so every answer respects them.
- inference is one batched forward pass: ``solve_many`` and ``solve_sequence`` (a trajectory's samples are
  independent for the network; ``q0`` is ignored).

Cache: the trained weights are stored as ``nn-<training>-<key>.npz`` (plain arrays, no pickle: loading runs no
code) in ``cache_dir`` (default: ``$PINLEG_CACHE_DIR`` or ``~/.cache/pinleg``), written atomically
(:func:`pinleg.io.atomic.write_atomic`). The key hashes the chain (joint types, axes, placements, limits, comfort zones,
tip frame), the training options, the seed and the scikit-learn version, so another model or other options train
their own file; a file that cannot be read, or whose stored key does not match its name, raises
:class:`~pinleg.errors.CacheError` naming it (delete it to retrain).

``nn+lmdls``: the network's guess refined by the damped least-squares batch core
(:meth:`LMDLSSolver.refine_many <pinleg.solvers.lmdls.LMDLSSolver.refine_many>`): network speed, solver accuracy.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sklearn
from scipy.special import expit
from threadpoolctl import threadpool_limits

from ..analysis.workspace import PAPER_WORKSPACE_SAMPLES, sample_workspace
from ..errors import CacheError, OptionError, TargetError
from ..io.atomic import write_atomic
from ..kernels.mlp import Weights, forward_into
from ..kernels.planar import bound
from . import register
from ._common import clip
from .base import RawBatch, StopReason, Task
from .batch import BatchSolver
from .options import SolverOptions, choice, flag, folder, integer, real

#: Bump when the file layout or the training recipe changes: old files are then ignored (another key).
#: 2: the analytical training set comes from the exact-interval comfort search (some targets get a better optimum).
CACHE_FORMAT = 2
TRAININGS = ("uniform", "analytical")
#: Train/validation/test shares of the samples (sec. 4).
SPLIT = (0.70, 0.15, 0.15)


def default_cache_dir() -> Path:
    """``$PINLEG_CACHE_DIR`` if set, else ``~/.cache/pinleg``."""
    env = os.environ.get("PINLEG_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "pinleg"


def model_fingerprint(leg) -> dict:
    """What the kinematics and comfort zones of a chain depend on, as JSON-able lists (for the cache key)."""
    m = leg.model
    joints = []
    for j in range(1, m.njoints):
        jm = m.joints[j]
        axis = np.array(jm.extract().axis).tolist() if jm.shortname() == "JointModelRevoluteUnaligned" else None
        joints.append({"type": jm.shortname(), "axis": axis, "parent": int(m.parents[j]),
                       "placement": np.asarray(m.jointPlacements[j].homogeneous).round(12).tolist()})
    frame = m.frames[leg.tip_id]
    return {"joints": joints, "tip": leg.tip, "tip_joint": int(frame.parentJoint),
            "tip_placement": np.asarray(frame.placement.homogeneous).round(12).tolist(),
            "lower": leg.lower.round(12).tolist(), "upper": leg.upper.round(12).tolist(),
            "comfort": [leg.comfort_lower.round(12).tolist(), leg.comfort_upper.round(12).tolist()]}


def split_indices(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A seeded permutation of range(n) cut 70/15/15 into (train, validation, test) indices."""
    idx = np.random.default_rng(seed).permutation(n)
    n_train, n_val = int(round(SPLIT[0] * n)), int(round(SPLIT[1] * n))
    return idx[:n_train], idx[n_train:n_train + n_val], idx[n_train + n_val:]


class _Network:
    """A trained 2-10-3 (or d-h-nq) perceptron as plain arrays, evaluated with numpy (one batched pass)."""

    ARRAYS = ("w1", "b1", "w2", "b2", "x_mean", "x_scale", "y_mean", "y_scale")
    w1: np.ndarray        # (d, h) input weights
    b1: np.ndarray        # (h,) hidden biases
    w2: np.ndarray        # (h, nq) output weights
    b2: np.ndarray        # (nq,) output biases
    x_mean: np.ndarray    # (d,) target standardisation [m]
    x_scale: np.ndarray   # (d,) [m]
    y_mean: np.ndarray    # (nq,) joint-angle standardisation [rad]
    y_scale: np.ndarray   # (nq,) [rad]

    def __init__(self, **arrays):
        for k in self.ARRAYS:
            setattr(self, k, np.ascontiguousarray(arrays[k], dtype=float))
        self._weights: tuple | None = None   # (the limits' bytes, the kernel's Weights, forward_into bound to them)

    def predict(self, targets: np.ndarray) -> np.ndarray:
        """q (N, nq) = de-standardised W2 s(W1 u + b1) + b2 for targets (N, d): the numpy form, the reference of
        :meth:`predict_clipped`."""
        u = (targets - self.x_mean) / self.x_scale
        return (expit(u @ self.w1 + self.b1) @ self.w2 + self.b2) * self.y_scale + self.y_mean

    def predict_clipped(self, targets: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
        """:meth:`predict` clipped into [lower, upper], for contiguous float targets (N, d): one compiled call
        (:func:`pinleg.kernels.mlp.forward_into`)."""
        out = np.empty((len(targets), len(self.b2)))
        key = (np.asarray(lower, dtype=float).tobytes(), np.asarray(upper, dtype=float).tobytes())
        if self._weights is None or self._weights[0] != key:   # the record made once per pair of limits
            weights = Weights(self.w1, self.b1, self.w2, self.b2, self.x_mean, self.x_scale, self.y_mean,
                              self.y_scale, np.ascontiguousarray(lower, dtype=float),
                              np.ascontiguousarray(upper, dtype=float))
            self._weights = (key, weights, bound(forward_into, targets, weights, out))
        _, weights, forward = self._weights
        forward(targets, weights, out)
        return out

    def to_bytes(self, meta: dict) -> bytes:
        buf = io.BytesIO()
        np.savez(buf, meta=np.array(json.dumps(meta)), **{k: getattr(self, k) for k in self.ARRAYS})
        return buf.getvalue()


@dataclass(frozen=True)
class NNOptions(SolverOptions):
    """Options of ``nn`` (see :class:`NNSolver`)."""

    tol: float = real(1e-3, above=0.0, unit="m", doc="success threshold on the tip error of the network's answer")
    max_iterations: int = integer(1, minimum=1, doc="one forward pass; kept for the common interface")
    training: str = choice("uniform", TRAININGS)
    samples: int = integer(PAPER_WORKSPACE_SAMPLES, minimum=20)
    seed: int = integer(0, minimum=0)
    hidden: int = integer(10, minimum=1)
    max_iter: int = integer(500, minimum=1, doc="L-BFGS iterations")
    cache_dir: Path | None = folder(None)
    cache: bool = flag(True)


@dataclass(frozen=True)
class NNLMDLSOptions(NNOptions):
    """Options of ``nn+lmdls``: those of ``nn`` (training "analytical" by default), with the refinement's
    ``tol``, ``max_iterations`` (LMDLS steps per start) and ``restarts``."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(100, minimum=1)
    training: str = choice("analytical", TRAININGS)
    restarts: int = integer(10, minimum=0)


@register
class NNSolver(BatchSolver):
    """The paper's MLP (2 inputs, 10 logistic hidden units, 3 linear outputs) trained once per model and cached.

    Options: ``tol`` (m, 1e-3: success threshold on the tip error of the network's answer), ``max_iterations``
    (1: one forward pass; kept for the common interface), ``training`` ("uniform", the paper's, or "analytical"),
    ``samples`` (127282, the paper's Monte Carlo count), ``seed`` (0: workspace draw, split and weight
    initialisation), ``hidden`` (10), ``max_iter`` (500 L-BFGS iterations), ``cache_dir`` (None: the default
    directory), ``cache`` (True; False trains in memory without reading or writing files).

    After construction: ``setup_time_s`` (training or loading, s), ``training_time_s`` (fitting time when it
    trained, including the analytical training set's generation; 0.0 when loaded), ``trained`` (bool),
    ``cache_path``, ``report`` (validation/test RMSE of the angles in rad and of the tip in m, sample counts).
    """

    name = "nn"
    respects_limits = True
    Options = NNOptions
    options: NNOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        o = self.options
        self.dim = 2 if leg.plane is not None else 3
        if self.options.training == "analytical" and not leg.planar:
            raise OptionError("training='analytical' needs a planar 3R chain (the analytical method's)")
        self.cache_dir = o.cache_dir if o.cache_dir is not None else default_cache_dir()
        if o.cache and self.cache_dir.exists() and not self.cache_dir.is_dir():
            raise OptionError(f"cache_dir {self.cache_dir} is not a folder")
        self.key = self._key()
        self.cache_path = self.cache_dir / f"nn-{self.options.training}-{self.key[:16]}.npz" if o.cache else None
        self.trained, self.training_time_s = False, 0.0
        t0 = time.perf_counter()
        if self.cache_path is not None and self.cache_path.exists():
            self.network, self.report = self._load(self.cache_path)
        else:
            t_train = time.perf_counter()
            self.network, self.report = self._train()
            self.training_time_s = time.perf_counter() - t_train
            self.trained = True
            if self.cache_path is not None:
                meta = {"key": self.key, "report": self.report, "training_time_s": self.training_time_s}
                try:
                    write_atomic(self.cache_path, self.network.to_bytes(meta))
                except OSError as exc:
                    raise CacheError(f"cannot write the network cache {self.cache_path}: {exc.strerror or exc}; "
                                     "give another cache_dir (or cache=False)") from None
        self._limits = (np.ascontiguousarray(leg.lower, dtype=float), np.ascontiguousarray(leg.upper, dtype=float))
        self.predict(np.zeros((1, self.dim)))      # compiles (or loads) the forward pass, outside any timed call
        self.setup_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ training and cache
    def _key(self) -> str:
        o = self.options
        spec = {"format": CACHE_FORMAT, "model": model_fingerprint(self.leg), "training": o.training,
                "samples": o.samples, "seed": o.seed, "hidden": o.hidden, "max_iter": o.max_iter,
                "dim": self.dim, "solver": "lbfgs", "activation": "logistic", "split": SPLIT,
                "sklearn": sklearn.__version__}
        return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()

    def _data(self):
        """Targets (n, d) and joint answers (n, nq): eq. 2's uniform draw and its FK, or, for "analytical", the
        comfort-resolved analytical solution of each drawn target (failed rows dropped)."""
        leg = self.leg
        if self.dim == 2:
            ws = sample_workspace(leg, self.options.samples, self.options.seed)  # eq. 2
            q, x = ws.q, ws.points
        else:  # a chain that is not planar: the same draw, 3-D tip positions
            q = leg.random_configurations(self.options.samples, seed=self.options.seed)
            x = leg.position(q)
        if self.options.training == "analytical":
            from . import make_solver

            res = make_solver(leg, "analytical").solve_many(x)
            keep = np.asarray(res.success, dtype=bool)
            x, q = x[keep], np.asarray(res.q)[keep]
        return x, q

    def _train(self):
        from sklearn.neural_network import MLPRegressor
        from sklearn.preprocessing import StandardScaler

        t0 = time.perf_counter()
        x, q = self._data()
        data_s = time.perf_counter() - t0
        train, val, test = split_indices(len(x), self.options.seed)
        xs, ys = StandardScaler().fit(x[train]), StandardScaler().fit(q[train])
        mlp = MLPRegressor(hidden_layer_sizes=(self.options.hidden,), activation="logistic", solver="lbfgs",
                           max_iter=self.options.max_iter, random_state=self.options.seed)
        t0 = time.perf_counter()
        # L-BFGS stopping at max_iter is the documented budget, not a failure. One BLAS thread: the products of
        # this small network are too thin to share out (two threads fit ~2x slower on 2 cores; same weights)
        with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
            warnings.simplefilter("ignore")
            mlp.fit(xs.transform(x[train]), ys.transform(q[train]))
        fit_s = time.perf_counter() - t0
        net = _Network(w1=mlp.coefs_[0], b1=mlp.intercepts_[0], w2=mlp.coefs_[1], b2=mlp.intercepts_[1],
                       x_mean=xs.mean_, x_scale=xs.scale_, y_mean=ys.mean_, y_scale=ys.scale_)
        report = {"samples": int(len(x)), "train": int(len(train)), "validation": int(len(val)),
                  "test": int(len(test)), "iterations": int(mlp.n_iter_), "data_time_s": data_s,
                  "fit_time_s": fit_s}
        for name, idx in (("validation", val), ("test", test)):
            qp = clip(self.leg, net.predict(x[idx]))
            tip = (self.leg.fk(qp) if self.dim == 2 else self.leg.position(qp)) - x[idx]
            report[f"{name}_angle_rmse_rad"] = float(np.sqrt(np.mean((qp - q[idx]) ** 2)))
            report[f"{name}_angle_rmse_per_joint_rad"] = np.sqrt(np.mean((qp - q[idx]) ** 2, axis=0)).tolist()
            report[f"{name}_tip_rmse_m"] = float(np.sqrt(np.mean(np.sum(tip**2, axis=1))))
        return net, report

    def _load(self, path: Path):
        fix = f"delete {path} to retrain"
        try:
            with np.load(path, allow_pickle=False) as f:
                meta = json.loads(str(f["meta"]))
                arrays = {k: f[k] for k in _Network.ARRAYS}
        except Exception as exc:  # truncated zip, missing array, bad JSON: all mean the file is unusable
            raise CacheError(f"cached network {path} is corrupt ({type(exc).__name__}: {exc}); {fix}") from None
        if not isinstance(meta, dict) or meta.get("key") != self.key:
            raise CacheError(f"cached network {path} belongs to another model or other training options "
                             f"(its key does not match); {fix}")
        net = _Network(**arrays)
        if net.w1.shape != (self.dim, self.options.hidden) or net.w2.shape != (self.options.hidden, self.leg.nq):
            raise CacheError(f"cached network {path} has the wrong layer shapes {net.w1.shape}, {net.w2.shape}; "
                             f"{fix}")
        return net, dict(meta.get("report", {}))

    # ------------------------------------------------------------------ inference
    def predict(self, targets) -> np.ndarray:
        """The network's joint angles (N, nq), clipped into the limits, for targets (N, d) (or one (d,)); targets
        of another shape, a :class:`TargetError` (the compiled pass would read past the first layer)."""
        targets = np.asarray(targets, dtype=float)
        if targets.ndim == 1:
            targets = targets[None]
        if targets.ndim != 2 or targets.shape[1] != self.dim:
            raise TargetError(f"the {self.name} network maps {self.dim}-D targets (N, {self.dim}); got shape "
                              f"{targets.shape}")
        if not targets.flags.c_contiguous:
            targets = np.ascontiguousarray(targets)
        return self.network.predict_clipped(targets, self._limits[0], self._limits[1])

    def _check_dim(self, task: Task):
        if task.dim != self.dim:
            raise TargetError(f"the {self.name} network maps {self.dim}-D targets; got {task.dim}-D ones")

    def _solve_batch(self, task, targets, q0):
        self._check_dim(task)
        q = self.predict(targets)
        ok = (task.error(q, targets) <= self.tol).tolist()
        reasons = [StopReason.CONVERGED if e else StopReason.NETWORK_ABOVE_TOL for e in ok]
        return RawBatch(q, np.ones(len(q), dtype=int), reasons)

    def _solve_path(self, task, targets, q0):
        """A trajectory's samples are independent for the network: one batched pass (q0 is not used)."""
        return self._solve_batch(task, targets, None)


@register
class NNLMDLSSolver(NNSolver):
    """The network's guess refined by damped least squares (``LMDLSSolver.refine_many``) to the LMDLS tolerance.

    Options: those of ``nn`` (training default "analytical", the better guess on the paper trajectory, see
    docs/methods.md), ``tol`` (1e-10 m), ``max_iterations`` (100 LMDLS steps per start) and ``restarts`` (10) of
    the refinement. ``extra`` is empty; ``iterations`` counts the LMDLS steps.
    """

    name = "nn+lmdls"
    Options = NNLMDLSOptions
    options: NNLMDLSOptions

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        from .lmdls import LMDLSSolver

        self.refiner = LMDLSSolver(leg, tol=self.tol, max_iterations=self.max_iterations,
                                   restarts=self.options.restarts, seed=self.options.seed)

    def _solve_batch(self, task, targets, q0):
        """Every target from the network's guess (inside the limits), refined by the LMDLS batch core
        (:meth:`LMDLSSolver.refine_batch <pinleg.solvers.lmdls.LMDLSSolver.refine_batch>`)."""
        self._check_dim(task)
        raw = self.refiner.refine_batch(task, targets, self.predict(targets))
        return RawBatch(raw.q, raw.iterations, raw.reasons)
