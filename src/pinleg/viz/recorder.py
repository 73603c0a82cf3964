"""A meshcat scene kept in this process, and the self-contained HTML page that replays it.

:class:`SceneRecorder` is a meshcat "window" (what ``meshcat.Visualizer(window=...)`` sends its commands to)
that keeps the scene tree exactly as ``meshcat-server`` does (``meshcat.servers.tree.SceneTree``: one object,
one transform and one animation per node, properties appended), without a server, a port or a browser.
:func:`scene_html` writes the tree as one HTML page: meshcat's viewer script (``viewer/dist/main.min.js``,
which loads nothing from the network) and every command inline, decoded synchronously on load — the same
content as the server's ``get_scene`` answer (``Visualizer.static_html()``), which wraps each command in a
``fetch("data:...")`` promise instead.

The page reads ``#t=SECONDS`` (or ``?t=``) from its address: it then pauses the animation at that time,
which is how the tests (and anyone) look at one moment of a replay.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"


class SceneRecorder:
    """An in-process stand-in for meshcat-server: ``send(command)`` updates the tree as the server would."""

    web_url = None

    def __init__(self):
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        packed = umsgpack.packb(data)
        cmd = data["type"]
        path = [p for p in data["path"].split("/") if p]
        if cmd == "set_transform":
            find_node(self.tree, path).transform = packed
        elif cmd == "set_object":
            node = find_node(self.tree, path)
            node.object, node.properties = packed, []
        elif cmd == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif cmd == "set_animation":
            find_node(self.tree, path).animation = packed
        elif cmd == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:  # capture_image and friends need a browser
            raise ValueError(f"a recorded scene cannot run {cmd!r}")

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, in the server's order, animations last."""
        out, animations = [], []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def get_scene(self) -> str:
        return scene_html(self.commands())

    def close(self) -> None:
        pass


_SEEK_JS = r"""
(function () {
  var m = /(?:^|[#&?])t=([0-9.eE+-]+)/.exec(location.hash + "&" + location.search.replace(/^\?/, ""));
  if (m) {
    var t = parseFloat(m[1]), a = viewer.animator;
    a.pause();
    a.seek(t);
    a.display_progress(t);
  }
})();
"""


def scene_html(commands: list[bytes], title: str = "pinleg", legend: list[tuple[str, str]] | None = None) -> str:
    """One self-contained HTML page replaying ``commands`` (packed meshcat commands) with meshcat's viewer.

    ``legend``: (label, CSS colour) pairs shown in a box at the top left.
    """
    js = VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in js.lower():  # would end the inline script early; meshcat 0.3.2's build has none
        js = js.replace("</script", "<\\/script")
    payload = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    legend_html = ""
    if legend:
        rows = "".join(f'<div><span style="display:inline-block;width:12px;height:12px;margin-right:6px;'
                       f'background:{html.escape(colour)}"></span>{html.escape(label)}</div>'
                       for label, colour in legend)
        legend_html = f'<div id="pinleg-legend">{rows}</div>'
    return f"""<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#pinleg-legend {{ position: absolute; left: 8px; top: 8px; padding: 4px 8px; font: 14px sans-serif;
                  background: rgba(255, 255, 255, 0.8); border-radius: 4px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
{legend_html}
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = {payload};
  for (var i = 0; i < commands.length; i++) {{
    var s = atob(commands[i]), bytes = new Uint8Array(s.length);
    for (var j = 0; j < s.length; j++) bytes[j] = s.charCodeAt(j);
    viewer.handle_command_bytearray(bytes);
  }}
}})();
{_SEEK_JS}
</script>
</body>
</html>
"""


def decode_commands(page: str) -> list[dict]:
    """The meshcat commands inside an HTML page from :func:`scene_html` or from the server's ``get_scene``
    (each ``data:...;base64,`` payload or inline base64 string), unpacked with msgpack."""
    import re

    out = []
    for m in re.finditer(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', page):
        out.append(umsgpack.unpackb(base64.b64decode(m.group(1))))
    start = page.find("var commands = [")
    if start >= 0:
        end = page.index("];", start)
        for s in json.loads(page[start + len("var commands = "):end + 1]):
            out.append(umsgpack.unpackb(base64.b64decode(s)))
    return out


__all__ = ["SceneRecorder", "scene_html", "decode_commands", "VIEWER_JS"]
