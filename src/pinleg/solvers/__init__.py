"""The IK methods behind one interface: :func:`solve`, :func:`solve_trajectory`, :func:`solve_many`.

Each method lives in its own module of this package and registers its :class:`~pinleg.solvers.base.Solver`
subclass with :func:`register`. The table :data:`METHOD_MODULES` says which module defines which method, so that a
method's module (and what it imports: scipy's optimisers, pymoo, scikit-learn) is imported only when that method
is asked for.

The front doors reuse solvers: :func:`solve`, :func:`solve_trajectory` and :func:`solve_many` called without
``solver=`` take a solver from a small cache kept on the leg (at most :data:`SOLVERS_PER_LEG` per leg, least
recently used dropped first), keyed by the method and the options as given; dropping the leg frees its solvers.
That is safe because a solver keeps no state from one call to the next (see :mod:`pinleg.solvers.base`).
:func:`make_solver` always makes a new one.
"""

from __future__ import annotations

import importlib
import time
from collections import OrderedDict

import numpy as np

from .._progress import Progress
from ..errors import OptionError
from ..model.leg import Leg, check_leg
from .base import IKResult, RawBatch, RawSolution, Solver, StopReason, TrajectoryResult, check_targets
from .options import SolverOptions

#: Method name -> the module of this package that defines it, in the paper's order, then pinleg's own methods.
#: A new method adds its line here (and registers its class with :func:`register` in that module).
METHOD_MODULES: dict[str, str] = {
    "analytical": "analytical",
    "ccd": "ccd",
    "mppi": "mppi",
    "lmdls": "lmdls",
    "optimization": "optimization",
    "moga": "moga",
    "nn": "nn",
    "nn+lmdls": "nn",
    "human": "human",
}

#: Solvers kept per leg by the front doors' cache: room for every method and a few option sets each, so that a
#: loop over all methods (a benchmark, a comparison) does not evict a solver before its next use.
SOLVERS_PER_LEG = 32

_REGISTRY: dict[str, type[Solver]] = {}
_CACHE_ATTRIBUTE = "_pinleg_solver_cache"


def register(cls: type[Solver]) -> type[Solver]:
    """Class decorator: ``cls`` answers to its ``name`` (which :data:`METHOD_MODULES` must list)."""
    if cls.name not in METHOD_MODULES:
        raise OptionError(f"method {cls.name!r} is not in pinleg.solvers.METHOD_MODULES; add it there")
    _REGISTRY[cls.name] = cls
    return cls


def methods() -> list[str]:
    """The method names, in the paper's order, then pinleg's own (nothing is imported)."""
    return list(METHOD_MODULES)


def solver_class(method: str) -> type[Solver]:
    """The Solver class of ``method`` (its module imported on first use), or an :class:`OptionError`."""
    if not isinstance(method, str) or method not in METHOD_MODULES:
        raise OptionError(f"unknown method {method!r}; methods are: {', '.join(methods())}")
    cls = _REGISTRY.get(method)
    if cls is None:
        importlib.import_module(f"{__name__}.{METHOD_MODULES[method]}")
        cls = _REGISTRY[method]
    return cls


def make_solver(leg: Leg, method: str = "lmdls", **options) -> Solver:
    """A new configured solver; reuse it to pay set-up (the network's training) once."""
    check_leg(leg)
    return solver_class(method)(leg, **options)


def cached_solver(leg: Leg, method: str, options: dict) -> Solver:
    """A solver of ``method`` with ``options`` for ``leg`` from the leg's cache (made and kept there on first
    use). Options that cannot be a key (unhashable values) get a new solver each time."""
    cache = leg.__dict__.get(_CACHE_ATTRIBUTE) if type(leg) is Leg else None
    if cache is None:
        check_leg(leg)
        cache = leg.__dict__.setdefault(_CACHE_ATTRIBUTE, OrderedDict())
    key = (method, tuple((k, type(v), v) for k, v in sorted(options.items()))) if options else method
    try:
        solver = cache.get(key)
    except TypeError:  # an unhashable option value: no reuse
        return make_solver(leg, method, **options)
    if solver is None:
        solver = cache[key] = make_solver(leg, method, **options)
        while len(cache) > SOLVERS_PER_LEG:
            cache.popitem(last=False)
    else:
        cache.move_to_end(key)
    return solver


def solve(leg: Leg, target, method: str = "lmdls", q0=None, **options) -> IKResult:
    """One target (2-D sagittal or 3-D position, m) from q0 (None: the method's default start), by a solver
    reused from the leg's cache (:func:`cached_solver`): in a loop, the solver is made once."""
    return cached_solver(leg, method, options).solve(target, q0)


def solve_trajectory(leg: Leg, targets, method: str = "lmdls", q0=None, solver: Solver | None = None,
                     progress=False, **options) -> TrajectoryResult:
    """Targets (N, d) in order, each sample warm-started from the previous answer.

    ``progress``: True shows a bar (plain lines when stderr is not a terminal), a callable gets (done, total)
    after each part (one sample for the methods that solve one target at a time, up to ``sequence_chunk`` for
    the others; once at the end for a method whose answer depends on the whole path); the answers are those of
    one call without it."""
    targets = check_targets(targets)
    t_setup = time.perf_counter()
    solver = _given_solver(leg, solver, options) or cached_solver(leg, method, options)
    # a solver built here: its construction time, which holds its set-up (the network's training); a given
    # solver: its own set-up time (adding both counted a network's training twice)
    setup = max(time.perf_counter() - t_setup, solver.setup_time_s)
    if q0 is not None:  # checked (and clipped with a warning) once, here, whichever path the method takes
        q0 = solver.check_start(q0)
    with Progress(progress, len(targets), f"{solver.name}: solving") as bar:
        t0 = time.perf_counter()
        step = solver.sequence_chunk
        if not bar.enabled or step is None:
            result = solver.solve_sequence(targets, q0)
        else:  # parts, each from the previous part's last answer: the answers of one call
            parts = []
            for i in range(0, len(targets), step):
                parts.append(solver.solve_sequence(targets[i:i + step], q0))
                q0 = parts[-1].q[-1]
                bar.update(min(i + step, len(targets)))
            result = TrajectoryResult.concatenate(parts)
        bar.update(len(targets))
        result.time_s = time.perf_counter() - t0
    result.setup_time_s = setup
    return result


def solve_many(leg: Leg, targets, method: str = "lmdls", q0=None, solver: Solver | None = None,
               progress=False, **options) -> TrajectoryResult:
    """Independent targets (N, d), each from the same start q0 (None: the method's default; batch methods also
    take one start per target, (N, nq)). ``progress`` as for :func:`solve_trajectory`."""
    targets = check_targets(targets)
    solver = _given_solver(leg, solver, options) or cached_solver(leg, method, options)
    with Progress(progress, len(targets), f"{solver.name}: solving") as bar:
        t0 = time.perf_counter()
        if not bar.enabled:
            result = solver.solve_many(targets, q0)
        else:
            per_target = q0 is not None and np.ndim(q0) == 2 and len(q0) == len(targets)
            parts, step = [], solver.progress_chunk
            for i in range(0, len(targets), step):
                parts.append(solver.solve_many(targets[i:i + step], np.asarray(q0)[i:i + step] if per_target else q0))
                bar.update(min(i + step, len(targets)))
            result = TrajectoryResult.concatenate(parts)
        result.time_s = time.perf_counter() - t0
    result.setup_time_s = solver.setup_time_s
    return result


def _given_solver(leg, solver, options) -> Solver | None:
    """``solver`` if it is a Solver made for ``leg`` (None stays None), else an :class:`OptionError`."""
    if solver is None:
        return None
    if not isinstance(solver, Solver):
        raise OptionError(f"solver must be a pinleg Solver (make_solver), got {type(solver).__name__}")
    check_leg(leg)
    if solver.leg is not leg:
        raise OptionError(f"this {solver.name} solver was made for {solver.leg!r}, not for {leg!r}")
    if options:
        raise OptionError(f"options {sorted(options)} cannot be given with a ready solver")
    return solver


__all__ = ["IKResult", "TrajectoryResult", "StopReason", "RawSolution", "RawBatch", "Solver", "SolverOptions",
           "solve", "solve_trajectory", "solve_many", "make_solver", "cached_solver", "methods", "solver_class",
           "register", "METHOD_MODULES"]
