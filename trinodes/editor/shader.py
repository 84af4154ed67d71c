"""
OCIO transforms as WebGL2 shaders
=================================

The page applies the preview LUT and the display/view transform on the GPU with the GLSL ES 3.0
code that OCIO's GPU shader generator writes (``GpuShaderDesc`` with
``GPU_LANGUAGE_GLSL_ES_3_0``), and the 1-D/2-D and 3-D textures it asks for, uploaded as they are.
A :class:`ShaderCode` holds that: the function text (``vec4 NAME(vec4)``), uniforms and textures
described as JSON plus one float32 payload holding every texture's values.

Public API: :class:`ShaderCode`, :func:`gpu_shader`, :func:`lut_shader`, :func:`display_shader`,
:func:`pick_view`.

Examples
--------
>>> import PyOpenColorIO as ocio
>>> code = gpu_shader(ocio.MatrixTransform.Scale([2.0, 2.0, 2.0, 1.0]), "scale")
>>> "vec4 scale(vec4 inPixel)" in code.text, code.textures, len(code.payload)
(True, [], 0)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import PyOpenColorIO as ocio

__all__ = ["ShaderCode", "display_shader", "gpu_shader", "lut_shader", "pick_view"]


@dataclass
class ShaderCode:
    """One OCIO GPU shader function: ``text`` (GLSL ES 3.0), ``textures`` (``name``, ``sampler``,
    ``dims`` 1, 2 or 3, ``width``, ``height``, ``depth``, ``channels`` 1 or 3, ``linear``,
    ``offset`` and ``count`` in float32 values of ``payload``), ``uniforms`` (name, type,
    value)."""

    text: str
    function: str
    textures: list = field(default_factory=list)
    uniforms: list = field(default_factory=list)
    payload: bytes = b""

    def header(self) -> dict:
        return {"text": self.text, "function": self.function, "textures": self.textures,
                "uniforms": self.uniforms}


def _uniform(u) -> dict | None:
    name, data = u
    kinds = {ocio.UNIFORM_DOUBLE: ("float", data.getDouble),
             ocio.UNIFORM_BOOL: ("bool", data.getBool),
             ocio.UNIFORM_FLOAT3: ("vec3", data.getFloat3),
             ocio.UNIFORM_VECTOR_FLOAT: ("float[]", data.getVectorFloat),
             ocio.UNIFORM_VECTOR_INT: ("int[]", data.getVectorInt)}
    kind, get = kinds.get(data.type, (None, None))
    if kind is None:
        return None
    value = get()
    value = list(value) if not isinstance(value, (bool, float, int)) else value
    return {"name": name, "type": kind, "value": value}


def gpu_shader(transform, function: str, config=None, context=None) -> ShaderCode:
    """The GLSL ES 3.0 function ``function`` (resources prefixed with it) applying ``transform``.

    ``config``: the OCIO config of a transform that names colour spaces (a display/view); baked
    transforms use a raw config with the processor cache off (OCIO 2.6 can return the processor of
    another LUT of the same size from its cache).
    """
    if config is None:
        config = ocio.Config.CreateRaw()
        config.setProcessorCacheFlags(ocio.PROCESSOR_CACHE_OFF)
    processor = config.getProcessor(transform) if context is None else \
        config.getProcessor(context, transform, ocio.TRANSFORM_DIR_FORWARD)
    gpu = processor.getDefaultGPUProcessor()
    desc = ocio.GpuShaderDesc.CreateShaderDesc(language=ocio.GPU_LANGUAGE_GLSL_ES_3_0,
                                               functionName=function,
                                               resourcePrefix=f"{function}_")
    gpu.extractGpuShaderInfo(desc)
    textures, chunks, offset = [], [], 0
    for tex in desc.get3DTextures():
        values = np.ascontiguousarray(tex.getValues(), np.float32)
        n = int(tex.edgeLen)
        textures.append({"name": tex.textureName, "sampler": tex.samplerName, "dims": 3,
                         "width": n, "height": n, "depth": n, "channels": 3,
                         "linear": tex.interpolation != ocio.INTERP_NEAREST,
                         "offset": offset, "count": int(values.size)})
        chunks.append(values)
        offset += values.size
    for tex in desc.getTextures():
        values = np.ascontiguousarray(tex.getValues(), np.float32)
        dims = 1 if tex.dimensions == ocio.GpuShaderDesc.TEXTURE_1D else 2
        channels = 1 if tex.channel == ocio.GpuShaderDesc.TEXTURE_RED_CHANNEL else 3
        textures.append({"name": tex.textureName, "sampler": tex.samplerName, "dims": dims,
                         "width": int(tex.width), "height": int(tex.height), "depth": 1,
                         "channels": channels,
                         "linear": tex.interpolation != ocio.INTERP_NEAREST,
                         "offset": offset, "count": int(values.size)})
        chunks.append(values)
        offset += values.size
    uniforms = [u for u in map(_uniform, desc.getUniforms()) if u is not None]
    payload = np.concatenate(chunks).tobytes() if chunks else b""
    return ShaderCode(desc.getShaderText(), function, textures, uniforms, payload)


def lut_shader(transform) -> ShaderCode:
    """The preview LUT (a baked ``shaper + Lut3D`` group) as the function ``trinodesLut``."""
    return gpu_shader(transform, "trinodesLut")


def display_shader(color, src, display, view) -> ShaderCode:
    """``src`` to ``display``/``view`` of ``color``'s config as the function ``trinodesDisplay``."""
    transform = ocio.DisplayViewTransform(src=color.resolve_space(src, "src"), display=display,
                                          view=view)
    return gpu_shader(transform, "trinodesDisplay", color.config, color.context)


def pick_view(color, display_referred: bool) -> tuple:
    """``(display, view)``: the config's default display; for a display-referred input its
    un-tone-mapped view (so a photograph looks as in any viewer), else the default view.

    Examples
    --------
    >>> from trinodes.color.config import ColorContext
    >>> ctx = ColorContext.from_sources(env={})
    >>> pick_view(ctx, True), pick_view(ctx, False)
    (('sRGB - Display', 'Un-tone-mapped'), ('sRGB - Display', 'ACES 1.0 - SDR Video'))
    """
    config = color.config
    display = config.getDefaultDisplay()
    if display_referred:
        for view in config.getViews(display):
            if "un-tone-mapped" in view.lower() or "untonemapped" in view.lower():
                return display, view
    return display, config.getDefaultView(display)
