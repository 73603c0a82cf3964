"""``pinleg ik``: OpenSim IK setups run from the command line, and bad input (one line on stderr, exit 2,
nothing written)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import OSIM_DATA

from pinleg.app.cli import main
from pinleg.io.jointfiles import read_mot


@pytest.fixture
def pipeline(tmp_path):
    """A copy of the gait2392 example whose setup solves 0.5-0.7 s (13 frames)."""
    folder = tmp_path / "pipeline"
    folder.mkdir()
    for f in OSIM_DATA.iterdir():
        if f.suffix in (".xml", ".osim", ".trc"):
            shutil.copy(f, folder / f.name)
    setup = folder / "subject01_Setup_IK.xml"
    setup.write_text(setup.read_text().replace(" 0.5 2.5", " 0.5 0.7"))
    return folder


def files(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_setup_runs_from_another_folder_and_writes_the_tool_s_files(pipeline, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["ik", str(Path("pipeline") / "subject01_Setup_IK.xml")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("subject01: 13 frames") and "R.Acromium" in out
    t, q, names = read_mot(pipeline / "subject01_walk1_ik.mot")
    assert len(t) == 13 and t[0] == 0.5 and names[:3] == ["pelvis_tilt", "pelvis_list", "pelvis_rotation"]
    assert abs(q[0, names.index("pelvis_tilt")] - np.radians(4.848)) < 1e-3  # OpenSim's first frame: 4.848 deg
    assert (pipeline / "subject01_ik_marker_errors.sto").is_file()


def test_tasks_file_and_time_range(pipeline, tmp_path, capsys):
    tasks = tmp_path / "tasks.xml"
    text = (pipeline / "subject01_Setup_IK.xml").read_text()
    tasks.write_text(text[text.index("<IKTaskSet"):text.index("</IKTaskSet>") + len("</IKTaskSet>")])
    out = tmp_path / "walk.mot"
    argv = ["ik", "--model", str(pipeline / "subject01_simbody.osim"), "--markers",
            str(pipeline / "subject01_walk1.trc"), "--tasks", str(tasks), "--time", "1", "1.1", "--out", str(out),
            "--errors", str(tmp_path / "e.sto"), "--quiet"]
    assert main(argv) == 0 and capsys.readouterr().out == ""
    t, q, names = read_mot(out)
    assert len(t) == 7 and abs(t[0] - 1.0) < 1e-9 and len(names) == 23
    assert (tmp_path / "e.sto").is_file()


def one_line_exit_2(capsys, argv) -> str:
    try:
        status = main(argv)
    except SystemExit as exc:
        status = exc.code
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and "Traceback" not in err
    assert err.count("\n") == 1 and err.startswith("pinleg ik: error: "), err
    return err


def rename_markers(trc: Path) -> None:
    """Every marker of the TRC renamed (``R.ASIS`` -> ``lab_R.ASIS``): none is the model's any more."""
    lines = trc.read_text().splitlines()
    lines[3] = "\t".join(f"lab_{w}" if i > 1 and w else w for i, w in enumerate(lines[3].split("\t")))
    trc.write_text("\n".join(lines) + "\n")


def unknown_joint(osim: Path) -> None:
    """The pelvis joint becomes a ``WobblyJoint``, a type OpenSim does not have."""
    text = osim.read_text()
    start = text.index('<CustomJoint name="ground_pelvis">')
    end = text.index("</CustomJoint>", start)
    osim.write_text(text[:start] + '<WobblyJoint name="ground_pelvis">' + text[start + 34:end] + "</WobblyJoint>"
                    + text[end + len("</CustomJoint>"):])


def edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))


@pytest.mark.parametrize("change, words", [
    (lambda f: edit(f / "subject01_Setup_IK.xml", "<model_file>subject01_simbody.osim",
                    "<model_file>missing_model.osim"), "missing_model.osim: model file not found"),
    (lambda f: edit(f / "subject01_Setup_IK.xml", "<marker_file>subject01_walk1.trc",
                    "<marker_file>gone/walk.trc"), "gone/walk.trc: marker file not found"),
    (lambda f: edit(f / "subject01_Setup_IK.xml", " 0.5 0.7", " 5 6"), "outside the trial"),
    (lambda f: edit(f / "subject01_Setup_IK.xml", "</InverseKinematicsTool>", ""), "malformed XML"),
    (lambda f: rename_markers(f / "subject01_walk1.trc"), "no marker of the file is a marker of the model"),
    (lambda f: unknown_joint(f / "subject01_simbody.osim"), "subject01_simbody.osim"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(pipeline, capsys, change, words):
    change(pipeline)
    before = files(pipeline)
    err = one_line_exit_2(capsys, ["ik", str(pipeline / "subject01_Setup_IK.xml")])
    assert words in err  # the file named as the setup writes it
    assert files(pipeline) == before


def test_bad_input_in_a_fresh_process_prints_no_warning(pipeline):
    edit(pipeline / "subject01_Setup_IK.xml", "<model_file>subject01_simbody.osim", "<model_file>nope.osim")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"))
    proc = subprocess.run([sys.executable, "-m", "pinleg.app.cli", "ik", "subject01_Setup_IK.xml"],
                          cwd=pipeline, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == [lines[0]] and "nope.osim: model file not found" in lines[0], proc.stderr


def test_options_are_checked(capsys, tmp_path):
    assert "not both" in one_line_exit_2(capsys, ["ik", "s.xml", "--out", str(tmp_path / "x.mot")])
    assert "--markers" in one_line_exit_2(capsys, ["ik", "--model", "m.osim"])
    assert "must be in (0, 1)" in one_line_exit_2(capsys, ["ik", "s.xml", "--tolerance", "2"])
