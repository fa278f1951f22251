"""The layer contract of pyproject.toml holds (the same check as ``make lint``), and the
checker itself sees upward imports, cycles and imports inside functions."""

from __future__ import annotations

import architecture as arch


def test_the_package_keeps_its_layers():
    text, ok = arch.report()
    assert ok, text


def test_the_checker_sees_what_breaks_the_layers(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "low").mkdir()
    (tmp_path / "pyproject.toml").write_text(
        '[tool.setuptools.package-dir]\n"cpo.pkg" = "pkg"\n"cpo.low" = "low"\n'
        '[tool.cpo.architecture]\nlayers = ["cpo.pkg", "cpo.low"]\n'
    )
    (tmp_path / "pkg" / "__init__.py").write_text("")
    (tmp_path / "pkg" / "a.py").write_text("from cpo.low import b\n")
    (tmp_path / "low" / "__init__.py").write_text("")
    (tmp_path / "low" / "b.py").write_text("def f():\n    from cpo.pkg import a\n    from . import c\n")
    (tmp_path / "low" / "c.py").write_text("from . import b\n")
    mods = arch.modules(tmp_path)
    es = arch.edges(mods)
    up = arch.upward(es, arch.layers(tmp_path))
    assert [(e.importer, e.imported) for e in up] == [("cpo.low.b", "cpo.pkg.a")]
    assert arch.cycles(es) == [["cpo.low.b", "cpo.low.c", "cpo.pkg.a"]]
    assert {(e.importer, e.imported) for e in arch.own_function_imports(es)} == {
        ("cpo.low.b", "cpo.pkg.a"),
        ("cpo.low.b", "cpo.low.c"),
    }
    assert not arch.report(tmp_path)[1]
