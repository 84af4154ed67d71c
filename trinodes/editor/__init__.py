"""
The editor
==========

``trinodes edit IMAGE_OR_GRAPH`` serves a local web page that shows the image through a display and
view, its point cloud with the fitted triangles as handles, and re-renders as the triangles are
dragged: a preview LUT applied in WebGL2 while dragging, the exact render of the proxy after the
pointer is released. Save writes the graph; ``trinodes render`` of it gives the final image.

The page's testable interface: elements with ``data-testid`` ``preview``, ``cloud``, ``save``,
``undo``, ``redo``, ``before-after``; ``window.trinodes.handles()`` (each vertex handle's
viewport position), ``state()`` (``structure``, ``edits``, ``filter``, ``gamut``, ``display``,
``view``), ``idle()`` (a promise: no render pending and the exact render shown),
``previewPixels()`` (the edited proxy as 8-bit RGBA through the page's display and view;
``previewPixels("lut")`` through the preview LUT), ``firstImage()`` and ``stats()``.

Needs the ``edit`` extra (Starlette, uvicorn, websockets) to serve; they are imported only then.
This package sits on top of the others: only the command line (:mod:`trinodes.cli.edit`) imports
it.

Public API: :class:`~.session.EditSession`, :class:`~.session.EditState`,
:func:`~.session.standard_graph` (:mod:`.session`), :func:`~.app.create_app` (:mod:`.app`),
:func:`~.command.serve` (:mod:`.command`); the command is :mod:`trinodes.cli.edit`.
"""

from .session import EditSession, EditState, standard_graph

__all__ = ["EditSession", "EditState", "standard_graph"]
