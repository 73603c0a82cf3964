"""Compile the methods' numba kernels ahead of use, as a step of its own, on both cores.

numba compiles a kernel on its first call and keeps the machine code in its disk cache (``cache=True``); a later
process loads it in a fraction of a second. Building a solver compiles or loads its kernels (each solver warms its
kernels up at construction, so no timed call ever compiles). :func:`precompile` builds one solver per set of kernels
(:func:`kernel_methods`: ``nn+lmdls`` refines with ``lmdls``'s, ``nn`` has none; ``human``'s own kernels build on
the analytical method's, :data:`AFTER`), so that a run can show the compile time apart from any method's set-up or
solve time. On a fresh machine (empty cache) the kernels of all methods take most of a minute and a half of one core
(docs/benchmarks.md, "First call and compile time"); on a warm cache loading them takes about a second.

With two cores a :class:`Helper` child process takes part of the work: :func:`schedule` gives it the analytical
kernels first when a network trains on the analytical method's answers, then shares the other kernel sets out
longest first (:data:`COMPILE_S`) to whichever of the two has less work so far, the helper's network fitting
(:data:`FIT_S`, done after its compiling) counted as its work. The helper compiles its share into numba's disk
cache and then trains the networks of ``nn`` and ``nn+lmdls`` into the network cache (plain :class:`NNSolver`
networks: ``nn+lmdls`` would build an LMDLS refiner, whose kernels this process compiles). This process compiles
the rest, waits for the helper's share and loads it from the cache (``pinleg reproduce`` starts the helper before
it builds the leg, so the leg's own kinematics compile here while the helper begins its share, :data:`LEG_S`);
whatever the helper did not report done (it failed or was killed) is compiled here, so a failed helper costs
time, never the run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Iterable

from .. import _interrupt as interrupt
from ..model.leg import Leg
from . import make_solver, solver_class

#: Methods whose construction trains a network (set-up, not compiling).
TRAINED = frozenset({"nn", "nn+lmdls"})
#: The method whose solver compiles a method's kernels where that is another one (None: no kernels of its own).
KERNELS_OF: dict[str, str | None] = {"nn+lmdls": "lmdls", "nn": None}
#: Kernel sets whose solver builds another set's too (``human`` runs the analytical method's kernels beside its
#: own): each goes to the process that compiles that other set, after it, so no set is compiled twice.
AFTER = {"human": "analytical"}
#: Cold compile time of each kernel set and training time of one network (s; wall times in a cold
#: ``pinleg reproduce`` on the 2-core reference machine at load about 1, where only their ratios matter): the
#: weights of :func:`schedule`. A method not listed weighs :data:`DEFAULT_COMPILE_S`; :data:`FIT_S` is the mean of
#: the two networks (nn 12.9 s, nn+lmdls's, with its analytical training set, 21.6 s); :data:`LEG_S` is the leg's
#: own kinematics, which this process compiles while the helper starts on its share.
COMPILE_S = {"optimization": 20.3, "lmdls": 19.1, "analytical": 17.8, "moga": 16.7, "mppi": 4.5, "ccd": 4.2,
             "human": 3.0}
DEFAULT_COMPILE_S = 10.0
FIT_S = 17.25
LEG_S = 8.6
#: Options of ``nn+lmdls`` that belong to its refinement, not to its network (not in the network's cache key).
REFINEMENT_OPTIONS = ("tol", "max_iterations", "restarts")


def kernel_methods(methods: Iterable[str]) -> list[str]:
    """The methods whose solvers compile the kernels of ``methods``, each once, in order (a set of :data:`AFTER`
    after the set it builds on)."""
    sets = [s for s in (KERNELS_OF.get(m, m) for m in methods) if s is not None]
    return list(dict.fromkeys(k for s in sets for k in (*([AFTER[s]] if s in AFTER else []), s)))


def network_jobs(jobs: dict[str, dict]) -> dict[str, dict]:
    """The plain networks (``nn`` options) that the trained methods of ``jobs`` (method -> options) load from
    the network cache: a method's options without its refinement's (:data:`REFINEMENT_OPTIONS`), its default
    training set made explicit (the cache file is the same: its key holds the network's options only). Methods
    with ``cache=False`` are left out (their network lives in the solver that trains it)."""
    out = {}
    for method, options in jobs.items():
        if method in TRAINED and options.get("cache", True):   # a network kept in memory only: trained there
            kept = {k: v for k, v in options.items() if k not in REFINEMENT_OPTIONS}
            out[method] = {"training": solver_class(method).defaults["training"], **kept}
    return out


def schedule(methods: Iterable[str], networks: dict[str, dict]) -> tuple[list[str], list[str]]:
    """The kernel sets of ``methods`` split between this process and the helper, each list longest first:
    ``(mine, helper's)``. The helper gets the analytical kernels first when one of ``networks``
    (:func:`network_jobs`) trains on the analytical method's answers, then each set in turn (longest first, by
    :data:`COMPILE_S`) goes to whichever has less work so far, the helper's work counting :data:`FIT_S` per
    network and this process's counting :data:`LEG_S`."""
    todo = kernel_methods(methods)
    helper: list[str] = []
    if any(o.get("training") == "analytical" for o in networks.values()):
        helper.append("analytical")
    mine: list[str] = []
    loads = [LEG_S, FIT_S * len(networks) + sum(map(weight, helper))]
    for m in sorted((m for m in todo if m not in helper and m not in AFTER), key=weight, reverse=True):
        lane = 0 if loads[0] <= loads[1] else 1
        (mine, helper)[lane].append(m)
        loads[lane] += weight(m)
    for m in (m for m in todo if m in AFTER):   # in the lane of the set it builds on, after it
        (helper if AFTER[m] in helper else mine).append(m)
    return mine, helper


def weight(method: str) -> float:
    return COMPILE_S.get(method, DEFAULT_COMPILE_S)


class Helper:
    """A child process (``python -m pinleg.solvers.precompile PLAN``: nothing of the caller's program is
    re-imported or forked) that builds the solvers of ``compile`` (their kernels go into numba's disk cache),
    writing one line as each is done, then trains the networks of ``train`` (method -> ``nn`` options) into the
    network cache and writes their fitting times. ``command`` replaces the child's command line (tests)."""

    def __init__(self, compile: list[str], train: dict[str, dict], command: list[str] | None = None):
        self.compile, self.train = list(compile), dict(train)
        plan = json.dumps({"compile": self.compile, "train": self.train})
        self.process = subprocess.Popen(command or [sys.executable, "-m", __name__, plan], stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL, text=True)
        #: Kernel sets the helper reported compiled, with the time each took there (s).
        self.compiled: dict[str, float] = {}
        self._trained: dict[str, float] | None = None

    def wait_compiled(self) -> dict[str, float]:
        """Wait until the helper has compiled its share (or ended without it); what it compiled (s each)."""
        while self._trained is None and len(self.compiled) < len(self.compile):
            if not self._read():
                break
        return self.compiled

    def training_times(self) -> dict[str, float]:
        """Wait for the helper to end; each network's fitting time in it (s; 0.0: it was loaded). Empty if it
        failed: this process then trains what the cache lacks."""
        while self._trained is None and self._read():
            pass
        self.process.wait()
        return self._trained if self._trained is not None and self.process.returncode == 0 else {}

    def kill(self) -> None:
        """End the helper (on an error or Ctrl-C in this process)."""
        self.process.kill()
        self.process.wait()

    def _read(self) -> bool:
        """One line of the helper's report; False at its end."""
        assert self.process.stdout is not None
        line = self.process.stdout.readline()
        if not line:
            return False
        try:
            msg = json.loads(line)
            if "compiled" in msg:
                self.compiled[str(msg["compiled"])] = float(msg["s"])
            elif "trained" in msg:
                self._trained = {str(m): float(t) for m, t in msg["trained"].items()}
        except (ValueError, TypeError, KeyError, AttributeError):
            return False
        return True


def start_helper(methods: Iterable[str], jobs: dict[str, dict]) -> Helper | None:
    """A :class:`Helper` for its share (:func:`schedule`) of the kernels of ``methods`` and for the networks of
    ``jobs`` (method -> options). None when it would have nothing to do, or only one kernel set and no network;
    networks whose options are not plain JSON values are left to this process (it then trains them as usual)."""
    networks = network_jobs(jobs)
    try:
        json.dumps(networks)
    except TypeError:
        networks = {}
    if not networks and len(kernel_methods(methods)) < 2:
        return None   # one kernel set and no network: a helper would add its start-up and share out nothing
    theirs = schedule(methods, networks)[1]
    return Helper(theirs, networks) if theirs or networks else None


def precompile(methods: Iterable[str], helper: Helper | None = None) -> float:
    """Compile (or load from numba's disk cache) the kernels of ``methods``; the wall time it took (s). With a
    ``helper``, this process builds the sets the helper does not (longest first), then waits for the helper's
    share and loads it from the cache; what the helper did not report done is compiled here."""
    t0 = time.perf_counter()
    leg = Leg.from_urdf()
    todo = kernel_methods(methods)
    if helper is not None:
        mine = sorted((m for m in todo if m not in helper.compile), key=weight, reverse=True)
        _build(leg, mine)
        helper.wait_compiled()
        todo = [m for m in todo if m not in mine]
    _build(leg, todo)
    return time.perf_counter() - t0


def _build(leg: Leg, methods: list[str]) -> None:
    for method in methods:
        make_solver(leg, method)
        interrupt.check()  # a Ctrl-C while numba wrote its cache was swallowed there: raise it here


def _say(msg: dict) -> None:
    print(json.dumps(msg), flush=True)


def work(plan: dict) -> None:
    """The helper's side: build each solver of ``plan["compile"]`` (a line each), then train the networks of
    ``plan["train"]`` (one line with their fitting times)."""
    leg = Leg.from_urdf(warm=False)  # the run compiles the leg's kinematics meanwhile; they load from the cache
    for method in plan["compile"]:
        t0 = time.perf_counter()
        make_solver(leg, method)
        _say({"compiled": method, "s": time.perf_counter() - t0})
    _say({"trained": {m: float(getattr(make_solver(leg, "nn", **o), "training_time_s", 0.0))
                      for m, o in plan["train"].items()}})


if __name__ == "__main__":
    work(json.loads(sys.argv[1]))
