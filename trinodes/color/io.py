"""
Image files
===========

Reading and writing image files with OpenImageIO, colour converted with OpenColorIO through a
:class:`~trinodes.color.config.ColorContext`.

Public API: :func:`read_image`, :func:`read_data_image`, :func:`write_image`,
:class:`StripReader`, :class:`StripWriter`, :func:`open_strips`, :func:`probe_image`,
:func:`check_output`, :class:`FileFormat`, :data:`FORMATS`.

Reading
-------
- All channels are read as float32. Colour is converted to the working space (``to_working``)
  on *unpremultiplied* colour and returned premultiplied (the :class:`~trinodes.color.image.Image`
  convention): files with unassociated alpha (PNG, most TIFF; OIIO reports
  ``oiio:UnassociatedAlpha``) are read as stored, converted, then premultiplied; associated files
  (EXR, DPX) are unpremultiplied, converted, re-premultiplied. Pixels with alpha 0 are converted
  as they are (emission survives).
- Grey images become colour: a 1-channel image (``Y``) is replicated into ``R, G, B``; a
  2-channel ``Y, A`` image into ``R, G, B, A``. This holds for data images too: every image on
  an edge has three colour channels.
- ``colorspace="auto"`` picks the source space from, in order: the file's ``oiio:ColorSpace``
  (mapped by ``ColorContext.map_interop_name``), the ``trinodes:ColorSpace`` that
  :func:`write_image` stores (EXR and PNG keep it), the config's file rules (only a rule other than
  the Default rule counts), else the format default: float/half pixels are ``scene_linear``;
  integer pixels (8/16-bit PNG, JPEG, TIFF, DPX) are sRGB-encoded Rec.709 (the config space
  ``srgb_rec709_scene`` / ``sRGB`` maps to; ColorError if the config has none). A warning tells
  when the file's tag is not in the config or disagrees with ``trinodes:ColorSpace``.
- Data colour spaces (``isdata``) are never converted: the image keeps the data tag.
- Metadata keeps the OIIO attributes of simple types (strings, numbers, short number tuples),
  minus those describing the file's encoding (``oiio:*``, ``tiff:*``, ``png:*``, ``jpeg:*``,
  ``dpx:*``, ``openexr:*``, ICC profile, compression, colour tags). Data and display windows and
  extra channels (AOVs, depth) are kept untouched.

Writing
-------
- :data:`FORMATS` lists the formats written, with their bit depths (the first is the
  default): EXR ``half|float``, TIFF ``uint16|uint8|float``, PNG ``uint8|uint16``,
  JPEG ``uint8``, DPX ``uint16|uint8|float``.
- The default colour space follows the bit depth: the working space for half/float, the sRGB
  space of the reading default for integer depths, and an image in a data space stays in it.
- EXR and DPX get premultiplied colour; PNG and TIFF get unassociated colour
  (``oiio:UnassociatedAlpha=1``), so an 8-bit PNG round trip is exact (except the colour of fully
  transparent pixels, which premultiplication makes 0). JPEG has no alpha: it gets the image over
  black (the premultiplied colour). Only EXR and TIFF keep extra channels.
- ``oiio:ColorSpace`` and ``trinodes:ColorSpace`` record the written space. OIIO stores it as
  the EXR ``colorInteropID`` when the space has an interop id (``trinodes:ColorSpace`` covers
  the others); PNG keeps sRGB, gamma and linear Rec.709 tags; DPX keeps sRGB and a linear
  transfer (read back as linear Rec.709, whatever the primaries); TIFF and JPEG keep at most
  sRGB. Read files written in other spaces with an explicit ``colorspace``. Custom string
  metadata (``trinodes:graph``) survives in EXR and PNG only.
- Files are written to a temporary file beside the target (``.NAME.tmp-PID-RANDOM.EXT``) and moved
  into place with ``os.replace``; on any failure the temporary file is removed, so a failed write
  never leaves a partial file nor destroys an existing one.
"""

from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import OpenImageIO as oiio

from trinodes.files import temp_name
from trinodes.color.config import PINNED_CONFIG, ColorContext, resolve_config
from trinodes.color.image import Image
from trinodes.errors import ColorError, ImageIOError

__all__ = [
    "FileFormat",
    "FORMATS",
    "read_image",
    "read_data_image",
    "write_image",
    "StripReader",
    "StripWriter",
    "open_strips",
    "probe_image",
    "check_output",
]

_BIT_DEPTHS = {"uint8": oiio.UINT8, "uint16": oiio.UINT16, "half": oiio.HALF, "float": oiio.FLOAT}
_FLOAT_TYPES = (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)


@dataclass(frozen=True)
class FileFormat:
    """What trinodes writes in one file format.

    Attributes
    ----------
    name
        Format name, for messages.
    bit_depths
        Bit depths written (``uint8``, ``uint16``, ``half``, ``float``); the first is the default.
    alpha
        ``"associated"`` (premultiplied), ``"unassociated"``, or ``None`` (no alpha channel:
        the image over black is written).
    extra_channels
        Whether channels beyond colour and alpha are written.
    compressions
        Compression names accepted (``"zip"``, ``"dwaa:45"``...); empty: none may be given.

    Examples
    --------
    >>> FORMATS[".png"].bit_depths[0], FORMATS[".exr"].alpha
    ('uint8', 'associated')
    """

    name: str
    bit_depths: tuple
    alpha: str | None
    extra_channels: bool
    compressions: tuple = ()


_EXR_COMPRESSIONS = ("none", "rle", "zip", "zips", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab")
_TIFF_COMPRESSIONS = ("none", "lzw", "zip", "packbits")

FORMATS = {
    ".exr": FileFormat("OpenEXR", ("half", "float"), "associated", True, _EXR_COMPRESSIONS),
    ".tif": FileFormat("TIFF", ("uint16", "uint8", "float"), "unassociated", True,
                       _TIFF_COMPRESSIONS),
    ".png": FileFormat("PNG", ("uint8", "uint16"), "unassociated", False),
    ".jpg": FileFormat("JPEG", ("uint8",), None, False),
    ".dpx": FileFormat("DPX", ("uint16", "uint8", "float"), "associated", False),
}
FORMATS[".tiff"] = FORMATS[".tif"]
FORMATS[".jpeg"] = FORMATS[".jpg"]

# Attributes that describe how the source file was encoded, meaningless once decoded.
_DROPPED_PREFIXES = ("oiio:", "tiff:", "png:", "jpeg:", "dpx:", "openexr:", "ICCProfile",
                     "trinodes:ColorSpace")
_DROPPED_KEYS = frozenset({"compression", "planarconfig", "colorInteropID", "chromaticities",
                           "Exif:ColorSpace"})
_MAX_TUPLE = 16  # longest number tuple kept as metadata (a 4x4 matrix)



# -- colour helpers ---------------------------------------------------------------------------

def _unpremultiply(rgb, alpha):
    out = np.array(rgb, dtype=np.float32, copy=True)
    np.divide(rgb, alpha[..., None], out=out, where=(alpha != 0)[..., None])
    return out


def _convert_premultiplied(ctx, rgb, alpha, src, dst):
    """Convert premultiplied colour on its unpremultiplied values; alpha-0 pixels as they are."""
    if alpha is None:
        return ctx.convert(rgb, src, dst)
    out = ctx.convert(_unpremultiply(rgb, alpha), src, dst)
    np.multiply(out, alpha[..., None], out=out, where=(alpha != 0)[..., None])
    return out


def _oiio_error(obj=None) -> str:
    text = (obj.geterror() if obj is not None else "") or oiio.geterror()
    lines = [line for line in str(text).splitlines() if line.strip()]
    return lines[0] if lines else "unknown OpenImageIO error"


# -- reading ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Layout:
    """Where each Image channel comes from in the file."""

    source: tuple
    channels: tuple
    alpha: int | None


#: Channels of a light-mixture weights image (``w0``, ``w1``: ``fit_illuminants``), which is
#: read with its channels as they are, not as grey replicated into colour.
_WEIGHT_CHANNEL = re.compile(r"w[0-9]+")


def _layout(spec) -> _Layout:
    names = list(spec.channelnames)
    if len(names) < 3 and all(_WEIGHT_CHANNEL.fullmatch(n) for n in names):
        return _Layout(tuple(range(len(names))), tuple(names), None)  # light weights, as they are
    alpha = spec.alpha_channel if 0 <= spec.alpha_channel < len(names) else None
    others = [i for i in range(len(names)) if i != alpha]
    if not others:  # a lone alpha channel is a grey image
        others, alpha = [alpha], None
    grey = len(others) < 3 or (names[others[0]] == "Y" and not {"R", "G", "B"} & set(names))
    colour = [others[0]] * 3 if grey else others[:3]
    colour_names = ("R", "G", "B") if grey else tuple(names[i] for i in colour)
    extras = others[1:] if grey else others[3:]
    has_alpha = alpha is not None
    source = colour + ([alpha] if has_alpha else []) + extras
    channels = colour_names + (("A",) if has_alpha else ()) + tuple(names[i] for i in extras)
    return _Layout(tuple(source), channels, 3 if has_alpha else None)


def _simple_value(value) -> bool:
    if isinstance(value, (str, int, float)):
        return True
    return (isinstance(value, tuple) and 0 < len(value) <= _MAX_TUPLE
            and all(isinstance(v, (int, float)) for v in value))


def _kept_attribute(name: str) -> bool:
    return name not in _DROPPED_KEYS and not name.startswith(_DROPPED_PREFIXES)


def _metadata(spec) -> dict:
    return {p.name: p.value for p in spec.extra_attribs
            if _kept_attribute(p.name) and _simple_value(p.value)}


def _from_oiio_tag(path, spec, ctx):
    return ctx.map_interop_name(spec.get_string_attribute("oiio:ColorSpace", ""))


def _from_trinodes_tag(path, spec, ctx):
    name = spec.get_string_attribute("trinodes:ColorSpace", "")
    return ctx.resolve_space(name) if ctx.has_space(name) else None


def _from_file_rules(path, spec, ctx):
    if ctx.config.filepathOnlyMatchesDefaultRule(path):
        return None
    name = ctx.config.getColorSpaceFromFilepath(path)[0]
    return ctx.resolve_space(name, field=f"{path}: file rule")


def _from_format(path, spec, ctx):
    if spec.channelformat(0) in _FLOAT_TYPES:
        return ctx.resolve_space("scene_linear") if ctx.has_space("scene_linear") \
            else ctx.working_space
    space = ctx.map_interop_name("srgb_rec709_scene")
    if space is None:
        raise ColorError(f"{path}: config {ctx.config_name} has no sRGB colour space for "
                         f"{spec.channelformat(0)} pixels; give the colour space explicitly")
    return space


# The "auto" colour space rules, tried in order; the last always answers.
_AUTO_RULES = (_from_oiio_tag, _from_trinodes_tag, _from_file_rules, _from_format)


def _warn_about_tags(path, spec, ctx, space):
    tag = spec.get_string_attribute("oiio:ColorSpace", "")
    tagged, ours = _from_oiio_tag(path, spec, ctx), _from_trinodes_tag(path, spec, ctx)
    if tag and tagged is None and ours is None:
        message = f"colour space tag {tag!r} is not in config {ctx.config_name}; using {space!r}"
    elif tagged and ours and tagged != ours:
        message = (f"oiio:ColorSpace {tag!r} and trinodes:ColorSpace {ours!r} disagree "
                   f"(the format cannot record {ours!r}?); using {tagged!r}")
    else:
        return
    warnings.warn(f"{path}: {message}", UserWarning, stacklevel=2)


def _source_space(path, spec, ctx, colorspace) -> str:
    if colorspace != "auto":
        return ctx.resolve_space(colorspace, field="colorspace")
    space = next(space for rule in _AUTO_RULES if (space := rule(path, spec, ctx)))
    _warn_about_tags(path, spec, ctx, space)
    return space


def _data_space(ctx) -> str:
    if ctx.has_space("data"):
        return ctx.resolve_space("data")
    for cs in ctx.config.getColorSpaces():
        if cs.isData():
            return cs.getName()
    raise ColorError(f"config {ctx.config_name} has no data colour space")


@lru_cache(maxsize=1)
def _pinned_context() -> ColorContext:
    config, name = resolve_config(cli=PINNED_CONFIG, env={})
    return ColorContext(config, name)


class _Decoder:
    """Turns raw float32 file pixels into Image pixels: layout, association, colour."""

    def __init__(self, path, spec, ctx, colorspace, to_working, data):
        self.ctx = ctx
        self.layout = _layout(spec)
        self.unassociated = (self.layout.alpha is not None
                             and spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 1)
        if data:
            self.src = self.dst = _data_space(ctx)
        else:
            self.src = _source_space(path, spec, ctx, colorspace)
            keep = not to_working or ctx.is_data(self.src)
            self.dst = self.src if keep else ctx.working_space

    def decode(self, raw) -> np.ndarray:
        px = np.ascontiguousarray(raw[..., list(self.layout.source)], dtype=np.float32)
        a = None if self.layout.alpha is None else px[..., self.layout.alpha]
        if self.unassociated:
            rgb = px[..., :3] if self.src == self.dst else self.ctx.convert(px[..., :3],
                                                                            self.src, self.dst)
            px[..., :3] = rgb * a[..., None]
        elif self.src != self.dst:
            px[..., :3] = _convert_premultiplied(self.ctx, px[..., :3], a, self.src, self.dst)
        return px


def _part_names(inp) -> list:
    names, index = [], 0
    while inp.seek_subimage(index, 0):
        names.append(inp.spec().get_string_attribute("oiio:subimagename", ""))
        index += 1
    inp.seek_subimage(0, 0)
    return names


def _seek_part(inp, path, part) -> int:
    if part is None:
        return 0
    names = _part_names(inp)
    if isinstance(part, str) and part in names:
        index = names.index(part)
    elif isinstance(part, int) and not isinstance(part, bool) and 0 <= part < len(names):
        index = part
    else:
        known = ", ".join(f"{i}" + (f" ({n!r})" if n else "") for i, n in enumerate(names))
        raise ImageIOError(f"{path}: no part {part!r} (parts: {known})")
    inp.seek_subimage(index, 0)
    return index


def _open_input(path, part):
    if not os.path.isfile(path):
        raise ImageIOError(f"{path}: no such image file")
    hint = oiio.ImageSpec()
    hint.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(path, hint)
    if inp is None:
        raise ImageIOError(f"{path}: cannot read image: {_oiio_error()}")
    try:
        subimage = _seek_part(inp, path, part)
        spec = inp.spec()
        if spec.deep or spec.depth > 1:
            raise ImageIOError(f"{path}: deep and volume images are not supported")
    except BaseException:
        inp.close()
        raise
    return inp, subimage, spec


def probe_image(path, part=None) -> tuple:
    """Open an image file's header (no pixels): ``(width, height, channels)``.

    Raises
    ------
    ImageIOError
        Missing or unreadable file (not an image, a corrupt header), unknown part, deep image.

    Examples
    --------
    >>> probe_image(os.path.join(os.path.dirname(__file__), "nope.exr"))
    Traceback (most recent call last):
    ...
    trinodes.errors.ImageIOError: ...nope.exr: no such image file
    """
    inp, _, spec = _open_input(os.fspath(path), part)
    inp.close()
    return spec.width, spec.height, spec.nchannels


class StripReader:
    """Read an image file whole or in strips of rows, decoded as :func:`read_image` does.

    A context manager; iterating yields :class:`Image` strips of ``rows`` rows whose
    ``data_window`` places them in the image. Strips are read with ``read_scanlines``.

    Parameters
    ----------
    path
        The image file.
    ctx
        The colour context; may be ``None`` only with ``data=True`` (pinned config's data space).
    colorspace, part, to_working
        As in :func:`read_image`.
    rows
        Rows per strip when iterating.
    data
        Read as data (no colour conversion, tagged with the config's data space).

    Attributes
    ----------
    path, width, height, channels, colorspace, source_colorspace, data_window, display_window,
    metadata, rows
        ``colorspace`` is the space of the strips, ``source_colorspace`` that of the file.

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "flat.png")
    >>> write_image(Image(np.full((400, 60, 3), 0.18), "ACEScg"), path, ctx)
    >>> with StripReader(path, ctx, rows=128) as reader:
    ...     heights = [strip.size[1] for strip in reader]
    >>> heights, reader.source_colorspace, reader.colorspace
    ([128, 128, 128, 16], 'sRGB Encoded Rec.709 (sRGB)', 'ACEScg')
    """

    def __init__(self, path, ctx=None, colorspace="auto", rows=64, part=None, to_working=True,
                 data=False):
        if ctx is None and not data:
            raise ValueError("a ColorContext is needed unless data=True")
        self.path = os.fspath(path)
        self.rows = max(1, int(rows))
        self._input, self._subimage, self._spec = _open_input(self.path, part)
        try:
            self._decoder = _Decoder(self.path, self._spec, ctx or _pinned_context(), colorspace,
                                     to_working, data)
        except BaseException:
            self.close()
            raise
        spec = self._spec
        self.width, self.height = spec.width, spec.height
        self.channels = self._decoder.layout.channels
        self.colorspace, self.source_colorspace = self._decoder.dst, self._decoder.src
        self.data_window = (spec.x, spec.y, spec.width, spec.height)
        self.display_window = (spec.full_x, spec.full_y, spec.full_width, spec.full_height)
        self.metadata = _metadata(spec)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Close the file (idempotent)."""
        if self._input is not None:
            self._input.close()
            self._input = None

    def _image(self, raw, y, rows) -> Image:
        x = self.data_window[0]
        return Image(self._decoder.decode(raw), self.colorspace, self.channels,
                     dict(self.metadata), (x, y, self.width, rows), self.display_window)

    def _check_open(self):
        if self._input is None:
            raise ImageIOError(f"{self.path}: reader is closed")

    def read(self, row=0, rows=None) -> Image:
        """Rows ``row .. row + rows`` (from the top of the data window) as an Image strip."""
        self._check_open()
        rows = self.height - row if rows is None else min(rows, self.height - row)
        if row < 0 or rows <= 0:
            raise ImageIOError(f"{self.path}: rows {row}..{row + (rows or 0)} outside the image")
        y = self.data_window[1] + row
        raw = self._input.read_scanlines(self._subimage, 0, y, y + rows, 0, 0,
                                         self._spec.nchannels, oiio.FLOAT)
        if raw is None:
            raise ImageIOError(f"{self.path}: cannot read pixels: {_oiio_error(self._input)}")
        return self._image(raw.reshape(rows, self.width, -1), y, rows)

    def read_all(self) -> Image:
        """The whole image (``read_image``, which also reads tiled files efficiently)."""
        self._check_open()
        raw = self._input.read_image(self._subimage, 0, 0, self._spec.nchannels, oiio.FLOAT)
        if raw is None:
            raise ImageIOError(f"{self.path}: cannot read pixels: {_oiio_error(self._input)}")
        raw = np.asarray(raw).reshape(self.height, self.width, -1)
        return self._image(raw, self.data_window[1], self.height)

    def __iter__(self):
        for row in range(0, self.height, self.rows):
            yield self.read(row, self.rows)


def open_strips(path, ctx=None, rows=64, **options) -> StripReader:
    """A :class:`StripReader` over ``path`` (``options``: colorspace, part, to_working, data).

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "flat.exr")
    >>> write_image(Image(np.zeros((400, 60, 3)), "ACEScg"), path, ctx)
    >>> with open_strips(path, ctx, rows=100) as strips:
    ...     len(list(strips))
    4
    """
    return StripReader(path, ctx, rows=rows, **options)


def read_image(path, ctx, colorspace="auto", part=None, to_working=True) -> Image:
    """Read an image file as an :class:`Image` (float32, premultiplied, working space).

    Parameters
    ----------
    path
        EXR, TIFF, PNG, JPEG, DPX or any format OpenImageIO reads.
    ctx
        The :class:`ColorContext`.
    colorspace
        Colour space of the file's colour, or ``"auto"`` (see the module rules).
    part
        Subimage of a multi-part file, by index or name (default: the first).
    to_working
        Convert colour to ``ctx.working_space``; otherwise keep the file's space.

    Raises
    ------
    ImageIOError
        Missing, unreadable or corrupt file, unknown part (message names the path).
    ColorError
        Unknown colour space.

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "matte.png")
    >>> write_image(Image(np.ones((4, 6, 4)), "ACEScg"), path, ctx)
    >>> img = read_image(path, ctx)
    >>> img.size, img.channels, img.colorspace
    ((6, 4), ('R', 'G', 'B', 'A'), 'ACEScg')
    """
    with StripReader(path, ctx, colorspace, part=part, to_working=to_working) as reader:
        return reader.read_all()


def read_data_image(path, part=None, ctx=None) -> Image:
    """Read an image as data (mattes, masks, normals): no colour conversion.

    The image is tagged with the data space of ``ctx``'s config (default: the pinned config's
    ``Raw``). Values are as stored, except that colour with unassociated alpha is premultiplied
    and grey is replicated into RGB, as for every Image.

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "normals.exr")
    >>> write_image(Image(np.full((2, 2, 3), -0.5), "Raw"), path, ctx)
    >>> img = read_data_image(path)
    >>> img.colorspace, img.pixels[0, 0].tolist()
    ('Raw', [-0.5, -0.5, -0.5])
    """
    with StripReader(path, ctx, part=part, data=True) as reader:
        return reader.read_all()


# -- writing ----------------------------------------------------------------------------------

def _file_format(path) -> FileFormat:
    ext = os.path.splitext(path)[1].lower()
    if ext not in FORMATS:
        known = ", ".join(sorted(FORMATS))
        raise ImageIOError(f"{path}: cannot write '{ext or 'no extension'}' files "
                           f"(written: {known})")
    return FORMATS[ext]


def _bit_depth(path, fmt, bit_depth) -> str:
    bit_depth = bit_depth or fmt.bit_depths[0]
    if bit_depth not in _BIT_DEPTHS:
        raise ImageIOError(f"{path}: unknown bit depth {bit_depth!r} "
                           f"(one of {', '.join(_BIT_DEPTHS)})")
    if bit_depth not in fmt.bit_depths:
        raise ImageIOError(f"{path}: {fmt.name} cannot store {bit_depth} "
                           f"(supported: {', '.join(fmt.bit_depths)})")
    return bit_depth


def _check_compression(path, fmt, compression):
    if compression is None:
        return
    if not fmt.compressions:
        raise ImageIOError(f"{path}: {fmt.name} takes no compression setting")
    if str(compression).split(":")[0].lower() not in fmt.compressions:
        raise ImageIOError(f"{path}: unknown {fmt.name} compression {compression!r} "
                           f"(one of {', '.join(fmt.compressions)})")


def check_output(path, bit_depth=None, compression=None) -> dict:
    """Check that ``path`` can be written with ``bit_depth`` and ``compression`` (before any
    pixel is computed): returns ``{}``, or ``{field: message}`` for ``path``, ``bit_depth`` and
    ``compression``.

    Examples
    --------
    >>> check_output("out.png", "half")
    {'bit_depth': 'PNG cannot store half (supported: uint8, uint16)'}
    >>> check_output("out.exr", "half", "dwaa:45")
    {}
    """
    path = os.fspath(path)
    try:
        fmt = _file_format(path)
    except ImageIOError as exc:
        return {"path": str(exc).removeprefix(f"{path}: ")}
    issues = {}
    for field, check in (("bit_depth", lambda: _bit_depth(path, fmt, bit_depth)),
                         ("compression", lambda: _check_compression(path, fmt, compression))):
        try:
            check()
        except ImageIOError as exc:
            issues[field] = str(exc).removeprefix(f"{path}: ")
    return issues


def _default_space(ctx, bit_depth, source) -> str:
    if ctx.is_data(source):
        return ctx.resolve_space(source)
    if _BIT_DEPTHS[bit_depth] in _FLOAT_TYPES:
        return ctx.working_space
    space = ctx.map_interop_name("srgb_rec709_scene")
    if space is None:
        raise ColorError(f"config {ctx.config_name} has no sRGB colour space for {bit_depth} "
                         "files; give the colour space explicitly")
    return space


def _set_attribute(spec, key, value, path):
    if isinstance(value, bool):
        value = int(value)
    try:
        if isinstance(value, (str, int, float)):
            spec.attribute(key, value)
        elif isinstance(value, (tuple, list)) and value and \
                all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            kind = "int" if all(isinstance(v, int) for v in value) else "float"
            spec.attribute(key, f"{kind}[{len(value)}]", tuple(value))
        else:
            raise TypeError(type(value).__name__)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ImageIOError(f"{path}: metadata {key!r}: unsupported value "
                           f"({type(value).__name__})") from exc


class _Encoder:
    """Turns Image pixels (premultiplied) into the pixels one file format stores."""

    def __init__(self, ctx, fmt, channels, dst):
        self.ctx, self.dst = ctx, dst
        if len(channels) < 3:  # a data image without colour (light weights): as it is
            self.select, self.channels = list(range(len(channels))), tuple(channels)
            self.alpha, self.mode = None, "data"
            return
        alpha = channels.index("A") if "A" in channels else None
        keep_alpha = alpha is not None and fmt.alpha is not None
        extras = [i for i in range(3, len(channels)) if i != alpha] if fmt.extra_channels else []
        self.select = [0, 1, 2] + ([alpha] if keep_alpha else []) + extras
        self.channels = tuple(channels[i] for i in self.select)
        self.alpha = 3 if keep_alpha else None
        self.mode = fmt.alpha if keep_alpha else "opaque"

    def encode(self, pixels, src) -> np.ndarray:
        px = np.ascontiguousarray(pixels[..., self.select], dtype=np.float32)
        if self.mode == "data":
            return px
        if self.mode == "unassociated":
            a = px[..., self.alpha]
            px[..., :3] = self.ctx.convert(_unpremultiply(px[..., :3], a), src, self.dst)
        elif self.src_differs(src):
            a = None if self.alpha is None else px[..., self.alpha]
            px[..., :3] = _convert_premultiplied(self.ctx, px[..., :3], a, src, self.dst)
        return px

    def src_differs(self, src) -> bool:
        return self.ctx.resolve_space(src) != self.dst


def _write_block(out, y0, y1, pixels) -> bool:
    """Write rows ``y0 .. y1`` (file coordinates); a seam for tests."""
    return out.write_scanlines(y0, y1, 0, pixels)


class StripWriter:
    """Write an image file strip by strip, atomically (temporary file, then ``os.replace``).

    A context manager: leaving it normally finishes the file and moves it into place; leaving
    it on an exception (or closing it before every row is written) removes the temporary file
    and leaves any existing target untouched.

    Parameters
    ----------
    path
        Target file; its extension picks the format (:data:`FORMATS`).
    ctx
        The :class:`ColorContext`.
    width, height
        Size of the data window in pixels.
    channels
        Channel names of the strips (the Image channels).
    colorspace, bit_depth, compression, metadata
        As in :func:`write_image`; ``metadata`` is written as given (plus the colour tags).
    data_window, display_window
        ``(x, y, w, h)``; the data window defaults to ``(0, 0, width, height)``.
    source_colorspace
        Colour space of the strips, used to pick the default ``colorspace`` (default: working).

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "ramp.exr")
    >>> with StripWriter(path, ctx, 4, 2) as writer:
    ...     writer.write(Image(np.zeros((1, 4, 3)), "ACEScg"))
    ...     writer.write(Image(np.ones((1, 4, 3)), "ACEScg"))
    >>> read_image(path, ctx).pixels[:, 0, 0].tolist()
    [0.0, 1.0]
    """

    def __init__(self, path, ctx, width, height, channels=("R", "G", "B"), colorspace=None,
                 bit_depth=None, compression=None, metadata=None, data_window=None,
                 display_window=None, source_colorspace=None):
        self.path = os.fspath(path)
        self.format = _file_format(self.path)
        self.bit_depth = _bit_depth(self.path, self.format, bit_depth)
        _check_compression(self.path, self.format, compression)
        source = source_colorspace or ctx.working_space
        self.colorspace = (ctx.resolve_space(colorspace, field="colorspace") if colorspace
                           else _default_space(ctx, self.bit_depth, source))
        self.width, self.height = int(width), int(height)
        self.in_channels = tuple(channels)
        self._encoder = _Encoder(ctx, self.format, self.in_channels, self.colorspace)
        data_window = tuple(data_window or (0, 0, self.width, self.height))
        spec = self._spec(data_window, tuple(display_window or data_window), compression,
                          metadata or {})
        self._origin_y = data_window[1]
        self._row = 0
        self._temp = self._temp_path()
        self._out = None
        self._open(spec)

    def _spec(self, data_window, display_window, compression, metadata):
        channels = self._encoder.channels
        spec = oiio.ImageSpec(self.width, self.height, len(channels),
                              _BIT_DEPTHS[self.bit_depth])
        spec.channelnames = channels
        spec.alpha_channel = -1 if self._encoder.alpha is None else self._encoder.alpha
        spec.x, spec.y = data_window[0], data_window[1]
        spec.full_x, spec.full_y, spec.full_width, spec.full_height = display_window
        for key, value in metadata.items():
            _set_attribute(spec, str(key), value, self.path)
        if compression:
            spec.attribute("compression", str(compression))
        if self._encoder.mode == "unassociated":
            spec.attribute("oiio:UnassociatedAlpha", 1)
        spec.attribute("oiio:ColorSpace", self.colorspace)
        spec.attribute("trinodes:ColorSpace", self.colorspace)
        return spec

    def _temp_path(self) -> str:
        """A temporary name beside the target; missing folders are made (like ``mkdir -p``)."""
        folder = os.path.dirname(os.path.abspath(self.path))
        if os.path.isdir(self.path):
            raise ImageIOError(f"{self.path}: is a folder, not an image file")
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as exc:
            raise ImageIOError(f"{self.path}: cannot make folder {folder}: "
                               f"{exc.strerror or exc}") from None
        return temp_name(self.path)

    def _open(self, spec):
        try:
            out = oiio.ImageOutput.create(self._temp)
            if out is None:
                raise ImageIOError(f"{self.path}: cannot write image: {_oiio_error()}")
            self._out = out
            if not out.open(self._temp, spec):
                raise ImageIOError(f"{self.path}: cannot write image: {_oiio_error(out)}")
        except BaseException:
            self.abort()
            raise

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()

    @property
    def rows_written(self) -> int:
        return self._row

    def write(self, strip: Image):
        """Write the next strip (an :class:`Image` with this writer's width and channels)."""
        if self._out is None:
            raise ImageIOError(f"{self.path}: writer is closed")
        try:
            rows = self._check_strip(strip)
            block = self._encoder.encode(strip.pixels, strip.colorspace)
            y0 = self._origin_y + self._row
            if not _write_block(self._out, y0, y0 + rows, block):
                raise ImageIOError(f"{self.path}: cannot write pixels: {_oiio_error(self._out)}")
            self._row += rows
        except BaseException:
            self.abort()
            raise

    def _check_strip(self, strip) -> int:
        width, rows = strip.size
        if tuple(strip.channels) != self.in_channels or width != self.width:
            raise ImageIOError(f"{self.path}: strip of {width} px, channels {strip.channels} "
                               f"does not match {self.width} px, channels {self.in_channels}")
        if self._row + rows > self.height:
            raise ImageIOError(f"{self.path}: strip goes past row {self.height}")
        return rows

    def close(self):
        """Finish the file and move it into place (every row must have been written)."""
        if self._out is None:
            return
        if self._row != self.height:
            self.abort()
            raise ImageIOError(f"{self.path}: only {self._row} of {self.height} rows written")
        try:
            out, self._out = self._out, None
            if not out.close():
                raise ImageIOError(f"{self.path}: cannot finish image: {_oiio_error(out)}")
            os.replace(self._temp, self.path)
        except OSError as exc:
            self.abort()
            raise ImageIOError(f"{self.path}: cannot move image into place: {exc}") from exc
        except BaseException:
            self.abort()
            raise

    def abort(self):
        """Drop the file being written: close it and remove the temporary file (idempotent)."""
        out, self._out = self._out, None
        if out is not None:
            try:
                out.close()
            except Exception:  # the write already failed; the removal below is what matters
                pass
        if os.path.exists(self._temp):
            os.remove(self._temp)


def write_image(image: Image, path, ctx, colorspace=None, bit_depth=None, compression=None,
                metadata=None):
    """Write an :class:`Image` to a file, atomically.

    Parameters
    ----------
    image
        The image (premultiplied colour in ``image.colorspace``).
    path
        Target file: ``.exr``, ``.tif``/``.tiff``, ``.png``, ``.jpg``/``.jpeg``, ``.dpx``.
    ctx
        The :class:`ColorContext`.
    colorspace
        Colour space to write; default: the working space for half/float, sRGB for integer
        depths, the image's own space for data images.
    bit_depth
        ``uint8``, ``uint16``, ``half`` or ``float``; default per format (:data:`FORMATS`).
    compression
        EXR (``zip``, ``piz``, ``dwaa:45``...) or TIFF (``zip``, ``lzw``...) compression.
    metadata
        Extra attributes (``{"trinodes:graph": json_text}``), over ``image.metadata``.

    Raises
    ------
    ImageIOError
        Unknown extension, unsupported bit depth or compression, or the write failed.
    ColorError
        Unknown colour space.

    Examples
    --------
    >>> import tempfile
    >>> ctx = ColorContext.from_sources(env={})
    >>> path = os.path.join(tempfile.mkdtemp(), "grey.png")
    >>> write_image(Image(np.full((2, 2, 3), 0.18), "ACEScg"), path, ctx)
    >>> read_image(path, ctx, to_working=False).pixels[0, 0].round(3).tolist()
    [0.463, 0.463, 0.463]
    """
    path = os.fspath(path)
    merged = {k: v for k, v in image.metadata.items() if _kept_attribute(k)}
    merged.update(metadata or {})
    width, height = image.size
    with StripWriter(path, ctx, width, height, image.channels, colorspace, bit_depth,
                     compression, merged, image.data_window, image.display_window,
                     image.colorspace) as writer:
        writer.write(image)
