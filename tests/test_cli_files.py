"""`pinleg solve` on files: paths and markers in, joint angles out; degrees at the edge; exit codes; progress
lines on a pipe; bad files refused in one line with nothing written."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import HUMAN_JOINTS_3D, HUMAN_TOE_OFFSET, human_urdf_path

import pinleg
from pinleg.app.cli import main
from pinleg.io.jointfiles import read_csv, read_mot
from pinleg.io.lab import markers_to_r0
from pinleg.io.readers import read_markers, read_path_csv

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
CSV = DATA / "fukuchi2018_healthy_rtoe.csv"
TRC = DATA / "fukuchi2018_healthy.trc"
C3D = DATA / "vancriekinge2023_stroke.c3d"


def _failure(capsys, argv, status=2) -> str:
    """Run ``pinleg ARGV``: the status, nothing on stdout, one line on stderr; returns the line."""
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == status, (argv, err)
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, (argv, err)
    return err


# ------------------------------------------------------------------------------------------------ degrees
def test_q0_and_theta0_are_degrees(capsys, leg):
    q0_deg = [30.0, 60.0, 95.0]
    assert main(["solve", "0.8", "-0.05", "--q0", *map(str, q0_deg)]) == 0
    ans = json.loads(capsys.readouterr().out)
    ref = pinleg.solve(leg, [0.8, -0.05], method="lmdls", q0=np.radians(q0_deg))
    np.testing.assert_allclose(ans["q_rad"], ref.q, atol=1e-12)
    assert main(["solve", "0.8", "0.2", "--method", "analytical", "--theta0", "10"]) == 0
    ans = json.loads(capsys.readouterr().out)
    ref = pinleg.solve(leg, [0.8, 0.2], method="analytical", theta0=math.radians(10))
    np.testing.assert_allclose(ans["q_rad"], ref.q, atol=1e-12)
    wrong = pinleg.solve(leg, [0.8, 0.2], method="analytical", theta0=10.0)  # 10 taken as radians
    assert not np.allclose(ans["q_rad"], wrong.q, atol=1e-6)


# ------------------------------------------------------------------------------------------------ paths
def test_csv_path_to_mot(capsys, tmp_path, leg):
    out = tmp_path / "angles.mot"
    assert main(["solve", "--path", str(CSV), "--out", str(out), "--quiet"]) == 0
    stdout = capsys.readouterr().out
    assert stdout.startswith(f"wrote {out}: 164 targets of {CSV.name}, 164/164 solved")
    t, q, names = read_mot(out)
    path = read_path_csv(CSV)
    np.testing.assert_allclose(t, path.t)
    assert names == leg.joint_names
    np.testing.assert_allclose(leg.fk(q), path.position, atol=1e-8)  # the written angles reach the path
    ref = pinleg.solve_trajectory(leg, path.position, method="lmdls")
    np.testing.assert_allclose(q, ref.q, atol=1e-8)  # solved in pieces, as in one call


def test_marker_of_a_c3d_to_csv_and_a_subject(capsys, tmp_path):
    out = tmp_path / "angles.csv"
    assert main(["solve", "--path", str(C3D), "--marker", "LToe", "--out", str(out), "--height", "1.6",
                 "--mass", "55", "--side", "left", "--quiet"]) == 0
    assert "150 frames of marker 'LToe'" in capsys.readouterr().out
    t, q, names = read_csv(out)
    data = read_markers(C3D)
    toe = markers_to_r0(data, hip="LHip", names=["LToe"]).positions["LToe"]
    leg = pinleg.Leg.from_urdf(pinleg.build_leg_urdf(1.6, 55, side="left"))
    np.testing.assert_allclose(t, data.t)
    np.testing.assert_allclose(leg.fk(q), toe, atol=1e-8)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_any_chain_with_3d_targets(capsys, tmp_path, human_leg_3d):
    q = human_leg_3d.random_configurations(5, seed=3, margin=0.2)
    targets = human_leg_3d.position(q)
    csv = tmp_path / "p.csv"
    csv.write_text("t,x,y,z\n" + "".join(f"{0.01 * i},{x},{y},{z}\n" for i, (x, y, z) in enumerate(targets)))
    out = tmp_path / "a.mot"
    rc = main(["solve", "--path", str(csv), "--out", str(out), "--urdf", str(human_urdf_path()), "--tip",
               "left_foot", "--tip-offset", ",".join(map(str, HUMAN_TOE_OFFSET)), "--joints",
               ",".join(HUMAN_JOINTS_3D), "--quiet"])
    assert rc == 0, capsys.readouterr().err
    _, q_out, names = read_mot(out)
    assert names == HUMAN_JOINTS_3D
    np.testing.assert_allclose(human_leg_3d.position(q_out), targets, atol=1e-7)


def test_unsolved_targets_give_status_1_and_the_file(capsys, tmp_path):
    csv = tmp_path / "far.csv"
    csv.write_text("x,y\n0.8,0.1\n2.5,0.0\n0.8,0.1\n")  # 2.5 m: beyond the leg, not a unit mistake
    out = tmp_path / "a.csv"
    assert main(["solve", "--path", str(csv), "--out", str(out), "--quiet"]) == 1
    out_text, err = capsys.readouterr()
    assert "2/3 solved" in out_text and out.exists()
    note, failed = err.splitlines()
    assert failed.startswith("pinleg solve: 1 of 3 targets not solved; the first, row 2: out of reach: target is "
                             "2.500 m from the hip; this leg reaches ")
    assert "no t column" in note and "time is the sample number" in note


def test_rate_gives_time(capsys, tmp_path):
    csv = tmp_path / "xy.csv"
    csv.write_text("0.8,0.1\n0.81,0.1\n0.82,0.1\n")
    out = tmp_path / "a.csv"
    assert main(["solve", "--path", str(csv), "--out", str(out), "--rate", "50", "--quiet"]) == 0
    np.testing.assert_allclose(read_csv(out)[0], [0, 0.02, 0.04])


def _treadmill_trc(tmp_path: Path) -> Path:
    """The healthy trial with the hip's mean forward motion subtracted from every marker (Y up), as a TRC."""
    lines = TRC.read_text().splitlines()
    rows = np.array([[float(v) for v in ln.split("\t")] for ln in lines[6:]])
    xyz = rows[:, 2:].reshape(len(rows), -1, 3)
    velocity = (xyz[-1, 0] - xyz[0, 0]) / (rows[-1, 1] - rows[0, 1])
    velocity[1] = 0.0
    xyz -= (rows[:, 1] - rows[0, 1])[:, None, None] * velocity
    body = ["\t".join([f"{int(r[0])}", f"{r[1]:.6f}", *(f"{v:.4f}" for v in p.ravel())]) for r, p in zip(rows, xyz)]
    path = tmp_path / "treadmill.trc"
    path.write_text("\n".join(lines[:6] + body) + "\n")
    return path


def test_treadmill_trial_from_the_command_line(capsys, tmp_path):
    path = _treadmill_trc(tmp_path)
    out = tmp_path / "a.mot"
    assert main(["solve", "--path", str(path), "--marker", "RToe", "--out", str(out), "--quiet"]) == 0
    assert "forward from heel to toe" in capsys.readouterr().out  # the foot markers found by name
    _, q, _ = read_mot(out)
    assert main(["solve", "--path", str(TRC), "--marker", "RToe", "--out", str(tmp_path / "b.mot"), "--quiet"]) == 0
    assert "forward from hip velocity" in capsys.readouterr().out
    _, q_overground, _ = read_mot(tmp_path / "b.mot")
    assert np.degrees(np.abs(q - q_overground)).max() < 10  # the same walk, seen from a 4.8 deg turned axis
    path.write_text(path.read_text().replace("RHeel", "RHeal"))  # no heel marker by name, and the hip stays put
    assert "give the foot's heel and toe markers" in _failure(capsys, ["solve", "--path", str(path), "--marker",
                                                                      "RToe", "--out", str(out)])
    assert main(["solve", "--path", str(path), "--marker", "RToe", "--foot", "RHeal,RToe", "--out", str(out),
                 "--quiet"]) == 0


# ------------------------------------------------------------------------------------------------ markers
def test_marker_ik_from_a_trc(capsys, tmp_path):
    out = tmp_path / "ik.mot"
    assert main(["solve", "--markers", str(TRC), "--map", "RHip=hip,RKnee=knee,RAnkle=ankle,RToe=toe",
                 "--out", str(out), "--height", "1.75", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "164/164 converged" in text and "RKnee->knee" in text
    t, q, names = read_mot(out)
    assert q.shape == (164, 3) and names == ["hip", "knee", "ankle"]
    # two points on the foot: the heel too
    assert main(["solve", "--markers", str(TRC), "--map", "RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe",
                 "--out", str(out), "--height", "1.75", "--quiet"]) == 0
    assert "RHeel->heel" in capsys.readouterr().out
    # a heavier toe: the toe fits closer, the others farther (weighted least squares)
    rms = {}
    for weights in ("RToe=1", "RToe=20"):
        assert main(["solve", "--markers", str(TRC), "--map", "RHip=hip,RKnee=knee,RAnkle=ankle,RToe=toe",
                     "--weights", weights, "--out", str(out), "--quiet"]) == 0
        text = capsys.readouterr().out
        rms[weights] = float(text.split("RToe->toe ")[1].split(" mm")[0])
    assert rms["RToe=20"] < rms["RToe=1"]


@pytest.mark.parametrize("argv, match", [
    (["--map", "RKnee=knee,RToe=toe"], "no marker is mapped to the frame 'hip'"),
    (["--map", "RHip=hip,RKnee"], "is not MARKER=frame"),
    (["--map", "RHip=hip,RKnee=knee,RKnee=ankle"], "names marker 'RKnee' twice"),
    (["--map", "RHip=hip,RGTRO=knee"], "no marker 'RGTRO'; markers are: RHip, RKnee"),
    (["--map", "RHip=hip,RKnee=nose"], "marker frame.*'nose'.* not in the leg"),
    (["--map", "RHip=hip,RToe=toe", "--method", "ccd"], "--method does not apply to --markers"),
    ([], "--markers needs --map"),
    (["--map", "RHip=hip,RToe=toe", "--weights", "RKnee=2"], "--weights names 'RKnee', which --map does not map"),
    (["--map", "RHip=hip,RToe=toe", "--weights", "RToe=-1"], "finite w >= 0"),
])
def test_marker_ik_bad_arguments(capsys, tmp_path, argv, match):
    import re

    out = tmp_path / "ik.mot"
    assert re.search(match, _failure(capsys, ["solve", "--markers", str(TRC), "--out", str(out), *argv]))
    assert not out.exists()


# ------------------------------------------------------------------------------------------------ progress
def test_progress_on_a_pipe_is_plain_lines(tmp_path):
    out = tmp_path / "a.mot"
    proc = subprocess.run([sys.executable, "-m", "pinleg.app.cli", "solve", "--path", str(CSV), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert "\r" not in proc.stderr and "\x1b" not in proc.stderr
    assert 1 <= len(lines) <= 40 and lines[-1] == "lmdls: solving: 164/164 targets (100 %)"
    quiet = subprocess.run([sys.executable, "-m", "pinleg.app.cli", "solve", "--path", str(CSV), "--out", str(out),
                            "--quiet"], capture_output=True, text=True, timeout=120)
    assert quiet.returncode == 0 and quiet.stderr == ""


# ------------------------------------------------------------------------------------------------ bad files
def _cut(src: Path, dst: Path, keep: float) -> Path:
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * keep)])
    return dst


def _trc_with_gap(tmp_path: Path, frames: range) -> Path:
    lines = TRC.read_text().splitlines()
    for i in frames:  # data rows start at line 7; blank the RToe columns (markers 5: columns 14-16)
        fields = lines[6 + i].split("\t")
        fields[14:17] = ["", "", ""]
        lines[6 + i] = "\t".join(fields)
    path = tmp_path / "gap.trc"
    path.write_text("\n".join(lines) + "\n")
    return path


def _trc_in_metres(tmp_path: Path) -> Path:
    """The TRC's header says m while its values are mm."""
    lines = TRC.read_text().splitlines()
    lines[2] = lines[2].replace("\tmm\t", "\tm\t")
    path = tmp_path / "metres.trc"
    path.write_text("\n".join(lines) + "\n")
    return path


BAD_FILES = {
    "empty trc": (lambda d: _cut(TRC, d / "e.trc", 0), [], "e.trc is empty"),
    "truncated trc": (lambda d: _cut(TRC, d / "t.trc", 0.5), [], "t.trc is truncated"),
    "empty c3d": (lambda d: _cut(C3D, d / "e.c3d", 0), [], "e.c3d is empty"),
    "truncated c3d": (lambda d: _cut(C3D, d / "t.c3d", 0.7), [], "t.c3d is truncated"),
    "empty csv": (lambda d: _cut(CSV, d / "e.csv", 0), [], "e.csv is empty"),
    "truncated csv": (lambda d: _cut(CSV, d / "t.csv", 0.5), [], "t.csv is truncated"),
    "missing marker": (lambda d: TRC, ["--marker", "RTOE"], "no marker 'RTOE'; markers are: RHip, RKnee, RAnkle"),
    "long gap": (lambda d: _trc_with_gap(d, range(40, 60)), [],
                 r"marker 'RToe' is missing in frames 41-60 \(20 frames\): pinleg fills gaps of at most 10"),
    "mm as m": (_trc_in_metres, [], "farther than any human leg .* the file's unit is 'm': are the values in "
                                    "millimetres"),
    "mm csv": (lambda d: _write(d / "mm.csv", "t,x,y\n0,800,100\n0.01,810,110\n"), [],
               r"mm.csv: a target \(row 2\) is .* times the leg's reach .*: is it in millimetres"),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_files_one_line_nothing_written(capsys, tmp_path, case):
    import re

    make, extra, match = BAD_FILES[case]
    path = make(tmp_path)
    if path.suffix != ".csv" and "--marker" not in extra:
        extra = ["--marker", "RToe"]
    out = tmp_path / "out" / "angles.mot"
    assert re.search(match, _failure(capsys, ["solve", "--path", str(path), "--out", str(out), *extra]))
    assert not out.exists() and not out.parent.exists()


def test_short_gap_is_filled(capsys, tmp_path):
    path = _trc_with_gap(tmp_path, range(40, 48))
    out = tmp_path / "a.csv"
    assert main(["solve", "--path", str(path), "--marker", "RToe", "--out", str(out), "--quiet"]) == 0
    assert main(["solve", "--path", str(TRC), "--marker", "RToe", "--out", str(tmp_path / "b.csv"), "--quiet"]) == 0
    q, q_ref = read_csv(out)[1], read_csv(tmp_path / "b.csv")[1]
    assert np.all(np.isfinite(q)) and not np.allclose(q[40:48], q_ref[40:48], atol=1e-6)  # interpolated there
    np.testing.assert_allclose(q[40:48], q_ref[40:48], atol=np.radians(5))  # and close to the recorded frames


@pytest.mark.parametrize("argv, match", [
    (["--path", str(CSV)], "give --out FILE.mot"),
    (["--path", str(CSV), "--out", "a.txt"], "must end in .mot"),
    (["--path", str(TRC), "--out", "a.mot"], "give --marker NAME"),
    (["--path", str(CSV), "--marker", "RToe", "--out", "a.mot"], "--marker is for a .trc/.c3d"),
    (["0.8", "0.1", "--path", str(CSV), "--out", "a.mot"], "give only one of a target X Y and --path"),
    (["--path", str(CSV), "--out", "a.mot", "--height", "1.7", "--urdf", "x.urdf"], "either --height/--mass"),
    (["--path", str(CSV), "--out", "a.mot", "--tip-offset", "0.1,0"], "three numbers X,Y,Z"),
    (["--path", str(TRC), "--marker", "RToe", "--out", "a.mot", "--vertical", "up"], "an axis is x, y, z"),
    (["--path", str(TRC), "--marker", "RToe", "--out", "a.mot", "--hip", "LHip", "--forward", "y"],
     "along the vertical"),
])
def test_path_bad_arguments(capsys, tmp_path, monkeypatch, argv, match):
    import re

    monkeypatch.chdir(tmp_path)
    assert re.search(match, _failure(capsys, ["solve", *argv]))
    assert list(tmp_path.iterdir()) == []
