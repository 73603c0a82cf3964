"""How far a chain reaches: bounds on the distance from its first moving joint (the hip) to the tip.

For a serial chain of revolute joints with joint origins p_1 (the hip, fixed in the world), p_2, ..., p_k and the
tip t, each segment |p_(j+1) - p_j| (and |t - p_k|) is a constant of the model, so by the triangle inequality

    min_m = max(0, 2 max_j s_j - sum_j s_j)  <=  |t - p_1|  <=  max_m = sum_j s_j,

whatever the joint angles and limits. A prismatic joint lengthens the segment after it by at most the larger of
|q_min| and |q_max|; a chain with one has min_m = 0. In the sagittal plane (2-D targets of a planar chain) the
segments are the in-plane parts of the placements (:attr:`pinleg.Leg.planar_parameters`); in 3-D the placements'
translations. A target farther than ``max_m`` from the hip (or nearer than ``min_m``) is out of reach: the
solvers' verdict says so (reason ``out of reach``, with the distance and the reach in the message).
"""

from __future__ import annotations

import math
import weakref
from typing import NamedTuple

import numpy as np

from ..errors import TargetError
from .leg import Leg

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


class Reach(NamedTuple):
    """``origin`` (d,) the hip in R0 (m), and the bounds ``min_m`` <= |tip - origin| <= ``max_m`` (m)."""

    origin: tuple
    min_m: float
    max_m: float

    def distance(self, target) -> float:
        """|target - origin| (m) for one target (d,)."""
        return math.dist(self.origin, target)

    def outside(self, distance: float) -> bool:
        """Whether a target at ``distance`` m from the hip cannot be reached by any posture."""
        return distance > self.max_m or distance < self.min_m

    def message(self, distance: float) -> str:
        """Why a target at ``distance`` m is out of reach, e.g. "target is 2.000 m from the hip; this leg
        reaches 1.125 m"."""
        if distance > self.max_m:
            return f"target is {distance:.3f} m from the hip; this leg reaches {self.max_m:.3f} m"
        return f"target is {distance:.3f} m from the hip; this leg reaches no nearer than {self.min_m:.3f} m"


def chain_reach(leg: Leg, dim: int) -> Reach:
    """The reach of ``leg``'s chain for ``dim``-D targets (2: the sagittal plane of a planar chain; 3: space),
    computed once per leg and kept while the leg lives."""
    per_leg = _CACHE.get(leg)
    if per_leg is None:
        per_leg = _CACHE[leg] = {}
    reach = per_leg.get(dim)
    if reach is None:
        reach = per_leg[dim] = _planar_reach(leg) if dim == 2 else _spatial_reach(leg)
    return reach


def _bounds(origin, segments, extra: float) -> Reach:
    segments = [float(s) for s in segments]
    total = sum(segments) + extra
    low = 0.0 if extra > 0 or not segments else max(0.0, 2.0 * max(segments) - sum(segments))
    return Reach(tuple(float(v) for v in origin), low, total)


def _planar_reach(leg: Leg) -> Reach:
    p = leg.planar_parameters
    if p is None:  # a 2-D task exists only for a planar chain (Task refuses the others first)
        raise TargetError("this chain is not planar: give 3-D targets")
    segments = [np.hypot(*p["tip_offset"])]
    j = int(p["tip_joint"])                 # joint ids count from 1; parents[j - 1] is joint j's parent
    while int(p["parents"][j - 1]) != 0:
        segments.append(np.hypot(*p["offsets"][j - 1]))
        j = int(p["parents"][j - 1])
    return _bounds(p["offsets"][j - 1], segments, 0.0)


def _spatial_reach(leg: Leg) -> Reach:
    m = leg.model
    tip_joint = int(m.frames[leg.tip_id].parentJoint)
    path = [int(j) for j in m.supports[tip_joint]][1:]         # the joints from the root to the tip's joint
    if not path:                                               # the tip on the world frame: it does not move
        t = np.asarray(m.frames[leg.tip_id].placement.translation)
        return Reach(tuple(float(v) for v in t), 0.0, 0.0)
    segments = [np.linalg.norm(m.jointPlacements[j].translation) for j in path[1:]]
    segments.append(np.linalg.norm(m.frames[leg.tip_id].placement.translation))
    extra = 0.0
    for j in path:
        if m.joints[j].shortname() in _PRISMATIC:
            i = m.joints[j].idx_q
            extra += max(abs(float(m.lowerPositionLimit[i])), abs(float(m.upperPositionLimit[i])))
    return _bounds(m.jointPlacements[path[0]].translation, segments, extra)
