"""
``trinodes edit``
=================

``trinodes edit IMAGE_OR_GRAPH [-k N] [-o GRAPH] [--port N] [--no-open]`` starts the editor on
``127.0.0.1`` and opens it in the browser. Given an image it fits a structure (``-k``) and edits
the standard graph (:func:`~trinodes.editor.session.standard_graph`), saved to ``-o`` (default
``<stem>.trinodes.json`` beside the image); given a graph file, it edits that graph's
``edit_structure``, ``structural_filter`` and ``gamut_reproject`` parameters (saved to ``-o`` or
the graph itself). Once listening it prints ``serving http://127.0.0.1:PORT/`` (flushed); Ctrl-C
or SIGTERM stop it.

Public API: :func:`add_edit_args`, :func:`cmd_edit`, :func:`serve`, :func:`build_session`.
"""

from __future__ import annotations

import os
import socket

from ..errors import Issue, ValidationError

__all__ = ["HOST", "add_edit_args", "build_session", "cmd_edit", "serve"]

#: The only address the editor listens on.
HOST = "127.0.0.1"


def add_edit_args(parser) -> None:
    """Arguments of ``trinodes edit`` (imports nothing heavy)."""
    parser.add_argument("input", metavar="IMAGE_OR_GRAPH", help="an image file, or a graph "
                        "file (.json) with an edit_structure node")
    parser.add_argument("-k", type=int, default=3, help="triangles to fit to an image (default 3)")
    parser.add_argument("-o", "--output", metavar="GRAPH", help="graph file that save writes "
                        "(default: <stem>.trinodes.json beside the image, or the graph itself)")
    parser.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default "
                        "8765; 0: a free port)")
    parser.add_argument("--no-open", action="store_true", help="do not open the browser")
    parser.add_argument("--set", metavar="NODE.PARAM=VALUE", action="append", default=[],
                        help="override a parameter of the graph; VALUE is JSON when it parses")


def build_session(args):
    """The :class:`~trinodes.editor.session.EditSession` for parsed ``trinodes edit`` args."""
    from ..engine.graph import Graph, parse_set
    from ..options import context_vars
    from .session import EditSession, standard_graph

    path = args.input
    if not os.path.isfile(path):
        raise ValidationError([Issue(path, "no such file")])
    if path.lower().endswith(".json"):
        graph = Graph.load(path)
        output = args.output or path
    else:
        graph = standard_graph(path, k=args.k, graph_path=args.output)
        output = graph.path
    if args.set:
        graph = graph.with_overrides(dict(parse_set(s) for s in args.set))
    return EditSession(graph, output=output, ocio=getattr(args, "ocio", None),
                       context_vars=context_vars(args))


def _missing_extra() -> None:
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
    import uvicorn

    from .app import MAX_MESSAGE, create_app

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


def cmd_edit(args) -> int:
    """Run ``trinodes edit``; returns the exit status (errors raise :class:`TrinodesError`)."""
    _missing_extra()
    session = build_session(args)
    try:
        serve(session, args.port, open_browser=not args.no_open)
    finally:
        session.close()
    return 0
