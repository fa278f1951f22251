"""Numbers and assignments typed by a user (cpo.core.params): one strict parser of ASCII
decimal for every number, and no assignment without a value."""

import pytest

from cpo.core.errors import InputError
from cpo.core.params import coerce, number_text, parse_assignments


@pytest.mark.parametrize("text", ["٥", "1_0", "١٠", "0x10", "5 5", "", "1e", "²"])
def test_a_number_not_in_ascii_decimal_is_refused(text):
    with pytest.raises(InputError, match="ASCII decimal"):
        number_text(text, "n")
    with pytest.raises(InputError):
        coerce(text, int, "n")
    with pytest.raises(InputError):
        coerce(text, float, "x")


def test_ascii_numbers_read_as_they_are_written():
    assert number_text("12", "n") == 12 and isinstance(number_text("12", "n"), int)
    assert number_text("-3", "n") == -3 and number_text("+.5", "x") == 0.5 and number_text("1e-3", "x") == 1e-3
    assert coerce("1e1", int, "n") == 10 and coerce("2.5", float, "x") == 2.5
    with pytest.raises(InputError, match="finite"):
        coerce("inf", float, "x")


def test_an_assignment_without_a_value_is_refused():
    assert parse_assignments(["length=4", "up=y"]) == {"length": "4", "up": "y"}
    with pytest.raises(InputError, match="no value after '='"):
        parse_assignments(["length="])
