"""The Python API: the README's examples run, the method table is the registry's, and the
method registry is the one dispatch of the API, the command line and the harness."""

import re
from pathlib import Path

import pytest

import cpo
from cpo.solvers import registry

README = Path(__file__).resolve().parents[2] / "README.md"


BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_python_examples_run(i, tmp_path, monkeypatch):
    """Every Python block of the README runs (each on its own, so the blocks run in parallel)."""
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[i], f"{README} (Python block {i + 1})", "exec"), {})


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


def test_readme_method_table_is_the_registry():
    text = README.read_text()
    table = text.split("<!-- methods -->\n", 1)[1].split("<!-- /methods -->", 1)[0].strip()
    assert table == registry.markdown_table()


def test_the_public_names():
    for name in (
        "instance",
        "solve",
        "pareto",
        "export",
        "methods",
        "MaxCoverage",
        "SetCover",
        "KCoverage",
        "Biobjective",
        "Result",
        "Status",
        "Camera",
        "Instance",
        "Error",
        "InputError",
        "ResourceError",
    ):
        assert hasattr(cpo, name), name
    assert issubclass(cpo.InputError, cpo.Error) and issubclass(cpo.ResourceError, cpo.Error)
    assert {m["family"] for m in cpo.methods()} >= {"exact", "heuristic", "meta"}


def test_method_specs_and_options(car_s):
    with pytest.raises(cpo.InputError, match="its options: iterations, tabu, target"):
        cpo.solve(car_s, n=5, method="rwls", particles=3)
    with pytest.raises(cpo.InputError, match="solves max-coverage, set-cover, not k-coverage"):
        cpo.solve(car_s, cpo.KCoverage(n=3), method="rwls")
    r = cpo.solve(car_s, n=5, method="rwls@iterations=20")
    assert r.params["iterations"] == 20 and r.method == "rwls"


def test_the_cli_and_the_harness_dispatch_through_the_registry(tmp_path, capsys):
    from cpo.analysis.harness import Grid, read_results, run_grid
    from cpo.cli import main

    assert main(["methods"]) == 0
    out = capsys.readouterr().out
    assert all(m.name in out for m in registry.methods())
    grid = Grid("api", ("car-S",), ("greedy", "multires:greedy@rules=thesis"), profile="thesis")
    rows = read_results(run_grid(grid, tmp_path / "g.jsonl", show_progress=False))
    direct = cpo.solve(cpo.instance("car-S", profile="thesis"), n=5, method="multires:greedy@rules=thesis")
    row = next(r for r in rows if r["method"] == "multires:greedy@rules=thesis")
    assert row["objective"] == direct.objective and row["params_digest"] == direct.provenance["params_digest"]
    assert (
        main(
            [
                "solve",
                "car-S",
                "--profile",
                "thesis",
                "--solver",
                "multires:greedy@rules=thesis",
                "--json",
                str(tmp_path / "c.json"),
                "--no-scene",
            ]
        )
        == 0
    )
    assert cpo.load_result(tmp_path / "c.json").objective == direct.objective
