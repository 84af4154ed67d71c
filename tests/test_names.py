"""trinodes.names: one name-table type, whose lookups say what an unknown name may have meant."""

import pytest

from trinodes.errors import Issue, ValidationError
from trinodes.names import NameTable, UnknownName, did_you_mean


def test_a_known_name_gives_its_value_and_an_extra_word_itself():
    table = NameTable("shaper", {"log": 1, "linear": 2}, extra=("auto",))
    assert table.lookup("log") == 1
    assert table.lookup("auto") == "auto"
    assert table.issues("linear", "--shaper") == []


def test_an_unknown_name_is_an_issue_with_the_close_matches_or_the_known_names():
    table = NameTable("shaper", {"log": 1, "linear": 2, "acescct": 3}, extra=("auto",))
    assert table.lookup("lineer", "--shaper") == Issue(
        "--shaper", "unknown shaper 'lineer' (did you mean 'linear'?)")
    assert str(table.lookup("gamma", "--shaper")) == (
        "--shaper: unknown shaper 'gamma' (known: auto, acescct, linear, log)")


def test_require_raises_a_validation_error_that_is_also_a_value_error():
    table = NameTable("quality", {"exact": 0, "preview": 1})
    with pytest.raises(UnknownName) as info:
        table.require("previwe", "--quality")
    assert isinstance(info.value, ValidationError) and isinstance(info.value, ValueError)
    assert info.value.issues[0].location == "--quality"
    assert "did you mean 'preview'" in str(info.value)


def test_a_table_is_a_mapping_plugins_may_extend():
    table = NameTable("mode", {"soft": 1})
    table["hard"] = 2
    assert sorted(table) == ["hard", "soft"] and len(table) == 2
    del table["hard"]
    assert "hard" not in table


def test_the_message_can_be_worded_for_its_table():
    nodes = NameTable("node", {"src": 0}, unknown="no {what} named {name}", listed=False)
    assert nodes.lookup("scr").message == "no node named 'scr' (did you mean 'src'?)"
    assert nodes.lookup("zzz").message == "no node named 'zzz'"
    assert did_you_mean("gian", ["gain"]) == " (did you mean 'gain'?)"
