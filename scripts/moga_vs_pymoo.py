"""The compiled NSGA-II of pinleg's moga method against pymoo's NSGA2 on the same problem.

Both run the moga method's problem (F1 = log(tip error + 1e-15), F2 = the log barrier 1e-6 rad inside the box, the
constraint error <= error_cap) with the same population, operators (SBX prob 0.9 eta 5, polynomial mutation eta 20,
binary tournament) and the same number of generations (no early stop), from a uniform first population, on the
same random reachable targets of the reference leg. Printed per engine (medians over the targets): wall time per
target, the least tip error on the final front, the least barrier among front members within 1e-4 m and the share
of targets with such a member, the front size.

    PYTHONPATH=src python scripts/moga_vs_pymoo.py [--targets 20] [--generations 60] [--pop 40] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM

import pinleg
from pinleg.kernels import nsga2
from pinleg.kernels.planar import planar_chain
from pinleg.solvers.base import Task
from pinleg.solvers.moga import ETA_CROSSOVER, ETA_MUTATION, _IKProblem

WITHIN = 1e-4


def run_pymoo(leg, target, pop_size, generations, seed, cap):
    """pymoo's NSGA2 on one target: (final front error (k,), barrier (k,))."""
    problem = _IKProblem(Task(leg, 2), target, cap)
    algorithm = NSGA2(pop_size=pop_size, sampling=leg.random_configurations(pop_size, seed=seed),
                      crossover=SBX(prob=0.9, eta=ETA_CROSSOVER), mutation=PM(eta=ETA_MUTATION),
                      eliminate_duplicates=False)
    algorithm.setup(problem, termination=("n_gen", generations), seed=seed, verbose=False)
    while algorithm.has_next():
        algorithm.next()
    x = np.clip(np.asarray(algorithm.opt.get("X"), dtype=float), leg.lower, leg.upper)
    return problem.objectives(x)


def run_kernel(leg, chain, target, pop_size, generations, seed, cap):
    """pinleg's compiled NSGA-II on one target: (final front error (k,), barrier (k,))."""
    pop = np.empty((pop_size, leg.nq))
    _, _, _, error, bar, rank = nsga2.solve_one(chain, leg.lower, leg.upper, target, leg.comfort_centre, False,
                                                pop_size, 0.02, cap, 0.0, generations, ETA_CROSSOVER, ETA_MUTATION,
                                                seed, pop)
    front = rank == 0
    return error[front], bar[front]


def summary(fronts, times):
    best = [e.min() for e, _ in fronts]
    within = [b[e <= WITHIN].min() for e, b in fronts if np.any(e <= WITHIN)]
    return (f"{np.median(times) * 1e3:8.2f} ms | {np.median(best):9.2e} | "
            f"{(np.median(within) if within else float('nan')):7.3f} | {len(within) / len(fronts):5.0%} | "
            f"{np.median([len(e) for e, _ in fronts]):4.0f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--pop", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    leg = pinleg.Leg.from_urdf()
    chain = planar_chain(leg)
    targets = leg.fk(leg.random_configurations(args.targets, seed=2024))
    cap = 0.01
    run_kernel(leg, chain, targets[0], args.pop, 2, args.seed, cap)          # compile outside the timing
    rows = {"pinleg kernel": run_kernel, "pymoo NSGA2": run_pymoo}
    print(f"{args.targets} targets, population {args.pop}, {args.generations} generations, seed {args.seed}")
    print("engine        | time/target | least error | least barrier within 1e-4 m | share | front")
    for name, fn in rows.items():
        fronts, times = [], []
        for target in targets:
            extra = (chain,) if fn is run_kernel else ()
            t0 = time.perf_counter()
            fronts.append(fn(leg, *extra, target, args.pop, args.generations, args.seed, cap))
            times.append(time.perf_counter() - t0)
        print(f"{name:13s} | {summary(fronts, times)}")


if __name__ == "__main__":
    main()
