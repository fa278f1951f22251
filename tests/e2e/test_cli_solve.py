"""`cpo solve` and `cpo export` from the command line."""

import json
import re

import numpy as np

import cpo
from cpo.cli import main


def test_solve_writes_result_and_scene(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(
        [
            "solve",
            "car-S",
            "--profile",
            "thesis",
            "--n",
            "5",
            "--time-limit",
            "60",
            "--json",
            str(out),
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "status=optimal" in text and "coverage:" in text and "cameras (5" in text and "scene.vtk" in text
    r = json.loads(out.read_text())
    for key in ("status", "objective", "bound", "gap", "time_s", "coverage_pct", "selected", "verified"):
        assert key in r
    assert r["verified"] and len(r["selected"]) == 5 and r["objective"] >= 268  # at least the thesis's greedy
    scene = next(tmp_path.glob("*-scene.vtk")).read_bytes()
    assert scene.startswith(b"# vtk DataFile") and b"SCALARS part int" in scene


def test_default_instance_needs_no_download(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("CPO_DATA_DIR", str(tmp_path / "empty"))
    monkeypatch.setenv("CPO_DATA_URL", "http://127.0.0.1:9")  # nothing may be fetched
    rc = main(["solve", "--time-limit", "120", "--out", str(tmp_path), "--no-scene"])
    assert rc == 0
    assert "on dozer" in capsys.readouterr().out


def test_orlib_from_the_command_line(orlib, tmp_path, capsys):
    f = orlib("scp41.txt")
    rc = main(["solve", "--orlib", str(f), "--json", str(tmp_path / "s.json")])
    assert rc == 0
    r = json.loads((tmp_path / "s.json").read_text())
    assert r["objective"] == 429 and r["status"] == "optimal" and r["model"] == "set-cover"
    line = next(s for s in capsys.readouterr().out.splitlines() if s.strip().startswith("columns ("))
    cols = [int(c) for c in line.split(":", 1)[1].split()]
    assert cols == [p + 1 for p in r["selected"]] and "nan" not in line


def test_export_command(tmp_path, capsys):
    rc = main(["export", "car-S", "--profile", "thesis", "--model", "set-cover", "--out", str(tmp_path / "m.lp")])
    assert rc == 0
    text = (tmp_path / "m.lp").read_text().lower()
    assert "min" in text.split()[:12]
    assert re.search(r"^(s\.t\.|st|subject to)$", text, re.M), text[:300]  # HiGHS's writer (auto) or Pyomo's
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    side = json.loads((tmp_path / "m.lp.json").read_text())
    assert side["model"] == "set-cover" and side["sense"] == "minimize"
    out = capsys.readouterr().out
    assert f"{side['rows']:,} rows x {side['columns']:,} columns, {side['nonzeros']:,} nonzeros" in out
    assert "note: the file holds the model after cpo's exact reductions only: not its LP-based fixing" in out
    # a folder given as the model file: one line, before any work, nothing left in it
    assert main(["export", "car-S", "--reduced", "--format", "mps", "--out", str(tmp_path)]) == 2
    assert "a folder; expected a model file to write" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.lp", "m.lp.json"]


def test_solve_errors(tmp_path, capsys):
    assert (
        main(
            [
                "solve",
                "car-S",
                "--profile",
                "thesis",
                "--model",
                "max-coverage-linearized",
                "--max-products",
                "10",
                "--out",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "product variables" in capsys.readouterr().err
    assert main(["solve", "car-S", "--profile", "thesis", "--time-limit", "-1", "--out", str(tmp_path)]) == 2
    assert "time limit must be a positive number of seconds" in capsys.readouterr().err


def test_rwls_set_cover_from_the_command_line(orlib, tmp_path):
    f = orlib("scp41.txt")
    out = tmp_path / "rw.json"
    rc = main(
        [
            "solve",
            "--orlib",
            str(f),
            "--unicost",
            "--model",
            "set-cover",
            "--solver",
            "rwls",
            "--time-limit",
            "60",  # a first run on a fresh machine also compiles the kernels
            "--target",
            "38",  # the best known unicost cover: RWLS stops there (in well under a second when warm)
            "--json",
            str(out),
        ]
    )
    assert rc == 0
    r = json.loads(out.read_text())
    assert r["verified"] and r["objective"] == 38 and r["bound"] == 33.0  # LP relaxation, rounded up
    assert main(["solve", "--orlib", str(f), "--model", "set-cover", "--solver", "rwls"]) == 2  # weighted: refused
    assert main(["solve", "--orlib", str(f), "--model", "set-cover", "--target", "38"]) == 2  # HiGHS has no target


def test_export_format_option_and_linearized_products(tmp_path):
    """--format picks the file format whatever the suffix; the sparse linearized model read
    back by highspy has the in-process optimum."""
    import highspy

    out = tmp_path / "lin.model"
    args = ["car-S", "--profile", "thesis", "--model", "max-coverage-linearized", "--products", "seen", "--n", "2"]
    assert main(["export", *args, "--format", "mps", "--out", str(out)]) == 0
    assert out.read_text().lstrip().upper().startswith(("NAME", "*", "ROWS"))
    side = json.loads((tmp_path / "lin.model.json").read_text())
    assert main(["solve", *args, "--json", str(tmp_path / "r.json"), "--no-scene"]) == 0
    r = json.loads((tmp_path / "r.json").read_text())
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    mps = tmp_path / "copy.mps"  # highspy picks its reader by the suffix
    mps.write_bytes(out.read_bytes())
    assert h.readModel(str(mps)) == highspy.HighsStatus.kOk
    h.run()
    assert abs(h.getInfo().objective_function_value - r["objective"]) < 1e-6 and r["status"] == "optimal"
    assert side["model"] == "max-coverage-linearized"


def test_an_infeasible_set_cover_says_why_and_exits_3(tmp_path, capsys):
    rc = main(["solve", "car-S", "--model", "set-cover", "-p", "p=0.99", "--out", str(tmp_path), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 3 and "status=infeasible" in out
    note = out.split("note: ", 1)[1].splitlines()[0]
    assert note.startswith("no selection covers p = 0.99 of the point weight: at most ")
    share = float(note.rsplit("ask for p <= ", 1)[1])
    files = [p.name for p in tmp_path.iterdir()]
    assert len(files) == 1 and files[0].endswith("-set-cover-highs-infeasible.json")
    # the share it names is feasible
    rc = main(["solve", "car-S", "--model", "set-cover", "-p", f"p={share}", "--out", str(tmp_path), "--quiet"])
    assert rc == 0 and "status=optimal" in capsys.readouterr().out


def test_a_mistyped_name_gets_the_close_ones(capsys):
    assert main(["solve", "carS"]) == 2
    assert "did you mean car-S," in capsys.readouterr().err


def test_show_keeps_the_solve_picture(tmp_path, capsys):
    assert main(["solve", "car-S", "--profile", "thesis", "--json", str(tmp_path / "r.json"), "--no-scene"]) == 0
    first = (tmp_path / "r.png").read_bytes()
    assert main(["show", str(tmp_path / "r.json")]) == 0
    assert "r-shown.png" in capsys.readouterr().out and (tmp_path / "r.png").read_bytes() == first
    assert (tmp_path / "r-shown.png").stat().st_size > 0
    assert main(["show", str(tmp_path / "r.json"), "--overwrite"]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["r-shown.png", "r.png"]


def test_the_reductions_read_as_a_chain(tmp_path, capsys):
    out = tmp_path / "r.json"
    args = ["solve", "car-M", "--method", "highs@fixing=on", "--json", str(out), "--no-scene", "--no-picture"]
    assert main([*args, "--quiet"]) == 0
    text = capsys.readouterr().out
    red = json.loads(out.read_text())["extra"]["reductions"]
    fix = red["lp_fixing"]
    chain = f"reductions: poses {red['n_poses_in']:,} -> {fix['of']:,} exact -> {fix['kept_poses']:,} LP fixing"
    assert chain in text and "      pose     mount orient" in text
    assert fix["of"] > fix["kept_poses"] >= red["n_poses_out"]


def test_bad_outputs_and_starts_are_refused_before_the_work(tmp_path, capsys):
    good = tmp_path / "r.json"
    assert main(["solve", "car-S", "--method", "greedy", "--json", str(good), "--no-scene", "--no-picture"]) == 0
    capsys.readouterr()
    assert main(["solve", "car-S", "--json", str(tmp_path)]) == 2
    assert "a folder; give the Result file's path" in capsys.readouterr().err
    (tmp_path / "file").write_text("")
    assert main(["solve", "car-S", "--out", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err
    assert "cannot be made a folder" in err
    d = json.loads(good.read_text())
    d["cameras"][0]["pose_id"] = 999_999
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    assert main(["solve", "car-S", "--method", "local-search", "--start", str(bad), "--out", str(tmp_path)]) == 2
    assert "is pose 999999, but 'car-S' has poses 0..1186" in capsys.readouterr().err
    del d["provenance"]["params_digest"]
    bad.write_text(json.dumps(d))
    assert main(["show", str(bad)]) == 2
    assert "names no parameter digest" in capsys.readouterr().err


def test_an_instance_name_from_a_file_never_leaves_the_results_folder(tmp_path, monkeypatch):
    import types

    from cpo.cli.outputs import results_folder

    monkeypatch.setenv("CPO_RESULTS_DIR", str(tmp_path))
    args = types.SimpleNamespace(out=None)
    for name in ("../escaped", "/etc/cpo", "a/../../b", "..", ""):
        folder = results_folder(args, types.SimpleNamespace(name=name)).resolve()
        assert folder.parent == tmp_path.resolve(), name


def test_thread_counts_are_capped_before_the_work(capsys):
    import os

    most = 4 * (os.cpu_count() or 1)
    assert main(["solve", "car-S", "--threads", "1000000"]) == 2
    assert f"threads: expected a thread count 1..{most}" in capsys.readouterr().err
    assert main(["solve", "car-S", "-o", "params.threads=100000"]) == 2
    assert f"params.threads: expected a thread count 0..{most}" in capsys.readouterr().err


def test_what_a_result_claims_that_the_instance_does_not_bear_out_is_said(tmp_path, capsys):
    good = tmp_path / "r.json"
    assert main(["solve", "car-S", "--method", "greedy", "--json", str(good), "--no-scene", "--no-picture"]) == 0
    d = json.loads(good.read_text())
    d["cameras"][0]["pose_id"] = 999_999
    d["cameras"][1]["pose_id"] = d["cameras"][2]["pose_id"]
    (tmp_path / "claims.json").write_text(json.dumps(d))
    capsys.readouterr()
    assert main(["show", str(tmp_path / "claims.json"), "--out", str(tmp_path / "p.png")]) == 0
    out = capsys.readouterr().out
    assert "note: camera 1 names pose 999999, which car-S does not have (0..1186)" in out
    assert f"note: camera 2 names pose {d['cameras'][2]['pose_id']}, but stands at" in out


def test_options_a_method_cannot_run_with_are_refused_before_the_work(tmp_path, capsys):
    import os

    out = ["--out", str(tmp_path), "--no-scene", "--no-picture"]
    cases = {
        ("-o", "params.no_such_option=1"): "params.no_such_option = 1: HiGHS has no such option",
        ("-o", "params.mip_rel_gap=-1"): "params.mip_rel_gap = -1: HiGHS has no such option or does not take",
        ("--method", "scip", "-o", "params.limits/gap=-1"): "params.limits/gap = -1: SCIP refuses it",
        ("--log-file", "/nonexistent/dir/log"): "its folder /nonexistent/dir does not exist or is not writable",
        ("--method", "annealing@iterations=1e18"): "annealing: iterations must be 1..10,000,000,000",
    }
    for args, said in cases.items():
        assert main(["solve", "car-S", *args, *out]) == 2, args
        assert said in capsys.readouterr().err, args
    assert main(["instance", "pub1-bulldozer", "-s", "seed=-1"]) == 2
    assert "seed must be a whole number >= 0, got -1" in capsys.readouterr().err
    os.mkfifo(tmp_path / "pipe.obj")
    assert main(["instance", "--mesh", str(tmp_path / "pipe.obj")]) == 2
    assert "pipe.obj: not a regular file (a device, a pipe or a socket)" in capsys.readouterr().err
    (tmp_path / "garbage.jsonl").write_bytes(b"\xff\xfe\x00garbage")
    assert main(["tables", str(tmp_path / "garbage.jsonl"), "--out", str(tmp_path / "t")]) == 2
    assert "not a benchmark results file (not UTF-8 text" in capsys.readouterr().err
    assert main(["tables", str(tmp_path / "missing.jsonl"), "--out", str(tmp_path / "t")]) == 2
    assert "missing.jsonl: no such results file" in capsys.readouterr().err


def test_the_reduced_export_is_the_model_cpo_solves_with_the_same_optimum(tmp_path, capsys):
    """`cpo export --reduced`: after LP fixing, fewer columns than the exact reductions alone;
    a plain HiGHS reading it reaches cpo's optimum, and its solution maps back, through the
    names file, to poses that achieve it on the instance."""
    import highspy

    args = ["car-M", "-p", "n=5"]
    assert main(["export", *args, "--out", str(tmp_path / "plain.mps")]) == 0
    assert main(["export", *args, "--reduced", "--out", str(tmp_path / "fixed.mps")]) == 0
    out = capsys.readouterr().out
    assert "and its LP reduced-cost fixing against the incumbent" in out
    plain, fixed = (json.loads((tmp_path / f"{k}.mps.json").read_text()) for k in ("plain", "fixed"))
    assert fixed["columns"] < plain["columns"] and fixed["fixing"]["kept_poses"] < fixed["fixing"]["of_poses"]
    assert main(["solve", *args, "--json", str(tmp_path / "r.json"), "--no-scene", "--no-picture"]) == 0
    r = json.loads((tmp_path / "r.json").read_text())
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    assert h.readModel(str(tmp_path / "fixed.mps")) == highspy.HighsStatus.kOk
    h.run()
    assert h.modelStatusToString(h.getModelStatus()) == "Optimal"
    assert abs(h.getInfo().objective_function_value - r["objective"]) < 1e-6 and r["status"] == "optimal"
    lp, x = h.getLp(), h.getSolution().col_value
    names = fixed["pose_variables"]
    chosen = [names[lp.col_names_[i]] for i in range(lp.num_col_) if lp.col_names_[i] in names and x[i] > 0.5]
    inst = cpo.instance("car-M")
    seen = np.asarray(inst.visibility[:, chosen].sum(axis=1)).ravel() > 0
    assert len(chosen) == 5 and abs(float(inst.weights[seen].sum()) - r["objective"]) < 1e-6
