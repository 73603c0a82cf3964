"""The replay of an OpenSim model (pinleg.osim.save_replay_html): one self-contained HTML page, the bones from
the model's .vtp meshes (or capsules when they are not found), the model's and the measured markers, every
keyframe at the model's own forward kinematics; rendered by headless Chromium and checked pixel by pixel."""

from __future__ import annotations

import dataclasses
import math
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pinleg.app.cli import main
from pinleg.errors import ConfigurationError, DataError, TrajectoryError
from pinleg.io.jointfiles import read_mot
from pinleg.io.readers import read_markers
from pinleg.osim import ReplayFile, read_model, save_replay_html, solve_ik
from pinleg.viz import decode_commands, screenshot

DATA = Path(__file__).resolve().parents[1] / "examples" / "data" / "opensim_gait2392"
MODEL = DATA / "subject01_simbody.osim"
STEP = 4  # every 4th row of the 60 Hz reference motion over 0.5-2.5 s: 31 frames


@pytest.fixture(scope="module")
def model():
    return read_model(MODEL)


@pytest.fixture(scope="module")
def motion(model):
    """OpenSim's own IK answer for the walk (its .mot: degrees for the rotational coordinates, metres for the
    pelvis translations), in model order, radians."""
    t, q, names = read_mot(DATA / "subject01_walk1_ik.mot")
    q = q[:, [names.index(c.name) for c in model.coordinates]]
    rotational = np.array([c.motion == "rotational" for c in model.coordinates])
    q[:, rotational] = np.deg2rad(q[:, rotational])
    rows = np.nonzero((t >= 0.5 - 1e-9) & (t <= 2.5 + 1e-9))[0][::STEP]
    return t[rows], q[rows]


@pytest.fixture(scope="module")
def markers():
    return read_markers(DATA / "subject01_walk1.trc")


def _page_is_self_contained(page: str) -> None:
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)\s*=", page)  # nothing loaded from elsewhere
    assert not re.search(r"""(fetch|import|url)\(\s*["']?(https?:)?//""", page)
    assert set(re.findall(r"https?://[^\s\"'<>)]+", page)) <= {"http://www.w3.org/1999/xhtml"}
    assert "MeshCat.Viewer" in page


def _objects(cmds, under: str) -> dict[str, dict]:
    """set_object commands by path, for the paths containing ``under``."""
    return {c["path"]: c for c in cmds if c["type"] == "set_object" and under in c["path"]}


def _meshes(cmds) -> dict[str, dict]:
    """The bodies' and the ground's mesh objects by path."""
    return {c["path"]: c for c in cmds
            if c["type"] == "set_object" and re.search(r"/(bodies/[^/]+|ground)/mesh\d+$", c["path"])}


def _node_of(model, frame: str) -> str:
    """The replay's node of the body (or the ground) a frame moves with."""
    body = model.frame_placement(frame)[0]
    return "/meshcat/pinleg/ground" if body == "/ground" else f"/meshcat/pinleg/bodies/{body.rsplit('/', 1)[-1]}"


def _transforms(cmds) -> dict[str, np.ndarray]:
    """The last set_transform of every path, as 4x4 (meshcat sends column-major)."""
    return {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T for c in cmds
            if c["type"] == "set_transform"}


def _clips(cmds) -> dict[str, dict[str, list]]:
    """The animation's tracks: {node path: {track name: keys}}."""
    anim = [c for c in cmds if c["type"] == "set_animation"][-1]
    return {a["path"]: {tr["name"]: tr["keys"] for tr in a["clip"]["tracks"]} for a in anim["animations"]}


def _rotation(quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _vtp_points(path: Path) -> int:
    return int(re.search(r'NumberOfPoints="(\d+)"', path.read_text()).group(1))


def _bare_model(tmp_path: Path, geometry: str | None = None) -> Path:
    """The model copied alone into tmp_path (no Geometry folder), or with a copy of its Geometry folder."""
    shutil.copy(MODEL, tmp_path / MODEL.name)
    if geometry:
        shutil.copytree(DATA / "Geometry", tmp_path / geometry)
    return tmp_path / MODEL.name


# ---------------------------------------------------------------------------------------------- the page
def test_replay_holds_the_meshes_the_markers_and_the_model_fk(model, motion, markers, tmp_path):
    t, q = motion
    rec = save_replay_html(model, (t, q), tmp_path / "walk.html", measured=markers, speed=0.5)
    page = rec.path.read_text()
    _page_is_self_contained(page)
    assert isinstance(rec, ReplayFile) and rec.size == rec.path.stat().st_size and not list(tmp_path.glob(".*.tmp"))
    assert rec.frames == t.size and rec.missing == () and rec.capsules == ()
    assert len(rec.meshes) == len(model.meshes) == 20  # 19 bones and the treadmill (on the ground)
    cmds = decode_commands(page)
    meshes = _meshes(cmds)
    transforms = _transforms(cmds)
    # every mesh the model names, whole (as many vertices as its .vtp file), scaled by its scale factors
    by_node = {}
    for m in model.meshes:
        by_node.setdefault(_node_of(model, m.frame), []).append(m)
    assert "/meshcat/pinleg/ground" in by_node
    for node, ms in by_node.items():
        for i, m in enumerate(ms):
            path = f"{node}/mesh{i}"
            position = meshes[path]["object"]["geometries"][0]["data"]["attributes"]["position"]
            assert len(position["array"].data) == 12 * _vtp_points(DATA / "Geometry" / m.file)
            assert np.allclose(transforms[path], np.diag([*m.scale, 1.0]))
    assert not _objects(cmds, "/capsule")
    # the model's markers sit at their locations in their bodies' frames; every measured marker has a ball
    assert len(_objects(cmds, "/markers/")) == len(model.markers)
    assert set(_objects(cmds, "/measured/")) == {f"/meshcat/pinleg/measured/{n}" for n in markers.names}
    # each keyframe: the bodies at the model's FK, so the model's markers at model.marker_positions(q)
    clips = _clips(cmds)
    body_index = {b.name: i for i, b in enumerate(model.bodies)}
    for k in (0, t.size // 2, t.size - 1):
        R, p = model.body_transforms(q[k])
        shown = {}
        for name, i in body_index.items():
            track = clips[f"/meshcat/pinleg/bodies/{name}"]
            assert len(track[".position"]) == t.size
            assert track[".position"][k]["time"] == pytest.approx((t[k] - t[0]) / 0.5)
            assert np.allclose(track[".position"][k]["value"], p[i], atol=1e-12)
            shown[name] = (_rotation(track[".quaternion"][k]["value"]), np.array(track[".position"][k]["value"]))
            assert np.allclose(shown[name][0], R[i], atol=1e-9)
        for j, mk in enumerate(model.markers):
            Rb, pb = shown[mk.body.rsplit("/", 1)[-1]]
            loc = transforms[f"/meshcat/pinleg/bodies/{mk.body.rsplit('/', 1)[-1]}/markers/{mk.name}"][:3, 3]
            assert np.allclose(Rb @ loc + pb, model.marker_positions(q[k])[j], atol=1e-9)
        row = int(np.argmin(np.abs(markers.t - t[k])))
        for name in markers.names[:5]:
            value = clips[f"/meshcat/pinleg/measured/{name}"][".position"][k]["value"]
            assert np.allclose(value, markers.positions[name][row])
    print(f"replay with meshes: {rec.size / 1e6:.2f} MB, {rec.frames} frames")


def test_capsules_stand_in_without_the_geometry_folder(model, motion, tmp_path):
    t, q = motion
    bare = read_model(_bare_model(tmp_path))
    rec = save_replay_html(bare, (t, q), tmp_path / "caps.html")
    _page_is_self_contained(rec.path.read_text())
    assert rec.meshes == () and rec.capsules == bare.body_names
    assert len(rec.missing) == 20 and all("not found" in line for line in rec.missing)  # each mesh listed once
    assert {line.split()[0] for line in rec.missing} == {m.file for m in model.meshes}
    cmds = decode_commands(rec.path.read_text())
    assert not _meshes(cmds)
    # the femur's capsule runs from the hip centre to the knee centre (the tibia's origin at the default pose)
    R, p = bare.body_transforms(bare.default_q)
    i, j = bare.body_names.index("femur_r"), bare.body_names.index("tibia_r")
    knee = R[i].T @ (p[j] - p[i])
    capsule = _transforms(cmds)["/meshcat/pinleg/bodies/femur_r/capsule0"]
    assert np.allclose(capsule[:3, 3], knee / 2) and np.allclose(capsule[:3, 1], knee / np.linalg.norm(knee))
    cylinder = _objects(cmds, "/femur_r/capsule0/cylinder")["/meshcat/pinleg/bodies/femur_r/capsule0/cylinder"]
    assert cylinder["object"]["geometries"][0]["height"] == pytest.approx(np.linalg.norm(knee))
    assert rec.size < 0.7 * save_replay_html(model, (t, q), tmp_path / "meshes.html").size


def test_one_missing_and_one_broken_mesh_are_listed_not_raised(model, motion, tmp_path, capfd):
    t, q = motion
    path = _bare_model(tmp_path, geometry="Geometry")
    (tmp_path / "Geometry" / "femur_r.vtp").unlink()
    (tmp_path / "Geometry" / "tibia_l.vtp").write_text('<?xml version="1.0"?>\n<VTKFile type="PolyData">')
    rec = save_replay_html(read_model(path), (t, q), tmp_path / "partial.html")
    assert rec.capsules == ("femur_r", "tibia_l") and len(rec.meshes) == 18
    assert [line.split()[0] for line in rec.missing] == ["femur_r.vtp", "tibia_l.vtp"]
    assert "not found" in rec.missing[0] and "tibia_l.vtp" in rec.missing[1]
    cmds = decode_commands(rec.path.read_text())
    assert "/meshcat/pinleg/bodies/femur_r/capsule0/cylinder" in _objects(cmds, "/capsule")
    assert "/meshcat/pinleg/bodies/femur_l/mesh0" in _meshes(cmds) and len(_meshes(cmds)) == 18
    out, err = capfd.readouterr()
    assert err == "" and out == ""  # listed in the result, nothing printed (VTK's messages silenced)


def test_meshes_found_in_the_models_folder_and_in_extra_folders(model, motion, tmp_path):
    t, q = motion
    short = (t[:3], q[:3])
    flat = tmp_path / "flat"
    flat.mkdir()
    path = _bare_model(flat)
    for f in (DATA / "Geometry").glob("*.vtp"):
        shutil.copy(f, flat / f.name)  # next to the model file
    assert len(save_replay_html(read_model(path), short, tmp_path / "a.html").meshes) == 20
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    alone = _bare_model(elsewhere)
    rec = save_replay_html(read_model(alone), short, tmp_path / "b.html", geometry=[DATA / "Geometry"])
    assert len(rec.meshes) == 20 and rec.missing == ()
    none = save_replay_html(model, short, tmp_path / "c.html", geometry=None)  # capsules asked for
    assert none.meshes == () and len(none.capsules) == 12 and all("not drawn" in m for m in none.missing)


def test_gaps_in_the_measured_markers_hide_them(model, motion, markers, tmp_path):
    t, q = motion
    row = [int(np.argmin(np.abs(markers.t - tk))) for tk in t]
    measured = {name: markers.positions[name][row].copy() for name in ("R.ASIS", "L.ASIS")}
    measured["R.ASIS"][5:9] = np.nan
    rec = save_replay_html(model, (t, q), tmp_path / "gaps.html", measured=measured)
    clips = _clips(decode_commands(rec.path.read_text()))
    gap = clips["/meshcat/pinleg/measured/R.ASIS"]
    assert [key["value"] for key in gap[".visible"]] == [not 5 <= k < 9 for k in range(t.size)]
    assert gap[".position"][6]["value"] == pytest.approx(measured["R.ASIS"][4].tolist())  # where last seen
    assert ".visible" not in clips["/meshcat/pinleg/measured/L.ASIS"]


def test_bad_input_names_what_is_wrong_and_writes_nothing(model, motion, markers, tmp_path):
    t, q = motion
    out = tmp_path / "bad.html"
    with pytest.raises(ConfigurationError, match=r"q must be \(31, 23\)"):
        save_replay_html(model, (t, q[:, :5]), out)
    with pytest.raises(TrajectoryError, match="strictly increasing"):
        save_replay_html(model, (t[::-1], q), out)
    result = solve_ik(model, markers, time_range=(1.0, 1.05))
    other = dataclasses.replace(result, coordinate_names=tuple(reversed(result.coordinate_names)))
    with pytest.raises(ConfigurationError, match="not the model's"):
        save_replay_html(model, other, out)
    with pytest.raises(DataError, match="cover"):
        save_replay_html(model, (t + 10.0, q), out, measured=markers)
    with pytest.raises(DataError, match=r"must have shape \(31, 3\)"):
        save_replay_html(model, (t, q), out, measured={"R.ASIS": np.zeros((3, 3))})
    assert not out.exists() and not list(tmp_path.iterdir())


def test_an_ik_result_replays_as_its_time_and_values(model, markers, tmp_path):
    result = solve_ik(model, markers, time_range=(1.0, 1.1))
    rec = save_replay_html(model, result, tmp_path / "ik.html", measured=markers)
    assert rec.frames == len(result.time) == 7
    clips = _clips(decode_commands(rec.path.read_text()))
    R, p = model.body_transforms(result.values[-1])
    last = clips["/meshcat/pinleg/bodies/tibia_r"]
    assert np.allclose(last[".position"][-1]["value"], p[model.body_names.index("tibia_r")], atol=1e-12)
    assert last[".position"][-1]["time"] == pytest.approx(result.time[-1] - result.time[0])


# ---------------------------------------------------------------------------------------------- Chromium
def _rgb(png) -> np.ndarray:
    return np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255


def _bone(img) -> np.ndarray:
    """Bone-coloured pixels (0.80, 0.70, 0.52, Lambert-shaded): warm, red well above blue; the background is
    white to grey-blue, the grid grey, the markers pink and blue."""
    return (img[..., 0] - img[..., 2] > 0.12) & (img[..., 1] > 0.35) & (img[..., 0] - img[..., 1] < 0.2)


def _projector(cmds, size):
    """Ground (OpenSim) points to pixels, from the page's own camera and root transform (a perspective camera
    at the given position looking at meshcat's origin, z up)."""
    cam = [c for c in cmds if c["type"] == "set_property" and c["path"].endswith("/Cameras/default/rotated/<object>")
           and c["property"] == "position"][-1]["value"]
    fov = [c for c in cmds if c["type"] == "set_property" and c["property"] == "fov"][-1]["value"]
    root = _transforms(cmds)["/meshcat/pinleg"]
    eye = np.array([cam[0], -cam[2], cam[1]])  # the camera node is y-up: world (x, -z, y)
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = math.tan(math.radians(fov) / 2)
    w, h = size

    def project(points):
        d = np.asarray(points) @ root[:3, :3].T + root[:3, 3] - eye
        depth = d @ forward
        x = (d @ right) / depth / (tan_v * w / h)
        y = (d @ up) / depth / tan_v
        return np.column_stack([(x + 1) / 2 * w, (1 - y) / 2 * h])

    return project


def test_replay_shows_the_model_in_headless_chromium(model, motion, markers, tmp_path):
    t, q = motion
    size = (640, 360)
    rec = save_replay_html(model, (t, q), tmp_path / "walk.html", measured=markers)
    project = _projector(decode_commands(rec.path.read_text()), size)
    k = t.size // 2
    shots = {}
    for kk in (0, k):
        img = _rgb(screenshot(rec.path, tmp_path / f"walk{kk}.png", t=float(t[kk] - t[0]), size=size))
        assert img.shape == (360, 640, 3)
        shots[kk] = img
        bone = _bone(img)
        assert bone.sum() > 3000, "the bones are not drawn"
        rows, cols = np.nonzero(bone)
        assert np.ptp(rows) > 1.5 * np.ptp(cols), "the skeleton does not stand upright"
        # every body origin (the joint centres, inside the bones) is drawn where the camera puts it
        px = project(model.body_origins(q[kk]))
        near = [bone[max(0, int(y) - 6):int(y) + 7, max(0, int(x) - 6):int(x) + 7].any() for x, y in px]
        assert np.mean(near) >= 0.9, f"bones missing at the projected joint centres: {px[~np.array(near)]}"
        # the drawn skeleton lies within the box of the projected joint centres (+ the head above the torso)
        assert cols.min() > px[:, 0].min() - 60 and cols.max() < px[:, 0].max() + 60
        assert rows.max() < px[:, 1].max() + 40
        pink = (img[..., 0] > 0.7) & (img[..., 1] < 0.45) & (img[..., 2] > 0.35)
        blue = (img[..., 2] - img[..., 0] > 0.3) & (img[..., 1] > 0.3)
        assert pink.sum() > 50 and blue.sum() > 50, "the model's or the measured markers are not drawn"
    changed = np.abs(shots[0] - shots[k]).max(axis=2) > 0.1
    assert changed.sum() > 500, "the model does not move"


def test_vtp_in_every_encoding_and_stl_read_the_same(model, motion, tmp_path):
    """The femur written by VTK itself as binary, compressed-appended and raw-appended .vtp and as .stl, in
    place of the ascii file the model names: the same triangles in the replay."""
    from vtkmodules.vtkIOGeometry import vtkSTLWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLPolyDataWriter

    t, q = motion
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(DATA / "Geometry" / "femur_r.vtp"))
    reader.Update()
    text = MODEL.read_text()
    vertices = {}
    for label, mode in (("ascii", None), ("binary", "binary"), ("appended", "appended"), ("raw", "raw"),
                        ("stl", "stl")):
        folder = tmp_path / label
        (folder / "Geometry").mkdir(parents=True)
        name = "femur_r.stl" if mode == "stl" else "femur_r.vtp"
        writer = vtkSTLWriter() if mode == "stl" else vtkXMLPolyDataWriter()
        writer.SetInputConnection(reader.GetOutputPort())
        writer.SetFileName(str(folder / "Geometry" / name))
        if mode == "binary":
            writer.SetDataModeToBinary()
        elif mode in ("appended", "raw"):
            writer.SetDataModeToAppended()
            writer.SetEncodeAppendedData(mode == "appended")
        elif mode is None:
            writer.SetDataModeToAscii()
        writer.Write()
        (folder / MODEL.name).write_text(text.replace("<mesh_file>femur_r.vtp</mesh_file>",
                                                      f"<mesh_file>{name}</mesh_file>"))
        rec = save_replay_html(read_model(folder / MODEL.name), (t[:3], q[:3]), folder / "r.html")
        assert rec.meshes == (str(folder / "Geometry" / name),) and "femur_r" not in rec.capsules
        cmds = decode_commands(rec.path.read_text())
        mesh = _meshes(cmds)["/meshcat/pinleg/bodies/femur_r/mesh0"]["object"]["geometries"][0]["data"]
        vertices[label] = (np.frombuffer(mesh["attributes"]["position"]["array"].data, dtype=np.float32),
                           np.frombuffer(mesh["index"]["array"].data, dtype=np.uint32))
    for label in ("binary", "appended", "raw"):
        assert np.array_equal(vertices[label][0], vertices["ascii"][0])
        assert np.array_equal(vertices[label][1], vertices["ascii"][1])
    # STL stores each triangle's corners: the same triangles, as sets of corner positions
    def corners(v, f):
        return sorted(tuple(sorted(map(tuple, v.reshape(-1, 3)[tri].round(6)))) for tri in f.reshape(-1, 3))

    assert corners(*vertices["stl"]) == corners(*vertices["ascii"])


def test_big_meshes_are_decimated_and_without_vtk_capsules_stand_in(model, motion, tmp_path, monkeypatch):
    t, q = motion
    short = (t[:3], q[:3])
    full = save_replay_html(model, short, tmp_path / "full.html")
    small = save_replay_html(model, short, tmp_path / "small.html", max_triangles=300)
    faces = {path: len(c["object"]["geometries"][0]["data"]["index"]["array"].data) // 12
             for path, c in _meshes(decode_commands(small.path.read_text())).items()}
    assert len(faces) == 20 and max(faces.values()) <= 330
    assert faces["/meshcat/pinleg/bodies/femur_r/mesh0"] < 908  # the .vtp's 908 triangles, decimated
    assert small.size < full.size - 500_000
    monkeypatch.setitem(sys.modules, "vtkmodules.vtkIOXML", None)  # as if vtk were not installed
    bare = save_replay_html(model, short, tmp_path / "novtk.html")
    assert bare.meshes == () and len(bare.capsules) == 12
    assert len(bare.missing) == 20 and all("vtk package is not installed" in m for m in bare.missing)


def test_a_mesh_on_an_offset_frame_moves_with_its_body(model, motion, tmp_path):
    """The femur's mesh moved onto a PhysicalOffsetFrame of the femur (translated and turned): drawn under the
    femur's node at the frame's offset, then scaled."""
    t, q = motion
    text = MODEL.read_text()
    start = text.index('<Mesh name="femur_r_geom_1">')
    end = text.index("</Mesh>", start) + len("</Mesh>")
    mesh = text[start:end]
    frame = ('<PhysicalOffsetFrame name="femur_r_bone"><socket_parent>..</socket_parent>'
             "<translation>0.01 -0.2 0.03</translation><orientation>0 0 0.5</orientation>"
             f"<attached_geometry>{mesh}</attached_geometry></PhysicalOffsetFrame>")
    body = text.index('<Body name="femur_r">')
    body_end = text.index("</Body>", body)
    inside = text[body:body_end].replace(mesh, "")
    inside = inside.replace("<components>", f"<components>{frame}", 1) if "<components>" in inside else \
        inside + f"<components>{frame}</components>"
    (tmp_path / "Geometry").mkdir()
    shutil.copy(DATA / "Geometry" / "femur_r.vtp", tmp_path / "Geometry")
    (tmp_path / "moved.osim").write_text(text[:body] + inside + text[body_end:])
    moved = read_model(tmp_path / "moved.osim")
    femur = [m for m in moved.meshes if m.file == "femur_r.vtp"]
    assert len(femur) == 1 and femur[0].frame == "/bodyset/femur_r/femur_r_bone"
    rec = save_replay_html(moved, (t[:3], q[:3]), tmp_path / "moved.html")
    assert "femur_r" not in rec.capsules
    placement = _transforms(decode_commands(rec.path.read_text()))["/meshcat/pinleg/bodies/femur_r/mesh0"]
    c, s = np.cos(0.5), np.sin(0.5)
    assert np.allclose(placement[:3, 3], [0.01, -0.2, 0.03])
    assert np.allclose(placement[:3, :3], np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) * femur[0].scale)


# ---------------------------------------------------------------------------------------------- pinleg ik --html
def test_pinleg_ik_html_with_the_models_meshes(model, tmp_path, capsys):
    argv = ["ik", "--model", str(MODEL), "--markers", str(DATA / "subject01_walk1.trc"), "--time", "1", "1.1",
            "--out", str(tmp_path / "walk.mot"), "--html", str(tmp_path / "walk.html")]
    assert main(argv) == 0
    summary, line = capsys.readouterr().out.splitlines()
    assert str(tmp_path / "walk.html") in summary
    assert line.startswith(f"{tmp_path / 'walk.html'}: replay of 7 frames") and "20 meshes drawn" in line
    assert "capsules" not in line and "not found" not in line
    page = (tmp_path / "walk.html").read_text()
    _page_is_self_contained(page)
    clips = _clips(decode_commands(page))
    # the pelvis moves as the .mot says (its origin is the ground_pelvis joint's translation)
    t, q, names = read_mot(tmp_path / "walk.mot")  # inDegrees=yes: read_mot gives every column in radians
    pelvis = np.degrees(q[:, [names.index(n) for n in ("pelvis_tx", "pelvis_ty", "pelvis_tz")]])  # metres
    shown = np.array([key["value"] for key in clips["/meshcat/pinleg/bodies/pelvis"][".position"]])
    assert shown.shape == (7, 3) and np.allclose(shown, pelvis, atol=1e-6)
    assert set(n for n in clips if "/measured/" in n) >= {"/meshcat/pinleg/measured/R.ASIS"}


def test_pinleg_ik_setup_html_without_geometry_lists_the_meshes_once(tmp_path, capsys):
    for f in DATA.iterdir():
        if f.suffix in (".xml", ".osim", ".trc"):
            shutil.copy(f, tmp_path / f.name)
    setup = tmp_path / "subject01_Setup_IK.xml"
    setup.write_text(setup.read_text().replace(" 0.5 2.5", " 0.5 0.6"))
    assert main(["ik", str(setup), "--html", str(tmp_path / "out" / "walk.html")]) == 0
    line = capsys.readouterr().out.splitlines()[1]
    assert "0 meshes drawn, capsules for 12 bodies (pelvis, femur_r," in line
    assert "20 meshes not found: sacrum.vtp, pelvis.vtp" in line and line.count("femur_r.vtp") == 1
    assert (tmp_path / "out" / "walk.html").is_file()


def test_pinleg_ik_html_bad_name_is_one_line_and_nothing_written(tmp_path, capsys):
    argv = ["ik", "--model", str(MODEL), "--markers", str(DATA / "subject01_walk1.trc"), "--time", "1", "1.1",
            "--out", str(tmp_path / "walk.mot"), "--html", str(tmp_path / "walk.png")]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "--html" in err and "must end in .html" in err
    assert not list(tmp_path.iterdir())
