"""`pinleg batch` on a real Dask cluster: a scheduler and two workers on 127.0.0.1 (subprocesses), one killed
with SIGKILL mid-run, running 24 marker-IK trials, three OpenSim IK setups (`ik SETUP.xml`, their outputs where
the setups name them), a corrupt C3D and a missing trial; every output equal byte for byte to the same command
run alone; no temporary file left; the summary's rows, the corrupt and missing inputs failing their own jobs
with their reasons; --resume redoing nothing; the local default cluster; jobs of every kind in turn on one
worker; Ctrl-C; bad jobs files (two jobs, or two setups, writing one file) refused before anything runs."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import NamedTuple

import pytest

import pinleg
from pinleg.app.cli import main
from pinleg.batch import read_summary, run
from pinleg.batch.cluster import connect
from pinleg.errors import JobsError
from pinleg.io.jointfiles import read_mot

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
OSIM = DATA / "opensim_gait2392"
TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
RIGHT = "--map RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe"
LEFT = "--map LHip=hip,LKnee=knee,LAnkle=ankle,LHeel=heel,LToe=toe --side left"
#: The environment of the subprocesses: they import this pinleg.
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(pinleg.__file__).parents[1]),
                                                    os.environ.get("PYTHONPATH", "")])}


def _trial_jobs() -> list[str]:
    """24 marker-IK trials: 3 recordings x (TRC, C3D) x (right, left leg) x (reference leg, scaled leg)."""
    lines = []
    for trial in TRIALS:
        for ext in ("trc", "c3d"):
            for side, mapping in (("r", RIGHT), ("l", LEFT)):
                name = f"{trial}_{ext}_{side}"
                lines.append(f"solve --markers trials/{trial}.{ext} {mapping} --out {name}.mot")
                lines.append(f"solve --markers trials/{trial}.{ext} {mapping} --scale "
                             f"--out scaled/{name}.mot --osim scaled/{name}.osim")
    return lines


CORRUPT = f"solve --markers trials/corrupt.c3d {RIGHT} --out corrupt.mot"
MISSING = f"solve --markers trials/missing.trc {RIGHT}  --out missing.mot   # two spaces kept in the summary"

#: Three InverseKinematicsTool setups of OpenSim's gait2392 example, each on a tenth of a second of the walk:
#: (name, time range, results_directory, output_motion_file, report_marker_locations).
SETUPS = (("walk_a", "0.5 0.6", "./", "walk_a_ik.mot", False),
          ("walk_b", "1.0 1.1", "results_b", "walk_b_ik.mot", True),
          ("walk_c", "1.5 1.6", "results_c/", "motions/walk_c.mot", False))
SETUP_JOBS = [f"ik setups/{name}.xml" for name, *_ in SETUPS]
GOOD = [*SETUP_JOBS, *_trial_jobs()]
ALL = [*GOOD, CORRUPT, MISSING]


def _write_setups(folder: Path) -> None:
    """The setups of :data:`SETUPS` in ``folder``, beside a copy of the model and the walk they name."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("subject01_simbody.osim", "subject01_walk1.trc"):
        shutil.copy(OSIM / name, folder)
    text = (OSIM / "subject01_Setup_IK.xml").read_text()
    for name, window, results, motion, locations in SETUPS:
        setup = (text.replace('name="subject01"', f'name="{name}"', 1)
                 .replace("<time_range> 0.5 2.5</time_range>", f"<time_range>{window}</time_range>")
                 .replace("<results_directory>./</results_directory>",
                          f"<results_directory>{results}</results_directory>")
                 .replace("<output_motion_file>subject01_walk1_ik.mot</output_motion_file>",
                          f"<output_motion_file>{motion}</output_motion_file>"
                          + ("<report_marker_locations>true</report_marker_locations>" if locations else "")))
        assert setup.count(window) == 1 and setup.count(motion) == 1
        (folder / f"{name}.xml").write_text(setup)


def _setup_outputs(name: str) -> list[str]:
    """The files a setup of :data:`SETUPS` writes, relative to its folder, in the order the tool writes them."""
    _, _, results, motion, locations = next(s for s in SETUPS if s[0] == name)
    files = [motion, (Path(results) / f"{name}_ik_marker_errors.sto").as_posix()]
    return files + ([(Path(results) / f"{name}_ik_model_marker_locations.sto").as_posix()] if locations else [])


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """A study folder: trials/ (the recorded trials and a corrupt C3D), setups/ (three OpenSim IK setups, their
    model and trial) and jobs.txt (the three setups, 24 trials, the corrupt one, a missing one, comments and
    blank lines)."""
    root = tmp_path_factory.mktemp("study")
    (root / "trials").mkdir()
    for trial in TRIALS:
        for ext in ("trc", "c3d"):
            shutil.copy(DATA / f"{trial}.{ext}", root / "trials")
    (root / "trials" / "corrupt.c3d").write_bytes(b"\x02\x50" + b"not a c3d file" * 40)
    _write_setups(root / "setups")
    lines = ["# 3 OpenSim IK setups, 24 marker-IK trials, a corrupt C3D and a missing TRC", *SETUP_JOBS, "",
             *_trial_jobs(), "", CORRUPT, MISSING]
    (root / "jobs.txt").write_text("\n".join(lines) + "\n")
    return root


def _outputs(line: str) -> list[str]:
    words = shlex.split(line, comments=True)
    return [words[i + 1] for i, w in enumerate(words) if w in ("--out", "--osim")]


class Singles(NamedTuple):
    """The bytes of every output of the good jobs run alone: ``outputs`` {path relative to the batch folder:
    bytes} of the trials, ``setups`` {path relative to the setups' folder: bytes} of the IK setups."""

    outputs: dict[str, bytes]
    setups: dict[str, bytes]


@pytest.fixture(scope="module")
def singles(study, tmp_path_factory) -> Singles:
    """Every good job run alone (``pinleg`` main in this process): the trials with their relative paths from
    the study folder, the setups in a copy of the setups' folder."""
    alone = tmp_path_factory.mktemp("alone")
    files = {}
    for line in _trial_jobs():
        argv = shlex.split(line)
        for i, word in enumerate(argv):
            if word.startswith("trials/"):
                argv[i] = str(study / word)
            if argv[i - 1] in ("--out", "--osim"):
                argv[i] = str(alone / word)
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert main(argv) == 0, line
        files.update({name: (alone / name).read_bytes() for name in _outputs(line)})
    setups = alone / "setups"
    _write_setups(setups)
    inputs = set(setups.rglob("*"))
    for name, *_ in SETUPS:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert main(["ik", str(setups / f"{name}.xml")]) == 0, name
    written = {p.relative_to(setups).as_posix(): p.read_bytes() for p in setups.rglob("*")
               if p.is_file() and p not in inputs}
    assert sorted(written) == sorted(f for name, *_ in SETUPS for f in _setup_outputs(name))
    return Singles(files, written)


def _leftovers(folder: Path) -> list[Path]:
    """Hidden, temporary or partial files and folders anywhere under ``folder``."""
    return [p for p in folder.rglob("*") if p.name.startswith(".") or p.suffix in (".tmp", ".part")]


def _check_outputs(out: Path, singles: Singles, study: Path) -> None:
    for name, data in singles.outputs.items():
        assert (out / name).read_bytes() == data, name
    for name, data in singles.setups.items():
        assert (study / "setups" / name).read_bytes() == data, name
    assert _leftovers(out) == [] and _leftovers(study) == []


def _check_rows(summary: Path, study: Path) -> list[dict]:
    """The summary's rows: one a job in jobs-file order, the good ones ok with their outputs, checksums, frames
    and marker errors, the corrupt and the missing trial failed with their reasons."""
    with open(summary, newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["job"] for r in rows] == ALL
    for row in rows:
        if row["job"] in (CORRUPT, MISSING):
            assert row["status"] == "failed" and row["outputs"] == "" and row["sha256"] == ""
            continue
        assert row["status"] == "ok" and row["error"] == "" and float(row["seconds"]) > 0, row
        if row["job"] in SETUP_JOBS:  # the setup's files, where the setup names them (absolute: outside DIR)
            name = Path(row["job"].split()[1]).stem
            outputs = [str(study / "setups" / f) for f in _setup_outputs(name)]
            assert row["outputs"].split(";") == outputs
            assert int(row["frames"]) == len(read_mot(outputs[0])[0]) >= 6
            assert 0 < float(row["rms_mm_markers"]) < 100 and row["rms_mm_hip"] == ""
        else:
            outputs = _outputs(row["job"])
            assert row["outputs"].split(";") == outputs
            assert int(row["frames"]) in (150, 164, 200) and row["rms_mm_markers"] == ""
            assert all(0 <= float(row[f"rms_mm_{frame}"]) < 100 for frame in ("hip", "knee", "ankle", "toe"))
        assert len(row["sha256"].split(";")) == len(outputs)
    by_line = {r["job"]: r for r in rows}
    assert "corrupt.c3d is not a readable C3D file" in by_line[CORRUPT]["error"]
    assert "file not found" in by_line[MISSING]["error"] and "missing.trc" in by_line[MISSING]["error"]
    return rows


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A Dask scheduler and two single-threaded workers (no nanny: a killed worker stays dead) on 127.0.0.1,
    as subprocesses: (address, {worker address: pid})."""
    from distributed import Client

    folder = tmp_path_factory.mktemp("cluster")
    file = folder / "scheduler.json"
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
                                           str(file), "--nthreads", "1", "--no-nanny", "--no-dashboard",
                                           "--host", "127.0.0.1"],
                                          env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            pids = client.run(os.getpid)
        yield address, pids
    finally:
        for proc in procs[::-1]:
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:  # a loaded machine: SIGKILL what SIGTERM did not stop
                proc.kill()
                proc.wait(timeout=20)


@pytest.fixture(scope="module")
def killed_run(study, cluster, tmp_path_factory):
    """The batch on the cluster, one worker killed (SIGKILL) as soon as it is running a job: (out folder,
    result, the victim's pid, the lines it was running when killed)."""
    from distributed import Client

    address, pids = cluster
    out = tmp_path_factory.mktemp("batch")
    victim_address, victim = sorted(pids.items())[0]
    killed: list[str] = []
    with Client(address, timeout="30s") as client:
        def kill_when_busy(done: int, total: int) -> None:
            running = client.processing().get(victim_address, []) if not killed else []
            if running:
                killed.extend(str(key) for key in running)
                os.kill(victim, signal.SIGKILL)

        result = run(study / "jobs.txt", out, client, progress=kill_when_busy, say=None)
    return out, result, victim, killed


def test_a_worker_killed_mid_run_loses_nothing(killed_run, singles, study):
    out, result, victim, killed = killed_run
    assert killed, "the victim worker never had a job to kill it in"
    assert _is_dead(victim)
    assert result.status == 1
    _check_rows(result.summary, study)
    _check_outputs(out, singles, study)
    # the jobs the victim held when it died were run again, on the other worker
    numbers = {int(key.split("-")[2]) for key in killed}
    assert numbers <= set(result.results)
    assert all(not result.results[n].worker.endswith(f":{victim}") for n in numbers)


def _is_dead(pid: int) -> bool:
    """Whether the process is gone or a zombie (killed, not yet reaped by its parent)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_resume_redoes_nothing_and_redoes_what_changed(killed_run, cluster, study):
    from distributed import Client

    out, first, _, _ = killed_run
    lines = (study / "jobs.txt").read_text().splitlines()
    failed = {n for n, line in enumerate(lines, 1) if line in (CORRUPT, MISSING)}
    stamps = {p: p.stat().st_mtime_ns for folder in (out, study / "setups") for p in folder.rglob("*")
              if p.is_file() and p.name != "summary.csv"}
    tampered = out / "scaled" / "physionet_parkinson_c3d_l.mot"
    good = tampered.read_bytes()
    with Client(cluster[0], timeout="30s") as client:
        again = run(study / "jobs.txt", out, client, resume=True, progress=False, say=None)
        assert len(again.skipped) == len(GOOD) and set(again.results) == failed  # the failed jobs run again
        assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
        assert again.rows[:len(GOOD)] == first.rows[:len(GOOD)]
        # an output changed after the run: its job, and only it, runs again and writes the same bytes
        tampered.write_bytes(good.replace(b"\n0", b"\n1", 1))
        # an IK setup's output deleted: that setup's job runs again
        (study / "setups" / "results_b" / "walk_b_ik_model_marker_locations.sto").unlink()
        third = run(study / "jobs.txt", out, client, resume=True, progress=False, say=None)
    redone = sorted(lines[n - 1] for n in set(third.results) - failed)
    assert len(redone) == 2 and redone[0] == "ik setups/walk_b.xml"
    assert "physionet_parkinson.c3d" in redone[1] and "--side left --scale" in redone[1]
    assert tampered.read_bytes() == good
    redone_files = {tampered, tampered.with_suffix(".osim")}  # the redone trial's two outputs
    kept = {p: t for p, t in stamps.items() if "walk_b" not in p.name and p not in redone_files}
    assert {p: p.stat().st_mtime_ns for p in kept} == kept
    summary = read_summary(out / "summary.csv")
    assert summary[redone[0]].status == "ok" and summary[redone[1]].status == "ok"
    assert _leftovers(out) == [] and _leftovers(study) == []


def test_the_local_default_runs_every_good_job(study, singles, tmp_path):
    out = tmp_path / "local"
    for name, *_ in SETUPS:  # the setups' files written by this batch, not left from another
        for file in _setup_outputs(name):
            (study / "setups" / file).unlink(missing_ok=True)
    done = subprocess.run([sys.executable, "-m", "pinleg.app.cli", "batch", str(study / "jobs.txt"), "--out", str(out)],
                          env=ENV, capture_output=True, text=True, timeout=600)
    assert done.returncode == 1, done.stderr
    good, total = len(GOOD), len(ALL)
    assert f"wrote {out / 'summary.csv'}: {good} ok, 2 failed" in done.stdout
    assert f"batch: {total}/{total} jobs (100 %) [ok {good}, failed 2, running 0]" in done.stderr.splitlines()
    assert "Dask dashboard at http://" in done.stderr
    _check_rows(out / "summary.csv", study)
    _check_outputs(out, singles, study)


def test_jobs_of_every_kind_in_turn_on_one_worker_give_the_single_runs(tmp_path):
    """The analytical method, marker IK on a model, a missing setup and another method, in turn on one worker:
    each output the single run's bytes, the missing setup failing alone, and the worker's environment and
    numba's configuration (``NUMBA_DISABLE_JIT``) as before the jobs."""
    trial = DATA / "fukuchi2018_healthy_rtoe.csv"
    lines = [f"solve --path {trial} --method analytical --out analytical.mot",
             f"ik --model {OSIM / 'subject01_simbody.osim'} --markers {OSIM / 'subject01_walk1.trc'} --time 1 1.05 "
             f"--out ik/walk.mot --errors ik/walk_errors.sto",
             "ik setups/missing.xml",
             f"solve --path {trial} --method lmdls --out lmdls.csv",
             f"solve --path {trial} --method analytical --out again.csv"]
    state = lambda: (os.environ.get("NUMBA_DISABLE_JIT"), __import__("numba").config.DISABLE_JIT)  # noqa: E731
    with connect(workers=1) as client:
        before = client.run(state)
        result = run(lines, tmp_path / "out", client, progress=False, say=None)
        assert client.run(state) == before and set(before.values()) == {(None, 0)}
    assert result.status == 1 and [row.status for row in result.rows] == ["ok", "ok", "failed", "ok", "ok"]
    assert "missing.xml" in result.rows[2].error and result.rows[2].outputs == ""
    for line in (line for line in lines if "missing" not in line):
        argv = shlex.split(line)
        names = [argv[i + 1] for i, word in enumerate(argv) if word in ("--out", "--errors")]
        for i, word in enumerate(argv):
            if argv[i - 1] in ("--out", "--errors"):
                argv[i] = str(tmp_path / "alone" / word)
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            assert main(argv) == 0, line
        for name in names:
            assert (tmp_path / "out" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes(), name
    assert _leftovers(tmp_path / "out") == []


def test_ctrl_c_keeps_the_finished_rows_and_outputs(study, tmp_path):
    jobs = tmp_path / "slow.txt"
    csv_path = DATA / "fukuchi2018_healthy_rtoe.csv"
    jobs.write_text("".join(f"solve --path {csv_path} --method ccd --out ccd/{k}.mot\n" for k in range(40)))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "pinleg.app.cli", "batch", str(jobs), "--out", str(out),
                             "--workers", "1"], env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and not _recorded(out / "summary.csv"):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert stderr.splitlines()[-1] == "pinleg batch: interrupted"
    rows = read_summary(out / "summary.csv")
    assert 1 <= len(rows) < 40 and all(r.status == "ok" for r in rows.values())
    alone = tmp_path / "alone.mot"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["solve", "--path", str(csv_path), "--method", "ccd", "--out", str(alone)]) == 0
    written = sorted((out / "ccd").iterdir())
    assert {out / row.outputs for row in rows.values()} <= set(written)
    for path in written:  # each whole: the single run's bytes (but the first line, the file's own name)
        assert path.read_bytes().split(b"\n", 1)[1] == alone.read_bytes().split(b"\n", 1)[1], path
    assert _leftovers(out) == []


def _recorded(summary: Path) -> bool:
    return summary.exists() and len(summary.read_text().splitlines()) > 1


def _refused(capsys, jobs: Path, out: Path, message: str) -> None:
    assert main(["batch", str(jobs), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1, captured.err
    assert captured.err.startswith("pinleg batch: error: ") and message in captured.err, captured.err
    assert not out.exists()


@pytest.mark.parametrize("text, message", [
    (None, "no such jobs file"),
    ("# nothing\n\n", "has no jobs"),
    ("reproduce --out r\n", "line 1: 'reproduce' cannot be a batch job (a job is one of: solve"),
    (f"solve --markers a.trc {RIGHT} --out a.mot --max-iterations 0\n", "line 1: solve: error: argument"),
    ("solve --markers 'a.trc --out a.mot\n", "line 1: No closing quotation"),
    ("solve 0.8 0.2\n", "line 1: the job writes no file"),
    (f"solve --markers a.trc {RIGHT} --out x/a.mot\n\nsolve --markers b.trc {RIGHT} --out x/../x/a.mot\n",
     "lines 1 and 3 both write"),
    (f"solve --markers a.trc {RIGHT} --out a.mot\nsolve --path {{out}}/a.mot --out b.mot\n",
     "line 2 reads"),
    (f"solve --markers a.trc {RIGHT} --out summary.csv\n", "the batch's summary"),
])
def test_a_bad_jobs_file_is_refused_before_anything_runs(capsys, tmp_path, text, message):
    jobs, out = tmp_path / "jobs.txt", tmp_path / "out"
    if text is not None:
        jobs.write_text(text.replace("{out}", str(out)))
    _refused(capsys, jobs, out, message)


def test_jobs_from_python_lines_and_their_errors(tmp_path):
    with pytest.raises(JobsError, match="line 2: 'animate' cannot be a batch job"):
        run(["solve 0.8 0.2 # one target", "animate --out a.html"], tmp_path / "out", say=None)


def test_a_scheduler_file_that_is_not_there_is_refused_before_anything_is_written(capsys, tmp_path):
    jobs, out = tmp_path / "jobs.txt", tmp_path / "out"
    jobs.write_text(f"solve --markers a.trc {RIGHT} --out a.mot\n")
    assert main(["batch", str(jobs), "--out", str(out), "--scheduler", str(tmp_path / "nope.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such scheduler file" in err
    assert not out.exists()


@pytest.mark.parametrize("other", [
    "ik setups/copy.xml",  # a setup naming the files of another
    "ik --model setups/subject01_simbody.osim --markers setups/subject01_walk1.trc --out {setups}/walk_a_ik.mot",
])
def test_setups_writing_one_file_are_refused_before_anything_runs(capsys, tmp_path, other):
    setups = tmp_path / "setups"
    _write_setups(setups)
    copy = (setups / "walk_a.xml").read_text().replace("<time_range>0.5 0.6", "<time_range>0.7 0.8")
    (setups / "copy.xml").write_text(copy)
    jobs, out = tmp_path / "jobs.txt", tmp_path / "out"
    jobs.write_text(f"ik setups/walk_a.xml\nik setups/walk_b.xml\n{other.format(setups=setups)}\n")
    inputs = set(setups.iterdir())
    _refused(capsys, jobs, out, f"lines 1 and 3 both write {setups / 'walk_a_ik.mot'}: give each job its own")
    assert set(setups.iterdir()) == inputs
