"""``python -m benchmarks.compare BEFORE [AFTER] [--repeats N] [--only A,B] [--children N]``: two checkouts of pinleg
measured side by side in one run, on the pinleg figures of the goals table (docs/benchmarks.md); prints Markdown.

One worker process per tree (``PYTHONPATH=TREE/src``; AFTER defaults to this repository) loads the leg and the
targets, runs every case once (the warm-up: numba compiles or loads its kernels), then runs the cases on demand;
the parent alternates the trees case by case (before, after; then after, before on the next repeat), so that both
see the same load. Wall and CPU time (``time.process_time``: less sensitive to other processes on a loaded machine)
are the medians of the repeats. Then the one-core analytical rate and the 10,000,000-target memory run, each in
the tree's own ``benchmarks.child``, alternated likewise. The workers use only the public API (``solve``,
``solve_many``, ``solve_trajectory``), so any two versions compare.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: The cases: paper path per method, solve_many on 100,000 targets, one target per pinleg.solve call.
PATH_METHODS = ("lmdls", "nn+lmdls", "ccd", "optimization", "moga", "mppi", "analytical")
CALL_METHODS = ("lmdls", "analytical", "ccd", "mppi")
CASES = [f"path:{m}" for m in PATH_METHODS] + ["many:lmdls"] + [f"call:{m}" for m in CALL_METHODS]
ONE_CORE = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
CHILDREN = {
    "rate": (["many", "--method", "analytical", "--n", "1000000", "--one-core"], ONE_CORE),
    "memory": (["many", "--method", "lmdls", "--n", "10000000"], {}),
}


def worker_cases(only: list[str]) -> dict[str, tuple[Callable[[], Any], int]]:
    """The worker's cases (name -> (call, targets it solves)), on the tree that PYTHONPATH points at."""
    import pinleg

    leg = pinleg.Leg.from_urdf()
    path = pinleg.paper_trajectory().position
    many = leg.fk(leg.random_configurations(100_000, seed=20240501))
    calls = leg.fk(leg.random_configurations(2_000, seed=20240502))
    cases: dict[str, tuple[Callable[[], Any], int]] = {}
    for m in PATH_METHODS:
        cases[f"path:{m}"] = (lambda m=m: pinleg.solve_trajectory(leg, path, method=m), len(path))
    cases["many:lmdls"] = (lambda: pinleg.solve_many(leg, many, method="lmdls"), len(many))
    for m in CALL_METHODS:
        cases[f"call:{m}"] = (lambda m=m: [pinleg.solve(leg, t, m) for t in calls], len(calls))
    return {k: v for k, v in cases.items() if k in only}


def worker(only: list[str]) -> None:
    """Warm every case, print a ready line, then one JSON line of times per case name read from stdin."""
    cases = worker_cases(only)
    for fn, _ in cases.values():
        fn()
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        fn, n = cases[line.strip()]
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        print(json.dumps({"wall": wall / n, "cpu": cpu / n}), flush=True)


def _env(tree: Path, extra: dict[str, str]) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": f"{tree / 'src'}{os.pathsep}{tree}", **extra}


def alternate_workers(trees: dict[str, Path], only: list[str], repeats: int) -> dict[tuple[str, str], list[dict]]:
    """(tree label, case) -> the workers' timings, the trees alternated case by case."""
    procs = {
        k: subprocess.Popen(
            [sys.executable, __file__, "--worker", "--only", ",".join(only)],
            cwd=t,
            env=_env(t, {}),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for k, t in trees.items()
    }
    for p in procs.values():
        assert p.stdout is not None and json.loads(p.stdout.readline())["ready"]
    got: dict[tuple[str, str], list[dict]] = {}
    for r in range(repeats):
        order = list(trees) if r % 2 == 0 else list(trees)[::-1]
        for case in only:
            for k in order:
                p = procs[k]
                assert p.stdin is not None and p.stdout is not None
                p.stdin.write(case + "\n")
                p.stdin.flush()
                got.setdefault((k, case), []).append(json.loads(p.stdout.readline()))
        print(f"repeat {r + 1}/{repeats}", file=sys.stderr, flush=True)
    for p in procs.values():
        assert p.stdin is not None
        p.stdin.close()
        p.wait()
    return got


def alternate_children(trees: dict[str, Path], repeats: int) -> dict[tuple[str, str], list[dict]]:
    """(tree label, child) -> the JSON of each tree's ``benchmarks.child`` runs, alternated."""
    got: dict[tuple[str, str], list[dict]] = {}
    for r in range(repeats):
        order = list(trees) if r % 2 == 0 else list(trees)[::-1]
        for what, (args, extra) in CHILDREN.items():
            for k in order:
                run = subprocess.run(
                    [sys.executable, "-m", "benchmarks.child", *args],
                    cwd=trees[k],
                    env=_env(trees[k], extra),
                    capture_output=True,
                    text=True,
                    timeout=1800,
                    check=True,
                )
                got.setdefault((k, what), []).append(json.loads(run.stdout.strip().splitlines()[-1]))
    return got


def fmt(s: float) -> str:
    """Seconds with a unit, three significant digits."""
    for unit, f in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if s >= f:
            return f"{s / f:.3g} {unit}"
    return f"{s / 1e-9:.3g} ns"


def table(workers: dict[tuple[str, str], list[dict]], children: dict[tuple[str, str], list[dict]]) -> str:
    """The Markdown table: per case the median before, after and their ratio, wall and CPU."""
    lines = [
        "| case | before | after | after / before | CPU before | CPU after | CPU after / before |",
        "|---|---|---|---|---|---|---|",
    ]
    for case in dict.fromkeys(c for _, c in workers):
        scale = 501 if case.startswith("path:") and case not in ("path:lmdls", "path:nn+lmdls") else 1
        med = {
            (k, kind): statistics.median(x[kind] for x in workers[(k, case)]) * scale
            for k in ("before", "after")
            for kind in ("wall", "cpu")
        }
        label = case + (" (the whole path)" if scale > 1 else " (per target)" if case[0] != "c" else " (per call)")
        lines.append(
            f"| {label} | {fmt(med['before', 'wall'])} | {fmt(med['after', 'wall'])} | "
            f"{med['after', 'wall'] / med['before', 'wall']:.3f} | {fmt(med['before', 'cpu'])} | "
            f"{fmt(med['after', 'cpu'])} | {med['after', 'cpu'] / med['before', 'cpu']:.3f} |"
        )
    if children:
        rate = {k: statistics.median(1e6 / x["seconds"] for x in children[(k, "rate")]) for k in ("before", "after")}
        lines.append(
            f"| analytical on one core, targets/s | {rate['before']:.3g} | {rate['after']:.3g} | "
            f"{rate['after'] / rate['before']:.3f} | | | |"
        )
        mem = {k: children[(k, "memory")] for k in ("before", "after")}
        sec = {k: statistics.median(x["seconds"] for x in v) for k, v in mem.items()}
        rss = {k: max(x["peak_rss"] for x in v) / 2**30 for k, v in mem.items()}
        lines.append(
            f"| 10,000,000 targets, lmdls solve_many (peak RSS {rss['before']:.2f} / {rss['after']:.2f} "
            f"GiB) | {fmt(sec['before'])} | {fmt(sec['after'])} | {sec['after'] / sec['before']:.3f} | | | |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.compare", description=__doc__.splitlines()[0])
    p.add_argument("before", nargs="?", type=Path, help="the other checkout (its src/ and benchmarks/)")
    p.add_argument("after", nargs="?", type=Path, default=ROOT, help="default: this repository")
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--only", metavar="A,B", help=f"these cases only (of: {', '.join(CASES)})")
    p.add_argument("--children", type=int, default=2, help="runs of the rate and memory children per tree")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    only = args.only.split(",") if args.only else CASES
    if args.worker:  # run as a script: its folder (benchmarks/) off the path, the tree's pinleg found first
        sys.path[:] = [d for d in sys.path if Path(d or ".").resolve() != Path(__file__).resolve().parent]
        worker(only)
        return 0
    if args.before is None or not (args.before / "src" / "pinleg").is_dir():
        p.error("BEFORE must be a pinleg checkout (with src/pinleg)")
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    print(table(alternate_workers(trees, only, args.repeats), alternate_children(trees, args.children)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
