"""The one validation of every name that becomes a path (cpo.core.paths): names refused or
made safe, links that leave cpo's folders refused, environment folders checked."""

import pytest

from cpo.core.errors import InputError
from cpo.core.paths import NAME_MAX, checked_name, data_search_path, inside, sanitize


@pytest.mark.parametrize(
    "bad", ["../../elsewhere/ESCAPED-grid", "..", ".hidden", "a/b", "a\\b", "", "x" * (NAME_MAX + 1), "-x", "a b", 3]
)
def test_a_name_that_is_not_one_file_name_is_refused(bad):
    with pytest.raises(InputError, match="expected one file name"):
        checked_name(bad, "name")


def test_a_plain_name_is_kept_as_it_is():
    assert checked_name("pub2-simulated_v1.2", "name") == "pub2-simulated_v1.2"


def test_sanitize_makes_one_name_and_refuses_an_overlong_one():
    assert sanitize("my car (v2)") == "my-car-v2"
    with pytest.raises(InputError, match=f"at most {NAME_MAX} characters"):
        sanitize("x" * 300)


def test_a_link_that_leaves_the_folder_is_refused(tmp_path):
    root, away = tmp_path / "results", tmp_path / "elsewhere"
    root.mkdir()
    away.mkdir()
    (root / "dozer").symlink_to(away)
    with pytest.raises(InputError, match="outside"):
        inside(root / "dozer", root, "the results folder")
    (root / "inner").mkdir()
    (root / "link").symlink_to(root / "inner")  # a link that stays inside is followed
    assert inside(root / "link", root, "x") == root / "link"


def test_a_data_folder_that_is_a_file_is_refused(tmp_path, monkeypatch):
    f = tmp_path / "passwd"
    f.write_text("x")
    monkeypatch.setenv("CPO_DATA_DIR", str(f))
    with pytest.raises(InputError, match=r"CPO_DATA_DIR: .* is not a folder"):
        data_search_path()
