"""``pinleg batch`` on a local Dask cluster: jobs per second on 1 and 2 workers, the engine's overhead per job,
memory per worker.

The jobs: 100 marker-IK trials (``pinleg solve --markers ... --out``), the 24 variants of the recorded trials
of examples/data (3 recordings x TRC/C3D x right/left leg x reference/scaled leg) in turn, each writing its own
files. Two local clusters (1 and 2 single-threaded worker processes, as ``pinleg batch --workers N`` starts
them) stay up side by side; each runs the jobs once to warm up (imports, numba's disk cache), then the timed
batches alternate between them (1, 2, 1, 2, ...). A batch's time is the wall time of :func:`pinleg.batch.run`
(planning, scheduling, the jobs, the summary). The same jobs run alone in this process through ``pinleg``'s
``main``, once a round beside the batches (warm), give the single-run time; the overhead per job is the
1-worker batch's time per job minus it.
Memory: each worker's resident set size after the batches.

Run alone: ``python -m benchmarks.batch [--rounds N] [--docs]`` (``--docs`` rewrites the measured region of
docs/batch.md).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shlex
import statistics
import tempfile
import time
from pathlib import Path

from pinleg.app.cli import main as pinleg_main
from pinleg.batch import run
from pinleg.batch.cluster import connect
from pinleg.io.atomic import rewrite_regions

from .registry import Context, Goal, Section, Table, case
from .runner import ROOT, load_average, machine

DATA = ROOT / "examples" / "data"
TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
MAPS = {"r": "--map RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe",
        "l": "--map LHip=hip,LKnee=knee,LAnkle=ankle,LHeel=heel,LToe=toe --side left"}
JOBS = 100
DOC = ROOT / "docs" / "batch.md"


def trial_jobs(n: int) -> list[str]:
    """``n`` marker-IK jobs, the 24 variants in turn, job ``k`` writing ``k-<variant>.mot`` (and ``.osim``)."""
    variants = [(t, ext, side, scale) for t in TRIALS for ext in ("trc", "c3d") for side in MAPS
                for scale in (False, True)]
    lines = []
    for k in range(n):
        trial, ext, side, scale = variants[k % len(variants)]
        name = f"{k:03d}-{trial}_{ext}_{side}{'_scaled' if scale else ''}"
        extra = f" --scale --osim {name}.osim" if scale else ""
        lines.append(f"solve --markers {DATA / f'{trial}.{ext}'} {MAPS[side]}{extra} --out {name}.mot")
    return lines


def single_runs(lines: list[str], folder: Path) -> list[float]:
    """The time (s) of each job run alone in this process (``pinleg`` main), its outputs into ``folder``."""
    times = []
    for line in lines:
        argv = shlex.split(line)
        for i in range(1, len(argv)):
            if argv[i - 1] in ("--out", "--osim"):
                argv[i] = str(folder / argv[i])
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert pinleg_main(argv) == 0, line
        times.append(time.perf_counter() - t0)
    return times


def _rss_mb() -> float:
    import psutil

    return psutil.Process().memory_info().rss / 2**20


def failing_jobs(n: int) -> list[str]:
    """``n`` jobs that fail at once (their input is missing): the engine's own cost per job."""
    return [f"solve --markers missing-{k}.trc {MAPS['r']} --out {k}.mot" for k in range(n)]


def measure(rounds: int, log=print) -> dict:
    """Jobs per second of ``rounds`` alternated batches on 1 and 2 workers, the start of a 1-worker cluster and
    its first batch, the engine rate, the single runs, worker memory."""
    lines = trial_jobs(JOBS)
    load_start = load_average()
    walls: dict[int, list[float]] = {1: [], 2: []}
    worker_s: list[float] = []
    alone_s: list[float] = []  # the mean time of a job alone, a round
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        folder = Path(tmp)
        t0 = time.perf_counter()
        clients = {1: stack.enter_context(connect(workers=1))}
        start_s = time.perf_counter() - t0
        clients[2] = stack.enter_context(connect(workers=2))
        for r in range(rounds + 1):  # round 0: the warm-up
            for n, client in clients.items():
                t0 = time.perf_counter()
                result = run(lines, folder / f"out-{n}-{r}", client, progress=False, say=None)
                wall = time.perf_counter() - t0
                assert result.status == 0, [row.error for row in result.rows if row.error]
                if r == 0 and n == 1:
                    start_s += max(res.seconds for res in result.results.values())
                if r:
                    walls[n].append(wall)
                    worker_s += [res.seconds for res in result.results.values()] if n == 1 else []
                log(f"  round {r}, {n} worker(s): {JOBS / wall:.1f} jobs/s")
            alone = single_runs(lines, folder / f"alone-{r}")  # beside the batches of this round
            alone_s += [statistics.fmean(alone)] if r else []
        engine = []
        for r in range(rounds):
            t0 = time.perf_counter()
            run(failing_jobs(2 * JOBS), folder / f"fail-{r}", clients[2], progress=False, say=None)
            engine.append(2 * JOBS / (time.perf_counter() - t0))
        rss = {n: sorted(c.run(_rss_mb).values()) for n, c in clients.items()}
    return {"walls": walls, "rss_mb": rss, "alone_s": alone_s, "worker_s": worker_s, "start_s": start_s,
            "engine_per_s": statistics.median(engine), "load_start": load_start}


def estimate(data: dict, trials: int = 10_000, cores: int = 100) -> Table:
    """A study of ``trials`` such trials on ``cores`` single-threaded workers, from the measured numbers."""
    per_job = statistics.median(data["walls"][1]) / JOBS
    compute, engine = trials * per_job / cores, trials / data["engine_per_s"]
    total = data["start_s"] + max(compute, engine)
    return Table(["term", "from", "s"],
                 [["compute", f"{trials:,} x {1e3 * per_job:.1f} ms / {cores} workers", f"{compute:.0f}"],
                  ["engine", f"{trials:,} / {data['engine_per_s']:.0f} jobs/s", f"{engine:.0f}"],
                  ["start", "a 1-worker cluster's start and first job", f"{data['start_s']:.0f}"],
                  [f"**{trials:,} trials on {cores} cores**", "start + max(compute, engine)",
                   f"**{total:.0f}** ({total / 60:.1f} min)"]])


def section_of(data: dict) -> Section:
    walls, alone = data["walls"], data["alone_s"]
    rate = {n: JOBS / statistics.median(w) for n, w in walls.items()}
    per_job = statistics.median(walls[1]) / JOBS
    alone_mean = statistics.median(alone)
    overhead = per_job - alone_mean
    speedup = rate[2] / rate[1]
    rss = data["rss_mb"]
    table = Table(["workers", "jobs/s (median)", "batches", "time per job (ms)", "speed-up", "worker RSS (MB)"],
                  [[str(n), f"{rate[n]:.1f}", str(len(walls[n])), f"{1e3 / rate[n]:.1f}",
                    f"{rate[n] / rate[1]:.2f}x", ", ".join(f"{v:.0f}" for v in rss[n])] for n in (1, 2)])
    jobs = Table(["measure", "ms per job"],
                 [["the job run alone (pinleg main, one process; median of rounds)", f"{1e3 * alone_mean:.1f}"],
                  ["the job inside a worker (scratch, rename, checksum; median)",
                   f"{1e3 * statistics.median(data['worker_s']):.1f}"],
                  ["1-worker batch, wall time / jobs (median of batches)", f"{1e3 * per_job:.1f}"],
                  ["overhead: the batch's time per job minus the job alone", f"{1e3 * overhead:.1f}"]])
    goals = [Goal("2 workers >= 1.7x the jobs/s of 1", f"{speedup:.2f}x", speedup >= 1.7),
             Goal("overhead per job <= 50 ms", f"{1e3 * overhead:.1f} ms", overhead <= 0.050)]
    text = (f"{JOBS} marker-IK trials (150-200 frames each) through `pinleg.batch.run` on local clusters of 1 and "
            f"2 single-threaded worker processes, alternated batches after a warm-up batch on each.")
    jobs.rows.append(["engine rate: jobs that fail at once, 2 workers (jobs/s)", f"{data['engine_per_s']:.0f}"])
    return Section("Batch on Dask", text, [table, jobs, estimate(data)], goals,
                   {"jobs_per_s": rate, "speedup": speedup, "overhead_s": overhead, "alone_s": alone_mean,
                    "rss_mb": rss, "start_s": data["start_s"], "engine_per_s": data["engine_per_s"],
                    "load_start": data["load_start"]})


@case("batch")
def batch(ctx: Context) -> Section:
    return section_of(measure(max(3, ctx.sizes.repeats), ctx.log))


def _region(section: Section, command: str) -> str:
    from .report import goals, table

    info = machine()
    head = (f"```\n{command}\n```\n\n- Machine: {info['CPU']}, {info['cores']} cores, Python {info['Python']}; "
            f"stamped {info['date']}.\n- Load average (1, 5, 15 min) at the start: {section.data['load_start']}; "
            f"at the end: {load_average()} (on a machine shared with other work, a load above its cores slows the "
            f"2-worker batches most).\n\n")
    return head + "\n\n".join(table(t) for t in section.tables) + "\n\n" + goals(section.goals)


def cli(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.batch", description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=5, help="timed batches on each cluster (default 5)")
    p.add_argument("--docs", action="store_true", help="rewrite the measured region of docs/batch.md")
    args = p.parse_args(argv)
    section = section_of(measure(args.rounds))
    command = "python -m benchmarks.batch" + (f" --rounds {args.rounds}" if args.rounds != 5 else "") + " --docs"
    text = _region(section, command)
    print(text)
    if args.docs:
        rewrite_regions(DOC, {"batch-benchmark": text})
        print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    raise SystemExit(cli())
