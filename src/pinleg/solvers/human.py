"""The ``human`` method: among the exact postures reaching each target, the one closest to how people walk.

The leg is redundant: a toe target E is reached by a one-parameter family of postures, the closed form
q(phi, b) of the analytical method (eqs. 8-15) for foot angles phi and knee branches b = +-1. ``human`` picks
from that family with a prior learned from recorded gait (:mod:`pinleg.motion.gait`):

1. features, all positions normalised by the leg length L = l1 + l2 (thigh + shank) relative to the hip, so they
   do not depend on the subject's size, the sample rate or the walking speed's timing:

   - ``solve`` / ``solve_many`` (independent targets): the position u = (E - H) / L alone;
   - ``solve_trajectory``: u, the path around it in arc length: u(s + d) - u(s) for arc-length offsets
     d in :data:`ARC_OFFSETS` (units of L; s the path's own arc length, linear interpolation between samples),
     and the path's extent (its range in each coordinate, the size of the stride).
     A path whose ends meet (closer than :data:`CLOSED_GAP` L) is a closed cycle and wraps around; an open
     path is clamped at its ends. Nothing depends on the number of samples or on time stamps;
2. the prior: an ensemble of small multilayer perceptrons (scikit-learn's ``MLPRegressor``, ReLU) mapping the
   features to the whole posture q_hat = (hip, knee, ankle), its weights stored as plain arrays
   (models/human_prior.npz, no pickle) and evaluated here with numpy;
3. away from what it learned, the comfortable posture: with d the distance of the standardised features to the
   nearest of the stored training features, the prediction is blended towards the analytical method's comfort
   solution q_c (its solve with the foot angle chosen by comfort): q_ref = (1 - a) q_hat + a q_c with
   a = clip((D - d_in) / (d_out - d_in), 0, 1); D = d for independent targets, D = max(median of d over
   :data:`FRAME_SAMPLES` samples spread evenly along the path, d / :data:`LOCAL_FACTOR`) for a path (a path is
   judged as a whole: a short unusual stretch of a walk keeps the learned posture, a circle gets comfort).
   Before that, a path far from the training data is tried rotated about the hip (:data:`ROTATIONS_DEG`): a
   rotation by delta is exactly the hip angle plus delta, so a walk in a frame beyond the training's hip shifts
   (a pelvis tilted further) is predicted in the rotation nearest the training data and rotated back, instead of
   falling back to comfort;
4. the exact answer: argmin over phi and b of sum_j w_j (q_j(phi, b) - q_ref,j)^2 (:data:`WEIGHTS`) among the
   closed-form postures inside the joint limits, a 1-D minimisation by nested grids (``grid`` foot angles over
   the limits' range for both branches, then :data:`REFINE_POINTS` around the best of the last level, on its
   branch, ``max_iterations`` levels in all: ~2e-6 rad). Every returned posture is a closed form: exact to
   rounding (~1e-15 m). A target with no in-limit closed form gets the analytical method's answer (its closest
   posture in the limits and ``success=False``).

The training set (:func:`training_set`): each recorded cycle on the reference leg, with the hip angle shifted by
the pelvis tilt range (:data:`HIP_SHIFTS_DEG`: both frames of the hip angle, pelvis and laboratory vertical, and
between), the joints' excursions about their cycle mean scaled (:data:`AMPLITUDE_RANGES`) and changed as walking
at another speed changes them (:data:`SPEED_RANGE`, :data:`pinleg.motion.gait.SPEED_MODEL`: the hip and ankle ranges,
the knee's stance and swing flexion each by its own ratio), as closed cycles and as open stretches of the cycle; in
the fit every walker weighs the same, however many cycles it has (scikit-learn's sample weights).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import OptionError, TargetError
from ..kernels import human as human_kernel
from . import register
from ._common import TWO_PI
from .analytical import AnalyticalSolver
from .base import RawBatch, StopReason, Task
from .batch import BatchSolver
from .options import SolverOptions, file, flag, integer, real

#: Arc-length offsets of the path features (units of the leg length L).
ARC_OFFSETS = (-0.6, -0.3, -0.15, -0.06, -0.02, 0.02, 0.06, 0.15, 0.3, 0.6)
#: A path whose last sample is this close to its first (units of L) is a closed cycle.
CLOSED_GAP = 0.06
#: Samples a trajectory needs for its path features (fewer: solve or solve_many, from positions alone).
MIN_SAMPLES = 8
#: Points of each refining level of the projection's nested grid (the first level has ``grid``).
REFINE_POINTS = 16
#: Newton steps of the projection's local search from the prior's foot angle, and the largest step (rad).
LOCAL_STEPS = 6
LOCAL_MAX_STEP = 0.2
#: Weights of the angle metric of step 4 (hip, knee, ankle).
WEIGHTS = (1.0, 1.0, 1.0)
#: Hip-angle shifts of the training set (deg): rotations of the path about the hip by the pelvis tilt range.
HIP_SHIFTS_DEG = (-15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0)
#: Scalings of each cycle's excursions about its mean in the training set: per cycle and hip shift, the recorded
#: excursions and AMPLITUDE_DRAWS seeded draws of (hip, knee / hip, ankle) factors, uniform in these ranges.
AMPLITUDE_RANGES = ((0.6, 1.25), (0.85, 1.15), (0.7, 1.3))
AMPLITUDE_DRAWS = 2
#: Walking speeds of the training set: per cycle and hip shift, SPEED_DRAWS seeded speeds uniform in SPEED_RANGE
#: (m/s), each cycle's excursions changed as :data:`pinleg.motion.gait.SPEED_MODEL` says that speed changes them (the
#: recording taken as comfortable walking, 1.3 m/s), every factor times its own uniform 1 +- SPEED_JITTER.
SPEED_DRAWS = 2
SPEED_RANGE = (0.4, 2.1)
SPEED_JITTER = 0.2
#: d_out / d_in of the comfort blend (d_in: the 99th percentile of training features' distance to the stored ones).
NOVELTY_SPAN = 1.5
#: A sample of a path counts as novel on its own when its distance exceeds LOCAL_FACTOR times the thresholds.
LOCAL_FACTOR = 2.0
#: Rotations of a novel path about the hip (deg) tried in search of its frame: rotating a toe path about the hip
#: by delta is exactly adding delta to the hip angle, so a path in a frame the prior never saw (a pelvis tilted
#: beyond the training shifts) is predicted in the rotation nearest the training data, and rotated back.
ROTATIONS_DEG = tuple(float(v) for v in np.arange(-30.0, 31.0, 5.0))
#: The rotations are tried when the path's median distance exceeds FRAME_SEARCH d_in (walks in a frame the prior
#: has seen sit near 0.35 d_in).
FRAME_SEARCH = 0.6
#: Samples of a path (spread evenly along it) on which the frame search is decided and its rotations compared.
FRAME_SAMPLES = 24
#: The shipped prior, and the folder of the shipped priors each fitted without one walker (:func:`held_out_prior`).
PRIOR_FILE = "human_prior.npz"
FOLDS_DIR = "human_folds"


# ---------------------------------------------------------------------------------------------- features
def is_closed(u: np.ndarray) -> bool:
    """Whether a normalised path u (N, 2) is a closed cycle: its ends closer than :data:`CLOSED_GAP`."""
    return len(u) > 2 and float(np.linalg.norm(u[-1] - u[0])) <= CLOSED_GAP


def path_features(u: np.ndarray, closed: bool | None = None) -> np.ndarray:
    """Features (N, 2 + 2 K + 2) of a normalised path u (N, 2) (positions over L from the hip): u,
    u(s + d) - u(s) for the K arc-length offsets d of :data:`ARC_OFFSETS` (s the cumulative arc length; a closed
    path wraps around, its closing segment counting, an open one is clamped at its ends), and the path's extent
    (the range of each coordinate over the whole path, the same on every sample: the stride's size, which walking
    speed and the walker change)."""
    u = np.asarray(u, dtype=float)
    closed = is_closed(u) if closed is None else closed
    seg = np.linalg.norm(np.diff(u, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if closed:
        total = s[-1] + float(np.linalg.norm(u[0] - u[-1]))
        if total <= 0:
            closed = False
    if closed:
        ss = np.concatenate([s - total, s, s + total, [2 * total]])
        uu = np.concatenate([u, u, u, u[:1]])
    else:
        ss, uu = s, u
    # strictly increasing abscissae for interp: repeated points get an infinitesimal spread
    ss = ss + np.arange(len(ss)) * 1e-12
    out = [u]
    for d in ARC_OFFSETS:
        q = s + d
        if closed:
            q = np.mod(q + total, 2 * total) - total
        out.append(np.stack([np.interp(q, ss, uu[:, 0]), np.interp(q, ss, uu[:, 1])], axis=1) - u)
    out.append(np.broadcast_to(np.ptp(u, axis=0), u.shape))
    return np.concatenate(out, axis=1)


def rotate(u: np.ndarray, delta: float) -> np.ndarray:
    """Positions u (N, 2) in R0 (x down, y forward) rotated about the hip so that the hip angle grows by delta."""
    c, s = np.cos(delta), np.sin(delta)
    return u @ np.array([[c, -s], [s, c]]).T


def rotate_features(x: np.ndarray, u: np.ndarray, delta: float) -> np.ndarray:
    """:func:`path_features` of ``rotate(u, delta)`` from the features x (N, F) of u (N, 2): the position and the
    arc-length differences are vectors and turn with the path (arc length does not change), the extent is the
    rotated path's own range."""
    blocks = rotate(x[:, :-2].reshape(len(x), -1, 2).reshape(-1, 2), delta).reshape(len(x), -1)
    return np.concatenate([blocks, np.broadcast_to(np.ptp(rotate(u, delta), axis=0), (len(x), 2))], axis=1)


# ---------------------------------------------------------------------------------------------- the prior
def neighbour_table(reference: np.ndarray) -> np.ndarray:
    """(F + 1, M) float32 (the stored features are float32): the stored features r (M, F) as columns with
    -|r|^2 / 2 below them, so that one product [z, 1] @ table gives z . r - |r|^2 / 2 for every r (the nearest r
    maximises it)."""
    ref = np.asarray(reference, dtype=float)
    return np.ascontiguousarray(np.vstack([ref.T, -0.5 * np.sum(ref * ref, axis=1)[None, :]]), dtype=np.float32)


class _OneBlasThread:
    """A context limiting BLAS to one thread: the prior's products are small (tens of columns), and threads
    only contend for the cores (measured on 2 shared cores: 501 x 25 by 25 x 4000 in 8 ms on one thread, 40 ms
    on the default threads). Nested uses cost nothing: only the outermost sets and restores the limit (setting it
    costs about a quarter of a millisecond: a solve sets it once)."""

    controller = None
    depth = 0
    limit = None

    def __enter__(self):
        cls = type(self)
        if cls.depth == 0:
            if cls.controller is None:
                from threadpoolctl import ThreadpoolController

                cls.controller = ThreadpoolController()
            cls.limit = cls.controller.limit(limits=1, user_api="blas")
        cls.depth += 1
        return self

    def __exit__(self, *exc):
        cls = type(self)
        cls.depth -= 1
        if cls.depth == 0:
            cls.limit.restore_original_limits()
            cls.limit = None
        return False


def _one_blas_thread() -> _OneBlasThread:
    """The context of :class:`_OneBlasThread`."""
    return _OneBlasThread()


class Network(NamedTuple):
    """One fitted ensemble: ReLU layers ``weights``/``biases`` per member (lists of lists of arrays), the
    standardisation of inputs (``x_mean``, ``x_scale``) and outputs (``y_mean``, ``y_scale``, rad), the stored
    standardised training features ``reference`` (M, F), the distance thresholds ``d_in`` < ``d_out`` and
    ``table``, :func:`neighbour_table` of the reference (None: computed at each :meth:`distance`)."""

    weights: list
    biases: list
    x_mean: np.ndarray
    x_scale: np.ndarray
    y_mean: np.ndarray
    y_scale: np.ndarray
    reference: np.ndarray
    d_in: float
    d_out: float
    table: np.ndarray | None = None

    def predict(self, x: np.ndarray) -> np.ndarray:
        """q_hat (N, 3) rad: the members' mean of the forward passes for features x (N, F), in float32 (the
        posture is a reference for the exact projection: 1e-7 rad does not matter, half the time does)."""
        z0 = ((x - self.x_mean) / self.x_scale).astype(np.float32)
        total = np.zeros((len(x), len(self.y_mean)), dtype=np.float32)
        with _one_blas_thread():
            for ws, bs in zip(self.weights, self.biases):
                z = z0
                for k, (w, b) in enumerate(zip(ws, bs)):
                    z = z @ w.astype(np.float32) + b.astype(np.float32)
                    if k < len(ws) - 1:
                        np.maximum(z, 0.0, out=z)
                total += z
        return self.y_mean + self.y_scale * total.astype(float) / len(self.weights)

    def distance(self, x: np.ndarray) -> np.ndarray:
        """d (N,): the distance of the standardised features x (N, F) to the nearest stored training feature
        (:meth:`nearest`)."""
        return self.nearest(x)[0]

    def nearest(self, x: np.ndarray, chunk: int = 128) -> tuple[np.ndarray, np.ndarray]:
        """(d (N,), k (N,)): the distance of the standardised features x (N, F) to the nearest stored training
        feature r and that feature's row in ``reference``: d^2 = |z|^2 - 2 max_r (z . r - |r|^2 / 2), one product
        with :func:`neighbour_table` per ``chunk`` rows (a chunk's (rows, M) product stays in the cache)."""
        z = (x - self.x_mean) / self.x_scale
        table = neighbour_table(self.reference) if self.table is None else self.table
        d, k = np.empty(len(z)), np.empty(len(z), dtype=np.intp)
        with _one_blas_thread():
            for i in range(0, len(z), chunk):
                zi = z[i:i + chunk]
                scores = np.hstack([zi, np.ones((len(zi), 1))]).astype(np.float32) @ table
                k[i:i + chunk] = scores.argmax(axis=1)
                best = scores[np.arange(len(zi)), k[i:i + chunk]]
                d[i:i + chunk] = np.sqrt(np.maximum(np.sum(zi * zi, axis=1) - 2.0 * best, 0.0))
        return d, k

    def novelty(self, d: np.ndarray) -> np.ndarray:
        """The blend weight a = clip((d - d_in) / (d_out - d_in), 0, 1) of distances d."""
        return np.clip((d - self.d_in) / (self.d_out - self.d_in), 0.0, 1.0)


class Prior(NamedTuple):
    """The learned prior: ``path`` (features of :func:`path_features`) and ``point`` (the position alone)."""

    path: Network
    point: Network


def save_prior(prior: Prior, path) -> None:
    """Write ``prior`` as a .npz of plain arrays (no pickle), whole or not at all."""
    import io

    from ..io.atomic import write_atomic

    arrays = {}
    for name, net in zip(("path", "point"), prior):
        arrays[f"{name}_members"] = np.array(len(net.weights))
        arrays[f"{name}_layers"] = np.array(len(net.weights[0]))
        for m, (ws, bs) in enumerate(zip(net.weights, net.biases)):
            for k, (w, b) in enumerate(zip(ws, bs)):
                arrays[f"{name}_w{m}_{k}"], arrays[f"{name}_b{m}_{k}"] = w, b
        for key in ("x_mean", "x_scale", "y_mean", "y_scale", "reference"):
            arrays[f"{name}_{key}"] = np.asarray(getattr(net, key), dtype=np.float32 if key == "reference"
                                                 else float)
        arrays[f"{name}_thresholds"] = np.array([net.d_in, net.d_out])
    arrays["arc_offsets"] = np.array(ARC_OFFSETS)
    buf = io.BytesIO()
    np.savez_compressed(buf, allow_pickle=False, **arrays)
    write_atomic(Path(path), buf.getvalue())


def held_out_prior(walker: str) -> Path | None:
    """The shipped prior fitted without ``walker``'s recordings (models/human_folds/prior-WALKER.npz, from
    ``scripts/fit_human_prior.py --folds``; walkers as :attr:`pinleg.motion.gait.Recording.who`), or None."""
    src = resources.files("pinleg").joinpath("models").joinpath(FOLDS_DIR).joinpath(f"prior-{walker}.npz")
    return Path(str(src)) if src.is_file() else None


def load_prior(path=None) -> Prior:
    """The prior from a .npz written by :func:`save_prior` (None: the shipped models/human_prior.npz)."""
    if path is None:
        src = resources.files("pinleg").joinpath("models").joinpath(PRIOR_FILE)
        with resources.as_file(src) as p:
            return load_prior(p)
    try:
        with np.load(path, allow_pickle=False) as z:
            if not np.allclose(z["arc_offsets"], ARC_OFFSETS) or len(z["path_x_mean"]) != 4 + 2 * len(ARC_OFFSETS):
                raise OptionError(f"prior {path} was fitted with other path features: refit it")
            nets = []
            for name in ("path", "point"):
                members, layers = int(z[f"{name}_members"]), int(z[f"{name}_layers"])
                ws = [[z[f"{name}_w{m}_{k}"] for k in range(layers)] for m in range(members)]
                bs = [[z[f"{name}_b{m}_{k}"] for k in range(layers)] for m in range(members)]
                d_in, d_out = (float(v) for v in z[f"{name}_thresholds"])
                ref = z[f"{name}_reference"].astype(float)
                nets.append(Network(ws, bs, z[f"{name}_x_mean"], z[f"{name}_x_scale"], z[f"{name}_y_mean"],
                                    z[f"{name}_y_scale"], ref, d_in, d_out, neighbour_table(ref)))
    except (OSError, KeyError, ValueError) as exc:
        if isinstance(exc, OptionError):
            raise
        raise OptionError(f"cannot read the human prior {path}: {exc}") from None
    return Prior(*nets)


# ---------------------------------------------------------------------------------------------- fitting
class TrainingSet(NamedTuple):
    """Features ``path`` (M, F) and ``point`` (M, 2), postures ``q`` (M, 3) rad and each row's ``weight`` (M,) in
    the fit: every walker weighs the same in all, however many cycles it has (mean 1)."""

    path: np.ndarray
    point: np.ndarray
    q: np.ndarray
    weight: np.ndarray


def _cycles(recording) -> list[np.ndarray]:
    """The recording's cycles (a list of (n, 3) arrays), split where the cycle position wraps."""
    starts = np.flatnonzero(np.diff(recording.cycle) < 0) + 1
    return [c for c in np.split(recording.q, starts) if len(c) >= 10]


def _amplitude(rng) -> np.ndarray:
    """(hip, knee, ankle) excursion factors: hip a_h, knee a_h times a second draw, ankle its own
    (:data:`AMPLITUDE_RANGES`)."""
    (h0, h1), (k0, k1), (a0, a1) = AMPLITUDE_RANGES
    hip = rng.uniform(h0, h1)
    return np.array([hip, hip * rng.uniform(k0, k1), rng.uniform(a0, a1)])


def _speed_change(rng, source: float | None):
    """A seeded :class:`pinleg.motion.gait.SpeedChange` for a recording walked at ``source`` m/s (None:
    :data:`pinleg.motion.gait.COMFORTABLE_SPEED`): a speed uniform in :data:`SPEED_RANGE`, the ratios of
    :func:`pinleg.motion.gait.speed_change` from the source to it, each times its own uniform 1 +-
    :data:`SPEED_JITTER`."""
    from ..motion.gait import SpeedChange, speed_change

    change = speed_change(source, rng.uniform(*SPEED_RANGE))
    return SpeedChange(*(f * rng.uniform(1 - SPEED_JITTER, 1 + SPEED_JITTER) for f in change))


def _variants(base: np.ndarray, rng, speed: float | None = None) -> list[np.ndarray]:
    """A resampled cycle (n, 3) starting at initial contact, walked at ``speed`` m/s (None: comfortable), and its
    changed excursions: :data:`AMPLITUDE_DRAWS` scalings about the mean (:func:`_amplitude`) and
    :data:`SPEED_DRAWS` walking speeds (:func:`_speed_change`)."""
    from ..motion.gait import change_speed

    mean = base.mean(axis=0)
    out = [base] + [mean + _amplitude(rng) * (base - mean) for _ in range(AMPLITUDE_DRAWS)]
    cycle = np.arange(len(base)) / len(base)
    return out + [change_speed(base, cycle, _speed_change(rng, speed)) for _ in range(SPEED_DRAWS)]


def training_set(recordings, leg, seed: int = 0, samples: int = 64) -> TrainingSet:
    """The training set on ``leg`` from gait recordings (:class:`pinleg.motion.gait.Recording`): each cycle resampled
    to ``samples`` per cycle, for every hip shift (:data:`HIP_SHIFTS_DEG`) and amplitude (:func:`_amplitude`),
    clipped 1e-3 rad inside the limits, as a closed cycle and as one open stretch (a seeded random 40-90 % of the
    cycle); each row weighted so that every walker (:attr:`pinleg.motion.gait.Recording.who`) weighs the same."""
    from ..motion.gait import resample_cycle

    rng = np.random.default_rng(seed)
    hip, length = _hip_and_length(leg)
    lo, hi = leg.lower + 1e-3, leg.upper - 1e-3
    xs, ps, qs, who = [], [], [], []
    for rec in recordings:
        for cyc in _cycles(rec):
            base = resample_cycle(cyc, samples)
            for shift in np.radians(HIP_SHIFTS_DEG):
                for changed in _variants(base, rng, rec.speed):
                    q = np.clip(changed + np.array([shift, 0.0, 0.0]), lo, hi)
                    u = (leg.fk(q) - hip) / length
                    xs.append(path_features(u, closed=True))
                    ps.append(u)
                    qs.append(q)
                    start = int(rng.integers(samples))
                    n = int(rng.integers(int(0.4 * samples), int(0.9 * samples)))
                    idx = (start + np.arange(n)) % samples
                    xs.append(path_features(u[idx], closed=False))
                    ps.append(u[idx])
                    qs.append(q[idx])
                    who += [rec.who] * (samples + n)
    names, walker = np.unique(np.array(who), return_inverse=True)
    weight = (len(walker) / len(names)) / np.bincount(walker)[walker]
    return TrainingSet(np.concatenate(xs), np.concatenate(ps), np.concatenate(qs), weight)


def _fit_network(x, y, weight, seed: int, members: int, hidden: tuple, max_iter: int, n_reference: int) -> Network:
    """One ensemble on features x (M, F) and postures y (M, 3) rad, both standardised (z = (v - mean) / std),
    each row weighing ``weight`` (M,) in the loss: ``members`` MLPRegressors (Adam, minibatches of 256, L2 penalty
    1e-4, one BLAS thread, seeds seed + m), the
    stored reference features (``n_reference`` seeded rows of z) and the thresholds d_in (the 99th percentile of
    2000 seeded rows' distances to the reference) and d_out = :data:`NOVELTY_SPAN` d_in."""
    from sklearn.neural_network import MLPRegressor
    from threadpoolctl import threadpool_limits

    x_mean, x_scale = x.mean(axis=0), x.std(axis=0) + 1e-9
    y_mean, y_scale = y.mean(axis=0), y.std(axis=0) + 1e-9
    zx, zy = (x - x_mean) / x_scale, (y - y_mean) / y_scale
    weights, biases = [], []
    for m in range(members):
        mlp = MLPRegressor(hidden_layer_sizes=hidden, alpha=1e-4, batch_size=256, learning_rate_init=2e-3,
                           max_iter=max_iter, tol=1e-5, n_iter_no_change=8, random_state=seed + m)
        with warnings.catch_warnings(), threadpool_limits(limits=1, user_api="blas"):
            warnings.simplefilter("ignore")  # stopping at max_iter is the budget, not a failure
            mlp.fit(zx, zy, sample_weight=weight)
        weights.append([w.copy() for w in mlp.coefs_])
        biases.append([b.copy() for b in mlp.intercepts_])
    rng = np.random.default_rng(seed)
    ref = zx[rng.choice(len(zx), size=min(n_reference, len(zx)), replace=False)]
    # the thresholds: d_in, the 99th percentile of the training features' distances to the stored ones
    probe = zx[rng.choice(len(zx), size=min(2000, len(zx)), replace=False)]
    r2 = np.sum(ref * ref, axis=1)
    d = np.sqrt(np.maximum((np.sum(probe**2, axis=1)[:, None] + r2 - 2 * probe @ ref.T).min(axis=1), 0))
    d_in = float(np.quantile(d, 0.99))
    return Network(weights, biases, x_mean, x_scale, y_mean, y_scale, ref, d_in, NOVELTY_SPAN * d_in,
                   neighbour_table(ref))


def fit_prior(recordings, leg=None, seed: int = 0, members: int = 3, hidden: tuple = (64, 64),
              max_iter: int = 50, n_reference: int = 4000) -> Prior:
    """Fit the prior on gait recordings (:func:`pinleg.motion.gait.load_recordings` or the script's conversion) on
    ``leg`` (None: the reference leg): two ensembles of ``members`` MLPs (``hidden`` ReLU layers, Adam,
    ``max_iter`` epochs, seeds seed .. seed + members - 1). Same seed, same prior."""
    from ..model.leg import Leg

    leg = Leg.from_urdf() if leg is None else leg
    data = training_set(recordings, leg, seed)
    path = _fit_network(data.path, data.q, data.weight, seed, members, hidden, max_iter, n_reference)
    point = _fit_network(data.point, data.q, data.weight, seed + 100, members, hidden, max_iter, n_reference)
    return Prior(path, point)


def _hip_and_length(leg) -> tuple[np.ndarray, float]:
    """The hip's position in the plane (m) and the leg length L = l1 + l2 (m) read from the model."""
    p = leg.planar_parameters
    if p is None or leg.nq != 3:
        raise OptionError(f"the human method needs a planar 3R leg; {leg!r} has {leg.nq} joint(s)")
    lengths = np.linalg.norm(p["offsets"][1:], axis=1)
    return np.asarray(p["offsets"][0], dtype=float), float(lengths[0] + lengths[1])


def _turning_tables(net: Network) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What :meth:`HumanSolver._best_rotation` needs of the path network, computed once: the stored features' vector
    rows over the scale, W (2 K + 2, M) float32 (x_v . W = P), the offset (M,) that does not turn: -|r|^2 / 2
    minus (x_mean / x_scale) . r over the vector features, and the stored features' extent rows (2, M)."""
    table = neighbour_table(net.reference) if net.table is None else net.table
    nv = table.shape[0] - 3
    w = (table[:nv] / net.x_scale[:nv, None]).astype(np.float32)
    return w, table[-1] - (net.x_mean[:nv] / net.x_scale[:nv]) @ table[:nv], table[nv:-1]


# ---------------------------------------------------------------------------------------------- the solver
@dataclass(frozen=True)
class HumanOptions(SolverOptions):
    """Options of ``human`` (see :class:`HumanSolver`)."""

    tol: float = real(1e-10, above=0.0, unit="m")
    max_iterations: int = integer(6, minimum=1, doc="levels of the nested grid search over the foot angle")
    grid: int = integer(64, minimum=8, doc="points of the first level of the nested grid")
    prior: Path | None = file(None, suffix=".npz", doc="None: the shipped prior; or a .npz from save_prior")
    fallback: bool = flag(True, doc="the comfort blend away from the training data")


@register
class HumanSolver(BatchSolver):
    """Exact IK whose posture is learned from recorded human gait (module docstring).

    Options: ``tol`` (m, success threshold, 1e-10; the answers are closed forms, exact to ~1e-15 m),
    ``max_iterations`` (levels of the nested grid search over the foot angle, 6), ``grid`` (points of its first
    level, 64), ``prior`` (None: the shipped prior; or the path of a .npz from :func:`save_prior`, e.g. from
    scripts/fit_human_prior.py),
    ``fallback`` (the comfort blend away from the training data, True; False uses the learned posture everywhere).
    ``extra`` holds ``foot_angle``, ``branch``, ``novelty`` (the blend weight a towards comfort) and
    ``frame_rotation`` (rad: the rotation of a path's frame found by :meth:`_path_frame`, 0 for independent targets).

    The shipped prior speaks the reference leg's convention (R0 x down, y forward; hip flexion, knee flexion,
    ankle 90 deg + dorsiflexion), which :func:`pinleg.build_leg_urdf` subjects share; on a chain with other axes
    (``Leg.human()``) its features are novel and the method gives the (exact) comfort posture.
    """

    name = "human"
    respects_limits = True
    Options = HumanOptions
    options: HumanOptions
    #: A path's features depend on the whole path: solve_trajectory's progress cannot cut it into parts.
    sequence_chunk = None

    def __init__(self, leg, **options):
        super().__init__(leg, **options)
        t0 = time.perf_counter()
        self.prior = load_prior(self.options.prior)
        self.hip, self.length = _hip_and_length(leg)
        self._analytical = AnalyticalSolver(leg)
        self.weights = np.array(WEIGHTS)
        human_kernel.warmup(self._analytical.kernel_constants)
        self._turning = _turning_tables(self.prior.path)
        self.setup_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ the exact projection
    def project(self, targets: np.ndarray, q_ref: np.ndarray, chunk: int = 2048):
        """The closed-form posture reaching each target (N, 2) closest to q_ref (N, 3) in the weighted angle metric,
        inside the limits: (q (N, 3), phi (N,), branch (N,), feasible (N,) bool). First the local minimum from
        q_ref's own foot angle (:meth:`_project_local`); where it does not settle inside the limits, the nested
        grid over every foot angle (:meth:`_project_chunk`)."""
        q, phi, branch, feasible = self._project_local(targets, q_ref)
        rest = np.flatnonzero(~feasible)
        for i in range(0, len(rest), chunk):
            sub = rest[i:i + chunk]
            q[sub], phi[sub], branch[sub], feasible[sub] = self._project_chunk(targets[sub], q_ref[sub])
        return q, phi, branch, feasible

    def _project_local(self, targets, q_ref):
        """Newton's method on the foot angle from q_ref's own, on the branch nearer q_ref there, compiled
        (:func:`pinleg.kernels.human.project_local`): at most :data:`LOCAL_STEPS` steps of at most
        :data:`LOCAL_MAX_STEP` rad. Settled (the last step below 1e-8 rad, the posture reachable, inside the limits
        and no farther from q_ref than at the start) is ``feasible``; the other rows are left to the grid."""
        n = len(targets)
        phi = np.array(self.leg.foot_angle(np.clip(q_ref, self.leg.lower, self.leg.upper)), dtype=float)
        q, branch, ok = np.empty((n, 3)), np.empty(n), np.empty(n, dtype=bool)
        human_kernel.project_local(self._analytical.kernel_constants, np.ascontiguousarray(targets, dtype=float),
                                   np.ascontiguousarray(q_ref, dtype=float), self.weights, LOCAL_STEPS,
                                   LOCAL_MAX_STEP, phi, q, branch, ok)
        return q, phi, branch, ok

    def _project_chunk(self, targets, q_ref):
        """Level 1: ``grid`` foot angles over the limits' range, both branches; each next level:
        :data:`REFINE_POINTS` around the best so far (+-1 step of the last level), its branch only."""
        lo, hi = self._analytical.foot_angle_range()
        if hi - lo >= TWO_PI:
            lo, hi = -np.pi, np.pi
        n, rows = len(targets), np.arange(len(targets))
        branches = np.array([[1.0, -1.0]])
        left, right = np.full(n, lo), np.full(n, hi)
        best_cost, best_phi, best_b = np.full(n, np.inf), np.full(n, lo), np.ones(n)
        for level in range(self.max_iterations):
            g = self.options.grid if level == 0 else REFINE_POINTS
            phis = left[:, None] + (right - left)[:, None] * np.linspace(0.0, 1.0, g)[None, :]
            b = branches if level == 0 else best_b[:, None]
            qq, reach = self._analytical.closed_form(targets[:, None, None, :], phis[:, :, None], b[:, None, :])
            inside = self.leg.within_limits(qq.reshape(-1, 3)).reshape(qq.shape[:-1]) & reach
            cost = np.where(inside, np.sum(self.weights * (qq - q_ref[:, None, None, :]) ** 2, axis=-1), np.inf)
            flat = cost.reshape(n, -1)
            k = np.argmin(flat, axis=1)
            kg, kb = np.unravel_index(k, cost.shape[1:])
            c = flat[rows, k]
            better = c < best_cost
            best_cost[better] = c[better]
            best_phi[better] = phis[rows, kg][better]
            best_b[better] = np.broadcast_to(b, (n, b.shape[1]))[rows, kb][better]
            step = (right - left) / (g - 1)
            left, right = best_phi - step, best_phi + step
        q, _ = self._analytical.closed_form(targets, best_phi, best_b)
        return q, best_phi, best_b, np.isfinite(best_cost)

    # ------------------------------------------------------------------ the prior's reference posture
    def _path_frame(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """A path's features, their distances (D of the module docstring) and the rotation delta (rad) they are
        taken in: none, unless the path's median distance exceeds :data:`FRAME_SEARCH` d_in and one of
        :data:`ROTATIONS_DEG` brings it nearer the training data (a smaller median distance). The median is that of
        the :data:`FRAME_SAMPLES` samples spread evenly along the path; the other samples' own distances only
        count where they could exceed :data:`LOCAL_FACTOR` times it (:meth:`_local_distances`)."""
        net = self.prior.path
        x = path_features(u)
        rows = np.unique(np.linspace(0, len(u) - 1, min(FRAME_SAMPLES, len(u))).round().astype(int))
        d_rows, k_rows = net.nearest(x[rows])
        delta = 0.0
        if np.median(d_rows) > FRAME_SEARCH * net.d_in:
            delta, d_rot, k_rot = self._best_rotation(x[rows], u, d_rows)
            if delta != 0.0:
                x, d_rows, k_rows = rotate_features(x, u, delta), d_rot, k_rot
        median = float(np.median(d_rows))
        # a path is novel as a whole (its median), a sample alone only if far beyond (LOCAL_FACTOR)
        d = self._local_distances(x, rows, (d_rows, k_rows), LOCAL_FACTOR * median)
        return x, np.maximum(median, d / LOCAL_FACTOR), delta

    def _local_distances(self, x: np.ndarray, rows: np.ndarray, nearest: tuple, above: float) -> np.ndarray:
        """Each sample's distance where it may exceed ``above``, else a bound not above it: ``nearest`` = (d, k) of
        the samples ``rows`` (:meth:`Network.nearest`); every sample's distance is at most its distance to the
        stored features nearest those samples (a few rows of the reference), and only the samples whose bound
        exceeds ``above`` are measured against the whole reference."""
        net = self.prior.path
        z = (x - net.x_mean) / net.x_scale
        near = net.reference[np.unique(nearest[1])]
        gap = np.sum(z * z, axis=1)[:, None] + np.sum(near * near, axis=1)[None, :] - 2.0 * (z @ near.T)
        bound = np.sqrt(np.maximum(gap.min(axis=1), 0.0))
        bound[rows] = nearest[0]
        far = np.flatnonzero(bound > above)
        if len(far):
            bound[far] = net.distance(x[far])
        return bound

    def _best_rotation(self, x: np.ndarray, u: np.ndarray,
                       own: np.ndarray) -> tuple[float, np.ndarray, np.ndarray | None]:
        """The rotation of :data:`ROTATIONS_DEG` (rad) whose median distance over the sampled features ``x`` (the
        rows of :meth:`_path_frame`; u the whole path) is the smallest, if smaller than that of ``own`` (the
        unrotated samples' distances), with its samples' distances and nearest stored rows; else (0, own, None).

        Every rotation in two products: the vector features (all but the extent) turn with the path, so with z the
        standardised features and r a stored one, z . r = cos(delta) P + sin(delta) Q + V(delta), P and Q the
        vector features unrotated and turned by 90 deg against r over the scale, V what does not turn (the rotated
        path's extent, the standardisation's offset); the maximum of z . r - |r|^2 / 2 over r is compiled
        (:func:`pinleg.kernels.human.rotated_scores`)."""
        net, (w, offset, extent_rows) = self.prior.path, self._turning
        deltas = np.radians([v for v in ROTATIONS_DEG if v != 0.0])
        c, s = np.cos(deltas), np.sin(deltas)
        nv = len(w)                                              # the vector features: (x, y) pairs, then the extent
        x0, x1 = x[:, 0:nv:2], x[:, 1:nv:2]
        turned = np.empty((len(x), nv))
        turned[:, 0::2], turned[:, 1::2] = -x1, x0
        with _one_blas_thread():
            p, q = (np.ascontiguousarray(v.astype(np.float32) @ w) for v in (x[:, :nv], turned))
        ux = c[:, None] * u[None, :, 0] - s[:, None] * u[None, :, 1]
        uy = s[:, None] * u[None, :, 0] + c[:, None] * u[None, :, 1]
        z_ext = (np.stack([np.ptp(ux, axis=1), np.ptp(uy, axis=1)], axis=1) - net.x_mean[nv:]) / net.x_scale[nv:]
        v = np.ascontiguousarray(offset[None, :] + z_ext @ extent_rows, dtype=np.float32)
        best = np.empty((len(deltas), len(x)))
        human_kernel.rotated_scores(p, q, v, c, s, best)
        c3, s3 = c[:, None, None], s[:, None, None]
        m0, m1, s0, s1 = net.x_mean[0:nv:2], net.x_mean[1:nv:2], net.x_scale[0:nv:2], net.x_scale[1:nv:2]
        z2 = (np.sum(((c3 * x0 - s3 * x1 - m0) / s0) ** 2, axis=2)
              + np.sum(((s3 * x0 + c3 * x1 - m1) / s1) ** 2, axis=2) + np.sum(z_ext**2, axis=1)[:, None])
        medians = np.median(np.sqrt(np.maximum(z2 - 2.0 * best, 0.0)), axis=1)
        j = int(np.argmin(medians))
        if not medians[j] < np.median(own):
            return 0.0, own, None
        d, k = net.nearest(rotate_features(x, u, deltas[j]))
        return float(deltas[j]), d, k

    def reference(self, targets: np.ndarray, as_path: bool) -> tuple[np.ndarray, np.ndarray, float]:
        """q_ref (N, 3) (the learned posture blended towards comfort where the features are novel), the blend
        weight a (N,) and the rotation of the path's frame (rad, :meth:`_path_frame`; 0 for independent targets)."""
        with _one_blas_thread():
            return self._reference(targets, as_path)

    def _reference(self, targets: np.ndarray, as_path: bool) -> tuple[np.ndarray, np.ndarray, float]:
        u = (targets - self.hip) / self.length
        net = self.prior.path if as_path else self.prior.point
        if as_path:
            x, d, delta = self._path_frame(u)
        else:
            x, delta = u, 0.0
            d = net.distance(x)
        a = net.novelty(d) if self.options.fallback else np.zeros(len(u))
        learned = np.flatnonzero(a < 1.0)  # a = 1: comfort alone, the prediction is not needed
        q_hat = np.zeros((len(u), 3))
        if len(learned):
            q_hat[learned] = net.predict(x[learned]) - np.array([delta, 0.0, 0.0])
        if np.any(a > 0):
            comfort = self._analytical.solve_many(targets)
            q_hat = q_hat + a[:, None] * (comfort.q - q_hat)
        return q_hat, a, delta

    def _solve_targets(self, task: Task, targets: np.ndarray, as_path: bool):
        if task.dim != 2:
            raise TargetError("the human method needs 2-D sagittal targets")
        q_ref, a, delta = self.reference(targets, as_path)
        fb_messages = None
        q, phi, branch, feasible = self.project(targets, q_ref)
        reasons = [StopReason.CONVERGED] * len(targets)
        iterations = np.full(len(targets), self.max_iterations)
        if not np.all(feasible):  # no closed form inside the limits: the analytical method's closest posture
            sub = np.flatnonzero(~feasible)
            fb = self._analytical.solve_many(targets[sub])
            q[sub] = fb.q
            phi[sub] = self.leg.foot_angle(fb.q)
            fb_messages = [""] * len(targets)
            for j, i in enumerate(sub):
                reasons[i], fb_messages[i] = fb.reasons[j], fb.messages[j]
        extra = {"foot_angle": phi, "branch": branch.astype(int), "novelty": a,
                 "frame_rotation": np.full(len(targets), delta)}
        return RawBatch(q, iterations, reasons, extra, fb_messages)

    def _solve_batch(self, task, targets, q0):
        return self._solve_targets(task, targets, as_path=False)

    def _solve_path(self, task, targets, q0):
        """A path (N, 2), N >= :data:`MIN_SAMPLES`: each posture from the path's features (q0 is not used)."""
        if len(targets) < MIN_SAMPLES:
            raise TargetError(f"the human method needs a trajectory of at least {MIN_SAMPLES} samples for its path "
                              f"features, got {len(targets)}; solve or solve_many take independent targets")
        return self._solve_targets(task, targets, as_path=True)


__all__ = ["HumanSolver", "Prior", "Network", "TrainingSet", "fit_prior", "load_prior", "save_prior", "held_out_prior",
           "path_features", "training_set", "ARC_OFFSETS", "MIN_SAMPLES"]
