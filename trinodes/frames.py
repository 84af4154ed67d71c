"""
Frame patterns and frame ranges
===============================

File paths of image sequences name their frame with a *frame pattern*, as in Nuke: each ``#`` or
``@`` stands for one digit (``plate.####.exr`` is ``plate.1001.exr``; ``plate.#.exr`` is
``plate.7.exr`` and ``plate.1001.exr``), and printf's ``%04d`` (four digits) or ``%d`` (no
padding) work too. This is *not* oiiotool's convention, where one ``#`` means four digits. A
negative frame is padded like printf's ``%04d`` (the sign counts: ``####`` gives ``-001``).

Frame ranges are written as on Nuke's and most render managers' command lines: ``1001-1100``,
``1001-1100x2`` (every second frame), ``1,5,10-20`` (a list of items), or a single frame.

Both go through `fileseq <https://github.com/justinfx/fileseq>`_, the VFX pipelines' library: a
token's width is ``fileseq.getPaddingNum`` in its ``PAD_STYLE_HASH1`` style (one digit per ``#``),
range items are ``fileseq.FrameSet`` ranges and :func:`format_frames` is
``FrameSet.framesToFrameRange``. Two things stay here because fileseq does not express them:
fileseq's ``FileSequence`` takes one frame token, in the file name, while a path here may hold
several (``v##/plate.####.exr``, all the same frame), so tokens are found and replaced here; and
fileseq's ranges accept more than this syntax (descending ``1010-1001``, ``y`` and ``:`` steps), so
each item is checked against it first, with a located message, before fileseq reads it.

Public API: :func:`has_frame_pattern`, :func:`expand_frame`, :func:`frame_path`,
:func:`scan_frames`, :func:`parse_frames`, :func:`format_frames`, :data:`MAX_FRAMES`.
"""

from __future__ import annotations

import glob
import re

from .errors import ImageIOError, Issue, ValidationError

__all__ = ["has_frame_pattern", "expand_frame", "frame_path", "scan_frames", "parse_frames",
           "format_frames", "MAX_FRAMES"]

#: A frame token: a run of ``#``, a run of ``@``, or printf's ``%d`` / ``%0Nd``.
_TOKEN = re.compile(r"#+|@+|%(0?\d*)d")
#: One item of a range in this syntax (a subset of fileseq's).
_ITEM = re.compile(r"^(-?\d+)(?:-(-?\d+)(?:x(\d+))?)?$")

#: The most frames one range may hold (a typo like ``1-100000000`` is an error, not a hang).
MAX_FRAMES = 1_000_000


def _fileseq():
    # function-level: fileseq's parser costs ~70 ms to import, and a render of still images
    # (no frame token, no range) needs none of it
    import fileseq

    return fileseq


def _width(match) -> int:
    """Digits a token pads to: one per ``#``/``@``, N for ``%0Nd``, none for ``%d``."""
    fileseq = _fileseq()
    return fileseq.getPaddingNum(match.group(0), pad_style=fileseq.PAD_STYLE_HASH1)


def has_frame_pattern(path) -> bool:
    """Whether ``path`` names its frame with ``#``, ``@`` or ``%d`` tokens.

    Examples
    --------
    >>> [has_frame_pattern(p) for p in ("plate.####.exr", "plate.%04d.exr", "a.exr")]
    [True, True, False]
    """
    return isinstance(path, str) and _TOKEN.search(path) is not None


def expand_frame(path: str, frame: int) -> str:
    """``path`` with every frame token replaced by ``frame``, zero-padded to the token's width.

    Examples
    --------
    >>> expand_frame("plate.####.exr", 1001), expand_frame("plate.@@@.exr", 7)
    ('plate.1001.exr', 'plate.007.exr')
    >>> [expand_frame(p, 12) for p in ("plate.%04d.exr", "plate.%d.exr", "p.#.exr")]
    ['plate.0012.exr', 'plate.12.exr', 'p.12.exr']
    """
    frame = int(frame)
    return _TOKEN.sub(lambda m: f"{frame:0{_width(m)}d}", path)


def frame_path(path: str, frame: int | None, field: str = "path") -> str:
    """The file of ``frame`` for a path that may be a pattern (a plain path is returned as is).

    Raises
    ------
    ImageIOError
        ``path`` is a pattern but ``frame`` is None; the message names the path and the frames
        found on disk.

    Examples
    --------
    >>> frame_path("plate.####.exr", 1001), frame_path("still.exr", None)
    ('plate.1001.exr', 'still.exr')
    """
    if not has_frame_pattern(path):
        return path
    if frame is None:
        found = scan_frames(path)
        hint = f" (frames on disk: {format_frames(found)})" if found else ""
        raise ImageIOError(f"{path}: {field} is a frame pattern but no frame is set; render "
                           f"with --frames{hint}")
    return expand_frame(path, frame)


def scan_frames(path: str) -> list:
    """Frame numbers of the files on disk that match the pattern ``path``, sorted.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> for f in (1001, 1002, 1004):
    ...     _ = (d / f"plate.{f}.exr").write_text("")
    >>> scan_frames(str(d / "plate.####.exr"))
    [1001, 1002, 1004]
    """
    parts, last = [], 0
    for m in _TOKEN.finditer(path):
        parts.append((path[last:m.start()], _width(m)))
        last = m.end()
    if not parts:
        return []
    tail = path[last:]
    regex = "".join(re.escape(text) + (r"(-?\d{%d,})" % max(width, 1)) for text, width in parts)
    matcher = re.compile(regex + re.escape(tail) + "$")
    wildcard = "".join(glob.escape(text) + "*" for text, _ in parts) + glob.escape(tail)
    frames = set()
    for name in glob.glob(wildcard):
        m = matcher.match(name)
        frame = int(m.group(1)) if m else None
        if m and len({int(g) for g in m.groups()}) == 1 and expand_frame(path, frame) == name:
            frames.add(frame)
    return sorted(frames)


def _item_frames(item: str, where: str):
    m = _ITEM.match(item)
    if m is None:
        raise ValidationError([Issue(where, f"{item!r} is not a frame, START-END or "
                                     f"START-ENDxSTEP (e.g. 1001-1100x2)")])
    start = int(m.group(1))
    end = int(m.group(2)) if m.group(2) is not None else start
    step = int(m.group(3)) if m.group(3) is not None else 1
    if end < start:
        raise ValidationError([Issue(where, f"{item!r} ends before it starts")])
    if step < 1:
        raise ValidationError([Issue(where, f"{item!r} has a step below 1")])
    if (end - start) // step + 1 > MAX_FRAMES:
        raise ValidationError([Issue(where, f"{item!r} holds more than {MAX_FRAMES} frames")])
    return _fileseq().FrameSet(item)


def parse_frames(text, where: str = "--frames") -> list:
    """The frames of a range text, sorted, each once.

    Parameters
    ----------
    text : str
        Comma-separated items, each a frame ``N``, a range ``A-B`` or a stepped range ``A-BxS``.
    where : str
        Where the text came from, for the error message (``--frames``, a parameter location).

    Raises
    ------
    ValidationError
        The text is empty or an item does not parse; one issue at ``where`` naming the item.

    Examples
    --------
    >>> parse_frames("1001-1005"), parse_frames("1001-1010x3"), parse_frames("1,5,10-12")
    ([1001, 1002, 1003, 1004, 1005], [1001, 1004, 1007, 1010], [1, 5, 10, 11, 12])
    """
    if isinstance(text, int) and not isinstance(text, bool):
        return [text]
    if not isinstance(text, str) or not text.strip():
        raise ValidationError([Issue(where, f"expected frames like 1001-1100, got {text!r}")])
    frames = set()
    for item in text.split(","):
        frames.update(_item_frames(item.strip(), where))
        if len(frames) > MAX_FRAMES:
            raise ValidationError([Issue(where, f"{text!r} holds more than {MAX_FRAMES} frames")])
    return sorted(frames)


def format_frames(frames) -> str:
    """A short text for a set of frames: runs as ``A-B``, evenly stepped runs as ``A-BxS``.

    Examples
    --------
    >>> format_frames([1001, 1002, 1003, 1007]), format_frames([1, 3, 5, 7]), format_frames([])
    ('1001-1003,1007', '1-7x2', '')
    """
    return _fileseq().FrameSet.framesToFrameRange(sorted({int(f) for f in frames}), sort=False,
                                                 compress=False)
