"""The forward pass of the networks of ``nn`` and ``nn+lmdls`` (:mod:`pinleg.solvers.nn`), compiled with numba:
a perceptron with one hidden layer of logistic units and linear outputs,

    q = clip((W2^T s(W1^T u + b1) + b2) * y_scale + y_mean, q_min, q_max),   u = (x - x_mean) / x_scale,

s(z) = 1 / (1 + exp(-z)), for each target x (d,) m, in one call for N targets (one pass per target, O(h)
scratch); the numpy form (``_Network.predict`` and a clip) is its reference (tested equal). One call instead of
the half dozen numpy operations of the batched form, each of which costs tens of microseconds when the caches are
cold (as after a garbage collection)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit


class Weights(NamedTuple):
    """A network as arrays: ``w1`` (d, h), ``b1`` (h,), ``w2`` (h, nq), ``b2`` (nq,), the standardisations
    ``x_mean``, ``x_scale`` (d,) m and ``y_mean``, ``y_scale`` (nq,) rad, and the limits ``lower``, ``upper``
    (nq,) rad its answers are clipped into."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    x_mean: np.ndarray
    x_scale: np.ndarray
    y_mean: np.ndarray
    y_scale: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@njit(cache=True, error_model="numpy")
def forward_into(targets, net, out):
    """The network's clipped answers (N, nq) rad into ``out`` for targets (N, d) m, the network's :class:`Weights`
    ``net``."""
    w1, b1, w2, b2 = net.w1, net.b1, net.w2, net.b2
    x_mean, x_scale, y_mean, y_scale = net.x_mean, net.x_scale, net.y_mean, net.y_scale
    lower, upper = net.lower, net.upper
    n, d = targets.shape
    h, m = w2.shape
    hidden = np.empty(h)
    for i in range(n):
        hidden[:] = 0.0
        for c in range(d):                            # W1^T u, one input at a time (contiguous rows of W1)
            u = (targets[i, c] - x_mean[c]) / x_scale[c]
            for k in range(h):
                hidden[k] += u * w1[c, k]
        for k in range(h):
            hidden[k] = 1.0 / (1.0 + math.exp(-(hidden[k] + b1[k])))
        for j in range(m):
            v = 0.0
            for k in range(h):
                v += hidden[k] * w2[k, j]
            out[i, j] = min(max((v + b2[j]) * y_scale[j] + y_mean[j], lower[j]), upper[j])
