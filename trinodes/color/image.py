"""
Image and mask values
=====================

The values that flow on image and mask edges of a graph.

Public API: :class:`Image`, :class:`Mask`, :class:`Origin`.

Conventions
-----------
- ``pixels`` is a C-contiguous ``float32`` array of shape ``(H, W, C)``; the first three channels
  are the colour channels (``R``, ``G``, ``B``), an ``A`` channel is alpha, every other channel is
  an *extra* channel (AOVs, depth) that colour nodes pass through untouched. An image of fewer
  than three channels is a data image (the light weights ``w0, w1`` of ``fit_illuminants``):
  it has no colour, and colour nodes refuse it.
- Colour on edges is *premultiplied* (associated) by alpha, as in EXR and Nuke.
- ``colorspace`` is the resolved name of the OCIO colour space the colour channels are in.
- ``origin`` says which file (and part of it) an image was read from, in which colour space,
  with which pixel type per channel: what ``write`` needs to keep the file's channel types and
  its other parts. Nodes that make new pixels from an image keep it (``with_rgb``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["Image", "Mask", "Origin"]


@dataclass(frozen=True)
class Origin:
    """The file an image was read from.

    Attributes
    ----------
    path
        Absolute path of the file.
    part, parts
        Index of the part (subimage) read, and how many parts the file has.
    colorspace
        Colour space of the file's colour channels.
    formats
        ``{channel: pixel type}`` (``"half"``, ``"float"``, ``"uint8"``...) of the file's
        channels, by the image's channel names.
    part_name
        Name of the part (``oiio:subimagename``), or ``""``.

    Examples
    --------
    >>> Origin("/plates/a.exr", 0, 2, "ACEScg", {"R": "half"}).formats["R"]
    'half'
    """

    path: str
    part: int = 0
    parts: int = 1
    colorspace: str | None = None
    formats: dict = field(default_factory=dict)
    part_name: str = ""


@dataclass(eq=False)
class Image:
    """An image on a graph edge.

    Parameters
    ----------
    pixels
        ``(H, W, C)`` float32 array, ``C >= 3``; colour premultiplied by alpha.
    colorspace
        Resolved name of the OCIO colour space of the colour channels.
    channels
        Channel names, one per channel; defaults to ``R, G, B[, A]`` and ``C4, C5, ...``.
    metadata
        Free-form metadata (OIIO attributes) carried to the output file.
    data_window, display_window
        ``(x, y, width, height)`` of the pixels and of the display frame (EXR windows).
    origin
        The :class:`Origin` of an image read from a file, else ``None``.

    Examples
    --------
    >>> img = Image(np.zeros((2, 3, 4), np.float32), "ACEScg")
    >>> img.channels, img.alpha_index, img.size
    (('R', 'G', 'B', 'A'), 3, (3, 2))
    """

    pixels: np.ndarray
    colorspace: str
    channels: tuple = ()
    metadata: dict = field(default_factory=dict)
    data_window: tuple | None = None
    display_window: tuple | None = None
    origin: Origin | None = None

    def __post_init__(self):
        px = np.asarray(self.pixels)
        if px.ndim == 2:
            px = px[:, :, None]
        if px.ndim != 3 or px.shape[2] < 1:
            raise ValueError(f"an image needs an (H, W, C) array, got shape {px.shape}")
        self.pixels = np.ascontiguousarray(px, dtype=np.float32)
        if not self.channels and px.shape[2] < 3:
            self.channels = tuple(f"C{i}" for i in range(px.shape[2]))
        if not self.channels:
            names = ["R", "G", "B", "A"][: px.shape[2]]
            names += [f"C{i}" for i in range(len(names), px.shape[2])]
            self.channels = tuple(names)
        self.channels = tuple(self.channels)
        if len(self.channels) != px.shape[2]:
            raise ValueError(f"{len(self.channels)} channel names for {px.shape[2]} channels")
        h, w = px.shape[:2]
        if self.data_window is None:
            self.data_window = (0, 0, w, h)
        if self.display_window is None:
            self.display_window = self.data_window

    @property
    def size(self) -> tuple:
        """``(width, height)`` in pixels."""
        return (self.pixels.shape[1], self.pixels.shape[0])

    @property
    def alpha_index(self) -> int | None:
        """Index of the ``A`` channel, or ``None``."""
        return self.channels.index("A") if "A" in self.channels else None

    @property
    def has_alpha(self) -> bool:
        return self.alpha_index is not None

    @property
    def rgb(self) -> np.ndarray:
        """View of the colour channels, ``(H, W, 3)``."""
        return self.pixels[:, :, :3]

    @property
    def alpha(self) -> np.ndarray | None:
        """View of the alpha channel, ``(H, W)``, or ``None``."""
        i = self.alpha_index
        return None if i is None else self.pixels[:, :, i]

    def with_rgb(self, rgb: np.ndarray, colorspace: str | None = None) -> "Image":
        """A new image with the colour channels replaced (other channels copied).

        An RGB-only image takes a float32 C-contiguous ``rgb`` as it is (no copy): images are
        never changed in place, so sharing memory is safe."""
        if len(self.channels) == 3 and np.shape(rgb) == self.pixels.shape:
            px = np.ascontiguousarray(rgb, dtype=np.float32)
        else:
            px = self.pixels.copy()
            px[:, :, :3] = rgb
        return replace(self, pixels=px, colorspace=colorspace or self.colorspace,
                       metadata=dict(self.metadata))

    def with_pixels(self, pixels: np.ndarray, colorspace: str | None = None) -> "Image":
        """A new image with all pixels replaced (same channel layout)."""
        return replace(self, pixels=pixels, colorspace=colorspace or self.colorspace,
                       metadata=dict(self.metadata))


@dataclass(eq=False)
class Mask:
    """A one-channel mask on a graph edge: ``(H, W)`` float32, usually in ``[0, 1]``.

    Examples
    --------
    >>> Mask(np.ones((4, 5))).size
    (5, 4)
    """

    values: np.ndarray

    def __post_init__(self):
        v = np.asarray(self.values)
        if v.ndim == 3 and v.shape[2] == 1:
            v = v[:, :, 0]
        if v.ndim != 2:
            raise ValueError(f"a mask needs an (H, W) array, got shape {v.shape}")
        self.values = np.ascontiguousarray(v, dtype=np.float32)

    @property
    def size(self) -> tuple:
        return (self.values.shape[1], self.values.shape[0])
