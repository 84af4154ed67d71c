"""
Serving the editor
==================

:func:`serve` runs an :class:`~trinodes.editor.session.EditSession` as a web app on
``127.0.0.1`` (uvicorn). Once listening it prints ``serving http://127.0.0.1:PORT/`` (flushed);
Ctrl-C or SIGTERM stop it. The command ``trinodes edit`` is :mod:`trinodes.cli.edit`.

Public API: :data:`HOST`, :func:`serve`, :func:`missing_extra`.
"""

from __future__ import annotations

import socket

from ..errors import Issue, ValidationError
from .app import MAX_MESSAGE, create_app

__all__ = ["HOST", "serve", "missing_extra"]

#: The only address the editor listens on.
HOST = "127.0.0.1"


def missing_extra() -> None:
    """Refuse, as bad input (exit 2), to serve without the ``edit`` extra installed."""
    try:
        import starlette  # noqa: F401
        import uvicorn  # noqa: F401
        import websockets  # noqa: F401
    except ImportError as exc:
        raise ValidationError([Issue("trinodes edit", f"needs the edit extra ({exc.name} is "
                                     "missing): pip install 'trinodes[edit]'")]) from None


def serve(session, port: int = 0, open_browser: bool = False, quiet: bool = False,
          on_ready=None) -> None:
    """Serve ``session`` on ``127.0.0.1:port`` until Ctrl-C or SIGTERM (or ``should_exit``).

    Prints ``serving http://127.0.0.1:PORT/`` (flushed) once listening; ``on_ready(server,
    url)`` is called then too (tests stop the server through ``server.should_exit``).
    """
    import uvicorn  # the optional edit extra

    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((HOST, int(port)))
    except OSError as exc:
        sock.close()
        raise ValidationError([Issue("--port", f"cannot listen on {HOST}:{port}: "
                                               f"{exc.strerror or exc}")]) from None
    port_ref = [sock.getsockname()[1]]
    url = f"http://{HOST}:{port_ref[0]}/"
    app = create_app(session, HOST, port_ref)

    class Server(uvicorn.Server):
        async def startup(self, sockets=None):
            await super().startup(sockets=sockets)
            if self.should_exit:
                return
            if not quiet:
                print(f"serving {url}", flush=True)
            if on_ready is not None:
                on_ready(self, url)
            if open_browser:
                import webbrowser  # only when asked to open a browser

                webbrowser.open(url)

    config = uvicorn.Config(app, log_level="warning", ws_max_size=MAX_MESSAGE,
                            ws="websockets-sansio", lifespan="off", timeout_graceful_shutdown=2)
    server = Server(config)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
