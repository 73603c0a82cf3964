"""The IK methods behind one interface: :func:`solve`, :func:`solve_trajectory`, :func:`solve_many`.

Each method lives in its own module and registers its :class:`~pinleg.solvers.base.Solver` subclass here.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import OptionError
from ..leg import Leg, check_leg
from .base import IKResult, Solver, TrajectoryResult, check_targets

_REGISTRY: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    _REGISTRY[cls.name] = cls
    return cls


#: One module per method, in the paper's order, then pinleg's own; ``nn`` registers ``nn`` and ``nn+lmdls``.
_MODULES = ("analytical", "ccd", "mppi", "lmdls", "optimization", "moga", "nn", "human")


_LOADED = False


def _load_methods():
    # imported lazily so that each module can import ``register`` from this package; a flag, not an empty
    # registry, says whether it ran: importing one method's module directly registers that method alone
    global _LOADED
    import importlib

    if not _LOADED:
        for name in _MODULES:
            importlib.import_module(f"{__name__}.{name}")
        # the paper's order whatever was imported first (a stable sort keeps nn before nn+lmdls)
        rank = {f"{__name__}.{m}": i for i, m in enumerate(_MODULES)}
        ordered = sorted(_REGISTRY.items(), key=lambda item: rank.get(item[1].__module__, len(rank)))
        _REGISTRY.clear()
        _REGISTRY.update(ordered)
        _LOADED = True


def solver_class(method: str) -> type[Solver]:
    _load_methods()
    if not isinstance(method, str) or method not in _REGISTRY:
        raise OptionError(f"unknown method {method!r}; methods are: {', '.join(methods())}")
    return _REGISTRY[method]


def methods() -> list[str]:
    _load_methods()
    return list(_REGISTRY)


def make_solver(leg: Leg, method: str = "lmdls", **options) -> Solver:
    """A configured solver; reuse it to pay set-up (the network's training) once."""
    check_leg(leg)
    return solver_class(method)(leg, **options)


def solve(leg: Leg, target, method: str = "lmdls", q0=None, **options) -> IKResult:
    """One target (2-D sagittal or 3-D position, m) from q0 (None: the method's default start)."""
    return make_solver(leg, method, **options).solve(target, q0)


def solve_trajectory(leg: Leg, targets, method: str = "lmdls", q0=None, solver: Solver | None = None,
                     **options) -> TrajectoryResult:
    """Targets (N, d) in order, each sample warm-started from the previous answer."""
    targets = check_targets(targets)
    t_setup = time.perf_counter()
    solver = _given_solver(leg, solver, options) or make_solver(leg, method, **options)
    # a solver built here: its construction time, which holds its set-up (the network's training); a given
    # solver: its own set-up time (adding both counted a network's training twice)
    setup = max(time.perf_counter() - t_setup, solver.setup_time_s)
    if q0 is not None:  # checked (and clipped with a warning) once, here, whichever path the method takes
        q0 = solver.check_start(q0)
    t0 = time.perf_counter()
    results = solver.solve_sequence(targets, q0) if hasattr(solver, "solve_sequence") else _sequence(solver,
                                                                                                     targets, q0)
    elapsed = time.perf_counter() - t0
    return _collect(results, elapsed, solver.name, setup)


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


def _sequence(solver, targets, q0):
    out, q = [], q0
    for target in targets:
        r = solver.solve(target, q)
        out.append(r)
        q = r.q
    return out


def solve_many(leg: Leg, targets, method: str = "lmdls", q0=None, solver: Solver | None = None,
               **options) -> TrajectoryResult:
    """Independent targets (N, d), each from the same start q0 (None: the method's default)."""
    targets = check_targets(targets)
    solver = _given_solver(leg, solver, options) or make_solver(leg, method, **options)
    t0 = time.perf_counter()
    results = solver.solve_many(targets, q0)
    return _collect(results, time.perf_counter() - t0, solver.name, solver.setup_time_s)


def _collect(results, elapsed, name, setup) -> TrajectoryResult:
    if isinstance(results, TrajectoryResult):
        results.time_s, results.setup_time_s = elapsed, setup
        return results
    return TrajectoryResult(q=np.array([r.q for r in results]), error=np.array([r.error for r in results]),
                            success=np.array([r.success for r in results]),
                            iterations=np.array([r.iterations for r in results]),
                            reasons=[r.reason for r in results], time_s=elapsed, method=name, setup_time_s=setup)


__all__ = ["IKResult", "TrajectoryResult", "Solver", "solve", "solve_trajectory", "solve_many", "make_solver",
           "methods", "register"]
