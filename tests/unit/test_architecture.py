"""The floors of pyproject.toml hold (the same check as ``make lint``), and the checker
itself sees what breaks them: upward imports between folders and inside a folder's order,
cycles, imports inside functions, a client script that imports a private name or climbs,
and a file no floor places."""

from __future__ import annotations

import architecture as arch
import pytest


def test_the_package_keeps_its_floors():
    text, ok = arch.report()
    assert ok, text
    # the report names every folder on its floor, top first
    floors = [line.split(":")[1].split("->")[0].strip() for line in text.splitlines() if line.startswith("  floor ")]
    assert floors == [
        "analysis/bench/",
        "cpo/",
        "analysis/",
        "solvers/",
        "instances/",
        "models/",
        "generators/",
        "core/",
    ]


def _tree(tmp_path, files: dict[str, str], inside: str = "") -> None:
    (tmp_path / "pyproject.toml").write_text(
        '[tool.setuptools.package-dir]\n"cpo" = "top"\n"cpo.pkg" = "pkg"\n"cpo.low" = "low"\n'
        '[tool.cpo.architecture]\nfloors = ["top/bench", "top", "pkg", "low"]\n' + inside
    )
    for folder in ("top", "top/bench", "pkg", "low"):
        (tmp_path / folder).mkdir(parents=True, exist_ok=True)
    for name in ("top/__init__.py", "pkg/__init__.py", "low/__init__.py"):
        (tmp_path / name).write_text("")
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)


def _bad(tmp_path):
    mods, scripts, c = arch.modules(tmp_path), arch.clients(tmp_path), arch.contract(tmp_path)
    es = arch.edges(mods, scripts)
    return {(e.importer, e.imported) for e in arch.upward(es, c, mods, tmp_path)}, es, scripts


def test_the_checker_sees_upward_imports_cycles_and_function_imports(tmp_path):
    _tree(
        tmp_path,
        {
            "pkg/a.py": "from cpo.low import b\n",
            "low/b.py": "def f():\n    from cpo.pkg import a\n    from . import c\n",
            "low/c.py": "from . import b\n",
        },
    )
    up, es, _ = _bad(tmp_path)
    assert up == {("cpo.low.b", "cpo.pkg.a")}
    assert arch.cycles(es) == [["cpo.low.b", "cpo.low.c", "cpo.pkg.a"]]
    assert {(e.importer, e.imported) for e in arch.own_function_imports(es)} == {
        ("cpo.low.b", "cpo.pkg.a"),
        ("cpo.low.b", "cpo.low.c"),
    }
    text, ok = arch.report(tmp_path)
    assert not ok and "cpo.low.b:2 imports cpo.pkg.a" in text


@pytest.mark.parametrize(
    "script, offence",
    [
        ("from cpo.pkg.a import _hidden\n", "private names imported by clients: 1"),
        ("from cpo.pkg._impl import thing\n", "private names imported by clients: 1"),
    ],
)
def test_a_client_script_may_import_only_public_names(tmp_path, script, offence):
    _tree(tmp_path, {"pkg/a.py": "", "top/bench/run.py": script})
    text, ok = arch.report(tmp_path)
    assert not ok and offence in text
    _tree(tmp_path, {"top/bench/run.py": "import cpo\nfrom cpo.pkg import a\nfrom cpo.pkg.a import visible\n"})
    text, ok = arch.report(tmp_path)
    assert ok, text


def test_the_order_inside_a_folder_is_kept(tmp_path):
    inside = '[tool.cpo.architecture.inside]\ntop = ["cpo | cpo.cli", "cpo.api"]\n'
    _tree(tmp_path, {"top/cli.py": "from cpo import api\n", "top/api.py": ""}, inside)
    assert arch.report(tmp_path)[1]
    _tree(tmp_path, {"top/cli.py": "", "top/api.py": "from cpo import cli\n"}, inside)
    up, _, _ = _bad(tmp_path)
    assert up == {("cpo.api", "cpo.cli")}
    # a module the folder's order does not name cannot be placed
    _tree(tmp_path, {"top/cli.py": "", "top/api.py": "", "top/extra.py": "from cpo import api\n"}, inside)
    up, _, _ = _bad(tmp_path)
    assert ("cpo.extra", "cpo.api") in up


def test_a_file_no_floor_places_fails(tmp_path):
    _tree(tmp_path, {"pkg/sub/stray.py": "import cpo\n"})
    text, ok = arch.report(tmp_path)
    assert not ok and "pkg/sub/stray.py" in text


def test_a_subpackage_s_modules_are_its_folder_s_and_rank_as_the_subpackage(tmp_path):
    inside = '[tool.cpo.architecture.inside]\ntop = ["top_cli_placeholder | cpo.cli", "cpo.api"]\n'
    _tree(
        tmp_path,
        {
            "top/cli/__init__.py": "",
            "top/cli/run.py": "from cpo import api\n",
            "top/api.py": "from cpo.cli import run\n",
        },
        inside,
    )
    up, _, _ = _bad(tmp_path)
    assert "cpo.cli.run" in arch.modules(tmp_path) and arch.unplaced(tmp_path) == []
    assert up == {("cpo.api", "cpo.cli.run")}  # the api below the command line imports it: upward


def test_the_layout_check_sees_a_test_file_out_of_place(tmp_path):
    _tree(tmp_path, {"pkg/thing.py": "", "tests/toys.py": ""})
    files = {
        "tests/unit/pkg/test_thing.py": "",  # in place
        "tests/unit/pkg/test_thing_edges.py": "",  # in place: a topic of thing
        "tests/unit/test_toys.py": "",  # in place: a module of tests/ itself
        "tests/unit/pkg/test_other.py": "",  # names no module of pkg/
        "tests/unit/test_loose.py": "",  # names no module of tests/
        "tests/unit/nowhere/test_thing.py": "",  # not a source folder
        "tests/integration/test_cli.py": 'import subprocess\nsubprocess.Popen(["cpo"])\n',  # end-to-end
        "tests/unit/pkg/test_thing_marked.py": "import pytest\npytestmark = pytest.mark.integration\n",
        "tests/test_stray.py": "",  # in no kind folder
    }
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    bad = {line.split(":")[0] for line in arch.layout_problems(tmp_path)}
    assert bad == {
        "tests/unit/pkg/test_other.py",
        "tests/unit/test_loose.py",
        "tests/unit/nowhere/test_thing.py",
        "tests/integration/test_cli.py",
        "tests/unit/pkg/test_thing_marked.py",
        "tests/test_stray.py",
    }


def test_the_length_check_sees_a_long_function_but_not_a_compiled_kernel(tmp_path):
    body = "".join(f"    x{i} = {i}\n" for i in range(85))
    _tree(tmp_path, {"pkg/long.py": f"def slow():\n{body}\n\n@nb.njit(cache=True)\ndef fast():\n{body}"})
    assert [line.split(" ", 1)[1] for line in arch.long_functions(tmp_path)] == ["slow (86 lines)"]


def test_the_length_check_sees_a_face_module_over_300_lines(tmp_path):
    _tree(tmp_path, {"top/face.py": "x = 1\n" * 301, "pkg/deep.py": "x = 1\n" * 400})
    assert arch.long_functions(tmp_path) == ["top/face.py: a face module of 301 lines (at most 300)"]
