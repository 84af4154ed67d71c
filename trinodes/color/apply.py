"""
Applying OCIO CPU processors to pixel arrays
============================================

Every OCIO processor the project runs on pixels goes through :func:`apply_processor`: float32
``(..., 3)`` colour, split into contiguous blocks across the thread budget (OCIO releases the GIL
while it applies), each block handed to OCIO through ``PackedImageDesc`` as rows of
:data:`LINE_PIXELS` pixels.

Public API: :func:`apply_processor`, :data:`LINE_PIXELS`.
"""

from __future__ import annotations

import numpy as np
import PyOpenColorIO as ocio

from ..threads import parallel_rows

__all__ = ["apply_processor", "LINE_PIXELS"]

#: Pixels per row of the image geometry handed to OCIO: OCIO converts one row at a time through a
#: scratch buffer, so a whole block passed as a single row runs about 3x slower.
LINE_PIXELS = 2048


def apply_processor(processor, rgb, threads=None, out=None) -> np.ndarray:
    """Apply an OCIO CPU processor to C-contiguous float32 ``(..., 3)`` colour.

    In place, or from ``rgb`` into ``out`` (same shape; ``rgb`` is then left as it is). Pixels are
    split in blocks across ``threads`` (default: the thread budget), each handed to OCIO as rows of
    :data:`LINE_PIXELS` pixels. Returns the array written.

    Examples
    --------
    >>> proc = ocio.Config.CreateRaw().getProcessor(
    ...     ocio.MatrixTransform.Scale([2.0, 2.0, 2.0, 1.0])).getDefaultCPUProcessor()
    >>> apply_processor(proc, np.ones((3, 3), np.float32))[0].tolist()
    [2.0, 2.0, 2.0]
    """
    dst = rgb if out is None else out
    src_flat, dst_flat = rgb.reshape(-1, 3), dst.reshape(-1, 3)
    base = src_flat.ctypes.data

    def block(part):  # a contiguous block of src_flat: the same rows of dst_flat
        lo = (part.ctypes.data - base) // src_flat.strides[0]
        _apply_rows(processor, part, None if out is None else dst_flat[lo:lo + part.shape[0]])

    if src_flat.shape[0]:
        parallel_rows(block, src_flat, threads)
    return dst


def _apply_rows(processor, src, dst=None):
    """One contiguous block of pixels (into ``dst``, or in place), as full rows of LINE_PIXELS
    and a last short row."""
    full = src.shape[0] // LINE_PIXELS * LINE_PIXELS
    parts = ((0, full, LINE_PIXELS, full // LINE_PIXELS),
             (full, src.shape[0], src.shape[0] - full, 1))
    for a, b, width, height in parts:
        if b <= a:
            continue
        descs = [ocio.PackedImageDesc(x[a:b], width, height, 3) for x in (src, dst)
                 if x is not None]
        processor.apply(*descs)
