"""The benchmark harness (resuming) and the tables built from a fixed results file."""

import json

import pytest

from cpo.analysis.harness import Grid, load_grid, read_results, run_grid
from cpo.analysis.tables import build_tables, integer_consistent


def test_harness_runs_resumes_and_skips_done_runs(tmp_path):
    grid = Grid(
        name="t",
        instances=("car-S",),
        methods=("greedy", "rwls", "highs"),
        seeds=(0, 1),
        time_limits=(30.0,),
        profile="thesis",
    )
    assert len(list(grid.runs())) == 4  # rwls twice (stochastic), greedy and highs once
    out = tmp_path / "r.jsonl"
    run_grid(grid, out, max_runs=2)
    assert len(read_results(out)) == 2
    with open(out, "a") as fh:
        fh.write('{"run_key": "cut off mid-wri')  # an interrupted write
    run_grid(grid, out)
    rows = read_results(out)
    assert len(rows) == 4 and len({r["run_key"] for r in rows}) == 4
    for r in rows:
        assert r["status"] in ("optimal", "feasible") and r["verified"]
        for key in (
            "instance",
            "profile",
            "method",
            "parameters",
            "seed",
            "objective",
            "bound",
            "gap",
            "time_s",
            "coverage_pct",
            "versions",
            "git_revision",
        ):
            assert key in r
    before = out.read_text()
    run_grid(grid, out)  # nothing left to do
    assert out.read_text() == before


def test_a_grid_gives_sampling_seeds_apart_from_method_seeds(tmp_path):
    from cpo.core.errors import InputError

    p = tmp_path / "g.toml"
    p.write_text(
        'instances = ["pub1-bulldozer", "car-S", "pub1-excavator@streams=independent"]\n'
        'methods = ["greedy-position"]\nsample_seeds = [0, 3]\n'
    )
    g = load_grid(p)
    assert g.instances == (
        "pub1-bulldozer@seed=0",
        "car-S",
        "pub1-excavator@streams=independent,seed=0",
        "pub1-bulldozer@seed=3",
        "pub1-excavator@streams=independent,seed=3",
    )  # seed-major; an instance that does not sample once
    p.write_text('instances = ["pub1-bulldozer"]\nmethods = ["greedy-position", "highs"]\nseeds = [0, 1, 2]\n')
    with pytest.raises(InputError, match=r"sample_seeds = \[\.\.\.\].*greedy-position, highs do not depend"):
        load_grid(p)  # method seeds on a Pub1 instance, refused when read
    p.write_text('instances = ["pub1-bulldozer"]\nmethods = ["ils"]\nseeds = [1, 2]\nsample_seeds = [0, 1]\n')
    assert load_grid(p).seeds == (1, 2)  # a random method with both seeds, each named
    p.write_text('instances = ["pub1-bulldozer"]\nmethods = ["ils"]\nseeds = [1, 2]\nsample_seeds = []\n')
    with pytest.raises(InputError, match=r"sample_seeds: expected a list of 1 to"):  # empty: never a pass
        load_grid(p)
    p.write_text('instances = ["car-S"]\nmethods = ["greedy"]\nsample_seeds = [0, 1]\n')
    with pytest.raises(InputError, match="none of the instances samples"):
        load_grid(p)
    p.write_text('instances = ["pub1-bulldozer@seed=2"]\nmethods = ["greedy"]\nsample_seeds = [0, 1]\n')
    with pytest.raises(InputError, match="names its own seed"):
        load_grid(p)
    p.write_text('instances = ["car-S", "pub1-bulldozer"]\nmethods = ["rwls"]\nseeds = [0, 1]\n')
    with pytest.raises(InputError, match="sample_seeds"):
        load_grid(p)
    for grid in ("pub1", "pub1-proven", "pub1-radius-48"):  # the project's own grids: 20 sampling seeds
        g = load_grid(f"analysis/grids/{grid}.toml")
        assert len({i.rsplit("seed=", 1)[1] for i in g.instances}) == 20


def test_a_grid_entry_may_name_a_preset():
    from cpo.analysis.harness import build_request

    assert build_request("pub1-mining-truck@preset=pub1-radius-48,seed=3", None) == {
        "name": "pub1-mining-truck",
        "profile": None,
        "overrides": {"seed": "3"},
        "preset": "pub1-radius-48",
    }


def test_grid_files(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text('name = "x"\ninstances = ["car-S"]\nmethods = ["greedy"]\nseeds = [1, 2]\n')
    g = load_grid(p)
    assert g.instances == ("car-S",) and g.seeds == (1, 2)
    p.write_text('instances = []\nmethods = ["greedy"]\n')
    from cpo.core.errors import InputError

    with pytest.raises(InputError, match="non-empty"):
        load_grid(p)


def test_integer_consistency():
    assert integer_consistent(90.1, 334)  # 301/334 = 90.12
    assert not integer_consistent(89.3, 294)  # the spec's example
    assert not integer_consistent(92.0, 334)


def test_tables_from_a_fixed_results_file(tmp_path):
    rows = [
        {
            "instance": "bulldozer-32",
            "method": "greedy",
            "seed": 0,
            "status": "feasible",
            "coverage_pct": 90.119760,
            "time_s": 0.5,
            "n_points": 334,
        },
        {
            "instance": "bulldozer-32",
            "method": "highs",
            "seed": 0,
            "status": "optimal",
            "coverage_pct": 94.011976,
            "time_s": 12.0,
            "n_points": 334,
        },
        {
            "instance": "bulldozer-32",
            "method": "rwls",
            "seed": 0,
            "status": "feasible",
            "coverage_pct": 93.0,
            "time_s": 2.0,
            "n_points": 334,
        },
        {
            "instance": "bulldozer-32",
            "method": "rwls",
            "seed": 1,
            "status": "feasible",
            "coverage_pct": 94.01,
            "time_s": 2.5,
            "n_points": 334,
        },
        {
            "instance": "bulldozer-32",
            "method": "multires:greedy",
            "seed": 0,
            "status": "feasible",
            "coverage_pct": 92.5,
            "time_s": 1.0,
            "n_points": 334,
            "extra": {"levels": [{"time_build_s": 0.2, "time_clustering_s": 0.1, "time_solve_s": 0.05}]},
        },
        {
            "instance": "bulldozer-32",
            "method": "multires:greedy@rules=thesis",
            "seed": 0,
            "status": "feasible",
            "coverage_pct": 91.92,
            "time_s": 0.5,
            "n_points": 334,
        },
        {
            "instance": "car-S",
            "method": "metropolis",
            "seed": 0,
            "status": "feasible",
            "coverage_pct": 80.0,
            "time_s": 1.0,
            "n_points": 323,
        },
    ]
    f = tmp_path / "fixed.jsonl"
    f.write_text("".join(json.dumps(r) + "\n" for r in rows))
    out = tmp_path / "tables"
    written = build_tables([f], out)
    assert (out / "pub2_table3.md").is_file() and (out / "pub2_table3.csv").is_file()
    assert (out / "coverage_vs_time.png").is_file() and (out / "mr_vs_sr.png").is_file()
    md = (out / "pub2_table3.md").read_text()
    line = next(x for x in md.splitlines() if x.startswith("| bulldozer | 32 |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    header = [c.strip() for c in md.splitlines()[4].strip("|").split("|")]
    col = dict(zip(header, cells, strict=True))
    assert col["GH_SR thesis"] == "90.1" and col["GH_SR cpo"] == "90.12" and col["GH_SR diff"] == "0.02"
    assert col["RWLS_SR cpo"] == "94.01"  # the best of the seeds
    assert col["LP_SR thesis"] == "—" and "LP_SR: the thesis could not run it" in col["notes"]
    assert col["GH_MR cpo (cpo rules)"] == "92.50" and col["GH_MR cpo (thesis rules)"] == "91.92"
    assert col["GH_MR diff"] == "-0.28"  # against the thesis-rule number: the fair comparison
    t4 = (out / "pub2_table4.md").read_text()
    assert "| bulldozer | 32 | — | 12.00 |" in t4  # LP_SR time, the thesis had none
    assert any(p.name == "pub2_table1.md" for p in written)
    t1 = (out / "pub2_table1.md").read_text()
    assert "81.0*" in t1 and "MS_SR: 81.0 is no integer count over J = 323" in t1
