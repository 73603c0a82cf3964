"""The viewer with the real things: a meshcat server started here, read back over zmq and HTTP; saved replays
rendered by headless Chromium (software WebGL) and checked pixel by pixel."""

from __future__ import annotations

import re
import socket
import time
import urllib.request

import numpy as np
import pytest
from PIL import Image
from scipy.optimize import least_squares

import pinleg
from pinleg.app import cli
from pinleg.viz import (
    LegScene,
    SceneRecorder,
    Viewer,
    ViewerError,
    ZmqWindow,
    decode_commands,
    display_rotation,
    save_animation_html,
    screenshot,
)
from pinleg.viz.replay import key_frames


def _lsq_trajectory(leg, samples):
    """Joint angles tracking the paper trajectory, solved here with scipy (no pinleg solver needed)."""
    traj = pinleg.paper_trajectory(samples)
    q, out = leg.comfort_centre.copy(), []
    for p in traj.position:
        q = least_squares(lambda v, p=p: np.r_[leg.fk(v) - p, 1e-3 * (v - leg.comfort_centre)], q,
                          bounds=(leg.lower, leg.upper)).x
        out.append(q)
    return traj.t, np.array(out), traj.position


@pytest.fixture(scope="module")
def paper_q(leg):
    t, q, targets = _lsq_trajectory(leg, 21)
    assert np.max(np.linalg.norm(leg.fk(q) - targets, axis=1)) < 2e-3
    return t, q, targets


def _matrix(cmd):
    return np.array(cmd["matrix"], dtype=float).reshape(4, 4).T  # meshcat sends column-major


def _last(cmds, kind, suffix):
    found = [c for c in cmds if c["type"] == kind and c["path"].endswith(suffix)]
    assert found, f"no {kind} for ...{suffix}"
    return found[-1]


def _rgb(png):
    return np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255


def _skin(img):
    """The reference URDF's skin-coloured pixels (0.87, 0.72, 0.6, shaded): warm, red well above blue, bright;
    the background is white to grey-blue, the grid grey, the target line black."""
    return (img[..., 0] - img[..., 2] > 0.15) & (img[..., 0] > 0.45)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------------------------------------- display frame
def test_display_rotation_turns_r0_x_down_and_y_forward(leg, human_leg, human_leg_3d):
    R = display_rotation(leg)
    assert np.allclose(R @ [1, 0, 0], [0, 0, -1])  # R0's x (down) is meshcat's -z
    assert np.allclose(R @ [0, 1, 0], [1, 0, 0])  # R0's y (forward) is meshcat's +x
    assert np.isclose(np.linalg.det(R), 1.0)
    for human in (human_leg, human_leg_3d):  # the human model's world is y-up, x forward; 3-D: no plane
        H = display_rotation(human)
        assert np.allclose(H @ [0, -1, 0], [0, 0, -1]) and np.allclose(H @ [1, 0, 0], [1, 0, 0])
        assert np.isclose(np.linalg.det(H), 1.0)


def test_scene_is_centred_and_framed(leg, paper_q):
    t, q, targets = paper_q
    scene = LegScene(leg, t, {"lsq": q}, targets)
    pts = np.concatenate([leg.joint_positions(qi) for qi in q] + [scene.targets])
    shown = pts @ scene.root_transform[:3, :3].T + scene.root_transform[:3, 3]
    # centred on meshcat's origin (where the orbit controls look) and lower than the pelvis everywhere
    assert np.all(np.abs((shown.min(axis=0) + shown.max(axis=0)) / 2) < 0.15)
    assert np.all(shown[:, 2] > scene.floor_z)
    # side view: the camera sits on the lateral axis (meshcat -y), far enough to see the whole leg
    x, y, z = scene.camera_position  # in the y-up "rotated" camera frame: world (x, -z, y)
    assert abs(x) < 1e-9 and abs(y) < 1e-9 and z > np.ptp(shown[:, 2]) / 2


# ---------------------------------------------------------------------------------------------- live server
def test_stream_to_a_live_server_and_read_the_scene_back(leg, paper_q, tmp_path):
    t, q, targets = paper_q
    with Viewer() as viewer:
        assert viewer.server is not None and viewer.server.running
        viewer.show(leg, t, {"lsq": q}, targets)
        speed = 4.0
        stats = viewer.stream(speed=speed)
        assert stats.frames_sent >= 2 and stats.frames_sent + stats.frames_skipped == len(t)
        assert stats.wall_s >= (t[-1] - t[0]) / speed - 1e-3  # paced by the trajectory's clock, not faster

        # a second client asks the server for its scene (meshcat's get_scene)
        other = ZmqWindow(viewer.zmq_url)
        try:
            assert other.web_url == viewer.web_url
            page = other.get_scene()
            cmds = decode_commands(page)
        finally:
            other.close()
        # meshcat's own static page (Visualizer.static_html) inlines its script and loads nothing from elsewhere
        assert page == viewer.static_html() and "MeshCat.Viewer" in page
        assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)\s*=", page)
        assert set(re.findall(r"https?://[^\s\"'<>)]+", page)) <= {"http://www.w3.org/1999/xhtml"}
        root = _matrix(_last(cmds, "set_transform", "/meshcat/pinleg"))
        assert np.allclose(root[:3, :3] @ [1, 0, 0], [0, 0, -1]) and np.allclose(root[:3, :3] @ [0, 1, 0], [1, 0, 0])
        toe = _matrix(_last(cmds, "set_transform", "/legs/lsq/model/visuals/toe_0"))
        assert np.allclose(toe[:3, 3], leg.position(q[-1]), atol=1e-9)  # the last sample was shown
        marker = _matrix(_last(cmds, "set_transform", "/target/marker"))
        assert np.allclose(marker[:3, 3][list(leg.plane)], targets[-1], atol=1e-9)
        kinds = {c["object"]["geometries"][0]["type"] for c in cmds
                 if c["type"] == "set_object" and "/visuals/" in c["path"]}
        assert kinds == {"CylinderGeometry", "BoxGeometry", "SphereGeometry"}  # the URDF's primitives
        camera = [c for c in cmds if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"
                  and c["property"] == "position"]
        assert camera and np.allclose(camera[-1]["value"][:2], 0)

        # the server's HTTP endpoint serves the viewer page, and a browser that opens it now sees the leg
        with urllib.request.urlopen(viewer.web_url, timeout=5) as page:
            assert page.status == 200 and b"MeshCat.Viewer" in page.read()
        img = _rgb(screenshot(viewer.web_url, tmp_path / "live.png", size=(640, 360), budget_ms=2000))
        assert _skin(img).sum() > 2000
        server = viewer.server
    assert not server.running


def test_default_ports_taken_and_no_server(leg, paper_q):
    held = []
    for port in (6000, 7000):  # meshcat's defaults; if someone else holds one, it is taken all the same
        s = socket.socket()
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a port in TIME_WAIT from a test before is ours
        try:
            s.bind(("127.0.0.1", port))
            s.listen(1)
            held.append(s)
        except OSError:
            s.close()
    try:
        with Viewer() as viewer:
            assert not viewer.zmq_url.endswith(":6000") and ":7000/" not in viewer.web_url
            t, q, targets = paper_q
            viewer.show(leg, t, {"lsq": q}, targets)
            assert viewer.stream(speed=np.inf).frames_sent == len(t)
    finally:
        for s in held:
            s.close()
    start = time.monotonic()
    with pytest.raises(ViewerError, match="no answer"):
        Viewer(zmq_url=f"tcp://127.0.0.1:{_free_port()}", timeout_s=0.5)
    assert time.monotonic() - start < 5  # an error, not a wait for ever


# ---------------------------------------------------------------------------------------------- HTML replays
def test_saved_html_is_self_contained_and_holds_the_animation(leg, paper_q, tmp_path):
    t, q, targets = paper_q
    path = save_animation_html(leg, t, {"lsq": q}, tmp_path / "replay.html", targets=targets, speed=0.5)
    page = path.read_text()
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)\s*=", page)  # nothing loaded from elsewhere
    assert not re.search(r"""(fetch|import|url)\(\s*["']?(https?:)?//""", page)
    assert set(re.findall(r"https?://[^\s\"'<>)]+", page)) <= {"http://www.w3.org/1999/xhtml"}  # a namespace only
    assert "MeshCat.Viewer" in page and not list(tmp_path.glob(".*.tmp"))
    cmds = decode_commands(page)
    anim = _last(cmds, "set_animation", "")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    toe = clips["/meshcat/pinleg/legs/lsq/model/visuals/toe_0"]
    position = next(tr for tr in toe["tracks"] if tr["name"] == ".position")
    assert position["keys"][-1]["time"] == pytest.approx((t[-1] - t[0]) / 0.5)
    assert np.allclose(position["keys"][-1]["value"], leg.position(q[-1]))
    assert np.allclose(position["keys"][0]["value"], leg.position(q[0]))


def test_replay_plays_in_headless_chromium(leg, paper_q, tmp_path):
    t, q, targets = paper_q
    one = save_animation_html(leg, t, {"lsq": q}, tmp_path / "one.html", targets=targets)
    shots = [_rgb(screenshot(one, tmp_path / f"t{k}.png", t=tk, size=(640, 360)))
             for k, tk in enumerate((0.0, t[-1] - t[0]))]
    masks = []
    for img in shots:
        assert img.shape == (360, 640, 3)
        warm = _skin(img)
        assert warm.sum() > 2000, "the leg is not drawn"
        masks.append(warm)
        rows, cols = np.nonzero(warm)
        assert np.ptp(rows) > np.ptp(cols), "the leg does not hang down"
        assert 0 < rows.min() and rows.max() < img.shape[0] - 1 and 0 < cols.min() and cols.max() < img.shape[1] - 1
    # the leg moves between the two moments, and the differences lie where the leg is
    changed = np.abs(shots[0] - shots[1]).max(axis=2) > 0.1
    assert changed.sum() > 1000
    assert (changed & (masks[0] | masks[1])).sum() > 0.5 * changed.sum()
    # seen from the side with forward to the right: the foot ends up further right (toe from y=-0.07 to 0.48 m)
    assert np.nonzero(masks[1])[1].max() > np.nonzero(masks[0])[1].max() + 20

    # several methods: coloured ghost legs (tab10 blue and orange over the background)
    two = save_animation_html(leg, t, {"lsq": q, "shifted": q + [0.2, 0.0, 0.0]}, tmp_path / "two.html",
                              targets=targets)
    img = _rgb(screenshot(two, tmp_path / "two.png", t=0.2, size=(640, 360)))
    blue = (img[..., 2] - img[..., 0] > 0.25) & (img[..., 1] > 0.3)
    orange = (img[..., 0] - img[..., 2] > 0.3) & (img[..., 1] > 0.35) & (img[..., 1] < 0.8)
    assert blue.sum() > 500 and orange.sum() > 500


def test_leg_without_visual_model_is_drawn_as_sticks(leg, paper_q):
    t, q, targets = paper_q
    bare = pinleg.Leg(leg.model, None, tip=leg.tip)
    scene = LegScene(bare, t, {"lsq": q}, targets)
    recorder = SceneRecorder()
    import meshcat

    scene.draw(meshcat.Visualizer(window=recorder), k=len(t) - 1)
    cmds = decode_commands(recorder.get_scene())
    joints = bare.joint_positions(q[-1])
    for j, p in enumerate(joints):
        assert np.allclose(_matrix(_last(cmds, "set_transform", f"/sticks/joint{j}"))[:3, 3], p)
    seg = _matrix(_last(cmds, "set_transform", "/sticks/segment0"))
    axis = seg[:3, 1]  # meshcat cylinders lie along their y axis
    assert np.allclose(np.cross(axis, joints[1] - joints[0]), 0, atol=1e-9)
    assert np.allclose(seg[:3, 3], (joints[0] + joints[1]) / 2)


def test_human_model_meshes_and_side_layout(human_leg, tmp_path):
    q = np.linspace(human_leg.comfort_lower, human_leg.comfort_upper, 5)
    t = np.linspace(0, 0.4, 5)
    path = save_animation_html(human_leg, t, {"a": q, "b": q[::-1].copy()}, tmp_path / "human.html",
                               layout="side")
    cmds = decode_commands(path.read_text())
    meshes = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("left_upperleg_0")]
    assert len(meshes) == 2 and meshes[0]["object"]["geometries"][0]["format"] == "stl"
    a = _matrix(_last(cmds, "set_transform", "/legs/a"))[:3, 3]
    b = _matrix(_last(cmds, "set_transform", "/legs/b"))[:3, 3]
    assert np.linalg.norm(a - b) > 0.3  # side by side


def test_key_frames_and_bad_input(leg, paper_q, tmp_path):
    t, q, targets = paper_q
    ks = key_frames(np.linspace(0, 0.5, 501), 1.0, 120.0)
    assert ks[0] == 0 and ks[-1] == 500 and np.all(np.diff(np.array(ks)[:-1]) >= 8)
    out = tmp_path / "x.html"
    with pytest.raises(pinleg.TrajectoryError):
        save_animation_html(leg, t[::-1], {"lsq": q}, out)
    with pytest.raises(pinleg.ConfigurationError):
        save_animation_html(leg, t, {"lsq": q[:-1]}, out)
    with pytest.raises(pinleg.ConfigurationError):
        save_animation_html(leg, t, {}, out)
    with pytest.raises(pinleg.TargetError):
        save_animation_html(leg, t, {"lsq": q}, out, targets=np.full((len(t), 2), np.nan))
    with pytest.raises(pinleg.OptionError):
        save_animation_html(leg, t, {"lsq": q}, out, layout="grid")
    with pytest.raises(pinleg.OptionError):
        save_animation_html(leg, t, {"lsq": q}, out, speed=0)
    assert not out.exists()


# ---------------------------------------------------------------------------------------------- command line
def test_cli_animate(tmp_path, capsys):
    out = tmp_path / "cli.html"
    assert cli.main(["animate", "--methods", "analytical,ccd", "--samples", "11", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "analytical: RMSE" in text and f"wrote {out}" in text
    assert decode_commands(out.read_text())
    assert cli.main(["animate", "--method", "analytical", "--samples", "11", "--serve", "--speed", "5"]) == 0
    text = capsys.readouterr().out
    assert re.search(r"viewer: http://127\.0\.0\.1:\d+/static/", text) and "streamed" in text
    assert cli.main(["animate", "--method", "analytical"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--out" in err[0]
    assert cli.main(["animate", "--method", "nope", "--out", str(out)]) == 2
    assert "unknown method" in capsys.readouterr().err
