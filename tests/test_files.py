"""Atomic writes and file identity (:mod:`trinodes.files`)."""

import os

import pytest

from trinodes.files import atomic_path, atomic_write_text, file_identity, stat_identity, temp_name


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.exr"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(str(target)) as tmp:
            assert tmp.endswith(".exr") and os.path.dirname(tmp) == str(tmp_path)
            open(tmp, "w").write("half")
            raise RuntimeError("the render failed")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr"]


def test_atomic_write_makes_missing_folders_and_replaces(tmp_path):
    target = tmp_path / "a" / "b" / "graph.json"
    atomic_write_text(str(target), "one")
    atomic_write_text(str(target), "two")
    assert target.read_text() == "two"
    assert temp_name(str(target)) != temp_name(str(target))


def test_identity_changes_with_the_file(tmp_path):
    path = tmp_path / "plate.exr"
    assert file_identity(str(path)).endswith("|missing") and stat_identity(str(path)) is None
    path.write_text("a")
    first, first_stat = file_identity(str(path)), stat_identity(str(path))
    path.write_text("ab")
    assert file_identity(str(path)) != first and stat_identity(str(path)) != first_stat
    assert stat_identity(str(path))[0] == 2
