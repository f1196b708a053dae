"""The viser server behind the 3-D view: on loopback only (browsers reach it through the service's own port,
signed in, see ``routes``), with a scene of its own for each connected browser.

A browser asks for ``/trials/{id}/{source}``; when it connects, its scene loads that trial's replay. Whatever
it then plays, pauses or scrubs is its own: no other browser sees it.
"""

from __future__ import annotations

import contextlib
import io
import re
import threading
import time
from collections.abc import Callable, Iterator

import viser
from dogbo_sim.contract import Trajectory

from dogbo.core.errors import ServiceError
from dogbo.trials.replays import ReplaySource
from dogbo.viewer.replay_scene import ReplayScene

SCENE_PATH = re.compile(r"^/trials/(\d+)/(preview|robot)$")
NO_TRIAL = "Open a trial's 3-D view from its card on the study page."
Resolve = Callable[[int, ReplaySource], tuple[str, Trajectory]]


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """What viser prints with ``rich`` to stdout, dropped (its ``verbose=False`` does not cover them)."""
    with contextlib.redirect_stdout(io.StringIO()):
        yield


class SceneServer:
    def __init__(self, resolve: Resolve, port: int = 0) -> None:
        """``resolve(trial_id, source)`` gives the label and replay of a trial, or raises ServiceError."""
        self.resolve = resolve
        with quiet_stdout():  # viser prints a banner with its loopback address, which no operator should open
            self.server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        self.scenes: dict[int, ReplayScene] = {}  # client id -> its scene
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        self._stop = threading.Event()
        self._clock = threading.Thread(target=self._play, name="dogbo-viewer-clock", daemon=True)
        self._clock.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    def _requested_path(self, client: viser.ClientHandle) -> str:
        # viser 1.1.1 (pinned) keeps each client's websocket connection, whose request carries the path the
        # browser asked for; viser's public API does not expose it. tests/backend/viewer/test_viewer.py guards this.
        connection = self.server._websock_server._live_connections.get(client.client_id)
        return connection.request.path if connection is not None and connection.request is not None else ""

    def _connect(self, client: viser.ClientHandle) -> None:
        scene = ReplayScene(client)
        match = SCENE_PATH.match(self._requested_path(client).partition("?")[0])
        if match is None:
            scene.show_message(NO_TRIAL)
        else:
            try:
                source: ReplaySource = "preview" if match[2] == "preview" else "robot"
                scene.load(*self.resolve(int(match[1]), source))
            except ServiceError as exc:
                scene.show_message(exc.message)
        with self._lock:
            self.scenes[client.client_id] = scene
        if client.client_id not in self.server.get_clients():  # it left while its scene was being built
            self._disconnect(client)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.scenes.pop(client.client_id, None)

    def _play(self) -> None:
        while not self._stop.wait(0.01):
            now = time.monotonic()
            with self._lock:
                scenes = list(self.scenes.values())
            for scene in scenes:
                scene.advance(now)

    def close(self) -> None:
        self._stop.set()
        self._clock.join(timeout=2)
        with quiet_stdout():  # and "(viser) Server stopped"
            self.server.stop()


class SceneServerHolder:
    """Starts the scene server on first use (it costs a port, threads and viser's start-up), and stops it with
    the service."""

    def __init__(self, resolve: Resolve, port: int = 0) -> None:
        self.resolve, self.port = resolve, port
        self._server: SceneServer | None = None
        self._lock = threading.Lock()

    def get(self) -> SceneServer:
        with self._lock:
            if self._server is None:
                self._server = SceneServer(self.resolve, self.port)
            return self._server

    def close(self) -> None:
        with self._lock:
            if self._server is not None:
                self._server.close()
                self._server = None
