"""Every script in examples/ runs from a foreign working directory, exits 0, prints what it shows and writes its
files where it is told (never into the repository). New scripts are found by glob and run too."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = sorted(EXAMPLES.glob("*.py"))
#: Arguments of a script where its defaults would take longer than a test should.
ARGS = {"many_targets.py": ["500"]}
#: Further runs of a script with other arguments: label -> (script, arguments).
MORE = {"own_subject_path.py --csv": ("own_subject_path.py", ["--csv", str(EXAMPLES / "data" /
                                                                         "fukuchi2018_healthy_rtoe.csv")])}
#: Run alone before the others: it uses the most methods, so it compiles their kernels into numba's cache once
#: (on a fresh install) instead of every script compiling them at the same time.
FIRST = "one_target.py"
#: A guard against a hung script, not a speed limit (a fresh install's first run compiles the kernels).
TIMEOUT_S = 600


def _start(name: str, args: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PINLEG_EXAMPLES_OUT": str(cwd / "out"), "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, str(EXAMPLES / name), *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every script (each from its own empty working directory, outputs to $PINLEG_EXAMPLES_OUT): FIRST alone, then
    the others at once; name -> (returncode, stdout, stderr, cwd, out)."""
    before = sorted(p.name for p in EXAMPLES.rglob("*"))
    todo = {s.name: (s.name, ARGS.get(s.name, [])) for s in SCRIPTS} | MORE
    order = sorted(todo, key=lambda label: label != FIRST)
    done = {}
    for batch in (order[:1], order[1:]):
        started = {}
        for label in batch:
            name, args = todo[label]
            cwd = tmp_path_factory.mktemp(Path(name).stem)
            started[label] = (_start(name, args, cwd), cwd)
        for label, (proc, cwd) in started.items():
            stdout, stderr = proc.communicate(timeout=TIMEOUT_S)
            done[label] = (proc.returncode, stdout, stderr, cwd, cwd / "out")
    assert sorted(p.name for p in EXAMPLES.rglob("*")) == before, "an example wrote into examples/"
    return done


def test_there_are_examples_and_each_is_listed_in_the_readme():
    assert len(SCRIPTS) >= 5
    readme = (EXAMPLES / "README.md").read_text()
    for script in SCRIPTS:
        assert f"`{script.name}`" in readme, f"{script.name} is not in examples/README.md"
        doc = script.read_text().split('"""')[1]
        assert len(doc.strip()) > 80, f"{script.name} has no docstring saying what it shows"


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_example_runs_from_any_directory(runs, script):
    code, stdout, stderr, cwd, out = runs[script.name]
    assert code == 0, f"{script.name} exited {code}:\n{stderr[-3000:]}"
    assert stdout.strip(), f"{script.name} printed nothing"
    assert "Traceback" not in stderr
    assert {p.name for p in cwd.iterdir()} <= {"out"}, "an example wrote into its working directory"


def test_one_target_shows_the_fields_and_an_unreachable_target(runs):
    stdout = runs["one_target.py"][1]
    for method in ("analytical", "ccd", "lmdls", "optimization"):
        assert any(line.startswith(method) and "True" in line for line in stdout.splitlines()), method
    assert "success=False" in stdout and "reason: " in stdout


def test_own_subject_writes_mot_files_that_opensim_reads(runs):
    import opensim

    stdout, out = runs["own_subject_path.py"][1], runs["own_subject_path.py"][4]
    assert "501/501 solved" in stdout
    knees = {}
    for model in ("gait2392", "rajagopal2016"):
        table = opensim.TimeSeriesTable(str(out / f"swing_{model}.mot"))
        assert list(table.getColumnLabels()) == ["hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
        assert table.getTableMetaDataAsString("inDegrees") == "yes"
        values = table.getMatrix().to_numpy()
        assert values.shape == (501, 3) and np.all(np.isfinite(values))
        knees[model] = values[:, 1]
    assert np.all(knees["gait2392"] < 0) and np.allclose(knees["rajagopal2016"], -knees["gait2392"])
    assert np.all((knees["rajagopal2016"] > 0) & (knees["rajagopal2016"] < 120))  # degrees, a knee's range


def test_own_subject_takes_a_path_from_a_csv(runs):
    from pinleg.io import jointfiles

    code, stdout, stderr, _, out = runs["own_subject_path.py --csv"]
    assert code == 0, stderr[-3000:]
    assert "164 targets over 1.09 s" in stdout and "164/164 solved" in stdout
    t, q, names = jointfiles.read_mot(out / "fukuchi2018_healthy_rtoe_gait2392.mot")
    assert q.shape == (164, 3) and names == ["hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    assert np.isclose(t[0], 0.0) and np.all(np.diff(t) > 0)


def test_recorded_trial_writes_a_replay_and_credits_the_data(runs):
    stdout, out = runs["recorded_trial.py"][1], runs["recorded_trial.py"][4]
    assert "Fukuchi et al. 2018" in stdout and "10.7717/peerj.5960" in stdout
    assert "164/164 frames converged" in stdout and "scaled leg from 164 frames: thigh" in stdout
    found = re.search(r"RMS marker error ([0-9.]+) mm on the reference leg, ([0-9.]+) mm on the scaled leg", stdout)
    assert found and float(found[2]) < float(found[1]) / 5  # scaling to the subject removes most of the residual
    page = (out / "recorded_trial.html").read_text()
    assert len(page) > 100_000 and page.lstrip().lower().startswith("<!doctype html") and "</html>" in page


def test_human_urdf_solves_the_swing(runs):
    stdout = runs["human_urdf.py"][1]
    assert stdout.count("251/251 solved") == 2 and "within limits: True" in stdout


def test_many_targets_reports_throughput_and_unreachable_grid_points(runs):
    stdout = runs["many_targets.py"][1]
    assert "500 random reachable targets" in stdout and "targets/s" in stdout
    assert all(f"{m} " in stdout and "100.0%" in stdout for m in ("analytical", "mppi", "lmdls"))
    assert "reachable" in stdout and "reason:" in stdout


def test_opensim_walk_solves_the_setup_and_writes_the_replay_with_its_bones(runs):
    stdout, out = runs["opensim_walk.py"][1], runs["opensim_walk.py"][4]
    assert "IK 0.5-2.5 s: 121 frames, 121 converged" in stdout and "CC BY 3.0" in stdout
    assert "121 frames" in stdout and "20 meshes drawn, 0 bodies as capsules, 0 meshes missing" in stdout
    page = (out / "walk.html").read_text()
    assert len(page) > 2_000_000 and page.lstrip().lower().startswith("<!doctype html") and "</html>" in page
