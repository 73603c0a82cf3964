"""A meshcat server and a client that never waits forever: :class:`MeshcatServer`, :class:`ZmqWindow`.

meshcat 0.3.2's own server (``python -m meshcat.servers.zmqserver``, the ``meshcat-server`` script) listens
for drawing commands on a ZeroMQ REP socket (tcp://127.0.0.1:6000 by default) and serves the browser viewer
over HTTP (http://127.0.0.1:7000/static/ by default). When a default port is taken it tries the next one,
up to 1000 ports on (``find_available_port``); it prints ``zmq_url=...`` and ``web_url=...`` on start-up.

meshcat's own client (``meshcat.Visualizer``) blocks without a time limit on every reply and on reading
the server's start-up lines, and leaves the server's output in a pipe nobody reads. Here the server writes
to a log file, start-up has a deadline, and every request has a receive timeout: a dead or absent server
becomes a :class:`ViewerError`, never a hang. Nothing waits for a browser.
"""

from __future__ import annotations

import atexit
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import umsgpack
import zmq

from ..errors import ViewerError


class MeshcatServer:
    """meshcat's ZeroMQ/WebSocket bridge in a subprocess (its own session, output in a log file).

    ``zmq_url`` (pass ``None`` for meshcat's default: the first free port from 6000) and ``web_url``, the page
    a browser opens. Stop it with :meth:`close` (or use it as a context manager); it is also stopped when
    Python exits.
    """

    def __init__(self, zmq_url: str | None = None, timeout_s: float = 20.0):
        self._log = tempfile.NamedTemporaryFile(prefix="pinleg-meshcat-", suffix=".log", delete=False)
        self.log_path = Path(self._log.name)
        args = [sys.executable, "-u", "-m", "meshcat.servers.zmqserver"]
        if zmq_url is not None:
            args += ["--zmq-url", str(zmq_url)]
        try:
            self.process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=self._log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        except OSError as exc:
            self._log.close()
            raise ViewerError(f"cannot start the meshcat server: {exc}") from None
        atexit.register(self.close)
        self.zmq_url, self.web_url = self._read_urls(timeout_s)

    def _read_urls(self, timeout_s):
        deadline = time.monotonic() + timeout_s
        while True:
            text = self.log_path.read_text(errors="replace")
            zmq_url = re.search(r"^zmq_url=(\S+)$", text, re.M)
            web_url = re.search(r"^web_url=(\S+)$", text, re.M)
            if zmq_url and web_url:
                return zmq_url.group(1), web_url.group(1)
            if self.process.poll() is not None:
                lines = text.strip().splitlines()
                tail = lines[-1] if lines else "no output"
                self.close()
                raise ViewerError(f"the meshcat server exited with status {self.process.returncode}: {tail}")
            if time.monotonic() > deadline:
                self.close()
                raise ViewerError(f"the meshcat server did not start within {timeout_s:g} s")
            time.sleep(0.05)

    @property
    def running(self) -> bool:
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server (terminate, then kill after 5 s) and remove its log."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if not self._log.closed:
            self._log.close()
        self.log_path.unlink(missing_ok=True)
        atexit.unregister(self.close)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return f"MeshcatServer(zmq_url={self.zmq_url!r}, web_url={self.web_url!r}, running={self.running})"


class ZmqWindow:
    """A meshcat client (what ``meshcat.Visualizer`` calls a window) with a receive timeout on every request.

    ``send(command)`` sends a meshcat command (``SetObject``, ``SetTransform``, ...), exactly as
    ``meshcat.visualizer.ViewerWindow.send`` does; ``get_scene()`` asks the server for the whole scene as one
    static HTML page (meshcat's ``get_scene`` request); ``web_url`` is asked of the server (``url`` request).
    """

    def __init__(self, zmq_url: str, timeout_s: float = 5.0):
        self.zmq_url = str(zmq_url)
        self.timeout_ms = int(timeout_s * 1000)
        self._socket = None
        self._connect()
        self.web_url = self._request([b"url"]).decode("utf-8")

    def _connect(self):
        try:
            s = zmq.Context.instance().socket(zmq.REQ)
            s.setsockopt(zmq.LINGER, 0)
            s.setsockopt(zmq.RCVTIMEO, self.timeout_ms)
            s.setsockopt(zmq.SNDTIMEO, self.timeout_ms)
            s.connect(self.zmq_url)
        except zmq.ZMQError as exc:
            raise ViewerError(f"bad meshcat zmq url {self.zmq_url!r}: {exc}") from None
        self._socket = s

    def _request(self, frames) -> bytes:
        if self._socket is None:
            raise ViewerError("the meshcat connection is closed")
        try:
            self._socket.send_multipart(frames)
            reply = self._socket.recv()
        except zmq.Again:
            # a REQ socket that missed its reply cannot send again: start a fresh one for the next request
            self._socket.close(linger=0)
            self._connect()
            raise ViewerError(f"no answer from a meshcat server at {self.zmq_url} within "
                              f"{self.timeout_ms / 1000:g} s") from None
        except zmq.ZMQError as exc:
            raise ViewerError(f"meshcat connection to {self.zmq_url} failed: {exc}") from None
        if reply.startswith(b"error"):
            raise ViewerError(f"the meshcat server answered: {reply.decode('utf-8', 'replace')}")
        return reply

    def send(self, command) -> None:
        data = command.lower()
        self._request([data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)])

    def get_scene(self) -> str:
        return self._request([b"get_scene"]).decode("utf-8")

    def close(self) -> None:
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None

    def __repr__(self):
        return f"ZmqWindow({self.zmq_url!r})"


__all__ = ["MeshcatServer", "ZmqWindow", "ViewerError"]
