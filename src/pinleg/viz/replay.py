"""Replays saved as one self-contained HTML file: :func:`save_animation_html`.

The scene (:class:`~pinleg.viz.scene.LegScene`) is drawn into an in-process recorder rather than a server,
its motion becomes a meshcat ``Animation`` (one position and one quaternion track per moving node, keyed at
the trajectory's own times), and the page holds meshcat's viewer script and every command inline: it plays
offline, from a file, with no server and no network, in any browser with WebGL. Open it and it plays (in a
loop by default); the viewer's "Animations" panel has play, pause, a time scrubber and the time scale;
``FILE.html#t=0.25`` opens it paused at t = 0.25 s of the replay.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Protocol

import meshcat
import numpy as np

from ..errors import OptionError, TrajectoryError
from ..io.atomic import write_atomic
from .recorder import SceneRecorder, scene_html
from .scene import Camera, LegScene


def _check_speed(speed, name: str = "speed") -> float:
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise OptionError(f"{name} must be a positive number, got {speed!r}") from None
    if not (math.isfinite(speed) and speed > 0):
        raise OptionError(f"{name} must be positive and finite, got {speed}")
    return speed


def key_frames(t, speed: float, max_fps: float) -> list[int]:
    """Sample indices kept as keyframes: the first, the last, and between them none closer than 1 / max_fps
    seconds of replay time to the previous one kept (the viewer interpolates between keyframes)."""
    times = (np.asarray(t, dtype=float) - t[0]) / speed
    keep, last = [0], times[0]
    for k in range(1, len(times) - 1):
        if times[k] - last >= 1.0 / max_fps - 1e-12:
            keep.append(k)
            last = times[k]
    if len(times) > 1:
        keep.append(len(times) - 1)
    return keep


class AnimatedScene(Protocol):
    """What :func:`animation_html` animates (:class:`~pinleg.viz.scene.LegScene`, the OpenSim model's scene):
    sample times ``t``, the ``names`` shown, a ``legend``, and the scene drawn and keyed into a visualizer."""

    t: np.ndarray

    @property
    def names(self) -> list[str]: ...

    def __len__(self) -> int: ...

    def legend(self) -> list[tuple[str, str]]: ...

    def draw(self, vis, k: int = 0) -> None: ...

    def animation(self, vis, speed: float = 1.0, frames=None) -> Any: ...


def animation_html(scene: AnimatedScene, speed: float = 1.0, loop: bool = True, title: str | None = None,
                   max_fps: float = 120.0) -> str:
    """The self-contained HTML page of a scene's animation; the replay lasts (t_N - t_1) / speed seconds,
    keyed at most ``max_fps`` times per second of replay."""
    speed = _check_speed(speed)
    max_fps = _check_speed(max_fps, "max_fps")
    if len(scene) < 2:
        raise TrajectoryError("an animation needs at least two samples")
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    scene.draw(vis, 0)
    anim = scene.animation(vis, speed, frames=key_frames(scene.t, speed, max_fps))
    vis.set_animation(anim, play=True, repetitions=math.inf if loop else 1)
    title = title or f"pinleg: {', '.join(scene.names)}"
    return scene_html(recorder.commands(), title=title, legend=scene.legend())


def save_animation_html(leg, t, q_by_name: dict, path, targets=None, *, layout: str = "ghost",
                        camera: Camera | None = None, **replay) -> Path:
    """Save the replay of one or several joint trajectories of ``leg`` as ONE self-contained HTML file.

    ``t`` (N,) s, strictly increasing; ``q_by_name`` {method name: q (N, nq) rad}; ``path`` the .html file
    (written atomically: whole or not at all); ``targets`` (N, 2) sagittal or (N, 3) m, drawn as a line with a
    moving marker. Keyword options: ``layout`` "ghost" (coloured transparent copies in one place) or "side"
    (copies offset laterally); ``speed`` (0.25: four times slower than real time); ``loop``; ``camera``
    (:class:`~pinleg.viz.scene.Camera`); ``title``; ``max_fps``: keyframes per second of replay at most (the
    viewer interpolates between them; 120 keeps a 1 kHz trajectory smooth and the file small). ``speed``
    (1.0), ``loop`` (True), ``title`` (None) and ``max_fps`` (120.0) go to :func:`animation_html`. Returns the path.
    """
    scene = LegScene(leg, t, q_by_name, targets, layout=layout, camera=camera)
    page = animation_html(scene, **replay)
    return write_atomic(Path(path), page)


__all__ = ["save_animation_html", "animation_html"]
