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

import meshcat

from .._io import write_atomic
from ..errors import OptionError, TrajectoryError
from .recorder import SceneRecorder, scene_html
from .scene import Camera, LegScene


def _check_speed(speed) -> float:
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise OptionError(f"speed must be a positive number, got {speed!r}") from None
    if not (math.isfinite(speed) and speed > 0):
        raise OptionError(f"speed must be positive and finite, got {speed}")
    return speed


def animation_html(scene: LegScene, speed: float = 1.0, loop: bool = True, title: str | None = None) -> str:
    """The self-contained HTML page of a scene's animation; the replay lasts (t_N - t_1) / speed seconds."""
    speed = _check_speed(speed)
    if len(scene) < 2:
        raise TrajectoryError("an animation needs at least two samples")
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    scene.draw(vis, 0)
    vis.set_animation(scene.animation(vis, speed), play=True, repetitions=math.inf if loop else 1)
    title = title or f"pinleg: {', '.join(scene.names)}"
    return scene_html(recorder.commands(), title=title, legend=scene.legend())


def save_animation_html(leg, t, q_by_name: dict, path, targets=None, *, layout: str = "ghost",
                        speed: float = 1.0, loop: bool = True, camera: Camera | None = None,
                        title: str | None = None) -> Path:
    """Save the replay of one or several joint trajectories of ``leg`` as ONE self-contained HTML file.

    ``t`` (N,) s, strictly increasing; ``q_by_name`` {method name: q (N, nq) rad}; ``path`` the .html file
    (written atomically: whole or not at all); ``targets`` (N, 2) sagittal or (N, 3) m, drawn as a line with a
    moving marker. Keyword options: ``layout`` "ghost" (coloured transparent copies in one place) or "side"
    (copies offset laterally); ``speed`` (0.25: four times slower than real time); ``loop``; ``camera``
    (:class:`~pinleg.viz.scene.Camera`); ``title``. Returns the path written.
    """
    scene = LegScene(leg, t, q_by_name, targets, layout=layout, camera=camera)
    page = animation_html(scene, speed=speed, loop=loop, title=title)
    return write_atomic(Path(path), page)


__all__ = ["save_animation_html", "animation_html"]
