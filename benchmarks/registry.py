"""The benchmark's cases and what they return: a case is a function of a :class:`Context` that measures and
returns a :class:`Section` (Markdown tables and the goals it checks). Cases register with :func:`case`, in the
modules of :data:`MODULES`, in the order they register."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import pinleg

#: Modules whose import registers cases, in report order.
MODULES = ("benchmarks.cases", "benchmarks.opensim_ik", "benchmarks.cli", "benchmarks.batch")


@dataclass(frozen=True)
class Sizes:
    """How much each case runs: ``repeats`` timed runs (alternated), ``budget_s`` for a method's timed runs,
    and the numbers of targets of each case."""

    repeats: int
    budget_s: float
    many: int            # lmdls solve_many and the other batch methods
    many_peer: int       # the peers' share of those targets (their time per target is flat in N)
    rate: int            # analytical on one core
    memory: int          # solve_many in a child process, peak RSS
    calls: int           # one target per pinleg.solve call
    compile_methods: tuple[str, ...] | None  # None: every method


FULL = Sizes(repeats=7, budget_s=30.0, many=100_000, many_peer=10_000, rate=1_000_000, memory=10_000_000,
             calls=2_000, compile_methods=None)
QUICK = Sizes(repeats=3, budget_s=4.0, many=10_000, many_peer=1_000, rate=100_000, memory=1_000_000,
              calls=200, compile_methods=("lmdls", "analytical"))


@dataclass
class Context:
    """What every case gets: the reference leg, the 501-sample paper path, the sizes and a log function."""

    sizes: Sizes
    log: Callable[[str], None] = print
    leg: pinleg.Leg = field(default_factory=pinleg.Leg.from_urdf)
    path: np.ndarray = field(default_factory=lambda: pinleg.paper_trajectory().position)

    def targets(self, n: int, seed: int) -> np.ndarray:
        """FK of ``n`` seeded random in-limit configurations: reachable 2-D targets (m)."""
        return self.leg.fk(self.leg.random_configurations(n, seed=seed))


@dataclass(frozen=True)
class Table:
    """Column headers and rows of cells (any value; rendered with ``str``)."""

    headers: list[str]
    rows: list[list[Any]]


@dataclass(frozen=True)
class Goal:
    """One goal: what is wanted, what was measured (text), whether it is met."""

    goal: str
    measured: str
    met: bool


@dataclass
class Section:
    """A case's report: a title, a paragraph on what was run, its tables, the goals it checks and raw numbers."""

    title: str
    text: str
    tables: list[Table] = field(default_factory=list)
    goals: list[Goal] = field(default_factory=list)
    data: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Case:
    name: str
    run: Callable[[Context], Section]


CASES: list[Case] = []


def case(name: str) -> Callable[[Callable[[Context], Section]], Callable[[Context], Section]]:
    """Register ``f(ctx) -> Section`` as the case ``name``."""
    def register(fn: Callable[[Context], Section]) -> Callable[[Context], Section]:
        if any(c.name == name for c in CASES):
            raise ValueError(f"benchmark case {name!r} registered twice")
        CASES.append(Case(name, fn))
        return fn
    return register


def load() -> list[Case]:
    """Import :data:`MODULES` (which registers their cases) and return the cases in order."""
    for module in MODULES:
        importlib.import_module(module)
    return list(CASES)
