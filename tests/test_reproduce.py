"""The reproduce job: every file exists and parses, the RMSE recomputed from the joint files with Pinocchio FK is
the one reported, JSON is strict, a re-run replaces the folder whole, an interrupted run leaves it untouched."""

import json
import math
import os

import numpy as np
import pytest

import pinleg
from pinleg import OptionError
from pinleg.app import reproduce
from pinleg.io.jointfiles import read_csv, read_mot

#: every method; the networks train on a small in-memory set here (their full training has its own tests)
METHODS = list(pinleg.METHODS)
SMALL_NET = {"samples": 3000, "max_iter": 100, "cache": False}
OPTIONS = {"nn": SMALL_NET, "nn+lmdls": SMALL_NET, "moga": {"max_iterations": 60}}
SAMPLES = 51


def _strict_json(text):
    def refuse(token):
        raise ValueError(f"non-standard JSON constant {token}")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "run"
    doc = reproduce.run(out, samples=SAMPLES, seed=0, methods=METHODS, repeats=1, progress=False,
                        workspace_samples=3000, options=OPTIONS)
    return out, doc


def test_every_file_exists_and_parses(run_dir):
    out, doc = run_dir
    data = _strict_json((out / "results.json").read_text())
    assert data == _strict_json(json.dumps(doc, allow_nan=False))
    rows = [r for m in METHODS for r in [m, *reproduce.VARIANTS.get(m, {})]]   # each method, then its variants
    assert list(data["methods"]) == rows
    assert data["methods"]["lmdls-plain"]["options"]["null_gain"] == 0.0
    tr = data["trajectory"]
    assert tr["samples"] == SAMPLES == len(tr["t"]) == len(tr["target"]) and tr["duration_s"] == pytest.approx(0.5)
    np.testing.assert_allclose(tr["target"], pinleg.paper_trajectory(SAMPLES).position)
    table = (out / "table5.md").read_text()
    for name in METHODS:
        assert f"| {name}" in table
        for png in reproduce.figure_names(name):
            assert (out / "figures" / png).read_bytes()[:4] == b"\x89PNG"
        assert (out / "animations" / f"{name}.html").stat().st_size > 1000  # nn+lmdls keeps its '+'
        t, q, names = read_csv(out / "joints" / f"{name}.csv")
        tm, qm, names_m = read_mot(out / "joints" / f"{name}.mot")
        assert names == names_m == ["hip", "knee", "ankle"]
        np.testing.assert_allclose(tm, t, atol=1e-15)
        np.testing.assert_allclose(qm, q, atol=1e-12)
    assert (out / "animations" / "all_methods.html").is_file()
    for png in ("workspace_trajectory.png", "comparison.png", "joints_all_methods.png"):
        assert (out / "figures" / png).read_bytes()[:4] == b"\x89PNG"
    assert "fig. 52" in (out / "figures" / "README.md").read_text()
    steps = data["step_times_s"]
    assert list(steps)[0] == "_compile" and steps["_compile"] >= 0   # compiling is a step of its own, first


def test_precompile_builds_each_untrained_method_once(monkeypatch):
    """The compile step builds one solver per method (so its kernels compile or load), never a network."""
    from pinleg.solvers import precompile as pc

    built = []
    monkeypatch.setattr(pc, "make_solver", lambda leg, method: built.append((leg.nq, method)))
    assert pc.precompile(["lmdls", "nn", "ccd", "lmdls", "nn+lmdls"]) >= 0
    assert built == [(3, "lmdls"), (3, "ccd")]


def test_the_run_has_the_usual_modes(run_dir):
    """mkdtemp's private 0700 is not left on the run: folders 0777 and files 0666 under the umask."""
    out, _ = run_dir
    mask = os.umask(0)
    os.umask(mask)
    entries = [out, *out.rglob("*")]
    assert len(entries) > 10
    for p in entries:
        assert p.stat().st_mode & 0o777 == (0o777 if p.is_dir() else 0o666) & ~mask, p


def test_rmse_recomputed_from_the_joint_files(run_dir, leg):
    out, doc = run_dir
    targets = np.array(doc["trajectory"]["target"])
    for name, r in doc["methods"].items():
        _, q, _ = read_csv(out / "joints" / f"{name}.csv")
        err = np.linalg.norm(leg.fk(q, fast=False) - targets, axis=1)  # Pinocchio's FK, not the planar path
        assert r["rmse_m"] == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-6, abs=1e-13), name
        assert r["max_error_m"] == pytest.approx(float(err.max()), rel=1e-6, abs=1e-13), name
        lo, hi = np.degrees(q.min(axis=0)), np.degrees(q.max(axis=0))
        np.testing.assert_allclose(np.array(r["joint_range_deg"]), np.column_stack([lo, hi]), atol=1e-9)


def test_metrics_are_consistent(run_dir, leg):
    out, doc = run_dir
    t = np.array(doc["trajectory"]["t"])
    for name, r in doc["methods"].items():
        _, q, _ = read_csv(out / "joints" / f"{name}.csv")
        ci = pinleg.comfort_index(leg, q, t)
        expected = "inf" if math.isinf(ci.value) else pytest.approx(ci.value, rel=1e-9)
        assert r["comfort_index"] == expected
        assert r["within_limits_fraction"] == pytest.approx(float(np.mean(leg.within_limits(q))))
        assert r["time_s"] > 0 and r["time_per_sample_s"] == pytest.approx(r["time_s"] / SAMPLES)
        assert r["repeats"] == len(r["time_runs_s"]) == 1
        assert set(r["comfort_terms"]) == {"energy", "com", "barrier"}
    assert doc["methods"]["analytical"]["paper"] is None
    assert doc["methods"]["ccd"]["paper"]["comfort_index"] == "inf"
    assert doc["methods"]["lmdls"]["paper"]["rmse"] == 0.0299
    assert doc["methods"]["nn+lmdls"]["paper"] is None and doc["methods"]["nn"]["trained"] is True
    assert doc["methods"]["moga"]["options"]["max_iterations"] == 60
    # the network on both training sets, each with what it reaches on the paper path
    variants = doc["network_variants"]
    assert set(variants) == {"uniform", "analytical"}
    target = np.array(doc["trajectory"]["target"])
    for training, v in variants.items():
        net = pinleg.make_solver(leg, "nn", **{**OPTIONS["nn"], "training": training})
        err = np.linalg.norm(leg.fk(net.predict(target)) - target, axis=1)
        assert v["paper_rmse_m"] == pytest.approx(float(np.sqrt(np.mean(err**2))), rel=1e-9)
        assert v["report"]["test_tip_rmse_m"] > 0
    assert "## The network on two training sets" in (out / "table5.md").read_text()


def test_rerun_replaces_the_folder_cleanly(tmp_path):
    out = tmp_path / "run"
    reproduce.run(out, samples=12, methods=["analytical", "ccd"], repeats=1, progress=False, workspace_samples=200,
                  animations=False)
    assert (out / "joints" / "ccd.csv").is_file()
    doc = reproduce.run(out, samples=12, methods=["analytical"], repeats=1, progress=False, workspace_samples=200,
                        animations=False)
    assert list(doc["methods"]) == ["analytical"]
    assert sorted(p.name for p in (out / "joints").iterdir()) == ["analytical.csv", "analytical.mot"]
    assert not (out / "animations").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary or old sibling folders left


def test_interrupted_run_leaves_the_earlier_run_untouched(tmp_path, monkeypatch):
    out = tmp_path / "run"
    reproduce.run(out, samples=12, methods=["analytical"], repeats=1, progress=False, workspace_samples=200,
                  animations=False)
    before = (out / "results.json").read_bytes()

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pinleg.viz.plots, "workspace_figure", interrupt)   # a Ctrl-C in the figures step
    with pytest.raises(KeyboardInterrupt):
        reproduce.run(out, samples=12, methods=["analytical", "ccd"], repeats=1, progress=False, animations=False)
    assert (out / "results.json").read_bytes() == before
    assert not (out / "joints" / "ccd.csv").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_bad_arguments(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    with pytest.raises(OptionError, match="refusing"):
        reproduce.run(tmp_path / "mine", samples=12, methods=["analytical"], progress=False)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
    with pytest.raises(OptionError, match="unknown method"):
        reproduce.run(tmp_path / "x", methods="analytical,nope", progress=False)
    with pytest.raises(OptionError, match="samples"):
        reproduce.run(tmp_path / "x", samples=3, progress=False)
    with pytest.raises(OptionError, match="repeats"):
        reproduce.run(tmp_path / "x", repeats=0, progress=False)
    (tmp_path / "file").write_text("")
    with pytest.raises(OptionError, match="not a folder"):
        reproduce.run(tmp_path / "file", methods=["analytical"], progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "mine"]


def test_auto_repeats_rule():
    assert reproduce.auto_repeats(0.01) == 5
    assert reproduce.auto_repeats(3.0) == 3
    assert reproduce.auto_repeats(60.0) == 1


def test_json_number():
    assert reproduce.json_number(float("inf")) == "inf"
    assert reproduce.json_number(float("nan")) is None
    assert reproduce.json_number(np.float64(1.5)) == 1.5


def test_docs_regions_are_rewritten_from_the_run(run_dir, tmp_path):
    """--docs: the marked regions of results.md and methods.md hold this run's numbers; the prose is kept."""
    from pathlib import Path

    from pinleg.app import reproduce_docs

    _, doc = run_dir
    repo_docs = Path(__file__).resolve().parents[1] / "docs"
    for name in reproduce_docs.REGIONS:
        (tmp_path / name).write_text((repo_docs / name).read_text())
    before = (tmp_path / "results.md").read_text()
    reproduce_docs.write_docs(doc, tmp_path, "pinleg reproduce --out X --docs docs")
    results, methods = (tmp_path / "results.md").read_text(), (tmp_path / "methods.md").read_text()
    assert "pinleg reproduce --out X --docs docs" in results
    for name, r in doc["methods"].items():
        row = next(line for line in results.splitlines() if line.startswith(f"| {name} ") and "paper" not in line
                   and line.count("|") == 12)
        assert reproduce_docs.num(r["rmse_m"], ".1e") in row and reproduce_docs.share(r["success_fraction"]) in row
        assert f"| {name} | {reproduce_docs.num(r['rmse_m'], '.2g')} |" in methods
    cycles = [v["rms_all_deg"] for k, v in doc["realism"].items() if k.endswith("/lmdls")]
    assert f"| lmdls | {np.mean(cycles):.1f} | {np.max(cycles):.1f} | {len(cycles)} | — (no fit) | — |" in results
    held, inside = ([v["rms_all_deg"] for k, v in doc["realism"].items() if k.endswith(end)]
                    for end in ("/human", "/human (in-sample)"))
    assert (f"| human | {np.mean(held):.1f} | {np.max(held):.1f} | {len(held)} | {np.mean(inside):.1f} | "
            f"{np.max(inside):.1f} |") in results
    assert "held out" in results.split("<!-- BEGIN reproduce-realism")[1].split("\n")[1]
    # the hand-written text outside the regions is untouched
    assert results.split("<!-- BEGIN reproduce-run")[0] == before.split("<!-- BEGIN reproduce-run")[0]
    assert results.split("<!-- END reproduce-realism -->")[1] == before.split("<!-- END reproduce-realism -->")[1]


def test_docs_rewrite_the_readme_table_beside_the_docs_folder(run_dir, tmp_path):
    """--docs also rewrites the README's run and Table 5 regions (the README sits beside docs/); its prose is kept."""
    from pathlib import Path

    from pinleg.app import reproduce_docs

    _, doc = run_dir
    repo = Path(__file__).resolve().parents[1]
    (tmp_path / "docs").mkdir()
    for name in reproduce_docs.REGIONS:
        (tmp_path / "docs" / name).write_text((repo / "docs" / name).read_text())
    (tmp_path / "README.md").write_text((repo / "README.md").read_text())
    written = reproduce_docs.write_docs(doc, tmp_path / "docs", "pinleg reproduce --out X --docs docs")
    readme = (tmp_path / "README.md").read_text()
    assert tmp_path / "README.md" in written and "pinleg reproduce --out X --docs docs" in readme
    for name, r in doc["methods"].items():
        assert any(line.startswith(f"| {name} ") and reproduce_docs.num(r["rmse_m"], ".1e") in line
                   for line in readme.splitlines())
    assert readme.split("<!-- BEGIN reproduce-run")[0] == (repo / "README.md").read_text().split(
        "<!-- BEGIN reproduce-run")[0]


def test_docs_figures_are_the_runs(run_dir, tmp_path):
    """--docs copies the run's figures over those the docs folder shows (and only those): figures and tables of
    the docs come from one run."""
    from pathlib import Path

    from pinleg.app import reproduce_docs

    out, doc = run_dir
    repo = Path(__file__).resolve().parents[1]
    (tmp_path / "figures").mkdir()
    for name in reproduce_docs.REGIONS:
        (tmp_path / name).write_text((repo / "docs" / name).read_text())
    for name in ("comparison.png", "realism.png", "human_cv.png"):
        (tmp_path / "figures" / name).write_bytes(b"an older figure")
    written = reproduce_docs.write_docs(doc, tmp_path, "pinleg reproduce --out X --docs docs", figures=out / "figures")
    for name in ("comparison.png", "realism.png"):
        assert (tmp_path / "figures" / name).read_bytes() == (out / "figures" / name).read_bytes()
        assert tmp_path / "figures" / name in written
    assert (tmp_path / "figures" / "human_cv.png").read_bytes() == b"an older figure"  # not a figure of the run
    assert not (tmp_path / "figures" / "workspace_trajectory.png").exists()


def test_shares_keep_a_decimal_unless_exact():
    from pinleg.app.reproduce_docs import share

    assert share(499 / 501) == "99.6 %" and share(1.0) == "100 %" and share(0.0) == "0 %"
    assert share(0.9999) == "100.0 %"


def test_docs_needs_a_full_run_and_marked_files(tmp_path, capsys):
    from pinleg.app.cli import main

    assert main(["reproduce", "--out", str(tmp_path / "r"), "--docs", str(tmp_path), "--methods", "lmdls"]) == 2
    assert "--docs publishes a full run" in capsys.readouterr().err
    (tmp_path / "results.md").write_text("no regions\n")
    (tmp_path / "methods.md").write_text("no regions\n")
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--docs", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "reproduce-run" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_realism_beside_table5(run_dir):
    """The realism table (every method on recorded gait) is in table5.md and realism.md, its figure in figures/,
    its numbers in results.json; human is the closest to the recordings."""
    out, doc = run_dir
    assert "## Realism" in (out / "table5.md").read_text() and (out / "realism.md").is_file()
    assert (out / "figures" / "realism.png").read_bytes()[:4] == b"\x89PNG"
    mean = {m: np.mean([v["rms_all_deg"] for k, v in doc["realism"].items() if k.endswith("/" + m)]) for m in METHODS}
    assert min(mean, key=mean.get) == "human"


def test_the_repository_docs_hold_every_region_once():
    from pathlib import Path

    from pinleg.app.reproduce_docs import check_docs

    check_docs(Path(__file__).resolve().parents[1] / "docs")  # an OptionError names a region lost in an edit


def test_networks_train_in_a_child_process_into_the_cache(tmp_path):
    """The helper fills the network cache (the parent then loads, not trains) and reports the fitting time;
    options that are not plain JSON, a network kept in memory, or no network and no kernels to share start
    nothing."""
    from pinleg.solvers import precompile as pc

    assert pc.start_helper(["lmdls"], {"lmdls": {}}) is None
    assert pc.start_helper(["nn"], {"nn": {"cache_dir": tmp_path}}) is None   # a Path is not plain JSON
    assert pc.start_helper(["nn"], {"nn": {"cache": False}}) is None
    opts = {"samples": 400, "max_iter": 5, "seed": 3, "cache_dir": str(tmp_path)}
    helper = pc.start_helper(["nn"], {"nn": opts})
    assert helper.compile == [] and helper.wait_compiled() == {}
    times = helper.training_times()
    assert set(times) == {"nn"} and times["nn"] > 0
    solver = pinleg.make_solver(pinleg.Leg.from_urdf(), "nn", **opts)
    assert not solver.trained and list(tmp_path.glob("nn-*.npz"))


def test_the_schedule_compiles_each_kernel_set_once():
    """Every method's kernels are compiled by exactly one of the two processes; the helper starts with the
    analytical kernels that the analytical training set needs, human's follow them there, and nn+lmdls's network
    is a plain nn network (its refinement's options are not the network's)."""
    from pinleg.solvers import precompile as pc

    nets = pc.network_jobs({"nn": {"seed": 0}, "nn+lmdls": {"seed": 0, "tol": 1e-9, "restarts": 2}, "ccd": {}})
    assert nets == {"nn": {"training": "uniform", "seed": 0}, "nn+lmdls": {"training": "analytical", "seed": 0}}
    mine, theirs = pc.schedule(METHODS, nets)
    assert sorted(mine + theirs) == sorted(pc.kernel_methods(METHODS)) and not set(mine) & set(theirs)
    assert theirs[0] == "analytical" and "nn" not in mine + theirs
    assert theirs.index("human") > theirs.index("analytical")   # human's kernels build on the analytical ones
    assert pc.schedule(["nn+lmdls"], nets)[1][0] == "analytical"   # compiled for the training set only
    # this process starts with the leg's own kinematics (LEG_S), so the longest set goes to the idle helper
    assert pc.schedule(["lmdls", "ccd"], {}) == (["ccd"], ["lmdls"])


def test_the_helper_builds_its_share_then_only_the_networks(monkeypatch, capsys):
    from pinleg.solvers import precompile as pc

    built = []
    monkeypatch.setattr(pc, "make_solver", lambda leg, method, **o: built.append((method, o)))
    pc.work({"compile": ["analytical", "ccd"], "train": pc.network_jobs({"nn+lmdls": {"seed": 1, "tol": 1e-9}})})
    assert built == [("analytical", {}), ("ccd", {}), ("nn", {"training": "analytical", "seed": 1})]
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [m.get("compiled") for m in lines[:2]] == ["analytical", "ccd"] and lines[2]["trained"] == {"nn+lmdls": 0.0}


def test_a_failed_helper_leaves_its_share_to_this_process(monkeypatch):
    """A helper that dies before reporting its share: this process compiles it (the run goes on)."""
    import sys

    from pinleg.solvers import precompile as pc

    built = []
    monkeypatch.setattr(pc, "make_solver", lambda leg, method: built.append(method))
    helper = pc.Helper(["ccd", "mppi"], {"nn": {}}, command=[sys.executable, "-c", "raise SystemExit(3)"])
    assert pc.precompile(["lmdls", "ccd", "mppi", "human"], helper) >= 0
    own = sorted(["analytical", "lmdls"], key=pc.weight, reverse=True)   # its own longest first (COMPILE_S),
    assert built == own + ["human", "ccd", "mppi"]                         # human's after the analytical ones,
    # then the share the helper left
    assert helper.training_times() == {}


def test_the_helper_is_killed_when_the_run_fails(tmp_path, monkeypatch):
    import sys

    from pinleg.solvers import precompile as pc

    started = []

    def helper(names, jobs):
        started.append(pc.Helper(["ccd"], {}, command=[sys.executable, "-c", "import time; time.sleep(60)"]))
        return started[0]

    def fail(names, helper):
        raise RuntimeError("compiler broke")

    monkeypatch.setattr(reproduce, "start_helper", helper)
    monkeypatch.setattr(reproduce, "precompile", fail)
    with pytest.raises(RuntimeError, match="compiler broke"):
        reproduce.run(tmp_path / "run", samples=12, methods=["ccd"], repeats=1, progress=False, animations=False)
    assert started[0].process.poll() is not None   # ended, not left running
    assert list(tmp_path.iterdir()) == []
