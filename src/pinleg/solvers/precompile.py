"""Compile the methods' numba kernels ahead of use, as a step of its own.

numba compiles a kernel on its first call and keeps the machine code in its disk cache (``cache=True``); a later
process loads it in a fraction of a second. Building a solver compiles or loads its kernels (each solver warms its
kernels up at construction, so no timed call ever compiles). :func:`precompile` builds one solver per method on
the reference leg, so that a run can show the compile time apart from any method's set-up or solve time: on a
fresh machine (empty cache) it is about 40 s of one core for all methods, on a warm cache well under a second.

Methods that train a network at construction (``nn``, ``nn+lmdls``) are not built here: their kernels are the ones
``lmdls`` and ``analytical`` compile, and their training is set-up, not compiling.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

from ..leg import Leg
from . import make_solver

#: Methods whose construction trains a network (set-up, not compiling).
TRAINED = frozenset({"nn", "nn+lmdls"})


def precompile(methods: Iterable[str]) -> float:
    """Compile (or load from numba's disk cache) the kernels of ``methods``; the wall time it took (s)."""
    t0 = time.perf_counter()
    leg = Leg.from_urdf()
    for method in dict.fromkeys(methods):
        if method not in TRAINED:
            make_solver(leg, method)
    return time.perf_counter() - t0
