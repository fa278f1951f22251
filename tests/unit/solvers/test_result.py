"""Result JSON files given back to cpo (--start, show, compare, design --result): whatever a
file holds, it loads as a Result or is refused with one InputError, never another exception."""

import json

import pytest
import scipy.sparse as sp
from fuzzing import PATHS, SETTINGS, mutate, values
from hypothesis import given

import cpo
from cpo.core.errors import InputError
from cpo.solvers.result import load_result


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    inst = cpo.Instance.from_matrix(sp.csc_matrix([[1, 0, 1], [0, 1, 1]], dtype=bool))
    r = cpo.solve(inst, cpo.MaxCoverage(n=2, one_per_position=False), "greedy")
    path = tmp_path_factory.mktemp("r") / "r.json"
    r.to_json(path)
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d["cameras"][0].update(pose_id="abc"), "camera pose_id: expected a non-negative integer"),
        (lambda d: d["cameras"][0].update(pose_id=2.5), "camera pose_id: expected a non-negative integer"),
        (lambda d: d["cameras"][0].update(pose_id=-1), "camera pose_id: expected a non-negative integer"),
        (lambda d: d["cameras"][0].update(pose_id=True), "camera pose_id: expected a non-negative integer"),
        (lambda d: d["cameras"][0].update(position=["a", "b", "c"], view=[1, 0, 0]), "camera position: expected"),
        (lambda d: d["cameras"][0].update(position=[0, 0, float("nan")], view=[1, 0, 0]), "NaN is not a number"),
        (lambda d: d.update(objective=float("inf")), "Infinity is not a number"),
        (lambda d: d.update(zzz=1), "unknown keys zzz"),
        (lambda d: d.update(cameras="x"), "cameras must be a list"),
        (lambda d: d.update(cameras=[1, 2]), "camera record: expected a table"),
        (lambda d: d.update(status="bogus"), "unknown status 'bogus'"),
        (lambda d: d.update(params=[1]), "params must be a JSON object"),
    ],
)
def test_bad_fields_are_refused_by_name(saved, tmp_path, edit, message):
    d = json.loads(json.dumps(saved))
    edit(d)
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(d))
    with pytest.raises(InputError, match=message) as e:
        load_result(f)
    assert str(f) in str(e.value)


def test_files_that_are_not_results(tmp_path):
    cases = {
        "folder": None,
        "array.json": "[1, 2]",
        "string.json": '"result"',
        "null.json": "null",
        "deep.json": "[" * 100_000 + "]" * 100_000,
        "binary.json": None,
        "empty.json": "",
    }
    (tmp_path / "folder").mkdir()
    (tmp_path / "binary.json").write_bytes(bytes(range(256)))
    for name, text in cases.items():
        if text is not None:
            (tmp_path / name).write_text(text)
        with pytest.raises(InputError) as e:
            load_result(tmp_path / name)
        assert str(tmp_path / name) in str(e.value), name
    with pytest.raises(InputError, match="no such result file"):
        load_result(tmp_path / "missing.json")


@SETTINGS
@given(path=PATHS, value=values(max_leaves=12))
def test_any_mutation_loads_or_is_refused(saved, tmp_path, path, value):
    d = mutate(saved, path, value)
    f = tmp_path / "m.json"
    f.write_text(json.dumps(d, allow_nan=True))
    try:
        r = load_result(f)
    except InputError:
        return
    assert isinstance(r, cpo.Result)
