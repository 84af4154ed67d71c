"""
The editor's web app (ASGI, Starlette)
======================================

Routes:

- ``GET /``: the page; ``GET /static/...``: its own assets (``trinodes/editor/static``), nothing
  else of the package;
- ``GET /files/PATH``: a file of the folder of the graph being edited (no way out of it: 404);
- ``GET /api/state``: the state, as ``window.trinodes.state()`` gives it;
- ``GET /api/image/NAME``: the proxy (``source``) or an exact render the websocket announced,
  half float RGB; ``weights``: the thumbnail of the lights' first weight, 8-bit grey (graphs with
  a ``fit_illuminants`` node);
- ``POST /api/save`` and ``POST /api/export``: write the graph, or the look as ``.clf``;
- ``WS /ws``: edits in, results out (:mod:`.protocol`).

Every websocket and POST must come from the page's own origin (``Origin`` header; 403 otherwise),
the ``Host`` must be the loopback address it listens on, request bodies are capped at
:data:`MAX_BODY` bytes and websocket messages at :data:`MAX_MESSAGE`.

Public API: :func:`create_app`, :data:`MAX_BODY`, :data:`MAX_MESSAGE`.
"""

from __future__ import annotations

import asyncio
import json
import os
import secrets
import time
from collections import OrderedDict

from ..errors import TrinodesError
from .protocol import state_from
from .session import EditState

__all__ = ["MAX_BODY", "MAX_MESSAGE", "STATIC", "create_app"]

#: Largest request body accepted (the page posts a state: a few kB).
MAX_BODY = 1 << 20

#: Largest websocket message accepted from the page.
MAX_MESSAGE = 1 << 20

#: The page's own assets.
STATIC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")


class Client:
    """One page: the latest edit it asked for, rendered by one worker task (latest wins)."""

    def __init__(self, ws, session, stats, images):
        self.ws, self.session, self.stats, self.images = ws, session, stats, images
        self.id = secrets.token_hex(8)
        self.pending = None            # (seq, state, final, received_at) not yet rendered
        self.wake = asyncio.Event()
        self.sent_lock = asyncio.Lock()

    async def send(self, data) -> None:
        async with self.sent_lock:
            if isinstance(data, bytes):
                await self.ws.send_bytes(data)
            else:
                await self.ws.send_text(json.dumps(data))

    def submit(self, seq, state, final, received) -> None:
        self.pending = (seq, state, final, received)   # a newer edit replaces one not started
        self.wake.set()

    async def worker(self) -> None:
        while True:
            await self.wake.wait()
            self.wake.clear()
            job, self.pending = self.pending, None
            if job is None:
                continue
            seq, state, final, received = job
            try:
                await self.render(seq, state, final, received)
            except TrinodesError as exc:
                await self.send({"type": "error", "seq": seq, "message": str(exc)})
            except Exception as exc:  # noqa: BLE001 (a bug: the page says so, the editor goes on)
                await self.send({"type": "error", "seq": seq, "message":
                                 f"internal error: {type(exc).__name__}: {exc}"})

    async def render(self, seq, state, final, received) -> None:
        session = self.session
        await asyncio.to_thread(session.set_state, state)
        target = session.state_dict(state)["structure"]
        code = await asyncio.to_thread(session.preview_lut, state)
        name = f"lut-{self.id}-{seq}"
        self.images.put(name, code.payload)
        await self.send({"type": "lut", "seq": seq, "final": final, "structure": target,
                         "vertex_colors": session.display_colors(target["vertices"]).tolist(),
                         "shader": code.header(), "url": f"/api/image/{name}"})
        self.stats["lut"].append(time.perf_counter() - received)
        if not final or self.pending is not None:
            return                     # a newer edit is waiting: it is rendered instead
        start = time.perf_counter()
        rgb = await asyncio.to_thread(session.exact_render, state)
        self.stats["exact_render"].append(time.perf_counter() - start)
        h, w = rgb.shape[:2]
        name = f"exact-{self.id}-{seq}"
        self.images.put(name, await asyncio.to_thread(_half_bytes, rgb))
        await self.send({"type": "exact", "seq": seq, "width": w, "height": h,
                         "url": f"/api/image/{name}"})
        self.stats["exact"].append(time.perf_counter() - start)


def _half_bytes(rgb) -> bytes:
    """An image as the page takes it: half float RGB, rows top first."""
    return rgb.astype("<f2").tobytes()


class Images:
    """The latest payloads (images, LUT textures, the cloud), by name, for ``GET /api/image/NAME``:
    the websocket only announces them (through uvicorn's websockets a message of 6 MB measured
    600 ms into Chromium, the same bytes over HTTP 9 ms)."""

    def __init__(self, keep: int = 32):
        self.keep, self.items = keep, OrderedDict()
        self.source = None             # the proxy, kept for every page
        self.weights = None            # the lights' weights thumbnail, kept for every page

    def put(self, name, data) -> None:
        self.items[name] = data
        self.items.move_to_end(name)
        while len(self.items) > self.keep:
            self.items.popitem(last=False)

    def get(self, name):
        fixed = {"source": self.source, "weights": self.weights}
        return fixed[name] if name in fixed else self.items.get(name)


def _allowed_origins(host, port) -> set:
    return {f"http://{h}:{port}" for h in (host, "127.0.0.1", "localhost")}


def create_app(session, host: str = "127.0.0.1", port_ref=None):
    """The ASGI app (Starlette) serving ``session`` (an
    :class:`~trinodes.editor.session.EditSession`).

    ``port_ref``: a one-item list holding the port it listens on (known once bound), for the
    ``Origin`` check.
    """
    # the optional `edit` extra: imported here, so that the package imports without it
    from starlette.applications import Starlette
    from starlette.middleware import Middleware
    from starlette.middleware.trustedhost import TrustedHostMiddleware
    from starlette.responses import FileResponse, JSONResponse, PlainTextResponse, Response
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles
    from starlette.websockets import WebSocketDisconnect

    port_ref = port_ref if port_ref is not None else [0]
    folder = os.path.realpath(os.path.dirname(session.output))
    stats = {"lut": [], "exact": [], "exact_render": []}
    images = Images()

    def origin_ok(headers) -> bool:
        return headers.get("origin") in _allowed_origins(host, port_ref[0])

    async def index(request):
        return FileResponse(os.path.join(STATIC, "index.html"),
                            headers={"Cache-Control": "no-store"})

    async def files(request):
        rel = request.path_params["path"]
        path = os.path.realpath(os.path.join(folder, rel))
        if os.path.commonpath([folder, path]) != folder or not os.path.isfile(path):
            return PlainTextResponse("not found", status_code=404)
        return FileResponse(path)

    async def body_json(request):
        if not origin_ok(request.headers):
            return None, PlainTextResponse("forbidden: foreign origin", status_code=403)
        length = request.headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_BODY):
            return None, PlainTextResponse("request too large", status_code=413)
        body = b""
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_BODY:
                return None, PlainTextResponse("request too large", status_code=413)
        try:
            return (json.loads(body) if body else {}), None
        except ValueError:
            return None, PlainTextResponse("not JSON", status_code=400)

    async def api_state(request):
        return JSONResponse(session.state_dict())

    async def api_save(request):
        message, error = await body_json(request)
        if error is not None:
            return error
        try:
            state = state_from(message, session.state)
            path = await asyncio.to_thread(session.save, state)
        except TrinodesError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)
        return JSONResponse({"saved": path, "url": f"/files/{os.path.basename(path)}"})

    async def api_export(request):
        message, error = await body_json(request)
        if error is not None:
            return error
        stem = os.path.splitext(os.path.basename(session.output))[0]
        stem = stem.removesuffix(".trinodes")
        path = os.path.join(folder, f"{stem}.look.clf")
        try:
            state = state_from(message, session.state)
            await asyncio.to_thread(session.export_look, path, state)
        except TrinodesError as exc:
            return JSONResponse({"error": str(exc)}, status_code=400)
        return JSONResponse({"saved": path, "url": f"/files/{os.path.basename(path)}"})

    async def api_image(request):
        data = images.get(request.path_params["name"])
        if data is None:
            return PlainTextResponse("not found", status_code=404)
        return Response(data, media_type="application/octet-stream",
                        headers={"Cache-Control": "no-store"})

    async def api_stats(request):
        return JSONResponse(stats)

    async def websocket(ws):
        if not origin_ok(ws.headers):
            await ws.close(code=1008)            # before accept: the handshake gets 403
            return
        await ws.accept()
        client = Client(ws, session, stats, images)
        task = asyncio.create_task(client.worker())
        try:
            await _hello(client)
            while True:
                text = await ws.receive_text()
                received = time.perf_counter()
                if len(text) > MAX_MESSAGE:
                    await client.send({"type": "error", "message": "message too large"})
                    continue
                try:
                    message = json.loads(text)
                    await _handle(client, message, received)
                except (ValueError, TrinodesError) as exc:
                    await client.send({"type": "error", "seq": _seq(_json_or_none(text)),
                                       "message": str(exc)})
        except WebSocketDisconnect:
            pass
        finally:
            task.cancel()

    routes = [Route("/", index), Route("/index.html", index),
              Route("/files/{path:path}", files),
              Route("/api/state", api_state), Route("/api/stats", api_stats),
              Route("/api/image/{name}", api_image),
              Route("/api/save", api_save, methods=["POST"]),
              Route("/api/export", api_export, methods=["POST"]),
              WebSocketRoute("/ws", websocket),
              Mount("/static", StaticFiles(directory=STATIC), name="static")]
    middleware = [Middleware(TrustedHostMiddleware, allowed_hosts=[host, "127.0.0.1", "localhost"])]
    app = Starlette(routes=routes, middleware=middleware)
    app.state.session, app.state.stats = session, stats
    return app


def _json_or_none(text):
    try:
        return json.loads(text)
    except ValueError:
        return None


def _seq(message):
    return message.get("seq") if isinstance(message, dict) else None


async def _hello(client) -> None:
    session = client.session
    info = await asyncio.to_thread(session.info)
    await client.send({"type": "init", "info": info, "state": session.state_dict()})
    # the first render starts now: its LUT is baked while the page fetches the image
    client.submit(0, EditState.from_message({}, session.state), True, time.perf_counter())
    if client.images.source is None:
        client.images.source = await asyncio.to_thread(_half_bytes, session.proxy_rgb())
    h, w = session.proxy_rgb().shape[:2]
    await client.send({"type": "source", "width": w, "height": h, "url": "/api/image/source"})
    thumb = session.weights_thumbnail()
    if thumb is not None:
        client.images.weights = thumb.tobytes()
        await client.send({"type": "lights", "lights": session.light_rgb(),
                           "node": session.lights_node, "width": thumb.shape[1],
                           "height": thumb.shape[0], "url": "/api/image/weights"})
    await _send_display(client)


async def _send_display(client) -> None:
    session = client.session
    code = await asyncio.to_thread(session.display_shader)
    points, colors = await asyncio.to_thread(session.cloud)
    vertices = session.state_dict()["structure"]["vertices"]
    lights = await asyncio.to_thread(session.light_colors)
    urls = {}
    for part, data in (("shader", code.payload), ("points", points.astype("<f4").tobytes()),
                       ("colors", colors.tobytes())):
        name = f"display-{client.id}-{part}-{secrets.token_hex(4)}"
        client.images.put(name, data)
        urls[part] = f"/api/image/{name}"
    await client.send({"type": "display", "display": session.display, "view": session.view,
                       "shader": code.header(), "points": len(points), "urls": urls,
                       "vertex_colors": session.display_colors(vertices).tolist(),
                       "light_colors": None if lights is None else lights.tolist()})


async def _handle(client, message, received) -> None:
    if not isinstance(message, dict):
        raise ValueError("expected a JSON object")  # noqa: TRY004 (reported to the page)
    kind = message.get("type")
    if kind == "edit":
        state = state_from(message, client.session.state)
        client.submit(message.get("seq"), state, bool(message.get("final", True)), received)
    elif kind == "display":
        await asyncio.to_thread(client.session.set_display, message.get("display"),
                                message.get("view"))
        await _send_display(client)
    else:
        raise ValueError(f"unknown message type {kind!r}")
