"""The command line: --help everywhere, `pinleg solve` answers JSON, `pinleg reproduce` writes its folder, and a
bad argument is one line on stderr with a non-zero exit status, never a traceback."""

import json
import subprocess
import sys

import numpy as np
import pytest

import pinleg
from pinleg.app.cli import main


def _one_line_error(capsys, argv, code=None):
    rc = main(argv) if code is None else _exit_code(argv)
    err = capsys.readouterr().err
    assert rc != 0
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in err, err
    return lines[0]


def _exit_code(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code


@pytest.mark.parametrize("argv", [["--help"], ["reproduce", "--help"], ["solve", "--help"], ["animate", "--help"]])
def test_help(capsys, argv):
    assert _exit_code(argv) == 0
    assert "usage: pinleg" in capsys.readouterr().out


def test_solve_prints_json(capsys, leg):
    target = pinleg.paper_trajectory(11).position[5]
    assert main(["solve", str(target[0]), str(target[1]), "--method", "analytical"]) == 0
    ans = json.loads(capsys.readouterr().out)
    assert ans["joint_names"] == ["hip", "knee", "ankle"]
    assert ans["success"] is True and ans["error_m"] < 1e-9
    np.testing.assert_allclose(np.radians(ans["q_deg"]), ans["q_rad"])
    np.testing.assert_allclose(leg.fk(np.array(ans["q_rad"])), target, atol=1e-9)
    assert set(ans) >= {"iterations", "reason", "method", "target_m", "within_limits"}


def test_solve_unreachable_is_an_answer_with_status_1(capsys):
    assert main(["solve", "3", "3", "--method", "lmdls"]) == 1
    out, err = capsys.readouterr()
    ans = json.loads(out)
    assert ans["success"] is False and ans["error_m"] > 1.0
    assert err.startswith("pinleg solve: the target was not solved: out of reach: target is 4.243 m from the hip; "
                          "this leg reaches ") and err.count("\n") == 1
    assert ans["reason"] == "out of reach" and "4.243 m" in ans["message"]


def test_solve_with_start_and_negative_numbers(capsys):
    assert main(["solve", "0.8", "-0.05", "--method", "lmdls", "--q0", "28.6", "57.3", "91.7"]) == 0
    assert json.loads(capsys.readouterr().out)["success"] is True


@pytest.mark.parametrize("argv", [
    ["solve", "0.8", "abc"],
    ["solve", "0.8", "nan"],
    ["solve", "0.8", "0.1", "--max-iterations", "0"],
    ["reproduce"],
    ["reproduce", "--out", "x", "--samples", "3"],
    ["reproduce", "--out", "x", "--samples", "many"],
    ["bogus"],
])
def test_argparse_errors_are_one_line(capsys, argv):
    _one_line_error(capsys, argv, code=True)


@pytest.mark.parametrize("argv, match", [
    (["solve", "0.8", "0.1", "--method", "nope"], "unknown method"),
    (["solve", "0.8"], "a target needs 2 or 3 numbers"),
    (["solve", "0.8", "0.1", "--method", "lmdls", "--q0", "1", "2"], "--q0 needs 3"),
    (["solve", "0.8", "0.1", "--method", "ccd", "--theta0", "0.2"], "--theta0 does not apply"),
    (["solve", "0.8", "0.1", "--urdf", "/nonexistent.urdf"], "URDF file not found"),
    (["reproduce", "--out", "/proc/pinleg-no/such", "--methods", "analytical"], "cannot create"),
    (["reproduce", "--methods", "analytical,nope", "--out", "x"], "unknown method"),
])
def test_pinleg_errors_are_one_line(capsys, argv, match):
    assert match in _one_line_error(capsys, argv)


def test_reproduce_refuses_a_file_as_out(capsys, tmp_path):
    (tmp_path / "f").write_text("")
    assert "not a folder" in _one_line_error(capsys, ["reproduce", "--out", str(tmp_path / "f")])


def test_reproduce_command_writes_the_folder(capsys, tmp_path):
    out = tmp_path / "r"
    rc = main(["reproduce", "--out", str(out), "--samples", "12", "--methods", "analytical,mppi", "--repeats", "1",
               "--workspace-samples", "100", "--no-animations", "--quiet"])
    assert rc == 0
    text = capsys.readouterr().out
    assert "analytical" in text and "mppi" in text
    assert list(json.loads((out / "results.json").read_text())["methods"]) == ["analytical", "mppi"]


def test_script_and_console_entry_point_give_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "scripts/reproduce_paper.py", "--out", str(tmp_path / "x"),
                           "--methods", "nope"], capture_output=True, text=True, cwd=_root())
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "unknown method" in proc.stderr


def _root():
    from pathlib import Path

    return Path(__file__).resolve().parents[1]


def test_one_analytical_target_runs_the_kernels_as_python_with_the_same_answer(leg):
    """`pinleg solve X Y --method analytical` in a fresh process: numba's JIT off (the kernels run as Python,
    no compiler started), `import pinleg.app.cli` loads neither numba nor Pinocchio, the solve does not import
    numba at all, and the answer is the compiled solver's in this process."""
    code = ("import json, sys\nfrom pinleg.app.cli import main\nbefore = sorted(sys.modules)\n"
            "rc = main(['solve', '0.8', '0.2', '--method', 'analytical'])\nused = 'numba' in sys.modules\n"
            "import numba\nprint(json.dumps([rc, numba.config.DISABLE_JIT, before, used]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    lines = proc.stdout.strip().splitlines()
    rc, disabled, before, used = json.loads(lines[-1])
    assert rc == 0 and disabled and not used, proc.stderr
    assert not [m for m in before if m.startswith(("numba", "pinocchio", "numpy"))]
    answer = json.loads("\n".join(lines[:-1]))
    compiled = pinleg.solve(leg, [0.8, 0.2], method="analytical")
    assert np.allclose(answer["q_rad"], compiled.q, atol=1e-12) and answer["success"]


def test_solve_imports_only_what_one_solve_needs():
    """`pinleg solve X Y` from a cold process imports the one method asked for, not the plotting, learning,
    viewer, optimisation or progress-bar libraries (the cold start stays short; timing itself is not tested)."""
    code = ("import json, sys\nfrom pinleg.app.cli import main\nrc = main(['solve', '0.8', '0.1'])\n"
            "print(json.dumps([rc, sorted(sys.modules)]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    rc, modules = json.loads(proc.stdout.strip().splitlines()[-1])
    assert rc == 0, proc.stderr
    heavy = ("matplotlib", "sklearn", "meshcat", "scipy.optimize", "scipy.spatial", "pymoo", "tqdm", "opensim",
             "ezc3d", "pinleg.app.reproduce", "pinleg.viz.plots", "pinleg.viz", "pinleg.solvers.nn",
             "pinleg.solvers.moga")
    loaded = [m for m in modules if m.startswith(heavy)]
    assert loaded == [], loaded
    assert "pinleg.solvers.lmdls" in modules


def test_reproduce_progress_on_a_pipe_is_plain_lines(tmp_path):
    """Off a terminal (a log file, CI) the progress of `pinleg reproduce` is plain lines, not tqdm's carriage
    returns and cursor codes; each bar ends with one line."""
    proc = subprocess.run([sys.executable, "-m", "pinleg.app.cli", "reproduce", "--out", str(tmp_path / "r"),
                           "--methods", "analytical", "--samples", "12", "--repeats", "1", "--workspace-samples",
                           "100", "--no-animations"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stderr and "\x1b" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert "pinleg reproduce: 1/1 method (100 %) [analytical]" in lines
    assert "analytical: solving: 12/12 targets (100 %)" in lines
    assert len(lines) == len(set(lines))  # no line twice
