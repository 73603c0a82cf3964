"""The command line under bad arguments and interruption: one line on stderr, a non-zero exit status, no traceback,
and no half-written output (``pinleg reproduce`` replaces an earlier run whole or leaves it untouched)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pinleg.app.cli import main
from pinleg.app.reproduce import run

SUBCOMMANDS = ("reproduce", "solve", "animate")
#: A quick reproduce: one fast method, few samples, a small workspace figure, no animations.
QUICK_RUN = [
    "--methods",
    "analytical",
    "--samples",
    "10",
    "--workspace-samples",
    "100",
    "--no-animations",
    "--quiet",
    "--repeats",
    "1",
]


def one_line_failure(capsys, argv) -> str:
    """Run ``pinleg ARGV``; assert a non-zero status, nothing on stdout and one line on stderr; return that line."""
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse's own errors exit through the parser
        status = exc.code
    out, err = capsys.readouterr()
    assert status not in (0, None), f"{argv} succeeded"
    assert "Traceback" not in out + err
    assert out == "", f"{argv} printed {out!r}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"{argv}: {err!r}"
    assert err.startswith("pinleg")
    return err


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_of_every_subcommand(capsys, command):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: pinleg {command}") and "--" in out


def test_no_or_unknown_subcommand(capsys):
    assert "required" in one_line_failure(capsys, [])
    assert "invalid choice" in one_line_failure(capsys, ["bogus"])


@pytest.fixture
def a_file(tmp_path):
    path = tmp_path / "a_file"
    path.write_text("not a folder")
    return path


SOLVE_BAD = [
    (["solve"], "give one of: a target X Y, --path FILE, --markers FILE"),
    (["solve", "0.8"], "a target needs 2 or 3 numbers"),
    (["solve", "0.8", "0.1", "0.2", "0.3"], "a target needs 2 or 3 numbers"),
    (["solve", "800", "100"], "is 806.2 m from the hip, .* times the leg's reach .*: is it in millimetres"),
    (["solve", "abc", "0.1"], "expected a number"),
    (["solve", "0.8", "0.1", "--method", "nope"], "unknown method 'nope'"),
    (["solve", "0.8", "0.1", "--method", ""], "unknown method ''"),
    (["solve", "0.8", "0.1", "--theta0", "nan"], "finite number"),
    (["solve", "0.8", "0.1", "--theta0", "0.1", "--method", "lmdls"], "does not apply"),
    (["solve", "0.8", "0.1", "--q0", "1", "2"], "needs 3 angles"),
    (["solve", "0.8", "0.1", "--q0", "1", "2", "inf"], "finite number"),
    (["solve", "0.8", "0.1", "--tol", "-1"], "'tol'.*> 0"),
    (["solve", "0.8", "0.1", "--tol", "0"], "'tol'"),
    (["solve", "0.8", "0.1", "--max-iterations", "0"], ">= 1"),
    (["solve", "0.8", "0.1", "--max-iterations", "2.5"], "expected an integer"),
    (["solve", "0.8", "0.1", "--seed", "-1"], ">= 0"),
    (["solve", "0.8", "0.1", "--seed", "1", "--method", "mppi"], "--seed does not apply"),
    (["solve", "0.8", "0.1", "--urdf", "/nonexistent.urdf"], "not found"),
    (["solve", "0.8", "0.1", "--tip", "nose"], "tip frame 'nose'"),
    (["solve", "0.8", "0.1", "--bogus"], "unrecognized arguments"),
    (["solve", "1e300", "0.1"], "beyond"),
]


@pytest.mark.parametrize("argv, match", SOLVE_BAD, ids=[" ".join(a[1:]) or "none" for a, _ in SOLVE_BAD])
def test_solve_bad_arguments(capsys, argv, match):
    import re

    assert re.search(match, one_line_failure(capsys, argv))


def test_solve_with_a_malformed_urdf(capfd, tmp_path):
    """capfd reads file descriptor 2 itself: urdfdom's own C++ lines would show there."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='r'><link name='a'>")
    assert "invalid XML" in one_line_failure(capfd, ["solve", "0.8", "0.1", "--urdf", str(bad)])
    nolimits = tmp_path / "nolimits.urdf"
    nolimits.write_text(
        "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/></joint></robot>"
    )
    assert "does not specify limits" in one_line_failure(capfd, ["solve", "0.8", "0.1", "--urdf", str(nolimits)])


def test_reproduce_bad_arguments(capsys, tmp_path, a_file):
    out = str(tmp_path / "run")
    cases = [
        (["reproduce"], "required: --out"),
        (["reproduce", "--out"], "expected one argument"),
        (["reproduce", "--out", out, "--samples", "1"], ">= 10"),
        (["reproduce", "--out", out, "--samples", "-5"], ">= 10"),
        (["reproduce", "--out", out, "--samples", "x"], "expected an integer"),
        (["reproduce", "--out", out, "--seed", "-1"], ">= 0"),
        (["reproduce", "--out", out, "--repeats", "0"], ">= 1"),
        (["reproduce", "--out", out, "--workspace-samples", "0"], ">= 1"),
        (["reproduce", "--out", out, "--methods", "nope"], "unknown method 'nope'"),
        (["reproduce", "--out", out, "--methods", "ccd,,lmdls"], "empty item"),
        (["reproduce", "--out", out, "--methods", "ccd,"], "empty item"),
        (["reproduce", "--out", out, "--methods", ","], "empty item|no method"),
        (["reproduce", "--out", out, "--methods", ""], "no method"),
        (["reproduce", "--out", str(a_file)], "not a folder"),
        (["reproduce", "--out", str(a_file / "sub")], "not a folder"),
        (["reproduce", "--out", out, "--bogus"], "unrecognized arguments"),
    ]
    for argv, match in cases:
        import re

        assert re.search(match, one_line_failure(capsys, argv)), argv
    assert not (tmp_path / "run").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]  # nothing created, no temp folders


def test_reproduce_refuses_a_folder_that_is_not_a_run(capsys, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert "refusing to replace it" in one_line_failure(capsys, ["reproduce", "--out", str(mine)] + QUICK_RUN)
    assert (mine / "thesis.tex").read_text() == "precious"


def test_animate_bad_arguments(capsys, tmp_path, a_file):
    html = str(tmp_path / "x.html")
    cases = [
        (["animate"], "give --out"),
        (["animate", "--out", html, "--methods", ""], "empty"),
        (["animate", "--out", html, "--methods", "ccd,,lmdls"], "empty item"),
        (["animate", "--out", html, "--methods", "ccd,ccd"], "twice"),
        (["animate", "--out", html, "--methods", "ccd,nope"], "unknown method 'nope'"),
        (["animate", "--out", html, "--method", "nope"], "unknown method 'nope'"),
        (["animate", "--out", html, "--method", "ccd", "--methods", "lmdls"], "not allowed with"),
        (["animate", "--out", html, "--samples", "1"], ">= 2"),
        (["animate", "--out", html, "--samples", "-5"], ">= 2"),
        (["animate", "--out", html, "--speed", "0"], "positive"),
        (["animate", "--out", html, "--speed", "nan"], "positive finite"),
        (["animate", "--out", html, "--delay", "-1"], "non-negative"),
        (["animate", "--out", html, "--layout", "upside"], "invalid choice"),
        (["animate", "--out", str(a_file / "x.html"), "--method", "ccd"], "not a folder"),
        (["animate", "--out", str(tmp_path), "--method", "ccd"], "is a folder"),
        (["animate", "--zmq-url", "garbage", "--method", "ccd", "--samples", "5"], "bad meshcat zmq url"),
    ]
    for argv, match in cases:
        import re

        assert re.search(match, one_line_failure(capsys, argv)), argv
    assert not Path(html).exists()


def test_console_entry_point_gives_one_line(tmp_path):
    """The module entry point as a user runs it: one line on stderr, status 2, no traceback."""
    for argv, status in (
        (["solve", "0.8", "0.1", "--method", "nope"], 2),
        (["solve", "x", "0.1"], 2),
        (["reproduce", "--out", str(tmp_path / "r"), "--methods", "a,,b"], 2),
    ):
        proc = subprocess.run(
            [sys.executable, "-m", "pinleg.app.cli", *argv], capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == status, proc.stderr
        assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr and proc.stdout == ""


# ------------------------------------------------------------------------------------------- whole or nothing
def leftovers(folder: Path) -> list[str]:
    """Temporary entries pinleg may create beside ``--out`` (the run being built, the run being replaced)."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_rerun_replaces_an_earlier_run_cleanly(capsys, tmp_path):
    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out)] + QUICK_RUN) == 0
    (out / "stale.txt").write_text("from an earlier run")
    (out / "figures" / "old_figure.png").write_bytes(b"old")
    assert main(["reproduce", "--out", str(out), "--methods", "mppi"] + QUICK_RUN[2:]) == 0
    capsys.readouterr()
    assert not (out / "stale.txt").exists() and not (out / "figures" / "old_figure.png").exists()
    assert not (out / "joints" / "analytical.csv").exists()  # the earlier run's method is gone with it
    assert list(json.loads((out / "results.json").read_text())["methods"]) == ["mppi"]
    assert leftovers(tmp_path) == []


def _interrupt(argv, cwd: Path, wait_for) -> subprocess.CompletedProcess:
    """Start ``pinleg ARGV``, send SIGINT once ``wait_for()`` is true (the run is under way), and collect it."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "pinleg.app.cli", *argv],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not wait_for() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _building(parent: Path, name: str, file: str | None = None):
    """True once the temporary folder of a run into ``parent/name`` exists (and holds ``file``, if given)."""

    def check():
        for p in parent.glob(f".{name}.tmp-*"):
            if file is None or (p / file).exists():
                return True
        return False

    return check


@pytest.mark.parametrize("phase", ["solving", "writing"])
def test_ctrl_c_leaves_the_earlier_run_intact(tmp_path, phase):
    out = tmp_path / "run"
    run(out, samples=10, methods=["analytical"], repeats=1, progress=False, workspace_samples=100, animations=False)
    before = snapshot(out)
    if phase == "solving":  # a slow method: interrupted while it solves
        argv, wait = ["--methods", "optimization", "--samples", "501"], _building(tmp_path, "run")
    else:  # a fast method and the paper's 127,282-sample workspace figure: interrupted while writing files
        argv, wait = (
            ["--methods", "analytical", "--samples", "501", "--repeats", "1"],
            _building(tmp_path, "run", "table5.md"),
        )
    proc = _interrupt(["reproduce", "--out", str(out), "--quiet", "--no-animations", *argv], tmp_path, wait)
    assert proc.returncode == 130, proc.stderr  # not -SIGINT: see the next test
    assert proc.stderr == "pinleg reproduce: interrupted\n"
    assert snapshot(out) == before  # the earlier run, byte for byte
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("cause, status", [(KeyboardInterrupt, 130), (ValueError, None)])
def test_a_system_error_from_ctrl_c_in_c_code_is_an_interruption(monkeypatch, tmp_path, capsys, cause, status):
    """Ctrl-C while C code runs (numba loading a cached kernel) can surface as a SystemError caused by the
    KeyboardInterrupt: the command stops as interrupted; a SystemError of any other cause is not hidden."""
    import pinleg.app.reproduce

    def compile_interrupted(names, helper=None):
        try:
            raise cause
        except BaseException as exc:
            raise SystemError("<built-in method> returned a result with an exception set") from exc

    monkeypatch.setattr(pinleg.app.reproduce, "precompile", compile_interrupted)
    argv = ["reproduce", "--out", str(tmp_path / "run"), "--methods", "mppi"] + QUICK_RUN[2:]
    if status is None:
        with pytest.raises(SystemError):
            main(argv)
    else:
        assert main(argv) == status
        assert capsys.readouterr().err == "pinleg reproduce: interrupted\n"
    assert leftovers(tmp_path) == []


def test_ctrl_c_swallowed_while_numba_compiles_still_stops_the_run(capsys, monkeypatch, tmp_path):
    """numba's compiler calls back into Python through ctypes; a Ctrl-C that lands there is reported as
    "Exception ignored" instead of raised. The run must still stop before it replaces the earlier one."""
    import ctypes

    import pinleg.app.reproduce

    def compile_interrupted(names, helper=None):
        def callback():
            raise KeyboardInterrupt

        ctypes.CFUNCTYPE(None)(callback)()  # swallowed, as inside numba's cache writer
        return 0.0

    out = tmp_path / "run"
    assert main(["reproduce", "--out", str(out)] + QUICK_RUN) == 0
    before = snapshot(out)
    capsys.readouterr()
    monkeypatch.setattr(pinleg.app.reproduce, "precompile", compile_interrupted)
    assert main(["reproduce", "--out", str(out), "--methods", "mppi"] + QUICK_RUN[2:]) == 130
    assert capsys.readouterr().err == "pinleg reproduce: interrupted\n"
    assert snapshot(out) == before
    assert leftovers(tmp_path) == []


#: A ``python -m`` program whose Ctrl-C lands in code run from a string, as one that lands while numba is imported
#: (namedtuple and dataclasses exec such code for each class they make; the solving phase above is interrupted
#: there in about half its runs): CPython then kills the process with SIGINT at exit unless told it was handled.
INTERRUPTED_IN_EXEC = """\
import sys

import pinleg.app.reproduce
from pinleg.app.cli import main


def precompile(names, helper=None):
    exec("raise KeyboardInterrupt", {})


pinleg.app.reproduce.precompile = precompile
sys.exit(main(sys.argv[1:]))
"""


def test_ctrl_c_in_code_run_from_a_string_still_exits_130(tmp_path):
    (tmp_path / "interrupted_in_exec.py").write_text(INTERRUPTED_IN_EXEC)
    out = tmp_path / "run"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "interrupted_in_exec",
            "reproduce",
            "--out",
            str(out),
            "--methods",
            "mppi",
            *QUICK_RUN[2:],
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert (proc.returncode, proc.stderr) == (130, "pinleg reproduce: interrupted\n")
    assert not out.exists() and leftovers(tmp_path) == []


def test_ctrl_c_without_an_earlier_run_leaves_nothing(tmp_path):
    out = tmp_path / "fresh"
    proc = _interrupt(
        [
            "reproduce",
            "--out",
            str(out),
            "--quiet",
            "--no-animations",
            "--methods",
            "analytical",
            "--samples",
            "501",
            "--repeats",
            "1",
        ],
        tmp_path,
        _building(tmp_path, "fresh", "table5.md"),
    )
    assert proc.returncode == 130 and proc.stderr == "pinleg reproduce: interrupted\n"
    assert sorted(os.listdir(tmp_path)) == []
