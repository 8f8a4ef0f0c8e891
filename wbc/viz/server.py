"""A Meshcat server on the loopback interface, and static pages of its scene.

Meshcat's own server listens on every interface; :class:`LoopbackBridge` binds the web server
to ``127.0.0.1`` only and serves a viewer page that understands ``?t=SECONDS``: the
animation is paused at that time (the viewer's own time slider, i.e. playback seconds).
That hook is what lets a headless browser photograph two chosen instants, and lets a user
share a link to a moment of a run. Static pages (:func:`static_page`) carry the same hook.

Run as ``python -m wbc.viz.server [--port P] [--zmq-url URL]``: it prints
``zmq_url=…`` and ``web_url=…`` and serves until killed. :class:`MeshcatServer` starts it
as a child process and stops it on :meth:`MeshcatServer.close`.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import subprocess
import sys
from pathlib import Path

import meshcat

from wbc.errors import InvalidInputError

#: Pauses the animation at ``?t=`` once the viewer has one, and keeps it there (commands
#: that arrive later, e.g. a scene replayed to a new browser, cannot move it on).
TIME_HOOK_JS = """
<script>
(function () {
  var t = parseFloat(new URLSearchParams(window.location.search).get("t"));
  if (!isFinite(t)) { return; }
  setInterval(function () {
    var a = window.viewer && window.viewer.animator;
    if (!a || !(a.duration > 0)) { return; }
    a.pause();
    a.seek(t);
    a.display_progress(Math.min(t, a.duration));
    document.title = "wbc view t=" + t;
  }, 100);
})();
</script>
"""

HOST = "127.0.0.1"


def hooked(html: str) -> str:
    """``html`` with :data:`TIME_HOOK_JS` before its closing body tag."""
    marker = "</body>"
    if marker not in html:
        raise InvalidInputError("not a Meshcat page: no </body>")
    head, _, tail = html.rpartition(marker)
    return head + TIME_HOOK_JS + marker + tail


def static_page(vis: meshcat.Visualizer) -> str:
    """A self-contained HTML page of the viewer's scene and animation (opens without server)."""
    return hooked(vis.static_html())


def write_static_page(vis: meshcat.Visualizer, out: str | Path) -> Path:
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(static_page(vis), encoding="utf-8")
    return path


class MeshcatServer:
    """A :class:`LoopbackBridge` in a child process (``python -m wbc.viz.server``)."""

    def __init__(self, port: int | None = None, zmq_url: str | None = None) -> None:
        args = [sys.executable, "-u", "-m", "wbc.viz.server"]
        if port is not None:
            args += ["--port", str(int(port))]
        if zmq_url is not None:
            args += ["--zmq-url", zmq_url]
        self.process = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
        )
        self.zmq_url = self._read_value("zmq_url")
        self.web_url = self._read_value("web_url")

    def _read_value(self, key: str) -> str:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            if line.startswith(f"{key}="):
                return line.strip().split("=", 1)[1]
        self.process.wait()
        raise InvalidInputError(
            f"the Meshcat server exited with code {self.process.returncode} before giving its "
            f"{key} (port already in use?)"
        )

    def alive(self) -> bool:
        return self.process.poll() is None

    def visualizer(self) -> meshcat.Visualizer:
        return connect(self.zmq_url)

    def close(self) -> None:
        if self.alive():
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(zmq_url: str) -> meshcat.Visualizer:
    """A visualizer on a running Meshcat server (quietly: Meshcat prints its URL itself)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer(zmq_url=zmq_url)


def viewer_url(web_url: str) -> str:
    """``http://127.0.0.1:PORT/static/`` for the server's web URL."""
    return web_url if web_url.endswith("/") else web_url + "/"


def _bridge_class():
    """The loopback bridge, built lazily: tornado and zmq are only needed to serve."""
    import tornado.web
    from meshcat.servers import zmqserver as zs

    index_html = hooked((Path(zs.VIEWER_ROOT) / zs.VIEWER_HTML).read_text(encoding="utf-8"))

    class HookedIndex(tornado.web.RequestHandler):
        def get(self, *_: str) -> None:
            self.set_header("Cache-Control", "no-store")
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.write(index_html)

    class LoopbackBridge(zs.ZMQWebSocketBridge):
        """Meshcat's bridge, listening on :data:`HOST` only, with the ``?t=`` viewer page."""

        def make_app(self):
            app = tornado.web.Application(
                [
                    (r"/static/(index\.html)?", HookedIndex),
                    (
                        r"/static/(.*)",
                        zs.StaticFileHandlerNoCache,
                        {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML},
                    ),
                    (r"/", zs.WebSocketHandler, {"bridge": self}),
                ]
            )
            listen = app.listen

            def listen_on_host(port: int, **kwargs):
                return listen(port, address=self.host, **kwargs)

            app.listen = listen_on_host
            return app

    return LoopbackBridge


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Meshcat server on 127.0.0.1 (wbc view)")
    parser.add_argument("--port", type=int, default=None, help="web port (default: 7000 up)")
    parser.add_argument("--zmq-url", default=None, help="ZeroMQ URL (default: tcp 6000 up)")
    args = parser.parse_args(argv)
    bridge = _bridge_class()(zmq_url=args.zmq_url, host=HOST, port=args.port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
