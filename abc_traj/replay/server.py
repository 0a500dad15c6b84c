"""The live replay: a meshcat server on 127.0.0.1 only, and the client that draws into it.

:func:`serve_replay` and :func:`serve_motions` start the server in a process of its own
(``python -m abc_traj.replay.server HOST PAGE_FILE``, see :func:`main`) and return a
:class:`ReplayServer` (a context manager; :meth:`ReplayServer.close` stops the server process).
:func:`serve_until_interrupted` serves until Ctrl-C. The page it serves has the same controls as
the page on disk (:mod:`abc_traj.replay.page`).

The server is meshcat's own (zmq ↔ websocket bridge and static file server), with both sockets on
127.0.0.1 only and on ports the system picks (port 0, zmq's "*"): meshcat would try 6000/7000
upwards, which races with any other program taking the port, and its tornado ``app.listen(port)``
would listen on every interface. Its start page is the replay page with our controls once the
client has written the page file, meshcat's own before.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import queue
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import IO

import meshcat
import tornado.web
import zmq
from meshcat.servers.zmqserver import (
    VIEWER_HTML,
    VIEWER_ROOT,
    StaticFileHandlerNoCache,
    WebSocketHandler,
    ZMQWebSocketBridge,
)
from meshcat.visualizer import ViewerWindow
from numpy.typing import ArrayLike
from tornado.httpserver import HTTPServer
from tornado.netutil import bind_sockets

from ..io.outputs import write_text
from ..model.robot import PlanarArm
from .page import _LIVE_VIEWER, _controls_page, _describe, _page_config
from .scene import Motion, ReplayError, ReplayScene, _checked_motion, _one_motion, build_motions_scene

LOCALHOST = "127.0.0.1"
"""The only address the live replay server listens on."""


# ------------------------------------------------------------------ the server process
class _StartPage(tornado.web.RequestHandler):
    """The replay page once the client has written it, meshcat's own page before."""

    def initialize(self, page_file: str) -> None:
        self.page_file = page_file

    def get(self) -> None:
        page = self.page_file if os.path.exists(self.page_file) else os.path.join(VIEWER_ROOT, VIEWER_HTML)
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
        with open(page, "rb") as handle:
            self.write(handle.read())


class LoopbackBridge(ZMQWebSocketBridge):
    """meshcat's zmq ↔ websocket bridge with both sockets on ``host`` and on free ports.

    Attributes ``zmq_url`` (``tcp://host:<port>``) and ``web_url`` (``http://host:<port>/static/``)
    say where it listens.
    """

    def __init__(self, host: str, page_file: str) -> None:
        self.page_file = page_file
        super().__init__(zmq_url=f"tcp://{host}:*", host=host, port=0)
        # meshcat records the port it was given (0); the page is on the one the system chose
        self.fileserver_port = self.bound_port
        self.web_url = f"http://{host}:{self.bound_port}/static/"

    def make_app(self) -> tornado.web.Application:
        app = tornado.web.Application([
            (r"/static/(?:" + VIEWER_HTML.replace(".", "[.]") + ")?", _StartPage, {"page_file": self.page_file}),
            (r"/static/(.*)", StaticFileHandlerNoCache, {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
            (r"/", WebSocketHandler, {"bridge": self}),
        ])

        def listen_on_a_free_loopback_port(port, **kwargs):
            sockets = bind_sockets(0, address=self.host)
            server = HTTPServer(app, **kwargs)
            server.add_sockets(sockets)
            self.bound_port = sockets[0].getsockname()[1]
            return server

        app.listen = listen_on_a_free_loopback_port
        return app

    def setup_zmq(self, url):
        socket, stream, _ = super().setup_zmq(url)
        return socket, stream, socket.getsockopt_string(zmq.LAST_ENDPOINT)


def _exit_at_end_of_input() -> None:
    sys.stdin.buffer.read()
    os._exit(0)


def main(argv: Sequence[str] | None = None) -> None:
    """Run the server: ``python -m abc_traj.replay.server HOST PAGE_FILE``.

    Prints ``zmq_url=...`` and ``web_url=...`` (one line each) once it listens, then serves until
    interrupted or until its standard input ends: the client holds a pipe to it and never
    writes, so that the server ends with the client however the client ends (SIGKILL too).
    """
    args = sys.argv[1:] if argv is None else list(argv)
    if len(args) != 2:
        print("usage: python -m abc_traj.replay.server HOST PAGE_FILE", file=sys.stderr)
        raise SystemExit(2)
    host, page_file = args
    if sys.stdin is not None:  # started with stdin closed: nothing to watch
        threading.Thread(target=_exit_at_end_of_input, name="client-watch", daemon=True).start()
    bridge = LoopbackBridge(host, page_file)
    print("zmq_url=" + bridge.zmq_url, flush=True)
    print("web_url=" + bridge.web_url, flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


# --------------------------------------------------------------------------- the client
class _LoopbackWindow(ViewerWindow):
    """meshcat's viewer window connected to a server we started (one zmq socket, with timeouts)."""

    def __init__(self, zmq_url: str, web_url: str, timeout_s: float) -> None:  # noqa: D107
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self._timeout_ms = int(timeout_s * 1000)
        self.connect_zmq()

    def connect_zmq(self) -> None:
        self.zmq_socket = self.context.socket(zmq.REQ)
        self.zmq_socket.setsockopt(zmq.LINGER, 0)
        self.zmq_socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        self.zmq_socket.setsockopt(zmq.SNDTIMEO, self._timeout_ms)
        self.zmq_socket.connect(self.zmq_url)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _start_server(timeout_s: float, page_file: Path) -> tuple[subprocess.Popen, str, str, IO[bytes]]:
    """Start the loopback meshcat server; return (process, zmq_url, web_url, stderr file).

    The server's start page is ``page_file`` once it exists (meshcat's own page before).
    """
    env = dict(os.environ)
    # the server imports abc_traj and meshcat from where this process found them
    package_parents = (Path(__file__).resolve().parents[2], Path(meshcat.__file__).resolve().parents[1])
    found = dict.fromkeys(str(p) for p in package_parents)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (*found, env.get("PYTHONPATH")) if p)
    stderr = tempfile.TemporaryFile()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "abc_traj.replay.server", LOCALHOST, str(page_file)],
        stdin=subprocess.PIPE,  # never written: its end tells the server that this process is gone
        stdout=subprocess.PIPE,
        stderr=stderr,
        env=env,
        start_new_session=True,  # Ctrl-C in a terminal reaches us, and we stop the server
    )
    lines: queue.Queue[str | None] = queue.Queue()

    def pump() -> None:  # keeps reading so the server never blocks on a full pipe
        for raw in proc.stdout:
            lines.put(raw.decode("utf-8", "replace").strip())
        lines.put(None)

    threading.Thread(target=pump, name="meshcat-server-stdout", daemon=True).start()
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout_s
    try:
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ReplayError(f"the meshcat server did not start within {timeout_s:g} s")
            try:
                line = lines.get(timeout=remaining)
            except queue.Empty:
                continue
            if line is None:
                proc.wait()
                stderr.seek(0)
                tail = stderr.read().decode("utf-8", "replace").strip().splitlines()[-1:]
                why = f": {tail[0]}" if tail else ""
                raise ReplayError(f"the meshcat server exited with code {proc.returncode}{why}")
            for key in ("zmq_url", "web_url"):
                if line.startswith(key + "="):
                    urls[key] = line[len(key) + 1 :]
    except BaseException:
        _stop_process(proc)
        stderr.close()
        raise
    return proc, urls["zmq_url"], urls["web_url"], stderr


def _stop_process(proc: subprocess.Popen, timeout_s: float = 5.0) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None:
            pipe.close()


class ReplayServer:
    """A meshcat server on 127.0.0.1 showing a replay; stop it with :meth:`close` or ``with``.

    Attributes
    ----------
    url : str
        The page to open, ``http://127.0.0.1:<port>/static/``.
    zmq_url : str
        Where the server takes scene commands, ``tcp://127.0.0.1:<port>``.
    visualizer : meshcat.Visualizer
        Connected to the server; send more commands through it while the server runs.
    process : subprocess.Popen
        The server process.
    scene : ReplayScene or None
        What :func:`serve_replay` drew.
    """

    def __init__(self, *, startup_timeout_s: float = 20.0, command_timeout_s: float = 30.0) -> None:
        self._page_dir = Path(tempfile.mkdtemp(prefix="abc-traj-replay-"))
        try:
            self.process, self.zmq_url, self.url, self._stderr = _start_server(
                startup_timeout_s, self._page_dir / "index.html"
            )
        except BaseException:
            shutil.rmtree(self._page_dir, ignore_errors=True)
            raise
        self._closed = False
        atexit.register(self.close)
        try:
            self._window = _LoopbackWindow(self.zmq_url, self.url, command_timeout_s)
        except BaseException:
            self.close()
            raise
        self.visualizer = meshcat.Visualizer(window=self._window)
        self.scene: ReplayScene | None = None

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._closed

    def show(self, motions: Sequence[Motion], **options) -> ReplayScene:
        """Draw ``motions`` (see :func:`build_motions_scene`) and make the start page the replay
        page with its controls and panel, connected to this server."""
        scene = build_motions_scene(self.visualizer, motions, **options)
        title, caption = _describe(motions, scene)
        page = _controls_page(title, caption, _page_config(motions, scene), _LIVE_VIEWER)
        write_text(self._page_dir / "index.html", page)
        self.scene = scene
        return scene

    def open(self) -> None:
        """Open the replay in the default web browser."""
        webbrowser.open(self.url, new=2)

    def close(self) -> None:
        """Disconnect and stop the server process (waits until it has exited). Idempotent."""
        if self._closed:
            return
        self._closed = True
        atexit.unregister(self.close)
        window = getattr(self, "_window", None)
        if window is not None:
            with contextlib.suppress(Exception):
                window.close()
        _stop_process(self.process)
        self._stderr.close()
        shutil.rmtree(self._page_dir, ignore_errors=True)

    def __enter__(self) -> ReplayServer:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "serving"
        return f"<ReplayServer {state} at {self.url}>"


def serve_motions(
    motions: Sequence[Motion],
    *,
    open_browser: bool = False,
    startup_timeout_s: float = 20.0,
    **options,
) -> ReplayServer:
    """Serve the replay of one or several motions live from a meshcat server on 127.0.0.1 only.

    Parameters
    ----------
    motions, **options
        As for :func:`build_motions_scene`.
    open_browser : bool
        Also open the page in the default web browser.
    startup_timeout_s : float
        How long (s) to wait for the server to start.

    Returns
    -------
    ReplayServer
        Its ``url`` is the page (``http://127.0.0.1:<port>/static/``), with the same controls as
        the page on disk; the animation starts when a browser opens it. Call ``close()`` (or use
        it in a ``with`` block) to stop the server.
    """
    motions = [_checked_motion(m) for m in motions]  # fail before starting a process
    server = ReplayServer(startup_timeout_s=startup_timeout_s)
    try:
        server.show(motions, **options)
    except BaseException:
        server.close()
        raise
    if open_browser:
        server.open()
    return server


def serve_replay(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    open_browser: bool = False,
    startup_timeout_s: float = 20.0,
    label: str = "",
    panel: Sequence[str] = (),
    **scene_options,
) -> ReplayServer:
    """Serve the replay of one motion live (see :func:`serve_motions`).

    ``arm``, ``times_s`` (N,) in s, ``q`` (N, n) in rad and ``scene_options`` are as for
    :func:`build_scene`; ``label`` and ``panel`` as for :func:`replay_html`.
    """
    motion, options = _one_motion(arm, times_s, q, label, panel, scene_options)
    return serve_motions([motion], open_browser=open_browser, startup_timeout_s=startup_timeout_s, **options)


def wait_until_interrupted(server: ReplayServer, *, stream: IO[str] | None = None, poll_s: float = 0.2) -> None:
    """Print the server's URL and wait for Ctrl-C (or the server's end); then close it."""
    out = sys.stdout if stream is None else stream
    try:
        print(f"Replay served at {server.url} (press Ctrl-C to stop)", file=out, flush=True)
        while server.process.poll() is None:
            time.sleep(poll_s)
        print("The replay server stopped.", file=out, flush=True)
    except KeyboardInterrupt:
        print("\nStopping the replay server.", file=out, flush=True)
    finally:
        server.close()


def serve_until_interrupted(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    open_browser: bool = False,
    stream: IO[str] | None = None,
    poll_s: float = 0.2,
    **scene_options,
) -> ReplayServer:
    """Serve the replay (see :func:`serve_replay`), print its URL and wait for Ctrl-C.

    Returns once interrupted (KeyboardInterrupt) or when the server process ends by itself; the
    server is closed either way.

    Parameters
    ----------
    arm, times_s, q, **scene_options
        As for :func:`serve_replay` (``times_s`` (N,) in s, ``q`` (N, n) in rad).
    open_browser : bool
        Also open the page in the default web browser.
    stream : text file, optional
        Where to print (default ``sys.stdout``).
    poll_s : float
        How often (s) to check that the server is still running.

    Returns
    -------
    ReplayServer
        The closed server (its ``process`` has exited).
    """
    server = serve_replay(arm, times_s, q, open_browser=open_browser, **scene_options)
    wait_until_interrupted(server, stream=stream, poll_s=poll_s)
    return server


if __name__ == "__main__":
    main()
