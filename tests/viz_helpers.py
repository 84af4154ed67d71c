"""Helpers shared by the picture tests."""

import argparse
import os

import numpy as np
import OpenImageIO as oiio

from trinodes.viz.sheet import _layout

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def read_png(path):
    """``(spec, pixels)`` of a PNG file, checking that it is one."""
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        assert inp.format_name() == "png"
        spec = inp.spec()
        pixels = inp.read_image(0, 0, 0, spec.nchannels, "uint8")
    finally:
        inp.close()
    return spec, np.asarray(pixels)


def assert_picture(path, size):
    """A 3-channel PNG of ``size = (width, height)`` whose pixels are not blank; its pixels."""
    spec, pixels = read_png(path)
    assert (spec.width, spec.height) == tuple(size)
    assert spec.nchannels == 3
    assert pixels.reshape(-1, 3).std(axis=0).min() > 10  # not blank
    return pixels


def flat(height, width, rgb):
    """A flat colour image, ``(height, width, 3)`` float32."""
    return np.broadcast_to(np.asarray(rgb, np.float32), (height, width, 3)).copy()


def tile_box(sheet_tiles, index, title=None):
    """The layout of a contact sheet of ``sheet_tiles`` and where tile ``index`` lands."""
    layout = _layout(sheet_tiles, None, title)
    x, y, cell_width = layout.cell(index)
    x += (cell_width - sheet_tiles[index].shape[1]) // 2
    return layout, x, y


def command_args(add_args, *argv):
    """The parsed ``argv`` of a picture command whose parser ``add_args`` fills, with the shared
    options (``--ocio``, ``--ocio-context``, ``--debug``) at their defaults."""
    parser = argparse.ArgumentParser()
    add_args(parser)
    args = parser.parse_args(list(argv))
    args.ocio, args.ocio_context, args.debug = None, [], False
    return args
