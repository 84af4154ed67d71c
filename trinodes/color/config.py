"""
OCIO configuration and colour context
=====================================

Loads the OpenColorIO config a render uses and wraps it in a :class:`ColorContext`: the one
object through which trinodes names colour spaces, builds processors and converts pixels.

Public API: :data:`PINNED_CONFIG`, :data:`CPU_OPTIMIZATION`, :func:`resolve_config`,
:func:`config_override_note`, :func:`shipped_configs`, :func:`config_variables`,
:class:`ColorContext` (``from_sources``, ``resolve_space``, ``has_space``, ``same_space``,
``is_linear``, ``is_data``, ``map_interop_name``, ``processor``, ``display_processor``,
``display_transform``, ``display_view``, ``display_space``, ``default_display_view``, ``apply``,
``convert``).

Config sources
--------------
:func:`resolve_config` takes the first given of ``--ocio`` (command line), ``$OCIO`` and the
graph's ``color.config``, else :data:`PINNED_CONFIG`: as in Nuke, the environment a show sets wins
over what a script says, and :func:`config_override_note` says so in one line when it happens. A
source is one of

- an ``ocio://`` URI of a config built into OCIO (floating names such as ``ocio://default`` are
  resolved to the versioned name they currently mean, which is what gets recorded);
- ``trinodes://NAME``: a config shipped in ``trinodes/data/ocio/trinodes-NAME.ocio``
  (``trinodes://rec709``, ``trinodes://shot``);
- a path to a ``.ocio`` / ``.ocioz`` file (relative paths are the caller's to resolve).

Colour space names are compared by their canonical name (``config.getCanonicalName``), so a role
(``scene_linear``) or an alias (``lin_ap1_scene``) names the same space as its full name.
"""

from __future__ import annotations

import copy
import os
import re
import threading
import weakref
from pathlib import Path

import numpy as np
import PyOpenColorIO as ocio

from ..errors import ColorError
from ..names import close_matches
from .apply import apply_processor

__all__ = ["PINNED_CONFIG", "CPU_OPTIMIZATION", "resolve_config", "config_override_note",
           "environment_defaults", "shipped_configs", "config_variables", "ColorContext"]

PINNED_CONFIG = "ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4"
"""The config used when no other is given: versioned, never the floating ``ocio://default``."""

# OCIO's default optimisation approximates pow/log/exp (about 2e-5 relative error, more than a
# 16-bit code); trinodes keeps every other default optimisation but computes those exactly.
CPU_OPTIMIZATION = ocio.OptimizationFlags(int(ocio.OPTIMIZATION_DEFAULT)
                                          & ~int(ocio.OPTIMIZATION_FAST_LOG_EXP_POW))
"""Optimisation flags of every CPU processor a :class:`ColorContext` builds."""

_SHIPPED_DIR = Path(__file__).resolve().parent.parent / "data" / "ocio"
_SHIPPED_SCHEME = "trinodes://"

# OpenImageIO colour space names (``oiio:ColorSpace`` values, lower-cased, without the ``ocio:``
# namespace OIIO gives some interop ids) that a config may not know, mapped to names to try in
# the config in order: interop ids, CG-config aliases and names, roles.
_OIIO_NAMES = {
    "linear": ("scene_linear",),
    "scene_linear": ("scene_linear",),
    "lin_srgb": ("lin_rec709_scene", "Linear Rec.709 (sRGB)"),
    "lin_rec709": ("lin_rec709_scene", "Linear Rec.709 (sRGB)"),
    "lin_rec709_scene": ("lin_rec709_scene", "Linear Rec.709 (sRGB)"),
    "srgb": ("srgb_rec709_scene", "sRGB Encoded Rec.709 (sRGB)", "srgb_tx", "sRGB - Texture"),
    "srgb_rec709_scene": ("srgb_rec709_scene", "sRGB Encoded Rec.709 (sRGB)", "srgb_tx",
                          "sRGB - Texture"),
    "srgb_texture": ("srgb_rec709_scene", "sRGB Encoded Rec.709 (sRGB)"),
    # OIIO's "Rec709" is the BT.709 camera OETF, which CG configs lack; the BT.1886 (gamma 2.4)
    # encoding is the standard space its files are displayed with.
    "rec709": ("g24_rec709_scene", "rec709_display", "Gamma 2.4 Encoded Rec.709"),
    "gamma1.8": ("g18_rec709_scene", "Gamma 1.8 Encoded Rec.709"),
    "gamma2.2": ("g22_rec709_scene", "Gamma 2.2 Encoded Rec.709"),
    "gamma2.4": ("g24_rec709_scene", "Gamma 2.4 Encoded Rec.709"),
    "acescg": ("lin_ap1_scene", "ACEScg"),
    "lin_ap1": ("lin_ap1_scene", "ACEScg"),
    "lin_ap1_scene": ("lin_ap1_scene", "ACEScg"),
    "aces": ("lin_ap0_scene", "ACES2065-1"),
    "aces2065-1": ("lin_ap0_scene", "ACES2065-1"),
    "lin_ap0_scene": ("lin_ap0_scene", "ACES2065-1"),
    "acescct": ("acescct_ap1", "ACEScct"),
    "lin_rec2020": ("lin_rec2020_scene", "Linear Rec.2020"),
    "lin_rec2020_scene": ("lin_rec2020_scene", "Linear Rec.2020"),
    "lin_p3d65_scene": ("lin_p3d65_scene", "Linear P3-D65"),
    "acescct_ap1_scene": ("acescct_ap1", "ACEScct"),
    "acescc_ap1_scene": ("acescc_ap1", "ACEScc"),
    "g24_rec709_scene": ("g24_rec709_scene", "g24_rec709", "Gamma 2.4 Encoded Rec.709"),
    "srgb_rec709_display": ("srgb_display", "sRGB - Display"),
    "srgb_p3d65_display": ("displayp3_display", "Display P3 - Display"),
    "g24_rec709_display": ("rec1886_rec709_display", "Rec.1886 Rec.709 - Display"),
    "pq_rec2020_display": ("rec2100_pq_display", "Rec.2100-PQ - Display"),
    "pq_p3d65_display": ("st2084_p3d65_display", "ST2084-P3-D65 - Display"),
    "g26_p3d65_display": ("p3d65_display", "P3-D65 - Display"),
    "raw": ("data", "Raw"),
    "data": ("data", "Raw"),
    "none": ("data", "Raw"),
}

_DIRECTIONS = {
    "forward": ocio.TRANSFORM_DIR_FORWARD,
    "inverse": ocio.TRANSFORM_DIR_INVERSE,
    ocio.TRANSFORM_DIR_FORWARD: ocio.TRANSFORM_DIR_FORWARD,
    ocio.TRANSFORM_DIR_INVERSE: ocio.TRANSFORM_DIR_INVERSE,
}


def shipped_configs() -> dict:
    """The configs shipped with trinodes, ``{"trinodes://NAME": path}``.

    Examples
    --------
    >>> "trinodes://rec709" in shipped_configs()
    True
    """
    return {f"{_SHIPPED_SCHEME}{p.stem[len('trinodes-'):]}": p
            for p in sorted(_SHIPPED_DIR.glob("trinodes-*.ocio"))}


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _load_builtin(value: str, source: str):
    try:
        resolved = ocio.ResolveConfigPath(value)
        return ocio.Config.CreateFromFile(resolved), resolved
    except Exception as exc:
        raise ColorError(f"{source}: unknown OCIO built-in config '{value}': "
                         f"{_first_line(exc)}") from exc


def _load_shipped(value: str, source: str):
    configs = shipped_configs()
    if value not in configs:
        known = ", ".join(configs) or "none"
        raise ColorError(f"{source}: unknown trinodes config '{value}' (shipped: {known})")
    return _load_file(str(configs[value]), source)[0], value


def _load_file(value: str, source: str):
    if not os.path.isfile(value):
        raise ColorError(f"{source}: OCIO config file '{value}' not found")
    try:
        return ocio.Config.CreateFromFile(value), os.path.abspath(value)
    except Exception as exc:
        raise ColorError(f"{source}: cannot load OCIO config '{value}': "
                         f"{_first_line(exc)}") from exc


# Source schemes, tried in order by prefix; the empty prefix (a file path) matches last.
_LOADERS = (("ocio://", _load_builtin), (_SHIPPED_SCHEME, _load_shipped), ("", _load_file))


#: Loaded, validated configs by :func:`_config_key`: each is read once per process (configs are
#: never changed once loaded), again when its file or an environment variable it reads changes.
_LOADED = {}
#: Per loaded config: the environment variables it reads and its cache ids by context (computing
#: one takes milliseconds). Weak keys: a config no longer used takes its entry with it.
_INFO = weakref.WeakKeyDictionary()
_LOADED_LOCK = threading.RLock()
_VARIABLE = re.compile(r"\$\{?([A-Za-z_][A-Za-z0-9_]*)")


def _config_key(value: str):
    """What a loaded config depends on: its source and, for a file, the file's size and time."""
    if value.startswith("ocio://"):
        return (value,)
    path = shipped_configs().get(value, value)
    try:
        st = os.stat(path)
    except OSError:
        return None                                  # not found: the loader says so
    return (value, os.path.abspath(path), st.st_mtime_ns, st.st_size)


def _info(config) -> dict:
    """``{"names": environment variables the config reads, "ids": memo}``, made once a config:
    the ones it declares and every ``$NAME`` its text uses (search paths, LUT file names)."""
    with _LOADED_LOCK:
        info = _INFO.get(config)
        if info is None:
            names = set(config.getEnvironmentVarNames())
            names.update(_VARIABLE.findall(config.serialize()))
            info = _INFO[config] = {"names": tuple(sorted(names)), "ids": {}}
        return info


def _env_key(config) -> tuple:
    """The values (``None`` when unset) of the environment variables the config reads."""
    return tuple((n, os.environ.get(n)) for n in _info(config)["names"])


def environment_defaults(config) -> dict:
    """``{name: default}`` of the environment variables ``config`` declares (``environment:``).

    Examples
    --------
    >>> environment_defaults(resolve_config(cli="trinodes://shot", env={})[0])
    {'SHOT': 'neutral'}
    """
    return {n: config.getEnvironmentVarDefault(n) for n in config.getEnvironmentVarNames()}


def config_variables(config) -> dict:
    """``{name: value}`` of the environment variables ``config`` reads that are set.

    Examples
    --------
    >>> config, _ = resolve_config(env={})
    >>> isinstance(config_variables(config), dict)
    True
    """
    return {n: v for n, v in _env_key(config) if v is not None}


def _load_config(value: str, source: str):
    key = _config_key(value)
    with _LOADED_LOCK:
        hit = _LOADED.get(key)
    if hit is not None and _env_key(hit[0]) == hit[2]:
        return hit[0], hit[1]
    loader = next(fn for prefix, fn in _LOADERS if value.startswith(prefix))
    config, resolved = loader(value, source)
    try:
        config.validate()
    except Exception as exc:
        raise ColorError(f"{source}: OCIO config '{value}' is invalid: "
                         f"{_first_line(exc)}") from exc
    # OCIO's processor cache keys on a transform's printed form, rounded to 6 digits: two
    # exposures of 10.123451 and 10.123459 stops would share a processor. ColorContext caches.
    config.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    if key is not None:
        with _LOADED_LOCK:
            _LOADED[key] = (config, resolved, _env_key(config))
    return config, resolved


def _cache_id(config, context, explicit: str) -> str:
    """OCIO's cache id of ``config`` in ``context``, plus the explicit context variables and the
    environment variables the config reads (OCIO's id leaves out values taken from the
    environment: a ``$SHOT`` LUT path would otherwise keep its id when ``$SHOT`` changes)."""
    env = _env_key(config)
    memo = _info(config)["ids"]
    with _LOADED_LOCK:
        if (explicit, env) not in memo:
            memo[(explicit, env)] = (config.getCacheID(context) + explicit + "".join(
                f"|${name}={value}" for name, value in env if value is not None))
        return memo[(explicit, env)]


def _graph_config(graph):
    if graph is None or isinstance(graph, str):
        return graph
    color = graph.get("color") or {}
    return color.get("config") if hasattr(color, "get") else None


def _sources(cli, graph, env):
    return (("--ocio", cli), ("$OCIO", env.get("OCIO")), ("color.config", _graph_config(graph)),
            ("pinned config", PINNED_CONFIG))


def config_override_note(cli=None, graph=None, env=os.environ) -> str | None:
    """One line saying that ``$OCIO`` overrides the graph's ``color.config``, or ``None``.

    Examples
    --------
    >>> config_override_note(graph={"color": {"config": "trinodes://shot"}},
    ...                      env={"OCIO": "trinodes://rec709"})
    "$OCIO (trinodes://rec709) overrides the graph's color.config (trinodes://shot)"
    >>> config_override_note(cli="trinodes://rec709", env={}) is None
    True
    """
    graph_value, env_value = _graph_config(graph), env.get("OCIO")
    if cli or not graph_value or not env_value or str(graph_value) == str(env_value):
        return None
    return f"$OCIO ({env_value}) overrides the graph's color.config ({graph_value})"


def resolve_config(cli=None, graph=None, env=os.environ):
    """Load the OCIO config of a render: ``--ocio`` > ``$OCIO`` > graph ``color.config`` > pinned.

    Parameters
    ----------
    cli
        The ``--ocio`` command line value, or ``None``.
    graph
        The graph document (a mapping with an optional ``color.config``), or that value itself.
    env
        Environment mapping read for ``OCIO``.

    Returns
    -------
    (ocio.Config, str)
        The validated config and its resolved name (versioned ``ocio://`` URI,
        ``trinodes://NAME`` or absolute file path) to record with the render.

    Raises
    ------
    ColorError
        The chosen source cannot be loaded or validated; the message names the source
        (``--ocio``, ``color.config`` or ``$OCIO``).

    Examples
    --------
    >>> config, name = resolve_config(graph={"color": {"config": "trinodes://rec709"}}, env={})
    >>> name, config.getCanonicalName("scene_linear")
    ('trinodes://rec709', 'Linear Rec.709 (sRGB)')
    """
    source, value = next((s, v) for s, v in _sources(cli, graph, env) if v)
    return _load_config(str(value), source)


def _suggest(name: str, candidates) -> str:
    by_lower = {c.lower(): c for c in candidates}
    key = name.lower().strip()
    close = close_matches(key, by_lower, n=3)
    if key:  # a short name is often the start of a long one ("sRGB" -> "sRGB - Display")
        close += [c for c in by_lower if c.startswith(key) and c not in close]
    close = close[:3]
    return f"; did you mean {', '.join(repr(by_lower[c]) for c in close)}?" if close else ""


class ColorContext:
    """An OCIO config, a working space and context variables: all colour work goes through it.

    Parameters
    ----------
    config
        A loaded ``ocio.Config`` (see :func:`resolve_config`).
    name
        The config's resolved name, used in messages and records.
    working_space
        Colour space (name, alias or role) of the linear working space.
    context_vars
        OCIO context variables (``{"SHOT": "sh010"}``) applied to every processor.
    notes
        One-line remarks a render reports, e.g. :func:`config_override_note`.

    Attributes
    ----------
    config, config_name, working_space, context, cache_id
        ``working_space`` is the canonical name; ``cache_id`` identifies config plus the context
        variables it uses, for caching anything computed with this context.

    Examples
    --------
    >>> ctx = ColorContext.from_sources(graph={"color": {"config": "trinodes://rec709"}}, env={})
    >>> ctx.working_space, ctx.is_linear("scene_linear"), ctx.is_data("Raw")
    ('Linear Rec.709 (sRGB)', True, True)
    >>> ctx.convert(np.array([0.5, 0.5, 0.5], np.float32), "sRGB Encoded Rec.709 (sRGB)",
    ...             "scene_linear").round(4)
    array([0.214, 0.214, 0.214], dtype=float32)
    """

    def __init__(self, config, name, working_space="scene_linear", context_vars=None, notes=()):
        self.config = config
        self.config_name = str(name)
        self.notes = tuple(notes)  # one-line remarks on how the config was chosen
        self.context_vars = dict(context_vars or {})
        self.context = self._make_context(config, self.context_vars)
        # The config's id covers the variables the config itself uses; the explicit ones are
        # added because a processor's LUT path may use them too.
        explicit = "".join(f"|{k}={v}" for k, v in sorted(self.context_vars.items()))
        self.cache_id = _cache_id(config, self.context, explicit)
        self._processors = {}
        self._lock = threading.Lock()
        self.working_space = self.resolve_space(working_space, field="color.working_space")

    @classmethod
    def from_sources(cls, cli=None, graph=None, env=os.environ, working_space="scene_linear",
                     context_vars=None) -> "ColorContext":
        """Build a context from the config :func:`resolve_config` picks.

        Examples
        --------
        >>> ColorContext.from_sources(env={}).config_name
        'ocio://cg-config-v2.2.0_aces-v1.3_ocio-v2.4'
        """
        config, name = resolve_config(cli, graph, env)
        return cls(config, name, working_space, context_vars)

    @staticmethod
    def _make_context(config, context_vars):
        context = copy.deepcopy(config.getCurrentContext())
        for key, value in context_vars.items():
            context.setStringVar(str(key), str(value))
        return context

    def __repr__(self) -> str:
        return (f"ColorContext({self.config_name!r}, working_space={self.working_space!r}, "
                f"context_vars={self.context_vars!r})")

    # -- colour space names -------------------------------------------------------------------

    def _all_names(self):
        names = list(self.config.getColorSpaceNames(ocio.SEARCH_REFERENCE_SPACE_ALL,
                                                    ocio.COLORSPACE_ALL))
        for name in list(names):
            names += list(self.config.getColorSpace(name).getAliases())
        return names + list(self.config.getRoleNames())

    def has_space(self, name) -> bool:
        """Whether ``name`` (name, alias or role) is a colour space of the config.

        Examples
        --------
        >>> ColorContext.from_sources(env={}).has_space("lin_ap1_scene")
        True
        """
        return isinstance(name, str) and bool(name) and bool(self.config.getCanonicalName(name))

    def resolve_space(self, name, field=None) -> str:
        """The canonical name of colour space ``name``; ``field`` names the graph field in errors.

        Raises
        ------
        ColorError
            ``"unknown colour space 'X' in config Y; did you mean 'Z'?"``.

        Examples
        --------
        >>> ColorContext.from_sources(env={}).resolve_space("scene_linear")
        'ACEScg'
        """
        if self.has_space(name):
            return self.config.getCanonicalName(name)
        prefix = f"{field}: " if field else ""
        hint = _suggest(name, self._all_names()) if isinstance(name, str) else ""
        raise ColorError(f"{prefix}unknown colour space {name!r} in config "
                         f"{self.config_name}{hint}")

    def is_linear(self, name) -> bool:
        """Whether the space is scene-linear (``config.isColorSpaceLinear``); data is not."""
        return bool(self.config.isColorSpaceLinear(self.resolve_space(name),
                                                   ocio.REFERENCE_SPACE_SCENE))

    def is_data(self, name) -> bool:
        """Whether the space holds data (``isdata``) that colour conversions leave untouched."""
        return bool(self.config.getColorSpace(self.resolve_space(name)).isData())

    def is_display(self, name) -> bool:
        """Whether the space is display-referred (a display's colour space, what a display/view
        transform outputs).

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.is_display("sRGB - Display"), ctx.is_display("sRGB Encoded Rec.709 (sRGB)")
        (True, False)
        """
        space = self.config.getColorSpace(self.resolve_space(name))
        return space.getReferenceSpaceType() == ocio.REFERENCE_SPACE_DISPLAY

    def same_space(self, a, b) -> bool:
        """Whether two names resolve to the same colour space.

        Examples
        --------
        >>> ColorContext.from_sources(env={}).same_space("scene_linear", "ACEScg")
        True
        """
        return self.resolve_space(a) == self.resolve_space(b)

    def map_interop_name(self, oiio_name) -> str | None:
        """Map an OpenImageIO colour space name (``oiio:ColorSpace``) to a config space, or None.

        The config is asked first (names, aliases such as the interop ids ``srgb_rec709_scene``,
        roles; with and without OIIO's ``ocio:`` prefix), then a small table of common OIIO
        names (``sRGB``, ``linear``, ``Rec709``, ``ocio:acescct_ap1_scene``...).

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.map_interop_name("sRGB"), ctx.map_interop_name("linear"), ctx.map_interop_name("x")
        ('sRGB Encoded Rec.709 (sRGB)', 'ACEScg', None)
        """
        if not isinstance(oiio_name, str) or not oiio_name.strip():
            return None
        oiio_name = oiio_name.strip()
        bare = oiio_name[len("ocio:"):] if oiio_name.lower().startswith("ocio:") else oiio_name
        candidates = (oiio_name, bare) + _OIIO_NAMES.get(bare.lower(), ())
        return next((self.config.getCanonicalName(c) for c in candidates
                     if self.config.getCanonicalName(c)), None)

    # -- processors ---------------------------------------------------------------------------

    def _cached(self, key, build):
        with self._lock:
            proc = self._processors.get(key)
        if proc is None:
            try:
                proc = self.config.getProcessor(self.context, build(), ocio.TRANSFORM_DIR_FORWARD) \
                    .getOptimizedCPUProcessor(CPU_OPTIMIZATION)
            except Exception as exc:
                what = " -> ".join(str(k) for k in key[1:3])
                raise ColorError(f"cannot build OCIO {key[0]} processor {what} in config "
                                 f"{self.config_name}: {_first_line(exc)}") from exc
            with self._lock:
                self._processors[key] = proc
        return proc

    def _file_transform(self, file, direction):
        path = str(file)
        known = {ext.lower() for _, ext in ocio.FileTransform.getFormats()}
        ext = os.path.splitext(path)[1].lstrip(".").lower()
        if ext not in known:
            raise ColorError(f"LUT file '{path}': unsupported format '.{ext}' "
                             f"(OCIO reads {', '.join(sorted('.' + k for k in known))})")
        try:
            self.context.resolveFileLocation(path)
        except Exception as exc:
            raise ColorError(f"LUT file '{path}' not found") from exc
        return ocio.FileTransform(src=path, interpolation=ocio.INTERP_BEST, direction=direction)

    def processor(self, src, dst, look=None, file=None, direction="forward", file_space=None):
        """A cached OCIO CPU processor from colour space ``src`` to ``dst``.

        Parameters
        ----------
        src, dst
            Colour spaces (names, aliases or roles).
        look
            Optional look name(s) (OCIO look syntax, e.g. ``"+grade, -shot"``) applied between
            ``src`` and ``dst`` through a ``LookTransform`` (looks convert to their process space).
        file
            Optional LUT file (``.cube``, ``.clf``, ``.spi3d``, ``.spi1d``... any format OCIO
            reads; found through the config search path and context variables) applied in
            ``file_space``: ``src -> file_space -> LUT -> file_space -> dst``.
        direction
            ``"forward"`` or ``"inverse"`` (or the OCIO enum): inverse gives the exact inverse of
            the forward processor, mapping ``dst`` back to ``src``.
        file_space
            Colour space the LUT expects and produces; defaults to ``src``.

        Raises
        ------
        ColorError
            Unknown space, look, LUT file or format, or both ``look`` and ``file`` given.

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.processor("ACEScg", "ACEScct") is ctx.processor("scene_linear", "ACEScct")
        True
        """
        key, build = self._transform_recipe(src, dst, look, file, direction, file_space)
        return self._cached(key, build)

    def transform(self, src, dst, look=None, file=None, direction="forward", file_space=None):
        """The OCIO transform that :meth:`processor` applies (for fusing node chains)."""
        return self._transform_recipe(src, dst, look, file, direction, file_space)[1]()

    def transform_processor(self, transform, optimization=None):
        """A CPU processor for any OCIO transform (e.g. a fused ``GroupTransform``).

        ``optimization``: OCIO optimisation flags, default :data:`CPU_OPTIMIZATION` (OCIO's
        default without its fast log/exp/pow approximations). Not cached here (a transform's
        printed form rounds its values, so it is no key); callers keep the processor for as long
        as they need it.

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> proc = ctx.transform_processor(ocio.ExponentTransform([2.0, 2.0, 2.0, 1.0]))
        >>> ctx.apply(proc, np.array([[0.5, 0.25, 1.0]], np.float32)).tolist()
        [[0.25, 0.0625, 1.0]]
        """
        try:
            return self.config.getProcessor(self.context, transform, ocio.TRANSFORM_DIR_FORWARD) \
                .getOptimizedCPUProcessor(CPU_OPTIMIZATION if optimization is None
                                          else optimization)
        except Exception as exc:
            raise ColorError(f"cannot build OCIO processor in config {self.config_name}: "
                             f"{_first_line(exc)}") from exc

    def _transform_recipe(self, src, dst, look, file, direction, file_space):
        src, dst = self.resolve_space(src, "src"), self.resolve_space(dst, "dst")
        if direction not in _DIRECTIONS:
            raise ColorError(f"direction: expected 'forward' or 'inverse', got {direction!r}")
        direction = _DIRECTIONS[direction]
        if look and file:
            raise ColorError("give a look or a LUT file, not both")
        if look:
            self.check_looks(look)
            key = ("look", src, dst, str(look), direction)
            return key, lambda: ocio.LookTransform(src=src, dst=dst, looks=str(look),
                                                   direction=direction)
        if file:
            fspace = self.resolve_space(file_space or src, "file_space")
            lut = self._file_transform(file, ocio.TRANSFORM_DIR_FORWARD)
            key = ("file", src, dst, str(file), fspace, direction)
            return key, lambda: ocio.GroupTransform([
                ocio.ColorSpaceTransform(src, fspace), lut, ocio.ColorSpaceTransform(fspace, dst)],
                direction=direction)
        key = ("space", src, dst, direction)
        return key, lambda: ocio.ColorSpaceTransform(src, dst, direction=direction)

    def check_looks(self, look) -> None:
        """Raise :class:`~trinodes.errors.ColorError` naming a look of ``look`` (OCIO look syntax,
        ``"+a, -b"``) that the config does not have."""
        known = list(self.config.getLookNames())
        for part in str(look).replace("|", ",").split(","):
            name = part.strip().lstrip("+-")
            if name and name not in known:
                raise ColorError(f"unknown look {name!r} in config {self.config_name}"
                                 f"{_suggest(name, known)}")

    def default_display_view(self) -> tuple:
        """The config's default ``(display, view)``.

        Examples
        --------
        >>> ColorContext.from_sources(env={}).default_display_view()
        ('sRGB - Display', 'ACES 1.0 - SDR Video')
        """
        display = self.config.getDefaultDisplay()
        return display, self.config.getDefaultView(display)

    def display_view(self, display=None, view=None) -> tuple:
        """Check a display and view of the config (defaults: the config's default display and
        that display's default view) and return them as ``(display, view)``.

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.display_view(view="Un-tone-mapped")
        ('sRGB - Display', 'Un-tone-mapped')
        """
        display = display or self.config.getDefaultDisplay()
        displays = list(self.config.getDisplays())
        if display not in displays:
            raise ColorError(f"unknown display {display!r} in config {self.config_name}"
                             f"{_suggest(display, displays)}")
        view = view or self.config.getDefaultView(display)
        views = list(self.config.getViews(display))
        if view not in views:
            raise ColorError(f"unknown view {view!r} of display {display!r} in config "
                             f"{self.config_name}{_suggest(view, views)}")
        return display, view

    def display_space(self, display=None, view=None) -> str:
        """The colour space a display/view's output is in (what its pixels are tagged).

        Examples
        --------
        >>> ColorContext.from_sources(env={}).display_space("sRGB - Display", "Raw")
        'Raw'
        """
        display, view = self.display_view(display, view)
        name = self.config.getDisplayViewColorSpaceName(display, view)
        if name == "<USE_DISPLAY_NAME>":
            name = display
        return self.config.getCanonicalName(name) or name

    def display_transform(self, src, display=None, view=None, looks_bypass=False):
        """OCIO's ``DisplayViewTransform`` from ``src`` to a display/view, the view's looks
        included unless ``looks_bypass`` (what ``oiiotool --ociodisplay`` applies)."""
        src = self.resolve_space(src, "src")
        display, view = self.display_view(display, view)
        return ocio.DisplayViewTransform(src=src, display=display, view=view,
                                         looksBypass=bool(looks_bypass))

    def display_processor(self, src, display=None, view=None):
        """A cached CPU processor from ``src`` to a display/view (defaults: the config's).

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> [round(v, 3) for v in ctx.display_processor("ACEScg").applyRGB([0.18, 0.18, 0.18])]
        [0.356, 0.356, 0.356]
        """
        src = self.resolve_space(src, "src")
        display, view = self.display_view(display, view)
        key = ("display", src, display, view)
        return self._cached(key, lambda: self.display_transform(src, display, view))

    # -- pixels -------------------------------------------------------------------------------

    @staticmethod
    def apply(processor, rgb, threads=None) -> np.ndarray:
        """Apply a CPU processor to ``(..., 3)`` colour; a new float32 array (``rgb`` is left as
        it is).

        Through :func:`trinodes.color.apply.apply_processor`: pixels split across ``threads``
        (default: the process's thread budget, :func:`trinodes.threads.get_threads`).

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.apply(ctx.processor("ACEScg", "ACEScg"), np.ones((2, 2, 3))).dtype
        dtype('float32')
        """
        src = np.asarray(rgb)
        if src.ndim == 0 or src.shape[-1] != 3:
            raise ValueError(f"expected (..., 3) colour, got shape {src.shape}")
        if src.dtype == np.float32 and src.flags.c_contiguous:   # OCIO reads it, writes the copy
            return apply_processor(processor, src, threads, out=np.empty(src.shape, np.float32))
        return apply_processor(processor, np.array(src, dtype=np.float32, order="C"), threads)

    def convert(self, rgb, src, dst) -> np.ndarray:
        """``(..., 3)`` colour converted from ``src`` to ``dst``: a float32 copy (plain copy when
        both name the same space).

        Examples
        --------
        >>> ctx = ColorContext.from_sources(env={})
        >>> ctx.convert(np.zeros(3), "ACEScg", "ACEScct").round(4)
        array([0.0729, 0.0729, 0.0729], dtype=float32)
        """
        if self.same_space(src, dst):
            out = np.array(rgb, dtype=np.float32, order="C", copy=True)
            if out.ndim == 0 or out.shape[-1] != 3:
                raise ValueError(f"expected (..., 3) colour, got shape {out.shape}")
            return out
        return self.apply(self.processor(src, dst), rgb)
