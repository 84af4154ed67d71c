"""Frame patterns and frame ranges (:mod:`trinodes.frames`)."""

import random

import pytest

from trinodes.errors import ImageIOError, ValidationError
from trinodes.frames import (
    MAX_FRAMES,
    expand_frame,
    format_frames,
    frame_path,
    has_frame_pattern,
    parse_frames,
    scan_frames,
)


@pytest.mark.parametrize("pattern, frame, expected", [
    ("plate.####.exr", 1001, "plate.1001.exr"),
    ("plate.####.exr", 7, "plate.0007.exr"),
    ("plate.#.exr", 1001, "plate.1001.exr"),  # one digit per '#', as in Nuke (not oiiotool)
    ("plate.@@@.exr", 7, "plate.007.exr"),
    ("plate.%04d.exr", 12, "plate.0012.exr"),
    ("plate.%d.exr", 12, "plate.12.exr"),
    ("plate.####.exr", -5, "plate.-005.exr"),
    ("v##/plate.####.exr", 3, "v03/plate.0003.exr"),
])
def test_expand_frame(pattern, frame, expected):
    assert has_frame_pattern(pattern)
    assert expand_frame(pattern, frame) == expected


def test_plain_paths_are_not_patterns():
    assert not has_frame_pattern("plate.exr")
    assert not has_frame_pattern(None)
    assert frame_path("still.exr", None) == "still.exr"


def test_a_pattern_without_a_frame_is_an_error_naming_the_path_and_the_frames_on_disk(tmp_path):
    for frame in (1001, 1002, 1003, 1005):
        (tmp_path / f"plate.{frame}.exr").write_text("")
    (tmp_path / "plate.10.exr").write_text("")  # too few digits for ####: not a frame of it
    pattern = str(tmp_path / "plate.####.exr")
    assert scan_frames(pattern) == [1001, 1002, 1003, 1005]
    with pytest.raises(ImageIOError, match=r"plate\.####\.exr: path is a frame pattern but no "
                                           r"frame is set.*frames on disk: 1001-1003,1005"):
        frame_path(pattern, None)


@pytest.mark.parametrize("text, frames", [
    ("1001-1005", [1001, 1002, 1003, 1004, 1005]),
    ("1001-1010x3", [1001, 1004, 1007, 1010]),
    ("1,5,10-12", [1, 5, 10, 11, 12]),
    ("1001", [1001]),
    (" 3, 1, 2-3 ", [1, 2, 3]),
    ("-2-1", [-2, -1, 0, 1]),
])
def test_parse_frames(text, frames):
    assert parse_frames(text) == frames


@pytest.mark.parametrize("text, message", [
    ("", "expected frames like 1001-1100"),
    ("1001-1100y2", "'1001-1100y2' is not a frame, START-END or START-ENDxSTEP"),
    ("1010-1001", "'1010-1001' ends before it starts"),
    ("1-10x0", "'1-10x0' has a step below 1"),
    ("1,,2", "'' is not a frame"),
    ("1-100000000", "holds more than 1000000 frames"),
])
def test_bad_frame_ranges_are_one_located_issue(text, message):
    with pytest.raises(ValidationError) as info:
        parse_frames(text)
    assert len(info.value.issues) == 1
    assert info.value.issues[0].location == "--frames"
    assert message in info.value.issues[0].message


def test_format_frames_round_trips():
    rng = random.Random(3)
    for _ in range(200):
        frames = sorted(set(rng.sample(range(990, 1030), rng.randint(1, 25))))
        assert parse_frames(format_frames(frames)) == frames
    assert format_frames(range(1001, 1101, 10)) == "1001-1091x10"


def test_every_token_of_a_path_takes_the_frame():
    assert expand_frame("v@/sh010.%03d.####.exr", 7) == "v7/sh010.007.0007.exr"


def test_scan_frames_reads_every_token_and_ignores_other_files(tmp_path):
    for frame in (5, 6, 1234):
        (tmp_path / f"v{frame:02d}.{frame:04d}.exr").write_text("")
    (tmp_path / "v05.0006.exr").write_text("")           # tokens disagree: not a frame
    (tmp_path / "v07.0007.png").write_text("")           # another extension
    assert scan_frames(str(tmp_path / "v##.####.exr")) == [5, 6, 1234]
    assert scan_frames(str(tmp_path / "still.exr")) == []


@pytest.mark.parametrize("text", ["1001-1100y2", "1001-1100:2", "1010-1001", "1001x2", "a-b",
                                  "1001-", "1.5"])
def test_range_syntax_is_narrower_than_fileseqs(text):
    # fileseq reads all of these (fill/stagger steps, descending ranges); this syntax does not
    with pytest.raises(ValidationError):
        parse_frames(text, "reference_frames")


def test_a_range_at_the_limit_parses_and_one_past_it_does_not():
    assert len(parse_frames(f"1-{MAX_FRAMES}")) == MAX_FRAMES
    with pytest.raises(ValidationError, match="holds more than"):
        parse_frames(f"0-{MAX_FRAMES}")
    with pytest.raises(ValidationError, match="holds more than"):
        parse_frames(f"1-{MAX_FRAMES},{MAX_FRAMES + 5}")


def test_parse_frames_takes_an_integer_and_names_where_the_text_came_from():
    assert parse_frames(1001) == [1001]
    with pytest.raises(ValidationError) as info:
        parse_frames(None, "/nodes/fit/params/reference_frames")
    assert info.value.issues[0].location == "/nodes/fit/params/reference_frames"


def test_format_frames_writes_runs_and_strides():
    assert format_frames([]) == ""
    assert format_frames([7]) == "7"
    assert format_frames([3, 1, 2, 2]) == "1-3"
    assert format_frames([1, 3]) == "1,3"
    assert format_frames([1, 2, 3, 10, 20, 30, 31]) == "1-3,10-30x10,31"
    assert format_frames([-4, -2, 0]) == "-4-0x2"
