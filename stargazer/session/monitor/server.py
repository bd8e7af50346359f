"""The web camera monitor: the paper's camera monitor (sec. 4.3, 5.1.1) and a live view of the tree.

A small Starlette app served by uvicorn in a background thread, on 127.0.0.1.  The session
publishes what happens; browsers get it through server-sent events and send controls back::

    mon = MonitorServer(port=0).start()       # port 0: any free port
    print(mon.url)                            # http://127.0.0.1:PORT/
    mon.publish("tree", director.tree_structure())        # {name, type, children[, path]}
    mon.publish("tick", snapshot.to_dict())               # {t, statuses: {path: status}, blackboard_changes}
    mon.publish("shot", {"t": 3.0, "shot": "point", "kind": "object", "modifiers": {...}, "movement": "track"})
    mon.publish("cues", cues.to_dict())
    mon.publish("frame", jpeg_bytes)                      # or an HxWx3 RGB array
    mon.publish("event", {"t": 3.1, "kind": "reload", "message": "tree reloaded"})
    for c in mon.controls():                              # drained each director tick
        c.kind   # "pause" | "resume" | "step" | "inject" | "reload"
    mon.stop()

The page (``monitor_static/``, plain JavaScript, no build step) shows the camera preview (send
the bare picture: the page draws its widgets over it, live) with
the shot icon and the left/right pointing indicators, framing, angle and movement, the tree
with live node statuses, the blackboard and a strip of recent cues, and has buttons for pause,
step one tick, inject a cue (name + duration) and reload the tree.

HTTP interface: ``GET /`` the page, ``GET /state`` everything as JSON, ``GET /events`` the SSE
stream (``event: <kind>``, JSON ``data``), ``GET /sensing.jpg`` the sensing camera's latest picture
with the sensed skeleton and hand landmarks drawn on (a camera take; 204 before the first), ``GET /frame.jpg`` the latest frame (204 before the
first), ``POST /control`` a JSON control (``Content-Type: application/json``; 400 with a
message if malformed, 403 for requests from other web sites, whose pages must not steer the
robot; only 127.0.0.1/localhost Host headers are served, against DNS rebinding).

Served on anything but loopback (``host="0.0.0.0"``) the monitor asks who you are: every request
but ``/static`` needs its ``token`` (made at start when not given; ``login_url`` carries it), as
``Authorization: Bearer TOKEN``, ``?token=TOKEN`` (which also sets a cookie for the page's own
requests) or that cookie; without it the page, ``/state``, ``/events``, ``/frame.jpg`` and
``/control`` answer 401, a wrong one 403.  ``tls=(cert, key)`` serves it over HTTPS::

    mon = MonitorServer(port=8080, host="0.0.0.0", tls=("monitor.pem", "monitor.key")).start()
    print(mon.login_url)                      # https://0.0.0.0:8080/?token=...

Node statuses are keyed by node path: a node's ``status_of`` or ``path`` field when the tree
structure carries one (the director's does), else the names from the root joined with ``/``.
Each tick's ``statuses`` lists the nodes ticked that tick; the others show as not ticked. A
``tree`` equal to the one already shown changes nothing (the director node re-sends its tree
every 2 s for monitors that join late); a different tree clears the statuses until the next tick.
"""

from __future__ import annotations

import asyncio
import ipaddress
import json
import math
import secrets
import socket
import threading
import time
from collections import deque
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

STATIC = Path(__file__).with_name("static")

#: control kinds the page can send
CONTROL_KINDS = ("pause", "resume", "step", "inject", "reload")

#: kinds ``publish`` accepts
PUBLISH_KINDS = ("tick", "shot", "cues", "tree", "frame", "sensing", "event")

#: flags shown on the recent-cues strip (rising edges)
CUE_FLAGS = ("raise_hand", "point_left", "point_right", "two_hand_point", "sweep", "hand_hidden",
             "speech_tight", "speech_high", "speech_normal", "facing_camera", "subject_lost")

MAX_INJECT_S = 60.0

#: the cookie the page's own requests carry the token in
TOKEN_COOKIE = "stargazer_token"


def is_loopback_host(host: str) -> bool:
    """True for an address that only this machine can reach (127.0.0.0/8, ::1, localhost)."""
    host = host.strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Control:
    """A request from the page, for the session to act on at its next director tick.

    ``kind``: ``pause``, ``resume``, ``step`` (``n`` ticks, then stay paused), ``inject``
    (hold cue flag ``cue`` true for ``duration`` s) or ``reload`` (re-read the tree file).
    """

    kind: str
    cue: str | None = None
    duration: float | None = None
    n: int = 1
    received: float = 0.0  # wall-clock time.time()

    def to_dict(self) -> dict:
        return asdict(self)


def parse_control(body: Any) -> Control:
    """Validate a control request (a JSON object); raises ``ValueError`` with a clear message."""
    from stargazer.cues.cueset import FLAGS
    from stargazer.errors import did_you_mean

    if not isinstance(body, dict):
        raise ValueError("a control is a JSON object like {\"kind\": \"step\"}")
    kind = body.get("kind")
    if kind not in CONTROL_KINDS:
        raise ValueError(f"unknown control kind {kind!r}; one of {', '.join(CONTROL_KINDS)}"
                         + did_you_mean(str(kind), CONTROL_KINDS))
    if kind == "inject":
        cue = body.get("cue")
        if not isinstance(cue, str) or cue not in FLAGS:
            raise ValueError(f"unknown cue {cue!r}" + did_you_mean(str(cue), FLAGS))
        try:
            duration = float(body.get("duration", 1.0))
        except (TypeError, ValueError):
            raise ValueError(f"duration must be a number of seconds, got {body.get('duration')!r}") from None
        if not (math.isfinite(duration) and 0 < duration <= MAX_INJECT_S):
            raise ValueError(f"duration must be in (0, {MAX_INJECT_S:g}] s, got {duration:g}")
        return Control("inject", cue=cue, duration=duration, received=time.time())
    if kind == "step":
        try:
            n = int(body.get("n", 1))
        except (TypeError, ValueError):
            raise ValueError(f"n must be a whole number of ticks, got {body.get('n')!r}") from None
        if not 1 <= n <= 1000:
            raise ValueError(f"n must be in 1..1000, got {n}")
        return Control("step", n=n, received=time.time())
    return Control(kind, received=time.time())


def _jsonable(v: Any) -> Any:
    try:
        from stargazer.session.outputs.log import plain

        return plain(v)
    except ImportError:  # pragma: no cover
        return json.loads(json.dumps(v, default=str))


class MonitorServer:
    """Serve the camera monitor on ``http://host:port/`` (``port=0`` picks a free port).

    ``token``: the secret every request must show (see the module doc); ``None`` makes one when
    ``host`` is not loopback, and needs none on loopback.  ``tls``: ``(certificate, key)`` PEM
    files to serve HTTPS.
    """

    #: the page shows the session's rendered picture
    wants_frames = True

    def __init__(self, port: int | None = 0, host: str = "127.0.0.1", cue_history: int = 200,
                 token: str | None = None, tls: tuple[str, str] | None = None):
        self.host = host
        self.port = int(port or 0)
        if token is not None and len(token) < 16:
            raise ValueError("monitor token: use at least 16 characters")
        self.token = token if token is not None or is_loopback_host(host) else secrets.token_urlsafe(24)
        self.tls = tls
        self.refused = {"unauthorized": 0, "forbidden": 0}
        self._lock = threading.Lock()
        self._controls: deque[Control] = deque()
        self._subscribers: set[asyncio.Queue] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self._seq = 0
        # the state a page needs when it (re)connects
        self._tree: dict | None = None
        self._statuses: dict[str, str] = {}
        self._blackboard: dict[str, Any] = {}
        self._tick_t: float | None = None
        self._shot: dict | None = None
        self._flags: dict[str, bool] = {}
        self._cue_log: deque[dict] = deque(maxlen=cue_history)
        self._events: deque[dict] = deque(maxlen=50)
        self._frame: bytes | None = None
        self._frame_index = 0
        self._sensing: bytes | None = None
        self._sensing_index = 0
        self._paused = False
        self.counts = {k: 0 for k in PUBLISH_KINDS}

    # ------------------------------------------------------------------ lifecycle
    @property
    def scheme(self) -> str:
        return "https" if self.tls else "http"

    @property
    def url(self) -> str:
        """The page's address (without the token: this one may be shown to others)."""
        return f"{self.scheme}://{self.host}:{self.port}/"

    @property
    def login_url(self) -> str:
        """The address to open in a browser: with ``?token=`` when one is needed (this machine's
        name in place of a wildcard address such as ``0.0.0.0``)."""
        host = socket.gethostname() if self.host in ("0.0.0.0", "::", "") else self.host
        return f"{self.scheme}://{host}:{self.port}/" + (f"?token={self.token}" if self.token else "")

    def start(self) -> "MonitorServer":
        import uvicorn

        if self._thread is not None:
            return self
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.host, self.port))
        except OSError as err:
            sock.close()
            raise OSError(f"camera monitor: cannot listen on {self.host}:{self.port}: {err.strerror}") from None
        self.port = sock.getsockname()[1]
        ssl = {"ssl_certfile": str(self.tls[0]), "ssl_keyfile": str(self.tls[1])} if self.tls else {}
        config = uvicorn.Config(self._app(), log_level="warning", access_log=False, lifespan="off",
                                timeout_graceful_shutdown=1, **ssl)
        self._server = uvicorn.Server(config)
        ready = threading.Event()

        def serve():
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            self._loop = loop
            ready.set()
            try:
                loop.run_until_complete(self._server.serve(sockets=[sock]))
            finally:
                pending = asyncio.all_tasks(loop)  # e.g. sse-starlette's shutdown watchers
                for task in pending:
                    task.cancel()
                loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
                loop.close()
                sock.close()

        self._thread = threading.Thread(target=serve, name="stargazer-monitor", daemon=True)
        self._thread.start()
        ready.wait(5)
        deadline = time.monotonic() + 10
        while not self._server.started and self._thread.is_alive() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not self._server.started:
            raise RuntimeError("camera monitor: the web server did not start")
        return self

    def stop(self) -> None:
        if self._thread is None:
            return
        self._stopping.set()
        self._broadcast("bye", {})
        self._server.should_exit = True
        self._thread.join(5)
        self._thread = None

    def __enter__(self) -> "MonitorServer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # ------------------------------------------------------------------ session side
    def publish(self, kind: str, data: Any) -> None:
        """Show ``data`` of ``kind`` (see :data:`PUBLISH_KINDS`) on every connected page."""
        if kind not in PUBLISH_KINDS:
            raise ValueError(f"unknown monitor kind {kind!r}; one of {', '.join(PUBLISH_KINDS)}")
        with self._lock:
            self.counts[kind] += 1
        if kind in ("frame", "sensing"):
            self._publish_frame(data, kind)
            return
        data = _jsonable(data if isinstance(data, dict) else {"value": data})
        with self._lock:
            if kind == "tree":
                if data == self._tree:
                    # the same tree again (the director node re-sends it every 2 s for monitors
                    # that join late): nothing changed, so this tick's statuses stand
                    return
                self._tree = data
                self._statuses = {}
                msg = data
            elif kind == "tick":
                self._tick_t = data.get("t")
                # nodes not listed were not ticked this tick: they show as "not ticked"
                self._statuses = dict(data.get("statuses") or {})
                changes = data.get("blackboard_changes") or {}
                self._blackboard.update(changes)
                msg = {"t": self._tick_t, "statuses": dict(self._statuses), "blackboard_changes": changes}
            elif kind == "shot":
                self._shot = data
                msg = data
            elif kind == "cues":
                flags = {k: bool(v) for k, v in (data.get("flags") or {}).items()}
                t = data.get("t")
                new = [k for k in CUE_FLAGS if flags.get(k) and not self._flags.get(k)]
                self._flags = flags
                for name in new:
                    self._cue_log.append({"t": t, "cue": name})
                msg = {"t": t, "flags": {k: v for k, v in flags.items() if v}, "new": new}
            else:  # event
                self._events.append(data)
                msg = data
        self._broadcast(kind, msg)

    def _publish_frame(self, data: Any, kind: str = "frame") -> None:
        """``frame``: the robot camera's picture; ``sensing``: the sensing camera's, with what it sees drawn on."""
        if not isinstance(data, (bytes, bytearray, memoryview)):
            import cv2
            import numpy as np

            img = np.asarray(data)
            if img.ndim != 3 or img.shape[2] != 3:
                raise ValueError(f"monitor frame: expected JPEG bytes or an HxWx3 RGB array, got shape {img.shape}")
            ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(img.astype(np.uint8), cv2.COLOR_RGB2BGR),
                                   [cv2.IMWRITE_JPEG_QUALITY, 75])
            if not ok:
                raise ValueError("monitor frame: JPEG encoding failed")
            data = jpg.tobytes()
        with self._lock:
            if kind == "sensing":
                self._sensing = bytes(data)
                self._sensing_index += 1
                idx = self._sensing_index
            else:
                self._frame = bytes(data)
                self._frame_index += 1
                idx = self._frame_index
        self._broadcast(kind, {"index": idx})

    def controls(self) -> list[Control]:
        """The controls sent since the last call, oldest first."""
        with self._lock:
            out = list(self._controls)
            self._controls.clear()
        return out

    def state(self) -> dict:
        """Everything the page shows, as one JSON-ready dict."""
        from stargazer.cues.cueset import FLAGS

        with self._lock:
            return {
                "tree": self._tree, "statuses": dict(self._statuses), "blackboard": dict(self._blackboard),
                "tick_t": self._tick_t, "shot": self._shot, "flags": {k: v for k, v in self._flags.items() if v},
                "cue_log": list(self._cue_log), "events": list(self._events), "frame_index": self._frame_index,
                "sensing_index": self._sensing_index,
                "paused": self._paused, "cue_names": list(FLAGS), "seq": self._seq,
            }

    # ------------------------------------------------------------------ web side
    def _broadcast(self, kind: str, msg: dict) -> None:
        loop = self._loop
        with self._lock:
            self._seq += 1
            item = (kind, msg)
            subs = list(self._subscribers)
        if loop is None or not subs or loop.is_closed():
            return

        def put():
            for q in subs:
                if q.full():  # a slow page: drop its oldest message (state is re-sent on reconnect)
                    try:
                        q.get_nowait()
                    except asyncio.QueueEmpty:
                        pass
                q.put_nowait(item)

        try:
            loop.call_soon_threadsafe(put)
        except RuntimeError:  # loop closed during shutdown
            pass

    def _origins(self, host_header: str | None = None) -> set[str]:
        hosts = {f"{h}:{self.port}" for h in (self.host, "127.0.0.1", "localhost", "[::1]")}
        if host_header:  # the page as this request addressed it: same origin
            hosts.add(host_header)
        return {f"{self.scheme}://{h}" for h in hosts}

    def _authorized(self, request) -> int | None:
        """None when the request shows the token (or none is needed), else the HTTP status to refuse it with."""
        import hmac

        if self.token is None:
            return None
        auth = request.headers.get("authorization", "")
        shown = (auth[7:].strip() if auth.lower().startswith("bearer ") else None) \
            or request.query_params.get("token") or request.cookies.get(TOKEN_COOKIE)
        if not shown:
            self.refused["unauthorized"] += 1
            return 401
        if not hmac.compare_digest(shown.encode(), self.token.encode()):
            self.refused["forbidden"] += 1
            return 403
        return None

    def _queue_control(self, c: Control) -> None:
        with self._lock:
            self._controls.append(c)
            if c.kind == "pause" or c.kind == "step":
                self._paused = True
            elif c.kind == "resume":
                self._paused = False
            paused = self._paused
        self._broadcast("control", {**c.to_dict(), "paused": paused})

    def _app(self):
        from sse_starlette.sse import EventSourceResponse
        from starlette.applications import Starlette
        from starlette.requests import Request
        from starlette.responses import FileResponse, JSONResponse, Response
        from starlette.routing import Mount, Route
        from starlette.staticfiles import StaticFiles

        async def index(request: Request):
            return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

        async def state(request: Request):
            return JSONResponse(self.state(), headers={"Cache-Control": "no-store"})

        async def frame(request: Request):
            with self._lock:
                data = self._frame
            if data is None:
                return Response(status_code=204)
            return Response(data, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

        async def sensing(request: Request):
            with self._lock:
                data = self._sensing
            if data is None:
                return Response(status_code=204)
            return Response(data, media_type="image/jpeg", headers={"Cache-Control": "no-store"})

        async def control(request: Request):
            # only this page may send controls: JSON bodies need a CORS preflight we never grant,
            # and a browser's Origin header must be this server (no cross-site requests)
            origin = request.headers.get("origin")
            if origin is not None and origin.rstrip("/") not in self._origins(request.headers.get("host")):
                return JSONResponse({"ok": False, "error": f"cross-origin control from {origin} refused"}, status_code=403)
            if request.headers.get("content-type", "").split(";")[0].strip() != "application/json":
                return JSONResponse({"ok": False, "error": "send controls as application/json"}, status_code=415)
            try:
                body = json.loads(await request.body() or b"null")
                c = parse_control(body)
            except ValueError as err:
                msg = str(err) if not isinstance(err, json.JSONDecodeError) else f"malformed JSON: {err}"
                return JSONResponse({"ok": False, "error": msg}, status_code=400)
            self._queue_control(c)
            return JSONResponse({"ok": True, "control": c.to_dict()})

        async def events(request: Request):
            q: asyncio.Queue = asyncio.Queue(maxsize=500)
            with self._lock:
                self._subscribers.add(q)

            async def gen():
                try:
                    yield {"event": "hello", "data": json.dumps({"state": self.state()})}
                    while not self._stopping.is_set():
                        try:
                            kind, msg = await asyncio.wait_for(q.get(), timeout=0.5)
                        except asyncio.TimeoutError:
                            if await request.is_disconnected():
                                break
                            continue
                        if kind == "bye":
                            break
                        yield {"event": kind, "data": json.dumps(msg, allow_nan=False, default=str)}
                finally:
                    with self._lock:
                        self._subscribers.discard(q)

            return EventSourceResponse(gen(), ping=10, headers={"Cache-Control": "no-store"})

        routes = [
            Route("/", index),
            Route("/state", state),
            Route("/frame.jpg", frame),
            Route("/sensing.jpg", sensing),
            Route("/control", control, methods=["POST"]),
            Route("/events", events),
            Mount("/static", app=StaticFiles(directory=str(STATIC)), name="static"),
        ]
        from starlette.middleware import Middleware
        from starlette.middleware.trustedhost import TrustedHostMiddleware

        # with a token, a rebound DNS name gains nothing (its pages do not have the token or its cookie),
        # and the machine's own names must work; without one, only loopback names are served
        hosts = ["*"] if self.token else sorted({self.host, "127.0.0.1", "localhost", "::1"})
        server = self

        class TokenMiddleware:
            """Every request but ``/static`` shows the token; ``?token=`` also sets the page's cookie."""

            def __init__(self, app):
                self.app = app

            async def __call__(self, scope, receive, send):
                if scope["type"] != "http" or server.token is None or scope["path"].startswith("/static/"):
                    return await self.app(scope, receive, send)
                request = Request(scope)
                status = server._authorized(request)
                if status is not None:
                    msg = ("this monitor needs its token: open the address it printed at start (…/?token=…)"
                           if status == 401 else "wrong token")
                    resp = JSONResponse({"ok": False, "error": msg}, status_code=status,
                                        headers={"WWW-Authenticate": "Bearer"} if status == 401 else None)
                    return await resp(scope, receive, send)
                if request.query_params.get("token"):
                    async def send_cookie(message):
                        if message["type"] == "http.response.start":
                            cookie = (f"{TOKEN_COOKIE}={server.token}; Path=/; HttpOnly; SameSite=Strict"
                                      + ("; Secure" if server.tls else ""))
                            message = dict(message, headers=list(message.get("headers", [])) +
                                           [(b"set-cookie", cookie.encode())])
                        await send(message)

                    return await self.app(scope, receive, send_cookie)
                return await self.app(scope, receive, send)

        return Starlette(routes=routes, middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=hosts),
                                                    Middleware(TokenMiddleware)])
