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
- ``colorspace="auto"`` picks the source space from, in order: the ``trinodes:ColorSpace`` that
  :func:`write_image` stores in every format (:mod:`trinodes.color.tags`), the file's
  ``oiio:ColorSpace`` (mapped by ``ColorContext.map_interop_name``), the config's file rules
  (only a rule other than the Default rule counts), else the format default: float/half pixels
  are ``scene_linear``; integer pixels (8/16-bit PNG, JPEG, TIFF, DPX) are sRGB-encoded Rec.709
  (the config space ``srgb_rec709_scene`` / ``sRGB`` maps to; ColorError if the config has
  none). One warning (through ``warn``) tells when a tag is not in the config, or when the two
  tags disagree in a file trinodes did not write, and which won.
- Every read checks OpenImageIO's error state: a truncated or corrupt file (a JPEG that decodes
  with grey rows included) is an :class:`~trinodes.errors.ImageIOError` naming the file.
- Pixels with a NaN or infinite colour or alpha value are counted (one warning with the count)
  and, by ``nonfinite``, kept as stored (never colour converted), set to 0, or refused.
- The image's :class:`~trinodes.color.image.Origin` records the file, part, colour space and
  the pixel type of each channel.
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
- Each channel keeps the pixel type it was read with by default (EXR per channel; other
  formats hold one type); ``bit_depth`` sets colour and alpha, ``aov_bit_depth`` the other EXR
  channels; data channels (:func:`is_data_channel`) are never converted nor rounded.
- An image read from one part of a multi-part EXR, written as EXR, gets the other parts of
  that file copied bit for bit (``other_parts="keep"``), in their places, with their names.
- ``oiio:ColorSpace`` records the written space where OIIO can carry it (EXR
  ``colorInteropID``; PNG sRGB, gamma and linear Rec.709; DPX sRGB and linear; TIFF and JPEG
  sRGB), ``trinodes:ColorSpace`` always: as an attribute in EXR and PNG, packed with the other
  ``trinodes:*`` attributes in TIFF ``DocumentName``, JPEG EXIF ``ImageHistory`` and the DPX
  user data (:mod:`trinodes.color.tags`). Attributes describing the source's colour encoding
  (ICC profile, EXIF colour space, Photoshop colour data) are dropped when the colour space
  changes.
- A :class:`~trinodes.color.image.Mask` is written as a one-channel data file.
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

from trinodes.color import tags
from trinodes.color.apply import apply_processor
from trinodes.color.config import PINNED_CONFIG, ColorContext, resolve_config
from trinodes.color.image import Image, Mask, Origin
from trinodes.color.integrity import truncation
from trinodes.color.nonfinite import POLICIES, fix_nonfinite, has_nonfinite, keep_nonfinite, nonfinite_pixels
from trinodes.errors import ColorError, ImageIOError
from trinodes.files import temp_name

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
    "is_data_channel",
    "ImageWarning",
    "OTHER_PARTS",
]

_BIT_DEPTHS = {"uint8": oiio.UINT8, "uint16": oiio.UINT16, "half": oiio.HALF, "float": oiio.FLOAT}
_FLOAT_TYPES = (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)
# Pixel types an EXR channel may keep as read (data channels: uint32 ids too).
_EXR_CHANNEL_TYPES = {"half": oiio.HALF, "float": oiio.FLOAT, "uint": oiio.UINT32,
                      "uint32": oiio.UINT32}

#: ``write``'s ``other_parts``: copy the other parts of the multi-part EXR an image came from, or not.
OTHER_PARTS = ("keep", "drop")


class ImageWarning(UserWarning):
    """A file's tags or pixels need attention (tags that disagree, non-finite pixels); nodes
    report these as render warnings, direct callers get a Python warning of this class."""


def _python_warning(message: str) -> None:
    warnings.warn(message, ImageWarning, stacklevel=4)


_DATA_PREFIXES = ("id", "crypto")


def is_data_channel(name: str, data_channels=()) -> bool:
    """Whether channel ``name`` holds data that is never converted or rounded: depth (``Z``,
    ``depth.Z``), ids (``id*``), cryptomattes (``crypto*``, any case), or a channel (or layer)
    listed in ``data_channels``.

    Examples
    --------
    >>> [is_data_channel(n) for n in ("Z", "depth.Z", "CryptoObject00.R", "id", "N.x")]
    [True, True, True, True, False]
    >>> is_data_channel("N.x", ["N"])
    True
    """
    layer, _, last = name.rpartition(".")
    listed = set(data_channels or ())
    return (last == "Z" or name.lower().startswith(_DATA_PREFIXES) or name in listed
            or (bool(layer) and layer in listed))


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
# Attributes that describe the colour encoding of the pixels: dropped when a write changes it.
_ENCODING_PREFIXES = ("ICCProfile", "photoshop:", "Exif:ColorSpace", "Exif:Gamma",
                      "Exif:WhitePoint", "Exif:PrimaryChromaticities", "Exif:YCbCrCoefficients",
                      "Exif:TransferFunction", "Exif:InteroperabilityIndex")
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


def _has_error(obj) -> bool:
    flag = obj.has_error  # a property in OpenImageIO 3, a method before
    return bool(flag() if callable(flag) else flag)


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


def _channel_types(spec) -> list:
    """The pixel type name of each channel of the file (``half``, ``float``, ``uint8``...)."""
    formats = list(spec.channelformats) or [spec.format] * spec.nchannels
    return [str(t) for t in formats]


def _simple_value(value) -> bool:
    if isinstance(value, (str, int, float)):
        return True
    return (isinstance(value, tuple) and 0 < len(value) <= _MAX_TUPLE
            and all(isinstance(v, (int, float)) for v in value))


def _kept_attribute(name: str) -> bool:
    return name not in _DROPPED_KEYS and not name.startswith(_DROPPED_PREFIXES)


def _metadata(spec) -> dict:
    ours = tags.unpack(spec)
    kept = {p.name: p.value for p in spec.extra_attribs
            if _kept_attribute(p.name) and _simple_value(p.value)
            and not (ours and tags.is_carrier(p.name))}
    kept.update({k: v for k, v in ours.items() if _kept_attribute(k) and _simple_value(v)})
    return kept


def _from_oiio_tag(path, spec, ctx):
    return ctx.map_interop_name(spec.get_string_attribute("oiio:ColorSpace", ""))


def _from_trinodes_tag(path, spec, ctx):
    name = tags.unpack(spec).get("trinodes:ColorSpace", "")
    return ctx.resolve_space(name) if isinstance(name, str) and ctx.has_space(name) else None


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
_AUTO_RULES = (_from_trinodes_tag, _from_oiio_tag, _from_file_rules, _from_format)


def _written_by_trinodes(spec) -> bool:
    return spec.get_string_attribute("Software", "").startswith("trinodes")


def _dpx_linear(path, ctx, tagged, trinodes) -> bool:
    """Whether the tags agree as far as a DPX file can say: its header holds a transfer curve,
    no primaries, so OIIO reads any linear DPX (ours in ACEScg too) as linear Rec.709."""
    return (os.path.splitext(os.fspath(path))[1].lower() == ".dpx" and ctx.is_linear(trinodes)
            and tagged == ctx.map_interop_name("lin_rec709_scene"))


def _tag_warning(path, spec, ctx, space) -> str | None:
    """The one warning about a file's colour-space tags, or ``None`` when they agree."""
    tag = spec.get_string_attribute("oiio:ColorSpace", "")
    ours = tags.unpack(spec).get("trinodes:ColorSpace", "")
    tagged, trinodes = _from_oiio_tag(path, spec, ctx), _from_trinodes_tag(path, spec, ctx)
    if ours and trinodes is None:
        using = f"oiio:ColorSpace {tagged!r}" if tagged else repr(space)
        return f"trinodes:ColorSpace {ours!r} is not in config {ctx.config_name}; using {using}"
    if tag and tagged is None and trinodes is None:
        return f"colour space tag {tag!r} is not in config {ctx.config_name}; using {space!r}"
    # a file trinodes wrote records its space in trinodes:ColorSpace; its oiio:ColorSpace is
    # only what the format could hold
    if tagged and trinodes and tagged != trinodes and not _written_by_trinodes(spec) \
            and not _dpx_linear(path, ctx, tagged, trinodes):
        return (f"trinodes:ColorSpace {trinodes!r} and oiio:ColorSpace {tag!r} disagree; "
                f"using trinodes:ColorSpace {trinodes!r}")
    return None


def _source_space(path, spec, ctx, colorspace, warn) -> str:
    if colorspace != "auto":
        return ctx.resolve_space(colorspace, field="colorspace")
    space = next(space for rule in _AUTO_RULES if (space := rule(path, spec, ctx)))
    message = _tag_warning(path, spec, ctx, space)
    if message:
        warn(f"{path}: {message}")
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
    """Turns raw float32 file pixels into Image pixels: layout, association, colour, and the
    ``nonfinite`` choice on the colour and alpha channels (data channels stay as stored)."""

    def __init__(self, path, spec, ctx, colorspace, to_working, data, nonfinite, warn):
        self.ctx, self.path = ctx, path
        self.layout = _layout(spec)
        self.unassociated = (self.layout.alpha is not None
                             and spec.get_int_attribute("oiio:UnassociatedAlpha", 0) == 1)
        if nonfinite not in POLICIES:
            raise ImageIOError(f"{path}: nonfinite: expected one of {', '.join(POLICIES)}, "
                               f"got {nonfinite!r}")
        self.nonfinite = nonfinite
        self.nonfinite_count = 0
        self.colour = 3 if self.layout.alpha is None else 4
        if data:
            self.src = self.dst = _data_space(ctx)
        else:
            self.src = _source_space(path, spec, ctx, colorspace, warn)
            keep = not to_working or ctx.is_data(self.src)
            self.dst = self.src if keep else ctx.working_space

    def decode(self, raw) -> np.ndarray:
        source = list(self.layout.source)
        # ``raw`` is this reader's own array (fresh from OIIO): used as it is when its channels are
        # already in order, and converted in place below; no whole-frame copy
        px = np.ascontiguousarray(raw if source == list(range(raw.shape[-1])) else raw[..., source],
                                  dtype=np.float32)
        colour = px[..., :self.colour]
        # the whole (contiguous) array is quick to scan; the colour channels only if it has any
        bad = nonfinite_pixels(colour) if has_nonfinite(px) else None
        count = 0 if bad is None else int(np.count_nonzero(bad))
        if count:
            self.nonfinite_count += count
            if self.nonfinite == "error":
                raise ImageIOError(f"{self.path}: {count} non-finite (NaN or infinite) pixels "
                                   "(nonfinite: error)")
            if self.nonfinite == "black":
                px[..., :self.colour] = fix_nonfinite(colour)
        stored = px[bad] if count and self.nonfinite == "keep" else None
        a = None if self.layout.alpha is None else px[..., self.layout.alpha]
        if self.unassociated:
            rgb = px[..., :3] if self.src == self.dst else self.ctx.convert(px[..., :3],
                                                                            self.src, self.dst)
            px[..., :3] = rgb * a[..., None]
        elif self.src != self.dst and a is None and px.shape[-1] == 3:
            if not self.ctx.same_space(self.src, self.dst):
                apply_processor(self.ctx.processor(self.src, self.dst), px)
        elif self.src != self.dst:
            px[..., :3] = _convert_premultiplied(self.ctx, px[..., :3], a, self.src, self.dst)
        if stored is not None:  # non-finite pixels are kept as stored, never half-converted
            px[bad] = stored
        return px

    def nonfinite_warning(self) -> str | None:
        if not self.nonfinite_count:
            return None
        fixed = "; set to 0 (nonfinite: black)" if self.nonfinite == "black" else \
            "; kept as they are"
        return (f"{self.path}: {self.nonfinite_count} non-finite (NaN or infinite) "
                f"pixel{'s' if self.nonfinite_count != 1 else ''}{fixed}")


def _part_names(inp) -> list:
    names, index = [], 0
    while inp.seek_subimage(index, 0):
        names.append(inp.spec().get_string_attribute("oiio:subimagename", ""))
        index += 1
    inp.geterror()  # clear the error of seeking past the last part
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
        if _has_error(inp):
            raise ImageIOError(f"{path}: cannot read image: {_oiio_error(inp)}")
        parts = len(_part_names(inp))
        subimage = _seek_part(inp, path, part)
        spec = inp.spec()
        if spec.deep or spec.depth > 1:
            raise ImageIOError(f"{path}: deep and volume images are not supported")
    except BaseException:
        inp.close()
        raise
    return inp, subimage, spec, parts


def probe_image(path, part=None) -> tuple:
    """Open an image file's header (no pixels): ``(width, height, channel names)``, the names
    as the image read from it has them (grey replicated into ``R, G, B``, alpha fourth).

    Cheap checks of the rest of the file find a truncated JPEG, PNG, EXR or DPX file
    (:func:`trinodes.color.integrity.truncation`).

    Raises
    ------
    ImageIOError
        Missing or unreadable file (not an image, a corrupt header, a truncated file), unknown
        part, deep image.

    Examples
    --------
    >>> probe_image(os.path.join(os.path.dirname(__file__), "nope.exr"))
    Traceback (most recent call last):
    ...
    trinodes.errors.ImageIOError: ...nope.exr: no such image file
    """
    path = os.fspath(path)
    inp, _, spec, _ = _open_input(path, part)
    inp.close()
    problem = truncation(path)
    if problem:
        raise ImageIOError(f"{path}: {problem}")
    return spec.width, spec.height, _layout(spec).channels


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
    colorspace, part, to_working, nonfinite, warn
        As in :func:`read_image`.
    rows
        Rows per strip when iterating.
    data
        Read as data (no colour conversion, tagged with the config's data space).

    Attributes
    ----------
    path, width, height, channels, colorspace, source_colorspace, data_window, display_window,
    metadata, rows, origin
        ``colorspace`` is the space of the strips, ``source_colorspace`` that of the file;
        ``origin`` (an :class:`~trinodes.color.image.Origin`) goes with every strip.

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
                 data=False, nonfinite="keep", warn=None):
        if ctx is None and not data:
            raise ValueError("a ColorContext is needed unless data=True")
        self.path = os.fspath(path)
        self.rows = max(1, int(rows))
        self._warn = warn or _python_warning
        self._input, self._subimage, self._spec, parts = _open_input(self.path, part)
        try:
            self._decoder = _Decoder(self.path, self._spec, ctx or _pinned_context(), colorspace,
                                     to_working, data, nonfinite, self._warn)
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
        types = _channel_types(spec)
        self.origin = Origin(os.path.abspath(self.path), self._subimage, parts,
                             self.source_colorspace,
                             {name: types[i] for name, i in zip(self.channels,
                                                                self._decoder.layout.source, strict=False)},
                             spec.get_string_attribute("oiio:subimagename", ""))

    @property
    def nonfinite_count(self) -> int:
        """Non-finite pixels (a NaN or infinite colour or alpha value) read so far."""
        return self._decoder.nonfinite_count

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Close the file (idempotent); warns once about the non-finite pixels read."""
        if getattr(self, "_input", None) is not None:
            self._input.close()
            self._input = None
            message = self._decoder.nonfinite_warning() if hasattr(self, "_decoder") else None
            if message:
                self._warn(message)

    def _image(self, raw, y, rows) -> Image:
        x = self.data_window[0]
        return Image(self._decoder.decode(raw), self.colorspace, self.channels,
                     dict(self.metadata), (x, y, self.width, rows), self.display_window,
                     self.origin)

    def _check_open(self):
        if self._input is None:
            raise ImageIOError(f"{self.path}: reader is closed")

    def _checked(self, raw):
        """Pixels OIIO returned, unless it failed or reported a decode error (a truncated
        JPEG decodes with grey rows and only an error state to tell)."""
        if raw is None or _has_error(self._input):
            raise ImageIOError(f"{self.path}: cannot read pixels: {_oiio_error(self._input)}")
        return raw

    def read(self, row=0, rows=None) -> Image:
        """Rows ``row .. row + rows`` (from the top of the data window) as an Image strip."""
        self._check_open()
        rows = self.height - row if rows is None else min(rows, self.height - row)
        if row < 0 or rows <= 0:
            raise ImageIOError(f"{self.path}: rows {row}..{row + (rows or 0)} outside the image")
        y = self.data_window[1] + row
        raw = self._checked(self._input.read_scanlines(self._subimage, 0, y, y + rows, 0, 0,
                                                       self._spec.nchannels, oiio.FLOAT))
        return self._image(raw.reshape(rows, self.width, -1), y, rows)

    def read_all(self) -> Image:
        """The whole image (``read_image``, which also reads tiled files efficiently)."""
        self._check_open()
        raw = self._checked(self._input.read_image(self._subimage, 0, 0, self._spec.nchannels,
                                                   oiio.FLOAT))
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


def read_image(path, ctx, colorspace="auto", part=None, to_working=True, nonfinite="keep",
               warn=None) -> Image:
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
    nonfinite
        Pixels with a NaN or infinite colour or alpha value: ``keep`` (as stored, never
        converted), ``black`` (those values set to 0, as ``oiiotool --fixnan black``) or
        ``error``. Either way their number is reported once through ``warn``.
    warn
        Called with each warning's text (tags that disagree, non-finite pixels); default: a
        Python :class:`ImageWarning`.

    Raises
    ------
    ImageIOError
        Missing, unreadable, truncated or corrupt file (any decode error OpenImageIO reports),
        unknown part, non-finite pixels with ``nonfinite="error"`` (message names the path).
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
    with StripReader(path, ctx, colorspace, part=part, to_working=to_working,
                     nonfinite=nonfinite, warn=warn) as reader:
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
    if ctx.is_data(source) or ctx.is_display(source):  # display-referred: already for the file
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
        if len(channels) < 3:  # a mask, or a data image without colour (light weights): as is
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
        # non-finite pixels are written as they are, never half-converted
        if self.mode == "unassociated":
            a = px[..., self.alpha]
            px[..., :3] = keep_nonfinite(px[..., :3], lambda rgb: self.ctx.convert(
                _unpremultiply(rgb, a), src, self.dst))
        elif self.src_differs(src):
            a = None if self.alpha is None else px[..., self.alpha]
            px[..., :3] = keep_nonfinite(px[..., :3], lambda rgb: _convert_premultiplied(
                self.ctx, rgb, a, src, self.dst))
        return px

    def src_differs(self, src) -> bool:
        return self.ctx.resolve_space(src) != self.dst


def _write_block(out, y0, y1, pixels) -> bool:
    """Write rows ``y0 .. y1`` (file coordinates); a seam for tests."""
    return out.write_scanlines(y0, y1, 0, pixels)


def _channel_bit_depths(fmt, channels, bit_depth, aov_bit_depth, data_channels, origin) -> list:
    """The pixel type of each written channel (see :func:`write_image`): the first three are
    colour, ``A`` alpha, a lone channel a mask (data)."""
    kept = dict(origin.formats) if origin is not None else {}
    per_channel = fmt.name == "OpenEXR"

    def own(name, allowed):
        depth = kept.get(name)
        return depth if depth in allowed else None

    if len(channels) < 3:  # a mask: data, float unless asked
        return [bit_depth or (own(channels[0], _EXR_CHANNEL_TYPES) if per_channel else None)
                or ("float" if per_channel else fmt.bit_depths[0])]
    colour = own(channels[0], fmt.bit_depths) or fmt.bit_depths[0]
    depths = []
    for i, name in enumerate(channels):
        if i < 3 or name == "A":
            depth = bit_depth or (own(name, fmt.bit_depths) if per_channel else None) or colour
        elif not per_channel:  # one pixel type for the whole file
            depth = bit_depth or colour
        elif is_data_channel(name, data_channels):
            depth = own(name, _EXR_CHANNEL_TYPES) or "float"
        else:
            depth = aov_bit_depth or own(name, fmt.bit_depths) or bit_depth or colour
        depths.append(depth)
    data = [n for n in channels[3:] if n != "A" and is_data_channel(n, data_channels)]
    if data and not per_channel and "float" in fmt.bit_depths:
        # one pixel type for the file (TIFF): a data channel is never rounded, so it is float
        depths = ["float"] * len(channels)
    return depths


def _type(depth):
    return _BIT_DEPTHS.get(depth) or _EXR_CHANNEL_TYPES[depth]


def _other_parts(path, origin, other_parts, fmt):
    """``(index, spec)`` of the other parts of the multi-part EXR ``origin`` came from, to copy."""
    if other_parts == "drop" or origin is None or origin.parts < 2 or fmt.name != "OpenEXR":
        return []
    inp = oiio.ImageInput.open(origin.path)
    if inp is None:
        raise ImageIOError(f"{path}: cannot read the other parts of {origin.path}: "
                           f"{_oiio_error()}")
    try:
        specs = []
        for index in range(origin.parts):
            if index == origin.part:
                continue
            if not inp.seek_subimage(index, 0):
                raise ImageIOError(f"{path}: {origin.path} has changed: no part {index}")
            spec = inp.spec()
            if spec.deep:
                raise ImageIOError(f"{path}: part {index} of {origin.path} is deep and cannot "
                                   "be copied; set other_parts to drop")
            specs.append((index, oiio.ImageSpec(spec)))
        return specs
    finally:
        inp.close()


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
        Channel names of the strips (the Image channels; one name for a mask).
    colorspace, bit_depth, compression, metadata, aov_bit_depth, data_channels, other_parts
        As in :func:`write_image`; ``metadata`` is written as given (plus the colour tags).
    data_window, display_window
        ``(x, y, w, h)``; the data window defaults to ``(0, 0, width, height)``.
    source_colorspace
        Colour space of the strips, used to pick the default ``colorspace`` (default: working).
    origin
        The :class:`~trinodes.color.image.Origin` of the strips: channel types to keep, the
        other parts to copy.
    warn
        Called with a warning's text (other parts a format cannot hold); default: a Python
        :class:`ImageWarning`.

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
                 display_window=None, source_colorspace=None, aov_bit_depth=None,
                 data_channels=(), origin=None, other_parts="keep", warn=None):
        self.path = os.fspath(path)
        self.format = _file_format(self.path)
        if bit_depth is not None:
            _bit_depth(self.path, self.format, bit_depth)
        if aov_bit_depth is not None:
            _bit_depth(self.path, self.format, aov_bit_depth)
        if other_parts not in OTHER_PARTS:
            raise ImageIOError(f"{self.path}: other_parts: expected one of "
                               f"{', '.join(OTHER_PARTS)}, got {other_parts!r}")
        _check_compression(self.path, self.format, compression)
        self.in_channels = tuple(channels)
        mask = len(self.in_channels) < 3
        source = source_colorspace or (_data_space(ctx) if mask else ctx.working_space)
        self._encoder = _Encoder(ctx, self.format, self.in_channels, None)
        self.bit_depths = _channel_bit_depths(self.format, self._encoder.channels, bit_depth,
                                              aov_bit_depth, data_channels, origin)
        self.bit_depth = self.bit_depths[0]
        if mask:
            self.colorspace = _data_space(ctx)
        else:
            self.colorspace = (ctx.resolve_space(colorspace, field="colorspace") if colorspace
                               else _default_space(ctx, self.bit_depth, source))
        self._encoder.dst = self.colorspace
        self.width, self.height = int(width), int(height)
        self._origin = origin
        self._others = _other_parts(self.path, origin, other_parts, self.format)
        if other_parts == "keep" and origin is not None and origin.parts > 1 and not self._others:
            (warn or _python_warning)(
                f"{self.path}: {self.format.name} holds one part: the other {origin.parts - 1} "
                f"of {origin.path} are not written (other_parts: drop says so quietly)")
        data_window = tuple(data_window or (0, 0, self.width, self.height))
        spec = self._spec(data_window, tuple(display_window or data_window), compression,
                          self._kept_metadata(ctx, metadata or {}))
        self._origin_y = data_window[1]
        self._row = 0
        self._temp = self._temp_path()
        self._out = None
        self._open(spec)

    def _kept_metadata(self, ctx, metadata) -> dict:
        """``metadata`` less what describes the source's colour encoding, once that changes."""
        source = self._origin.colorspace if self._origin is not None else None
        if source is None or ctx.same_space(source, self.colorspace):
            return dict(metadata)
        return {k: v for k, v in metadata.items() if not str(k).startswith(_ENCODING_PREFIXES)}

    def _spec(self, data_window, display_window, compression, metadata):
        channels = self._encoder.channels
        types = [_type(d) for d in self.bit_depths]
        widest = oiio.FLOAT if oiio.FLOAT in types else types[0]
        spec = oiio.ImageSpec(self.width, self.height, len(channels), widest)
        if len(set(self.bit_depths)) > 1:
            spec.channelformats = tuple(oiio.TypeDesc(t) for t in types)
        spec.channelnames = channels
        spec.alpha_channel = -1 if self._encoder.alpha is None else self._encoder.alpha
        if "Z" in channels:
            spec.z_channel = channels.index("Z")
        spec.x, spec.y = data_window[0], data_window[1]
        spec.full_x, spec.full_y, spec.full_width, spec.full_height = display_window
        attributes = dict(metadata)
        attributes["trinodes:ColorSpace"] = self.colorspace
        if self._others and self._origin.part_name and "oiio:subimagename" not in attributes:
            attributes["oiio:subimagename"] = self._origin.part_name
        self._attributes = attributes
        ext = os.path.splitext(self.path)[1]
        for key, value in tags.carry(ext, attributes).items():
            _set_attribute(spec, str(key), value, self.path)
        if compression:
            spec.attribute("compression", str(compression))
        if self._encoder.mode == "unassociated":
            spec.attribute("oiio:UnassociatedAlpha", 1)
        spec.attribute("oiio:ColorSpace", self.colorspace)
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
            if not self._others:
                if not out.open(self._temp, spec):
                    raise ImageIOError(f"{self.path}: cannot write image: {_oiio_error(out)}")
                return
            ours = self._origin.part
            specs = [s for _, s in self._others]
            specs.insert(sum(1 for i, _ in self._others if i < ours), spec)
            if not out.supports("multiimage") or not out.open(self._temp, tuple(specs)):
                raise ImageIOError(f"{self.path}: cannot write a multi-part file: "
                                   f"{_oiio_error(out)}")
            self._spec_ours = spec
            self._copied = 0
            self._copy_parts(lambda index: index < ours, first=True)
            if self._copied:
                self._append(spec)
        except BaseException:
            self.abort()
            raise

    def _append(self, spec):
        if not self._out.open(self._temp, spec, "AppendSubimage"):
            raise ImageIOError(f"{self.path}: cannot write a part: {_oiio_error(self._out)}")

    def _copy_parts(self, which, first=False):
        """Copy the other parts chosen by ``which(index)`` from the origin file, bit for bit."""
        inp = oiio.ImageInput.open(self._origin.path)
        if inp is None:
            raise ImageIOError(f"{self.path}: cannot read {self._origin.path}: {_oiio_error()}")
        try:
            for index, spec in self._others:
                if not which(index):
                    continue
                if not (first and self._copied == 0):
                    self._append(spec)
                pixels = inp.read_image(index, 0, 0, spec.nchannels, oiio.UNKNOWN)
                if pixels is None or _has_error(inp):
                    raise ImageIOError(f"{self.path}: cannot read part {index} of "
                                       f"{self._origin.path}: {_oiio_error(inp)}")
                if not self._out.write_image(pixels):
                    raise ImageIOError(f"{self.path}: cannot write part {index}: "
                                       f"{_oiio_error(self._out)}")
                self._copied += 1
        finally:
            inp.close()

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

    def write(self, strip):
        """Write the next strip (an :class:`Image` with this writer's width and channels, or a
        :class:`~trinodes.color.image.Mask` for a one-channel writer)."""
        if self._out is None:
            raise ImageIOError(f"{self.path}: writer is closed")
        try:
            pixels, space, channels = _strip_values(strip, self.colorspace)
            rows = self._check_strip(pixels, channels or self.in_channels)
            # in bands of rows: the encoded (selected, converted) copy and OIIO's conversion to
            # the file's pixel type hold one band at a time, not a whole frame
            band = max(1, _WRITE_BAND_PIXELS // max(1, self.width))
            for r in range(0, rows, band):
                n = min(band, rows - r)
                block = self._encoder.encode(pixels[r:r + n], space)
                y0 = self._origin_y + self._row
                if not _write_block(self._out, y0, y0 + n, block):
                    raise ImageIOError(f"{self.path}: cannot write pixels: "
                                       f"{_oiio_error(self._out)}")
                self._row += n
        except BaseException:
            self.abort()
            raise

    def _check_strip(self, pixels, channels) -> int:
        rows, width = pixels.shape[:2]
        if tuple(channels) != self.in_channels or width != self.width:
            raise ImageIOError(f"{self.path}: strip of {width} px, channels {channels} "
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
            if self._others:
                self._copy_parts(lambda index: index > self._origin.part)
            out, self._out = self._out, None
            if not out.close():
                raise ImageIOError(f"{self.path}: cannot finish image: {_oiio_error(out)}")
            if self.format.name == "DPX":
                tags.add_dpx_user_data(self._temp, self._attributes, os.path.basename(self.path))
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


def _strip_values(strip, data_space):
    """``(pixels (H, W, C), colour space, channel names)`` of an Image or a Mask strip."""
    if isinstance(strip, Image):
        return strip.pixels, strip.colorspace, strip.channels
    values = np.asarray(strip.values, np.float32)[..., None]
    return values, data_space, None


#: Pixels in one band of :meth:`StripWriter.write` (12 MiB of float32 RGB).
_WRITE_BAND_PIXELS = 1 << 20


def write_image(image, path, ctx, colorspace=None, bit_depth=None, compression=None,
                metadata=None, aov_bit_depth=None, data_channels=(), other_parts="keep",
                channel_name="Y"):
    """Write an :class:`Image` (or a :class:`~trinodes.color.image.Mask`) to a file, atomically.

    Parameters
    ----------
    image
        The image (premultiplied colour in ``image.colorspace``), or a mask: a one-channel
        file (channel ``channel_name``) of data, never colour converted.
    path
        Target file: ``.exr``, ``.tif``/``.tiff``, ``.png``, ``.jpg``/``.jpeg``, ``.dpx``.
    ctx
        The :class:`ColorContext`.
    colorspace
        Colour space to write; default: the working space for half/float, sRGB for integer
        depths, the image's own space for data images.
    bit_depth
        ``uint8``, ``uint16``, ``half`` or ``float`` for the colour and alpha channels; default
        (``None``): each channel keeps the pixel type it was read with where the format stores
        it (EXR: per channel), else the format's default (:data:`FORMATS`).
    compression
        EXR (``zip``, ``piz``, ``dwaa:45``...) or TIFF (``zip``, ``lzw``...) compression.
    metadata
        Extra attributes (``{"trinodes:graph": json_text}``), over ``image.metadata``.
    aov_bit_depth
        Pixel type of the extra channels of an EXR (default: each keeps its own, else
        ``bit_depth``). Data channels (:func:`is_data_channel`: ``Z``, ``id*``, ``crypto*``,
        ``data_channels``) keep their type whatever is asked (float when unknown): their
        values are never converted nor rounded.
    other_parts
        ``keep``: an image read from one part of a multi-part EXR, written as EXR, gets the
        file's other parts copied bit for bit (names and attributes too); ``drop``.
    channel_name
        The channel of a mask file.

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
    if isinstance(image, Mask):
        width, height = image.size
        with StripWriter(path, ctx, width, height, (channel_name,), None, bit_depth,
                         compression, dict(metadata or {})) as writer:
            writer.write(image)
        return
    merged = {k: v for k, v in image.metadata.items() if _kept_attribute(k)}
    merged.update(metadata or {})
    width, height = image.size
    with StripWriter(path, ctx, width, height, image.channels, colorspace, bit_depth,
                     compression, merged, image.data_window, image.display_window,
                     image.colorspace, aov_bit_depth, data_channels, image.origin,
                     other_parts) as writer:
        writer.write(image)
