"""Compile the methods' numba kernels ahead of use, as a step of its own.

numba compiles a kernel on its first call and keeps the machine code in its disk cache (``cache=True``); a later
process loads it in a fraction of a second. Building a solver compiles or loads its kernels (each solver warms its
kernels up at construction, so no timed call ever compiles). :func:`precompile` builds one solver per method on
the reference leg, so that a run can show the compile time apart from any method's set-up or solve time: on a
fresh machine (empty cache) it took 85-87 s of one core for all methods (AMD EPYC, quiet machine), on a warm
cache about a second.

Methods that train a network at construction (``nn``, ``nn+lmdls``) are not built by :func:`precompile`: their
kernels are the ones ``lmdls`` and ``analytical`` compile, and their training is set-up, not compiling. On two
cores :func:`train_networks` trains them in a child process meanwhile (numba's compiler and the network's L-BFGS
fit both keep one core busy), filling the network cache that the methods then load.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterable

from .. import _interrupt as interrupt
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
            interrupt.check()  # a Ctrl-C while numba wrote its cache was swallowed there: raise it here
    return time.perf_counter() - t0


def train_networks(jobs: dict[str, dict]) -> subprocess.Popen | None:
    """Start a child process that trains (or loads) the network of each method of ``jobs`` (method -> options)
    on the reference leg into the network cache, while this process compiles the kernels on the other core.

    A plain child (``python -m pinleg.solvers.precompile JOBS``): nothing of the caller's program is re-imported
    or forked. None when there is nothing to train or the options are not plain JSON values (this process then
    trains as usual)."""
    jobs = {m: o for m, o in jobs.items() if m in TRAINED}
    try:
        text = json.dumps(jobs)
    except TypeError:
        return None
    if not jobs:
        return None
    return subprocess.Popen([sys.executable, "-m", __name__, text], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)


def training_times(child: subprocess.Popen) -> dict[str, float]:
    """Wait for a child of :func:`train_networks`; each network's fitting time in it (s; 0.0: it was loaded).
    Empty if the child failed: this process then trains what the cache lacks."""
    out, _ = child.communicate()
    if child.returncode != 0:
        return {}
    try:
        return {str(m): float(t) for m, t in json.loads(out).items()}
    except (ValueError, AttributeError):
        return {}


def _train(jobs: dict[str, dict]) -> dict[str, float]:
    leg = Leg.from_urdf()
    return {m: float(getattr(make_solver(leg, m, **o), "training_time_s", 0.0)) for m, o in jobs.items()}


if __name__ == "__main__":
    print(json.dumps(_train(json.loads(sys.argv[1]))))
