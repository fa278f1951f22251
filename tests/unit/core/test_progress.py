"""CPO_PROGRESS is read strictly (cpo.core.progress)."""

import pytest

from cpo.core.errors import InputError
from cpo.core.progress import enabled


@pytest.mark.parametrize("value, shown", [("0", False), ("no", False), ("1", True), ("YES", True)])
def test_the_known_values(value, shown, monkeypatch):
    monkeypatch.setenv("CPO_PROGRESS", value)
    assert enabled() is shown


def test_an_unknown_value_is_refused(monkeypatch):
    monkeypatch.setenv("CPO_PROGRESS", "banana")
    with pytest.raises(InputError, match="CPO_PROGRESS='banana'"):
        enabled()
