"""Live streaming to a meshcat server: :class:`Viewer`, :func:`stream_trajectory`.

``Viewer()`` starts meshcat's server headless (first free ports from 6000 for zmq and 7000 for the web
page); ``Viewer(zmq_url="tcp://127.0.0.1:6000")`` uses a running one. Nothing waits for a browser: the server
keeps the scene, and a browser that opens ``viewer.web_url`` later is sent the current state.

Streaming follows the trajectory's clock: sample k is shown at (t_k - t_0) / speed seconds after the start;
samples already overdue, or closer than 1 / max_fps to the previous one shown, are skipped (the last one never
is), so the replay keeps real time whatever the sample rate. ``speed=math.inf`` sends every sample at once.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import meshcat

from ..errors import OptionError
from .scene import Camera, LegScene
from .server import MeshcatServer, ViewerError, ZmqWindow


@dataclass
class StreamStats:
    """What a stream did: ``frames_sent``, ``frames_skipped``, ``commands`` (set_transform messages),
    ``wall_s`` (s), ``late_s``: the largest lag behind schedule of a frame shown (s)."""

    frames_sent: int
    frames_skipped: int
    commands: int
    wall_s: float
    late_s: float


class Viewer:
    """A meshcat viewer to stream leg trajectories to (a server started here, or one at ``zmq_url``).

    ``web_url``: the page to open in a browser. ``timeout_s``: the longest wait for any answer of the server.
    Use as a context manager, or call :meth:`close` (stops the server if it was started here).
    """

    def __init__(self, zmq_url: str | None = None, timeout_s: float = 5.0, start_timeout_s: float = 20.0):
        self.server: MeshcatServer | None = None
        if zmq_url is None:
            self.server = MeshcatServer(timeout_s=start_timeout_s)
            zmq_url = self.server.zmq_url
        try:
            self.window = ZmqWindow(zmq_url, timeout_s=timeout_s)
        except BaseException:
            if self.server:
                self.server.close()
            raise
        self.vis = meshcat.Visualizer(window=self.window)
        self.scene: LegScene | None = None

    @property
    def web_url(self) -> str:
        return self.window.web_url

    @property
    def zmq_url(self) -> str:
        return self.window.zmq_url

    def show(self, leg, t, q_by_name: dict, targets=None, layout: str = "ghost",
             camera: Camera | None = None) -> LegScene:
        """Draw the leg(s) at the first sample, the target path and the tip paths; returns the scene."""
        self.scene = LegScene(leg, t, q_by_name, targets, layout=layout, camera=camera)
        self.scene.draw(self.vis, 0)
        return self.scene

    def display(self, k: int) -> None:
        """Show sample k of the current scene."""
        self._need_scene().send_frame(self.vis, int(k))

    def _need_scene(self) -> LegScene:
        """The current scene; a ViewerError before :meth:`show`."""
        if self.scene is None:
            raise ViewerError("nothing to stream: call show() first")
        return self.scene

    def stream(self, speed: float = 1.0, max_fps: float = 60.0, sleep=time.sleep) -> StreamStats:
        """Play the current scene's trajectory in real time (``speed`` 2: twice as fast; ``math.inf``: every
        sample, no waiting). Returns what was sent."""
        scene = self._need_scene()
        speed, max_fps = _playback_rates(speed, max_fps)
        times = (scene.t - scene.t[0]) / speed     # when sample k is due, s after the start
        realtime = math.isfinite(speed)
        n = len(scene)
        sent = skipped = commands = 0
        late = 0.0
        last_shown = -math.inf
        start = time.monotonic()
        for k in range(n):
            if realtime:
                now = time.monotonic() - start
                if k < n - 1 and (times[k + 1] <= now or times[k] - last_shown < 1.0 / max_fps):
                    skipped += 1                    # the next sample is already due, or this one comes too soon
                    continue
                if times[k] > now:
                    sleep(times[k] - now)
                late = max(late, time.monotonic() - start - times[k])
            commands += scene.send_frame(self.vis, k)
            last_shown = times[k]
            sent += 1
        return StreamStats(frames_sent=sent, frames_skipped=skipped, commands=commands,
                           wall_s=time.monotonic() - start, late_s=float(late))

    def static_html(self) -> str:
        """The server's own snapshot of the scene as one HTML page (meshcat's ``Visualizer.static_html``)."""
        return self.vis.static_html()

    def close(self) -> None:
        self.window.close()
        if self.server is not None:
            self.server.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"Viewer(web_url={self.web_url!r}, zmq_url={self.zmq_url!r})"


def stream_trajectory(leg, t, q_by_name: dict, targets=None, zmq_url: str | None = None, speed: float = 1.0,
                      layout: str = "ghost", camera: Camera | None = None) -> StreamStats:
    """Stream to the meshcat server at ``zmq_url`` (which must be running: a server started here would stop
    with the call) and return the stream's statistics."""
    if zmq_url is None:
        raise OptionError("stream_trajectory needs the zmq_url of a running meshcat server; use Viewer() to "
                          "start one")
    with Viewer(zmq_url=zmq_url) as viewer:
        viewer.show(leg, t, q_by_name, targets, layout=layout, camera=camera)
        return viewer.stream(speed=speed)


__all__ = ["Viewer", "StreamStats", "stream_trajectory"]


def _playback_rates(speed, max_fps) -> tuple[float, float]:
    """``speed`` (> 0, may be inf) and ``max_fps`` (> 0) as floats; an OptionError naming a bad one."""
    try:
        speed, max_fps = float(speed), float(max_fps)
    except (TypeError, ValueError):
        raise OptionError("speed and max_fps must be numbers") from None
    if not speed > 0 or math.isnan(speed):
        raise OptionError(f"speed must be positive, got {speed}")
    if not max_fps > 0:
        raise OptionError(f"max_fps must be positive, got {max_fps}")
    return speed, max_fps
