"""Screenshots of a saved replay in headless Chromium (software WebGL): :func:`screenshot`.

The recipe (Debian: ``apt-get install chromium``)::

    chromium --headless --no-sandbox --disable-gpu --use-angle=swiftshader --enable-unsafe-swiftshader \\
        --disable-background-networking --disable-component-update --disable-sync --no-first-run \\
        --user-data-dir=TMPDIR --window-size=1280,720 --virtual-time-budget=1000 \\
        --screenshot=OUT.png "file:///.../replay.html#t=0.25"

SwiftShader is Chromium's CPU implementation of WebGL; ``--enable-unsafe-swiftshader`` lets WebGL fall back to
it without a GPU. ``#t=0.25`` makes the page pause its animation at 0.25 s of replay time before the shot;
``--virtual-time-budget`` lets the page run (on virtual time) until it is idle.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from .server import ViewerError

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
         "--hide-scrollbars", "--mute-audio")


def find_chromium() -> str:
    """The Chromium (or Chrome) executable: ``$PINLEG_CHROMIUM``, else the first of CANDIDATES on PATH."""
    env = os.environ.get("PINLEG_CHROMIUM")
    if env:
        return env
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    raise ViewerError("no Chromium found (apt-get install chromium, or set PINLEG_CHROMIUM)")


def screenshot(source, png_path, t: float | None = None, size=(1280, 720), budget_ms: int = 1000,
               timeout_s: float = 60.0) -> Path:
    """Render a saved replay (``source`` a file path) or a live viewer (``source`` its http:// URL) in headless
    Chromium to ``png_path``; ``t``: pause a replay's animation at t s first."""
    if isinstance(source, str) and re.match(r"^(https?|file)://", source):
        url = source
    else:
        html_path = Path(source).resolve()
        if not html_path.is_file():
            raise ViewerError(f"no such file: {html_path}")
        url = html_path.as_uri()
    url += "" if t is None else f"#t={float(t):.6g}"
    png_path = Path(png_path).resolve()
    png_path.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="pinleg-chromium-") as profile:
        args = [find_chromium(), *FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
                f"--virtual-time-budget={int(budget_ms)}", f"--screenshot={png_path}", url]
        try:
            proc = subprocess.run(args, stdin=subprocess.DEVNULL, capture_output=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"Chromium did not finish the screenshot within {timeout_s:g} s") from None
    if not png_path.is_file():
        tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()[-1:] or ["no output"]
        raise ViewerError(f"Chromium wrote no screenshot (status {proc.returncode}): {tail[0]}")
    return png_path


__all__ = ["screenshot", "find_chromium", "FLAGS"]
