"""Writing and reading the small image files tests feed to ``read`` nodes (through OIIO).

Public API: :func:`write_image`, :func:`read_image`.
"""

import numpy as np
import OpenImageIO as oiio

__all__ = ["write_image", "read_image"]


def write_image(path, pixels, channels=None, fmt=oiio.FLOAT):
    """Write ``(H, W)`` or ``(H, W, C)`` pixels; ``channels`` names them (``"A"`` is alpha).
    Values are written as given (uint8 codes to a ``UINT8`` file stay codes). Returns the path
    as a string."""
    pixels = np.asarray(pixels)
    if pixels.dtype == np.float64:
        pixels = pixels.astype(np.float32)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], pixels.shape[2], fmt)
    if channels:
        spec.channelnames = channels
        if "A" in channels:
            spec.alpha_channel = channels.index("A")
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(), np.ascontiguousarray(pixels))
    assert buf.write(str(path), fmt), buf.geterror()
    return str(path)


def read_image(path, channels=None) -> np.ndarray:
    """All channels (or the first ``channels``) of an image file as float32 ``(H, W, C)``."""
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        n = channels or inp.spec().nchannels
        return inp.read_image(0, 0, 0, n, oiio.FLOAT)
    finally:
        inp.close()
