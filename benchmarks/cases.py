"""The benchmark's rows. Every pinleg figure times the whole public call with the default options
(``solve_trajectory(leg, path, method=m)``, ``solve_many(leg, targets, method=m)``, ``solve(leg, target, m)``),
after a first call that is reported apart (numba compiling or loading its cache, set-up, a network loading).
The peers: rtb's C++ ``ik_LM`` with joint limits and pink (a QP per step), at lmdls's tolerance."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

import pinleg
from pinleg.app.reproduce import PAPER_TABLE5, VARIANTS

from . import peers
from .registry import Context, Goal, Section, Table, case
from .report import fmt_gib, fmt_m, fmt_ratio, fmt_share, fmt_time
from .runner import Timing, alternate, run_child

RTB, PINK = "rtb ik_LM", "pink"
#: Methods with a vectorised ``solve_many``, timed on the random-target batch.
BATCH = ("lmdls", "nn+lmdls", "analytical", "mppi", "ccd")
#: Methods timed one target per ``pinleg.solve`` call.
FRONT_DOOR = ("lmdls", "analytical", "ccd", "mppi")
#: Speed goals: per target on the paper path (x ik_LM), solve_many (x ik_LM), analytical (targets/s, one core),
#: memory (bytes for 1e7 targets), one call (s) and its ratio to a per-call ik_LM.
PATH_SPEEDUP, MANY_SPEEDUP, RATE, MEMORY, CALL_SPEEDUP = 10.0, 100.0, 1e6, 2 * 2**30, 2.0
#: Methods run through solve_many on ``Sizes.memory`` targets (lmdls: the default method).
MEMORY_METHODS = ("lmdls",)
CALL_BUDGET_S = {"lmdls": 20e-6, "analytical": 20e-6, "ccd": 50e-6, "mppi": 50e-6}
#: The paper's methods: at least as fast as Table 5 at the paper's accuracy (RMSE bound, m) or better.
PAPER_RMSE = {"ccd": 1e-9, "optimization": 1e-9, "moga": 1.34e-4, "mppi": 1e-9}
PAPER_TIME_S = {m: float(PAPER_TABLE5[m]["time_s"]) for m in ("ccd", "optimization", "moga")}
PAPER_TIME_S["mppi"] = 25e-3  # the goal for MPPI is 25 ms, not the paper's 2.8 s
SEED = 20240501
#: human on the paper path: at most this many times the analytical method's time on it.
HUMAN_RATIO = 100.0


def peer_tol(leg: pinleg.Leg) -> float:
    """The peers' tolerance (m): lmdls's, so that both stop at the same tip error."""
    return float(pinleg.make_solver(leg, "lmdls").tol)


def quality(leg: pinleg.Leg, q: np.ndarray, targets: np.ndarray, tol: float, success=None) -> dict[str, float]:
    """RMSE and max of the tip error (m, pinleg's FK), the share inside the limits, and the share successful:
    the method's own verdict, or for a peer error <= tol inside the limits."""
    err = np.linalg.norm(leg.fk(q) - targets, axis=1)
    inside = leg.within_limits(q)
    ok = (err <= tol) & inside if success is None else np.asarray(success, bool)
    return {"rmse": float(np.sqrt(np.mean(err**2))), "max": float(err.max()), "within": float(inside.mean()),
            "success": float(ok.mean())}


def _answers(out: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """(q, success or None) of a pinleg result or a peer's run."""
    if isinstance(out, peers.PeerRun):
        return out.q, None
    return np.asarray(out.q), np.asarray(out.success)


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or not b else a / b


def _pink_goal(where: str, per: dict[str, float], m: str) -> Goal:
    r = _ratio(per[PINK], per[m])
    return Goal(f"{m} faster than pink ({where})", f"{fmt_ratio(r)} ({fmt_time(per[m])} vs {fmt_time(per[PINK])})",
                r is not None and r > 1.0)


def _row_quality(ctx: Context, t: Timing, targets: np.ndarray, tol: float) -> dict[str, float]:
    q, success = _answers(t.last)
    return quality(ctx.leg, q, targets, tol, success)


# ---------------------------------------------------------------------------------------------- paper path
def _path_calls(ctx: Context, tol: float) -> dict[str, Callable[[], Any]]:
    leg, path = ctx.leg, ctx.path
    calls: dict[str, Callable[[], Any]] = {}
    for m in pinleg.METHODS:
        calls[m] = partial(pinleg.solve_trajectory, leg, path, method=m)
        for label, options in VARIANTS.get(m, {}).items():  # Table 5's extra rows (lmdls-plain)
            extra: dict[str, Any] = dict(options)
            calls[label] = partial(pinleg.solve_trajectory, leg, path, method=m, **extra)
    calls[RTB] = lambda: peers.rtb_ik_lm(path, warm=True, tol=tol)
    calls[PINK] = lambda: peers.pink_ik(path, warm=True, tol=tol)
    return calls


def _path_goals(per: dict[str, float], qual: dict[str, dict], n: int) -> list[Goal]:
    goals = []
    for m in ("lmdls", "nn+lmdls"):
        r = _ratio(per[RTB], per[m])
        goals.append(Goal(f"{m} on the paper path >= {PATH_SPEEDUP:g}x faster per target than ik_LM",
                          f"{fmt_ratio(r)} ({fmt_time(per[m])} vs {fmt_time(per[RTB])})",
                          r is not None and r >= PATH_SPEEDUP))
        goals.append(_pink_goal("paper path, per target", per, m))
    r = _ratio(per["human"], per["analytical"])
    goals.append(Goal(f"human on the paper path (far from gait) <= {HUMAN_RATIO:g}x the analytical method's time",
                      f"{fmt_ratio(r)} ({fmt_time(per['human'] * n)} vs {fmt_time(per['analytical'] * n)})",
                      r is not None and r <= HUMAN_RATIO))
    for m, bound in PAPER_RMSE.items():
        t, rmse = per[m] * n, qual[m]["rmse"]
        goals.append(Goal(f"{m}: paper path <= {fmt_time(PAPER_TIME_S[m])} at RMSE <= {bound:g} m",
                          f"{fmt_time(t)}, RMSE {fmt_m(rmse)} m", t <= PAPER_TIME_S[m] and rmse <= bound))
    return goals


@case("path")
def paper_path(ctx: Context) -> Section:
    """Every method on the 501-sample paper path through solve_trajectory, against both peers warm-started."""
    tol = peer_tol(ctx.leg)
    n = len(ctx.path)
    ctx.log(f"  paper path ({n} samples)")
    timings = alternate(_path_calls(ctx, tol), ctx.sizes.repeats, ctx.sizes.budget_s, ctx.log)
    per = {k: t.median_s / n for k, t in timings.items()}
    qual = {k: _row_quality(ctx, t, ctx.path, tol) for k, t in timings.items()}
    rows = [[f"`{k}`", fmt_time(t.first_s), fmt_time(t.median_s), fmt_time(per[k]), len(t.times_s),
             fmt_m(qual[k]["rmse"]), fmt_m(qual[k]["max"]), fmt_share(qual[k]["success"]),
             fmt_share(qual[k]["within"]), fmt_ratio(_ratio(per[RTB], per[k])),
             fmt_ratio(_ratio(per[PINK], per[k]))] for k, t in timings.items()]
    headers = ["method", "first call", f"time ({n})", "per target", "runs", "RMSE (m)", "max error (m)",
               "success", "within limits", "vs ik_LM", "vs pink"]
    text = (f"`pinleg.solve_trajectory(leg, path, method=m)` with the default options on the paper's {n}-sample "
            "path (Table 3), each sample warm-started from the previous answer; the peers likewise, at lmdls's "
            f"tolerance {tol:g} m. Time: median of the timed runs of the whole call (alternated); first call: "
            "the warm-up, apart. `vs ik_LM`, `vs pink`: how many times faster per target than the peer.")
    return Section("The paper trajectory", text, [Table(headers, rows)], _path_goals(per, qual, n),
                   {"per_target_s": per, "quality": qual})


#: Timed runs of the human-vs-analytical case (the issue's measure: the best of 5 in a warm process).
HUMAN_RUNS = 5


@case("human-path")
def human_path(ctx: Context) -> Section:
    """``human`` against the analytical method on the paper path (far from gait), each solver built once (a warm
    process), alternated: best and median of :data:`HUMAN_RUNS` timed runs after a warm-up, their ratio, and
    human's answer checked exact and inside the limits."""
    n = len(ctx.path)
    ctx.log(f"  human vs analytical, paper path ({n} samples)")
    solvers = {m: pinleg.make_solver(ctx.leg, m) for m in ("human", "analytical")}
    calls = {m: partial(pinleg.solve_trajectory, ctx.leg, ctx.path, solver=s) for m, s in solvers.items()}
    timings = alternate(calls, HUMAN_RUNS, float("inf"), ctx.log)
    best = {m: min(t.times_s) for m, t in timings.items()}
    qual = {m: _row_quality(ctx, t, ctx.path, 1e-6) for m, t in timings.items()}
    rows = [[f"`{m}`", fmt_time(best[m]), fmt_time(t.median_s), fmt_m(qual[m]["rmse"]),
             fmt_share(qual[m]["within"])] for m, t in timings.items()]
    ratio, median_ratio = (_ratio(best["human"], best["analytical"]),
                           _ratio(timings["human"].median_s, timings["analytical"].median_s))
    rows.append(["human / analytical", fmt_ratio(ratio), fmt_ratio(median_ratio), "", ""])
    exact = qual["human"]["rmse"] <= 1e-6 and qual["human"]["within"] == 1.0
    goals = [Goal(f"human on the paper path <= {HUMAN_RATIO:g}x the analytical method (best of {HUMAN_RUNS}), "
                  "tip RMSE <= 1e-6 m, inside the limits",
                  f"{fmt_ratio(ratio)} ({fmt_time(best['human'])} vs {fmt_time(best['analytical'])}), RMSE "
                  f"{fmt_m(qual['human']['rmse'])} m", ratio is not None and ratio <= HUMAN_RATIO and exact)]
    text = (f"`pinleg.solve_trajectory(leg, path, solver=s)` on the paper's {n}-sample path with one `human` and "
            "one `analytical` solver built beforehand (a warm process), alternated: the best and the median of "
            f"{HUMAN_RUNS} timed runs after a warm-up, and their ratio.")
    return Section("human away from gait", text, [Table(["method", f"best of {HUMAN_RUNS}", "median",
                                                         "RMSE (m)", "within limits"], rows)], goals,
                   {"best_s": best, "ratio": ratio})


# ---------------------------------------------------------------------------------------------- many targets
def _many_calls(ctx: Context, targets: np.ndarray, k: int, tol: float) -> dict[str, Callable[[], Any]]:
    leg = ctx.leg
    calls: dict[str, Callable[[], Any]] = {m: partial(pinleg.solve_many, leg, targets, method=m) for m in BATCH}
    calls[RTB] = lambda: peers.rtb_ik_lm(targets[:k], tol=tol)
    calls[PINK] = lambda: peers.pink_ik(targets[:k], tol=tol)
    return calls


@case("many")
def many_targets(ctx: Context) -> Section:
    """solve_many on N random reachable targets from the default start; the peers one target at a time on a
    share of them (their time per target does not depend on N)."""
    tol, n, k = peer_tol(ctx.leg), ctx.sizes.many, ctx.sizes.many_peer
    targets = ctx.targets(n, SEED)
    ctx.log(f"  {n:,} random targets (peers: the first {k:,})")
    timings = alternate(_many_calls(ctx, targets, k, tol), ctx.sizes.repeats, ctx.sizes.budget_s, ctx.log)
    size = {key: (k if key in (RTB, PINK) else n) for key in timings}
    per = {key: t.median_s / size[key] for key, t in timings.items()}
    qual = {key: _row_quality(ctx, t, targets[:size[key]], tol) for key, t in timings.items()}
    rows = [[f"`{key}`", f"{size[key]:,}", fmt_time(t.first_s), fmt_time(t.median_s), fmt_time(per[key]),
             len(t.times_s), fmt_share(qual[key]["success"]), fmt_m(qual[key]["max"]),
             fmt_ratio(_ratio(per[RTB], per[key])), fmt_ratio(_ratio(per[PINK], per[key]))]
            for key, t in timings.items()]
    headers = ["method", "N", "first call", "time", "per target", "runs", "success", "max error (m)", "vs ik_LM",
               "vs pink"]
    r = _ratio(per[RTB], per["lmdls"])
    goal = Goal(f"lmdls solve_many on {n:,} targets >= {MANY_SPEEDUP:g}x faster per target than ik_LM",
                f"{fmt_ratio(r)} ({fmt_time(per['lmdls'])} vs {fmt_time(per[RTB])})",
                r is not None and r >= MANY_SPEEDUP and n >= 100_000)
    goals = [goal, _pink_goal(f"solve_many on {n:,} targets, per target", per, "lmdls")]
    text = (f"`pinleg.solve_many(leg, targets, method=m)` on {n:,} reachable targets (FK of seeded random "
            "in-limit configurations), every target from the default start (the comfort centre; lmdls: its start "
            "table of answers over the workspace, docs/methods.md); the peers "
            f"one target at a time on the first {k:,}. Ratios are per target.")
    return Section("Random reachable targets", text, [Table(headers, rows)], goals,
                   {"per_target_s": per, "quality": qual})


# ---------------------------------------------------------------------------------------------- one core
ONE_CORE_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@case("analytical-rate")
def analytical_rate(ctx: Context) -> Section:
    """The analytical method's comfort-resolved batch on one core (a child process pinned to one CPU)."""
    n = ctx.sizes.rate
    runs = [run_child(["many", "--method", "analytical", "--n", str(n), "--one-core"], ONE_CORE_ENV)
            for _ in range(max(1, ctx.sizes.repeats // 3))]
    best = sorted(runs, key=lambda r: r["seconds"])[len(runs) // 2]
    rate = n / best["seconds"]
    ctx.log(f"  analytical on one core: {rate:.3g} targets/s, success {best['success']:.4f}")
    rows = [[f"{n:,}", len(runs), fmt_time(best["seconds"]), f"{rate:.3g}", fmt_share(best["success"]),
             fmt_m(best["max_error"])]]
    goal = Goal(f"analytical >= {RATE:.0e} targets/s on one core, every target solved",
                f"{rate:.3g} targets/s, success {fmt_share(best['success'])}",
                rate >= RATE and best["success"] == 1.0)
    text = ("`pinleg.solve_many(leg, targets, method=\"analytical\")` (its comfort search choosing the foot angle) "
            "in a child process pinned to one CPU, NUMBA_NUM_THREADS=1 and one BLAS thread, after a warm-up "
            "call; the median of the runs.")
    return Section("The analytical method on one core", text,
                   [Table(["N", "runs", "time", "targets/s", "success", "max error (m)"], rows)], [goal],
                   {"runs": runs})


# ---------------------------------------------------------------------------------------------- memory
@case("memory")
def memory(ctx: Context) -> Section:
    """solve_many on ctx.sizes.memory targets in a child process: time and peak resident memory."""
    n = ctx.sizes.memory
    runs = {m: run_child(["many", "--method", m, "--n", str(n)]) for m in MEMORY_METHODS}
    rows = [[f"`{m}`", f"{n:,}", fmt_time(r["seconds"]), f"{n / r['seconds']:.3g}", fmt_gib(r["peak_rss"]),
             fmt_gib(r["rss_before"]), fmt_share(r["success"]), fmt_m(r["max_error"])] for m, r in runs.items()]
    for m, r in runs.items():
        ctx.log(f"  {m} on {n:,}: {r['seconds']:.3g} s, peak RSS {fmt_gib(r['peak_rss'])}")
    lm = runs["lmdls"]
    goal = Goal(f"{n:,} targets through solve_many (lmdls, the default) in < 2 GiB",
                f"peak RSS {fmt_gib(lm['peak_rss'])}, {fmt_time(lm['seconds'])}",
                lm["peak_rss"] < MEMORY and n >= 10_000_000)
    text = (f"`pinleg.solve_many(leg, targets, method=m)` on {n:,} reachable targets in a child process, after a "
            "warm-up call on 1,000. Peak RSS: the process's resident peak (VmHWM, reset just before the call), "
            "Python, Pinocchio and the targets themselves included; the RSS before the call beside it.")
    headers = ["method", "N", "time", "targets/s", "peak RSS", "RSS before", "success", "max error (m)"]
    return Section("Memory", text, [Table(headers, rows)], [goal], {"runs": runs})


# ---------------------------------------------------------------------------------------------- front door
def _door_calls(ctx: Context, targets: np.ndarray, tol: float) -> dict[str, Callable[[], Any]]:
    leg = ctx.leg
    calls: dict[str, Callable[[], Any]] = {m: partial(_solve_each, leg, targets, m) for m in FRONT_DOOR}
    calls[RTB] = lambda: [peers.rtb_one(t, tol=tol) for t in targets]
    calls[PINK] = lambda: [peers.pink_one(t, tol=tol) for t in targets]
    return calls


def _solve_each(leg: pinleg.Leg, targets: np.ndarray, method: str) -> list:
    """``pinleg.solve`` once per target, in a Python loop."""
    return [pinleg.solve(leg, t, method) for t in targets]


def _door_success(ctx: Context, out: list, targets: np.ndarray, tol: float) -> float:
    if isinstance(out[0], np.ndarray):
        return quality(ctx.leg, np.array(out), targets, tol)["success"]
    return float(np.mean([r.success for r in out]))


def _door_goals(per: dict[str, float]) -> list[Goal]:
    goals = []
    for m, budget in CALL_BUDGET_S.items():
        r = _ratio(per[RTB], per[m])
        goals.append(Goal(f"pinleg.solve(leg, target, \"{m}\") <= {fmt_time(budget)} a call and >= "
                          f"{CALL_SPEEDUP:g}x faster than a per-call ik_LM",
                          f"{fmt_time(per[m])} a call, {fmt_ratio(r)}",
                          per[m] <= budget and r is not None and r >= CALL_SPEEDUP))
        goals.append(_pink_goal("one target per call", per, m))
    return goals


@case("front-door")
def front_door(ctx: Context) -> Section:
    """One target per pinleg.solve call, in a loop, against one target per peer call."""
    tol, n = peer_tol(ctx.leg), ctx.sizes.calls
    targets = ctx.targets(n, SEED + 1)
    ctx.log(f"  {n:,} calls of pinleg.solve")
    timings = alternate(_door_calls(ctx, targets, tol), ctx.sizes.repeats, ctx.sizes.budget_s, ctx.log)
    per = {k: t.median_s / n for k, t in timings.items()}
    rows = [[f"`{k}`", f"{n:,}", fmt_time(t.first_s / n), fmt_time(per[k]), len(t.times_s),
             fmt_share(_door_success(ctx, t.last, targets, tol)), fmt_ratio(_ratio(per[RTB], per[k])),
             fmt_ratio(_ratio(per[PINK], per[k]))] for k, t in timings.items()]
    headers = ["method", "calls", "first loop, per call", "per call", "runs", "success", "vs ik_LM", "vs pink"]
    text = ("`pinleg.solve(leg, target, m)` called once per target in a Python loop, default options, from the "
            "default start; the peers called once per target likewise (rtb: `ETS.ik_LM` on a pose built in the "
            "call; pink: a new configuration per call). Per call: median loop time / calls.")
    return Section("One target per call", text, [Table(headers, rows)], _door_goals(per), {"per_call_s": per})


# ---------------------------------------------------------------------------------------------- first call
def _first_calls(method: str) -> tuple[dict, dict]:
    """(empty numba cache, numba cache on disk): two fresh processes sharing a new NUMBA_CACHE_DIR."""
    cache = tempfile.mkdtemp(prefix="pinleg-numba-")
    try:
        env = {"NUMBA_CACHE_DIR": cache}
        return run_child(["first-call", "--method", method], env), run_child(["first-call", "--method", method], env)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


@case("first-call")
def first_call(ctx: Context) -> Section:
    """Cold start per method: the first solve_trajectory of the paper path in a fresh process, with an empty
    numba cache (compiling) and with the cache on disk (loading), beside the warm second call."""
    methods = ctx.sizes.compile_methods or pinleg.METHODS
    rows, data = [], {}
    for m in methods:
        cold, cached = _first_calls(m)
        data[m] = {"empty_cache": cold, "disk_cache": cached}
        ctx.log(f"  {m}: first call {cold['first_s']:.3g} s (empty cache), {cached['first_s']:.3g} s (on disk)")
        rows.append([f"`{m}`", fmt_time(cold["import_s"]), fmt_time(cold["first_s"]), fmt_time(cached["first_s"]),
                     fmt_time(cached["second_s"]), fmt_time(cold["first_s"] - cached["first_s"])])
    text = ("A fresh process per cell: import pinleg and load the leg (import), then "
            "`solve_trajectory(leg, path, method=m)` twice. The numba cache (NUMBA_CACHE_DIR) is a new empty folder "
            "for the first process, and the one it filled for the second. Compile: the difference of the two "
            "first calls. A network (nn, nn+lmdls) loads from pinleg's own cache (or trains into it) in the first "
            "call. None of this is in any timed figure above. `pinleg reproduce` compiles the kernels of all its "
            "methods as a step of its own (`_compile`), on two cores when the machine has them: a helper process "
            "compiles part of them into the numba cache and then trains the networks, while the run compiles the "
            "rest and then loads the helper's part (`pinleg.solvers.precompile`; docs/results.md has a cold run).")
    headers = ["method", "import", "first call, empty numba cache", "first call, numba cache on disk",
               "second call", "compile"]
    return Section("First call and compile time", text, [Table(headers, rows)], [], data)


# ---------------------------------------------------------------------------------------------- profile
def _where(key: tuple[str, int, str]) -> str:
    """``module/file.py:line(function)`` for a pinleg function, the bare name for a built-in."""
    file, line, func = key
    if file == "~":
        return func
    parts = file.replace("\\", "/").split("/")
    tail = "/".join(parts[parts.index("pinleg"):]) if "pinleg" in parts else parts[-1]
    return f"{tail}:{line}({func})"


def _profile(fn: Callable[[], Any], top: int) -> tuple[float, list[list[str]]]:
    """(profiled total s, the ``top`` functions by own time as table rows) of one call under cProfile."""
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.runcall(fn)
    stats = pstats.Stats(prof)
    total = stats.total_tt  # type: ignore[attr-defined]
    rows = sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:top]  # type: ignore[attr-defined]
    return total, [[f"`{_where(k)}`", f"{v[1]:,}", fmt_time(v[2]), fmt_share(v[2] / total), fmt_time(v[3])]
                   for k, v in rows]


@case("profile")
def profile(ctx: Context, top: int = 8) -> Section:
    """cProfile of lmdls (the default method) on the paper path and on 10,000 random targets, after a warm-up."""
    leg, targets = ctx.leg, ctx.targets(10_000, SEED + 2)
    runs = {"paper path, `solve_trajectory`": lambda: pinleg.solve_trajectory(leg, ctx.path, method="lmdls"),
            "10,000 random targets, `solve_many`": lambda: pinleg.solve_many(leg, targets, method="lmdls")}
    tables, data = [], {}
    for title, fn in runs.items():
        fn()
        total, rows = _profile(fn, top)
        data[title] = total
        tables.append(Table([f"{title}: function (by own time)", "calls", "own time", "share", "cumulative"], rows))
    text = ("Where lmdls's time goes, by cProfile (which adds a cost per Python call, so the shares matter, not "
            "the totals; a compiled numba kernel is one entry).")
    return Section("Where the time goes (lmdls)", text, tables, [], {"profiled_s": data})
