"""
The editor's render session
===========================

One :class:`EditSession` per ``trinodes edit``: the graph being edited, its *section* (the chain of
colour nodes from the ``recolor`` that takes the edited structure down to the last colour node
before the output: ``rec -> filter -> gamut`` in the standard graph) and a *proxy* of the image
that feeds it (the read image resized with OIIO to a long side of at most :data:`PROXY_SIZE`).

Upstream of the edit (the read and the fit, on the full image) is computed once and stays in the
graph's memory cache (content keys); an edit changes only parameters of the edit, filter and gamut
nodes, so each render computes the edited structure and the section, on the proxy:

- :meth:`EditSession.preview_lut`: the section baked into a shaper + 3-D LUT by the preview bake
  (:func:`trinodes.engine.preview.bake_chain`), as the GLSL ES 3.0 shader and textures of OCIO's
  GPU shader generator (:mod:`trinodes.editor.shader`), for the page to apply in WebGL2;
- :meth:`EditSession.exact_render`: the section rendered exactly on the proxy.

When the graph has a ``fit_illuminants`` node, its ``lights`` and ``weights`` are computed once
too: :meth:`EditSession.state_dict` gives the light colours and the page shows them, with a
thumbnail of the first light's weight (:meth:`EditSession.weights_thumbnail`).

The section ends before a node that is not a point operator (``relight``: each pixel has its own
light) or that is masked; :func:`section_end` says which and why, and the page shows it.

Public API: :class:`EditSession`, :class:`EditState`, :func:`standard_graph`, :func:`section_end`,
:data:`PROXY_SIZE`, :data:`MAX_CLOUD_POINTS`, :data:`WEIGHTS_SIZE`.

Examples
--------
>>> import os, tempfile
>>> from trinodes.engine.graph import Graph
>>> folder = tempfile.mkdtemp()
>>> g = standard_graph(os.path.join(folder, "photo.png"), k=2)
>>> sorted(g.nodes)
['edit', 'filter', 'fit', 'gamut', 'out', 'rec', 'src']
>>> g.nodes["out"].params
{'path': 'photo.edit.exr', 'bit_depth': 'half'}
"""

from __future__ import annotations

import contextlib
import copy
import os
import shutil
import tempfile
import threading
from dataclasses import dataclass, field

import numpy as np

from ..bake import bake_section
from ..color.io import write_image
from ..engine import registry
from ..engine.execute import Executor
from ..engine.graph import Graph, parse_ref
from ..engine.node import ColorNode
from ..engine.params import FilePath
from ..engine.preview import DEFAULT_SIZE, bake_chain
from ..errors import Issue, ValidationError
from ..method.edit import edit_structure, resolve_triangle
from .shader import display_shader, lut_shader, pick_view

__all__ = ["MAX_CLOUD_POINTS", "PROXY_SIZE", "WEIGHTS_SIZE", "EditSession", "EditState",
           "section_end", "standard_graph"]

#: Longest side of the proxy image the editor renders.
PROXY_SIZE = 2048

#: Most points of the point cloud (bins of the working-space colours).
MAX_CLOUD_POINTS = 200_000

#: Bins per axis of the point cloud's colour histogram.
CLOUD_BINS = 64

#: Longest side of the thumbnail of the lights' weights the page shows.
WEIGHTS_SIZE = 160

#: The keys of a triangle edit the editor writes (one entry per triangle).
EDITOR_OPS = ("scale_height", "scale_radius", "rotate_deg")


def standard_graph(image_path: str, k="auto", graph_path: str | None = None) -> Graph:
    """The editor's graph for an image: read -> fit -> edit -> recolor -> filter -> gamut -> write.

    Paths are relative to the folder of ``graph_path`` (default: ``<stem>.trinodes.json`` beside
    the image); ``out`` writes ``<stem>.edit.exr``, half, in the working space.
    """
    image_path = os.path.abspath(image_path)
    stem = os.path.splitext(os.path.basename(image_path))[0]
    graph_path = os.path.abspath(graph_path or os.path.join(os.path.dirname(image_path),
                                                            f"{stem}.trinodes.json"))
    folder = os.path.dirname(graph_path)
    g = Graph(path=graph_path)
    g.add("src", "read", path=os.path.relpath(image_path, folder))
    g.add("fit", "fit_structure", inputs={"image": "src"}, k=k if k == "auto" else int(k))
    g.add("edit", "edit_structure", inputs={"structure": "fit"}, edits=[])
    g.add("rec", "recolor", inputs={"image": "src", "source": "fit", "target": "edit"})
    g.add("filter", "structural_filter", inputs={"image": "rec", "structure": "edit"}, factor=1.0)
    g.add("gamut", "gamut_reproject", inputs={"image": "filter"}, method="preserve_hue")
    g.add("out", "write", inputs={"image": "gamut"}, path=f"{stem}.edit.exr", bit_depth="half")
    return g


@dataclass
class EditState:
    """What the page edits: the edit node's ``edits``, the filter's and the gamut node's params."""

    edits: list = field(default_factory=list)
    filter: dict | None = None
    gamut: dict | None = None

    @classmethod
    def from_message(cls, message: dict, current: EditState) -> EditState:
        """The state a page message asks for (missing keys keep ``current``'s values)."""
        edits = message.get("edits", current.edits)
        if not isinstance(edits, list):
            raise ValidationError([Issue("edits", "expected a list of edits")])
        filt, gamut = message.get("filter", current.filter), message.get("gamut", current.gamut)
        for name, value in (("filter", filt), ("gamut", gamut)):
            if value is not None and not isinstance(value, dict):
                raise ValidationError([Issue(name, "expected an object of parameters")])
        return cls(copy.deepcopy(edits), copy.deepcopy(filt), copy.deepcopy(gamut))

    def to_dict(self) -> dict:
        return {"edits": self.edits, "filter": self.filter, "gamut": self.gamut}


def _consumers(graph, name) -> list:
    return [n for n, nd in graph.nodes.items()
            if any(parse_ref(ref)[0] == name for ref in nd.inputs.values())]


def _image_consumers(graph, name) -> list:
    return [n for n, nd in graph.nodes.items()
            if "image" in nd.inputs and parse_ref(nd.inputs["image"])[0] == name]


def _is_section_node(graph, name) -> bool:
    nd = graph.nodes[name]
    cls = registry.get(nd.op)
    return cls is not None and issubclass(cls, ColorNode) and "mask" not in nd.inputs


def find_section(graph) -> tuple:
    """``(edit, chain)``: the ``edit_structure`` node and the colour chain from its ``recolor``.

    Raises :class:`ValidationError` when the graph has no ``edit_structure`` feeding the target of
    a ``recolor``.
    """
    for name, nd in graph.nodes.items():
        if nd.op != "recolor" or "target" not in nd.inputs:
            continue
        edit = parse_ref(nd.inputs["target"])[0]
        if edit not in graph.nodes or graph.nodes[edit].op != "edit_structure":
            continue
        if not _is_section_node(graph, name):
            continue
        chain = [name]
        while True:
            nxt = _image_consumers(graph, chain[-1])
            if len(nxt) != 1 or len(_consumers(graph, chain[-1])) != 1 \
                    or not _is_section_node(graph, nxt[0]):
                break
            chain.append(nxt[0])
        return edit, chain
    raise ValidationError([Issue("/nodes", "nothing to edit: the editor needs an edit_structure "
                                           "node feeding the target of an unmasked recolor")],
                          graph.path)


def section_end(graph, chain) -> dict | None:
    """Why the section (what the preview shows) ends before the graph's output:
    ``{"node", "op", "why"}`` of the node after its last one, or None when that is a sink (the
    ``write``) or nothing takes it. The preview is a 3-D LUT of the section: one colour transform
    for every pixel, which a node whose result differs from pixel to pixel cannot join."""
    users = _consumers(graph, chain[-1])
    if not users or all(registry.get(graph.nodes[n].op).sink for n in users):
        return None
    if len(users) > 1:
        return {"node": users[0], "op": graph.nodes[users[0]].op,
                "why": f"the output of {chain[-1]!r} goes to {len(users)} nodes "
                       f"({', '.join(users)}); the preview follows one chain"}
    name, op = users[0], graph.nodes[users[0]].op
    cls = registry.get(op)
    if cls is not None and issubclass(cls, ColorNode) and "mask" in graph.nodes[name].inputs:
        why = "it is masked, so its result differs from pixel to pixel"
    elif "image" not in graph.nodes[name].inputs or parse_ref(
            graph.nodes[name].inputs["image"])[0] != chain[-1]:
        why = f"it takes {chain[-1]!r} on another input than its image"
    else:
        why = "it is not a point operator: its result differs from pixel to pixel" + (
            " (each pixel has its own light)" if op in ("relight", "balance") else "")
    return {"node": name, "op": op,
            "why": f"{why}, which the preview's 3-D LUT cannot hold; the preview shows the image "
                   f"before it (trinodes render renders the whole graph)"}


def _first_of(graph, chain, op):
    return next((n for n in chain if graph.nodes[n].op == op), None)


def _upstream_read(graph, ref):
    """The ``read`` node an image reference comes from through image inputs, or None."""
    name = parse_ref(ref)[0]
    seen = set()
    while name in graph.nodes and name not in seen:
        seen.add(name)
        nd = graph.nodes[name]
        if nd.op == "read":
            return name
        if "image" not in nd.inputs:
            return None
        name = parse_ref(nd.inputs["image"])[0]
    return None


def _is_display_referred(graph, read_name) -> bool:
    """Whether the read file holds 8- or 16-bit integers (a photograph, display-referred)."""
    import OpenImageIO as oiio  # only for the header's pixel type

    if read_name is None:
        return False
    path = graph.nodes[read_name].params.get("path", "")
    path = path if os.path.isabs(path) else os.path.join(graph.base_dir, path)
    inp = oiio.ImageInput.open(path)
    if inp is None:
        oiio.geterror()
        return False
    try:
        return inp.spec().format.basetype in (oiio.UINT8, oiio.UINT16)
    finally:
        inp.close()


def _resize(image, long_side):
    """The image resized with OIIO so that its long side is at most ``long_side``."""
    import OpenImageIO as oiio  # resize of the proxy

    h, w = image.pixels.shape[:2]
    scale = long_side / max(w, h)
    if scale >= 1.0:
        return image
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    buf = oiio.ImageBuf(np.ascontiguousarray(image.pixels))
    out = oiio.ImageBufAlgo.resize(buf, roi=oiio.ROI(0, nw, 0, nh, 0, 1, 0, image.pixels.shape[2]))
    pixels = np.ascontiguousarray(out.get_pixels(oiio.FLOAT), np.float32)
    return image.with_pixels(pixels.reshape(nh, nw, -1))


def split_edits(structure, edits) -> tuple:
    """``(prefix, per_triangle)``: the edits the editor keeps as they are, and the editor's own
    rotate/scale values per triangle index merged from the trailing rotate/scale-only edits."""
    def editor_edit(e):
        return isinstance(e, dict) and "triangle" in e and set(e) - {"triangle"} <= set(EDITOR_OPS)

    cut = len(edits)
    while cut > 0 and editor_edit(edits[cut - 1]):
        cut -= 1
    values = [{"rotate_deg": 0.0, "scale_radius": 1.0, "scale_height": 1.0}
              for _ in range(structure.k)]
    for i, e in enumerate(edits[cut:]):
        t = resolve_triangle(structure, e["triangle"], f"edits[{cut + i}].triangle")
        values[t]["rotate_deg"] += float(e.get("rotate_deg", 0.0))
        values[t]["scale_radius"] *= float(e.get("scale_radius", 1.0))
        values[t]["scale_height"] *= float(e.get("scale_height", 1.0))
    return list(edits[:cut]), values


class EditSession:
    """A graph being edited: the section, the proxy and the render state.

    Parameters
    ----------
    graph
        A :class:`~trinodes.engine.graph.Graph` with an ``edit_structure`` feeding a ``recolor``.
    output
        Where :meth:`save` writes the graph (default: the graph's own path).
    ocio, context_vars
        As for :meth:`Graph.render`.
    lut_size
        Lattice points per axis of the preview LUT.
    written
        The graph as its file has it (``${NAME}`` not expanded), which :meth:`save` writes with
        the edited parameters; default ``graph``, which the session renders (expanded).
    """

    def __init__(self, graph, output=None, ocio=None, context_vars=None, lut_size=DEFAULT_SIZE,
                 proxy_size=PROXY_SIZE, written=None):
        self.graph = graph
        self.written = graph if written is None else written
        self.output = os.path.abspath(output or graph.path)
        self.ocio, self.context_vars = ocio, dict(context_vars or {})
        self.lut_size = int(lut_size)
        self.lock = threading.Lock()   # one render at a time (the engine's caches are shared)
        self.color = graph.check(ocio=ocio, context_vars=self.context_vars)
        self.edit_node, self.chain = find_section(graph)
        self.filter_node = _first_of(graph, self.chain, "structural_filter")
        self.gamut_node = _first_of(graph, self.chain, "gamut_reproject")
        self.source_ref = graph.nodes[self.chain[0]].inputs["image"]
        self.source_node = parse_ref(graph.nodes[self.edit_node].inputs["structure"])[0]
        self._tmp = None
        self.live = self._live_graph()
        try:
            self.source = self._read_source()
            self.proxy = _resize(self.source, proxy_size)
            self.live = self._live_graph(self._proxy_path())
            self.structure = self.live.evaluate(self.source_node, ocio=ocio,
                                                context_vars=self.context_vars)
            self.lights_node, self.lights, self.weights = self._lights()
        except BaseException:
            self.close()
            raise
        self.display_referred = _is_display_referred(graph, _upstream_read(graph, self.source_ref))
        self.display, self.view = pick_view(self.color, self.display_referred)
        self.state = self._graph_state()
        self._cloud = None

    # -- set-up ------------------------------------------------------------------------------------
    def _live_graph(self, proxy_path=None) -> Graph:
        """The graph the session renders: no sinks, the section fed the proxy (when resized)."""
        nodes = {n: copy.deepcopy(nd) for n, nd in self.graph.nodes.items()
                 if not registry.get(nd.op).sink}
        live = Graph(nodes, self.graph.color, path=self.graph.path)
        if getattr(self, "live", None) is not None:
            live._cache = self.live._cache      # the full-size read and fit stay computed
        if proxy_path is not None:
            live.add("__proxy__", "read", path=proxy_path, colorspace=self.source.colorspace)
            live.nodes[self.chain[0]].inputs["image"] = "__proxy__"
        return live

    def _lights(self) -> tuple:
        """``(node, lights, weights thumbnail)`` of the graph's first ``fit_illuminants`` node
        (computed once, on the full image), or ``(None, None, None)`` when it has none."""
        name = next((n for n, nd in self.live.nodes.items() if nd.op == "fit_illuminants"), None)
        if name is None:
            return None, None, None
        outputs = self.live.render(targets=[name], ocio=self.ocio,
                                   context_vars=self.context_vars).outputs[name]
        return name, outputs["lights"], _resize(outputs["weights"], WEIGHTS_SIZE)

    def _read_source(self):
        name, port = parse_ref(self.source_ref)
        return self.live.evaluate(name, port, ocio=self.ocio, context_vars=self.context_vars)

    def _proxy_path(self):
        """The proxy as a float EXR in the session's folder (None when the image is the proxy)."""
        if self.proxy is self.source:
            return None
        self._tmp = tempfile.mkdtemp(prefix="trinodes-edit-")
        path = os.path.join(self._tmp, "proxy.exr")
        write_image(self.proxy, path, self.color, colorspace=self.proxy.colorspace,
                    bit_depth="float")
        return path

    def _graph_state(self) -> EditState:
        nodes = self.graph.nodes
        return EditState(copy.deepcopy(nodes[self.edit_node].params.get("edits", [])),
                         copy.deepcopy(nodes[self.filter_node].params) if self.filter_node else None,
                         copy.deepcopy(nodes[self.gamut_node].params) if self.gamut_node else None)

    def close(self) -> None:
        """Remove the session's temporary files (the proxy)."""
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    # -- what the page shows -----------------------------------------------------------------------
    def _apply(self, graph, state) -> Graph:
        """``graph`` with the state's parameters (the filter's and gamut's replaced as a whole)."""
        graph.nodes[self.edit_node].params["edits"] = copy.deepcopy(state.edits)
        for node, params in ((self.filter_node, state.filter), (self.gamut_node, state.gamut)):
            if node and params is not None:
                graph.nodes[node].params = copy.deepcopy(params)
        return graph

    def target(self, state: EditState):
        """The edited structure (checked: bad edits raise a one-line error)."""
        return edit_structure(self.structure, state.edits)

    def info(self) -> dict:
        """What the page needs at start: the source structure, the editor's base structure and
        frame, displays, the proxy's size and the node names."""
        prefix, values = split_edits(self.structure, self.state.edits)
        base = edit_structure(self.structure, prefix)
        frame = base.frame
        theta, r, h = frame.to_cylindrical(np.asarray(base.vertices))
        return {
            "graph": os.path.basename(self.output),
            "nodes": {"edit": self.edit_node, "filter": self.filter_node, "gamut": self.gamut_node,
                      "chain": self.chain},
            "section_end": section_end(self.graph, self.chain),
            "source": self.structure.to_dict(),
            "base": {"prefix": prefix, "values": values,
                     "names": list(base.names or [str(i) for i in range(base.k)]),
                     "black": frame.black.tolist(), "white": frame.white.tolist(),
                     "u": frame.u.tolist(), "v": frame.v.tolist(),
                     "a": frame.a.tolist(), "theta_deg": np.degrees(theta).tolist(),
                     "r": r.tolist(), "h": h.tolist()},
            "gamut_methods": list(_choices("gamut_reproject", "method")),
            "displays": {d: list(self.color.config.getViews(d))
                         for d in self.color.config.getDisplays()},
            "display": self.display, "view": self.view,
            "working_space": self.color.working_space,
            "proxy": {"width": int(self.proxy.pixels.shape[1]),
                      "height": int(self.proxy.pixels.shape[0])},
            "full": {"width": int(self.source.pixels.shape[1]),
                     "height": int(self.source.pixels.shape[0])},
        }

    def state_dict(self, state: EditState | None = None) -> dict:
        state = state or self.state
        target = self.target(state)
        return {"structure": target.to_dict(), **state.to_dict(), "display": self.display,
                "view": self.view, "lights": self.light_rgb()}

    def light_rgb(self) -> list | None:
        """The lights' colours ``[[r, g, b], ...]`` (working space, unit luminance), or None."""
        return None if self.lights is None else np.asarray(self.lights.colors).tolist()

    def light_colors(self, display=None, view=None) -> np.ndarray | None:
        """The lights' swatches, uint8 ``(K, 3)``: each colour scaled to a largest component of
        1, through the display and view; None without lights."""
        if self.lights is None:
            return None
        rgb = np.asarray(self.lights.colors, np.float32)
        return self.display_colors(rgb / rgb.max(axis=1, keepdims=True), display, view)

    def weights_thumbnail(self) -> np.ndarray | None:
        """The first light's weight ``w0`` on a long side of at most :data:`WEIGHTS_SIZE`, uint8
        ``(H, W)`` (0: none of it, 255: all); None without lights."""
        if self.weights is None:
            return None
        w0 = self.weights.pixels[:, :, self.weights.channels.index("w0")]
        return np.clip(np.round(np.nan_to_num(w0) * 255.0), 0, 255).astype(np.uint8)

    def proxy_rgb(self) -> np.ndarray:
        """The proxy's colour, float32 ``(H, W, 3)``, in the working space."""
        return self.proxy.rgb

    def cloud(self, display=None, view=None) -> tuple:
        """``(positions float32 (N, 3), colours uint8 (N, 3))``: the proxy's colours binned
        (mean colour of each occupied bin of a 64^3 histogram, the fullest
        :data:`MAX_CLOUD_POINTS` bins) and each bin's display colour."""
        if self._cloud is None:
            rgb = self.proxy_rgb().reshape(-1, 3)
            rgb = rgb[np.isfinite(rgb).all(axis=1)]
            q = np.clip((rgb * CLOUD_BINS).astype(np.int64), 0, CLOUD_BINS - 1)
            index = (q[:, 0] * CLOUD_BINS + q[:, 1]) * CLOUD_BINS + q[:, 2]
            counts = np.bincount(index, minlength=CLOUD_BINS ** 3)
            sums = np.stack([np.bincount(index, rgb[:, c], CLOUD_BINS ** 3) for c in range(3)], 1)
            full = np.flatnonzero(counts)
            if len(full) > MAX_CLOUD_POINTS:
                full = full[np.argsort(-counts[full], kind="stable")[:MAX_CLOUD_POINTS]]
            self._cloud = (sums[full] / counts[full, None]).astype(np.float32)
        return self._cloud, self.display_colors(self._cloud, display, view)

    def display_colors(self, rgb, display=None, view=None) -> np.ndarray:
        proc = self.color.display_processor(self.color.working_space, display or self.display,
                                            view or self.view)
        out = self.color.apply(proc, np.ascontiguousarray(rgb, np.float32))
        return np.clip(np.round(out * 255.0), 0, 255).astype(np.uint8)

    def set_display(self, display, view) -> None:
        self.color.display_processor(self.color.working_space, display, view)   # checks names
        self.display, self.view = display, view

    def display_shader(self, display=None, view=None):
        return display_shader(self.color, self.color.working_space, display or self.display,
                              view or self.view)

    # -- rendering ---------------------------------------------------------------------------------
    def preview_transform(self, state: EditState):
        """The section, with ``state``'s parameters, baked by the preview bake: an OCIO
        ``GroupTransform`` (shaper + 3-D LUT) from the proxy's colours to the section's output."""
        with self.lock:
            live = self._apply(self.live, state)
            needed = sorted({parse_ref(ref)[0] for n in self.chain
                             for port, ref in live.nodes[n].inputs.items() if port != "image"})
            executor = Executor(live, self.color, cache=live._cache)
            values = executor.run(needed).outputs
            with _kernel_threads(1):
                transform, space, _ = bake_chain(executor, self.chain, self.proxy.colorspace,
                                                 self.lut_size, "auto", values)
        return transform, space

    def preview_lut(self, state: EditState) -> dict:
        """The preview LUT as OCIO's GLSL ES 3.0 shader and its textures
        (:func:`trinodes.editor.shader.lut_shader`), for the section output in the working space."""
        transform, space = self.preview_transform(state)
        if not self.color.same_space(space, self.color.working_space):
            import PyOpenColorIO as ocio  # a section ending in another space: convert back

            transform = ocio.GroupTransform([transform, self.color.transform(
                space, self.color.working_space)])
        return lut_shader(transform)

    def exact_render(self, state: EditState) -> np.ndarray:
        """The section rendered exactly on the proxy: float32 ``(H, W, 3)`` in the working space."""
        with self.lock:
            live = self._apply(self.live, state)
            result = live.render(targets=[self.chain[-1]], ocio=self.ocio,
                                 context_vars=self.context_vars)
        image = next(iter(result.outputs[self.chain[-1]].values()))
        if not self.color.same_space(image.colorspace, self.color.working_space):
            return self.color.convert(image.rgb, image.colorspace, self.color.working_space)
        return image.rgb

    def set_state(self, state: EditState) -> None:
        """Make ``state`` current; a bad one raises a one-line error and changes nothing."""
        self.target(state)
        with self.lock:
            try:
                self._apply(self.live, state).check(ocio=self.ocio, context_vars=self.context_vars)
            except Exception:
                self._apply(self.live, self.state)
                raise
        self.state = state

    # -- files -------------------------------------------------------------------------------------
    def saved_graph(self, state: EditState | None = None) -> Graph:
        """The graph as written (``${NAME}`` kept) with ``state``'s parameters; every other node
        and key as it was."""
        g = self.written.copy()
        return self._apply(g, state or self.state)

    def save(self, state: EditState | None = None) -> str:
        """Write the graph with ``state``'s parameters to :attr:`output`, atomically."""
        self.target(state or self.state)          # edits that do not apply are refused
        self._apply(self.graph.copy(), state or self.state).check(
            ocio=self.ocio, context_vars=self.context_vars)
        g = self.saved_graph(state)
        if os.path.abspath(g.path or "") != self.output:
            _rebase_paths(g, self.output)
        g.save(self.output)
        return self.output

    def export_look(self, path, state: EditState | None = None) -> str:
        """Write the section with ``state``'s parameters as a LUT file (``.clf``) by the bake."""
        g = self._apply(self.graph.copy(), state or self.state)
        g._cache = self.live._cache            # the full-size read and fit are computed already
        with self.lock:                        # the caches are shared with the renders
            result = bake_section(g, self.chain[0], self.chain[-1], path, size=self.lut_size,
                                  ocio=self.ocio, context_vars=self.context_vars)
        return result.path


@contextlib.contextmanager
def _kernel_threads(n):
    """The method's numba kernels on at most ``n`` threads in this thread, for a while: on the
    36 000 points of a 33^3 lattice one thread measured 3x faster than two on a busy machine."""
    import numba  # the kernels' runtime (imported by them already)

    before = numba.get_num_threads()
    numba.set_num_threads(max(1, min(n, before)))
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _choices(op, param):
    cls = registry.get(op)
    for p in cls.params:
        if p.name == param:
            return getattr(p, "choices", None) or ()
    return ()


def _rebase_paths(graph, new_path) -> None:
    """Rewrite the relative path parameters of ``graph`` for a file saved at ``new_path``."""
    old, new = graph.base_dir, os.path.dirname(os.path.abspath(new_path))
    if old == new:
        return
    for nd in graph.nodes.values():
        cls = registry.get(nd.op)
        for p in cls.params:
            value = nd.params.get(p.name)
            # "${ROOT}/..." is taken for an absolute path: it is left as it is
            if isinstance(p, FilePath) and isinstance(value, str) and value \
                    and not os.path.isabs(value) and not value.startswith("${"):
                nd.params[p.name] = os.path.relpath(os.path.join(old, value), new)

