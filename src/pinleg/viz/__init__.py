"""The viewer: meshcat scenes of a leg's joint trajectories, streamed live or saved as one HTML file.

- :func:`save_animation_html` — one self-contained HTML replay (plays offline, no server);
- :class:`Viewer` — a live meshcat server (started headless, or reached by its zmq URL) to stream to;
- :class:`LegScene` — what is drawn: the leg(s), the target path, the tip paths, the camera;
- :func:`screenshot` — a saved replay rendered by headless Chromium (software WebGL).
"""

from .chromium import find_chromium, screenshot
from .live import StreamStats, Viewer, stream_trajectory
from .recorder import SceneRecorder, decode_commands, scene_html
from .replay import animation_html, save_animation_html
from .scene import LAYOUTS, OBLIQUE_VIEW, SIDE_VIEW, Camera, LegScene, display_rotation
from .server import MeshcatServer, ViewerError, ZmqWindow

__all__ = ["save_animation_html", "animation_html", "Viewer", "stream_trajectory", "StreamStats", "LegScene",
           "Camera", "SIDE_VIEW", "OBLIQUE_VIEW", "LAYOUTS", "display_rotation", "MeshcatServer", "ZmqWindow",
           "ViewerError", "SceneRecorder", "scene_html", "decode_commands", "screenshot", "find_chromium"]
