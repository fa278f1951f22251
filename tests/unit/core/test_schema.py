"""The validation layer of the documents cpo reads (cpo.core.schema): versions, field checks and
the refusals they give, through each reader that uses it."""

import json
import os
import re

import pytest

from cpo.core import schema
from cpo.core.errors import InputError


def test_fields_are_checked_and_named():
    fields = {"n": schema.whole(1, 10), "x": schema.number(0.0, above=True), "tags": schema.names()}
    assert schema.check({"n": 3, "x": 2, "tags": ["a"]}, fields, "f.toml") == {"n": 3, "x": 2.0, "tags": ("a",)}
    for doc, said in [
        ({"n": True}, "f.toml: n: expected a whole number >= 1 and <= 10, got True"),
        ({"n": 11}, "n: expected a whole number >= 1 and <= 10, got 11"),
        ({"x": 0}, "x: expected a finite number > 0, got 0"),
        ({"x": float("nan")}, "x: expected a finite number > 0, got nan"),
        ({"tags": []}, "tags: expected a non-empty list of names, got []"),
        ({"tags": ["a", 3]}, "tags: expected a non-empty list of names"),
        ({"y": 1}, "unknown keys ['y']"),
    ]:
        with pytest.raises(InputError) as e:
            schema.check(doc, fields, "f.toml")
        assert said in str(e.value)
    assert schema.check({"y": 1}, fields, "f", others=True) == {"y": 1}
    nested = schema.table(schema.list_of(schema.optional(schema.whole(0))))
    assert nested({"a": [1, None]}) == {"a": (1, None)}
    with pytest.raises(schema.Bad, match="'a' is not"):
        nested({"a": [-1]})


def test_documents_that_are_not_tables_of_keys(tmp_path):
    cases = {
        "list.json": "[1, 2]",
        "bad.json": "{",
        "deep.json": "[" * 100_000,
        "bad.toml": "a = ",
        "bin.json": b"\xff\xfe\x00",
    }
    for name, body in cases.items():
        p = tmp_path / name
        p.write_bytes(body if isinstance(body, bytes) else body.encode())
        with pytest.raises(InputError, match=f"{name}: "):
            schema.read_document(p, "grid file")
    with pytest.raises(InputError, match="a folder; expected a grid file"):
        schema.read_document(tmp_path, "grid file")
    os.mkfifo(tmp_path / "pipe.json")
    with pytest.raises(InputError, match="not a regular file"):
        schema.read_document(tmp_path / "pipe.json", "grid file")
    big = tmp_path / "big.json"
    big.write_text(json.dumps({"a": "x" * 2000}))
    with pytest.raises(InputError, match="more than a grid file can hold"):
        schema.read_document(big, "grid file", max_bytes=1000)


def test_a_newer_version_is_refused_by_every_reader(tmp_path):
    from cpo.analysis.harness import load_grid
    from cpo.generators.scene_spec import load_scene
    from cpo.solvers.result import load_result

    grid = tmp_path / "g.toml"
    grid.write_text('version = 1\ninstances = ["dozer"]\nmethods = ["greedy"]\n')
    assert load_grid(grid).instances == ("dozer",)
    grid.write_text('version = 2\ninstances = ["dozer"]\nmethods = ["greedy"]\n')
    with pytest.raises(
        InputError, match=re.escape("g.toml: a grid file of version 2; this cpo reads versions up to 1")
    ):
        load_grid(grid)
    grid.write_text('version = "1"\ninstances = ["dozer"]\nmethods = ["greedy"]\n')
    with pytest.raises(InputError, match="version: expected a version number >= 1, got '1'"):
        load_grid(grid)

    scene = tmp_path / "s.toml"
    scene.write_text('version = 9\nmesh = "room.ply"\n')
    with pytest.raises(InputError, match=re.escape("s.toml: a scene file of version 9")):
        load_scene(scene)

    result = tmp_path / "r.json"
    result.write_text(json.dumps({"schema": 3, "status": "optimal"}))
    with pytest.raises(InputError, match=re.escape("r.json: a Result of version 3; this cpo reads versions up to 2")):
        load_result(result)


def test_instance_metadata_carries_its_own_checksum(tmp_path):
    import numpy as np
    import scipy.sparse as sp

    from cpo.core.instance import Instance, load_instance_folder, read_meta, save_instance, write_meta

    A = sp.csc_matrix(np.random.default_rng(0).random((20, 8)) < 0.3)
    folder = save_instance(Instance.from_matrix(A), tmp_path / "m")
    raw = (folder / "meta.json").read_text()
    assert raw.rstrip().endswith(f'"meta_sha256": "{read_meta(folder)["meta_sha256"]}"\n}}')
    (folder / "meta.json").write_text(raw.replace('"format_version": 3', '"format_version": 3 '))  # one byte more
    with pytest.raises(InputError, match=re.escape("meta.json: its checksum differs from its content")):
        load_instance_folder(folder)
    meta = json.loads(raw)
    meta["name"] = "renamed"
    write_meta(folder, meta)  # an edit signed by cpo's own writer loads
    assert load_instance_folder(folder).name == "renamed"
    meta["format_version"] = 4
    write_meta(folder, meta)
    with pytest.raises(InputError, match="instance metadata of version 4; this cpo reads versions up to 3"):
        load_instance_folder(folder)
    meta["format_version"] = 3
    meta["counts"] = {"n_poses": -1}
    write_meta(folder, meta)
    with pytest.raises(InputError, match="corrupt metadata: counts: expected a table whose values"):
        load_instance_folder(folder)


@pytest.mark.parametrize(
    "text, said",
    [
        ('{"objective": NaN}', "NaN is not a number JSON allows"),
        ('{"objective": -Infinity}', "-Infinity is not a number JSON allows"),
        ('{"objective": 1e400}', "1e400 is beyond the range of a number"),
        ('{"cameras": [], "cameras": [1]}', "the key 'cameras' appears twice"),
        ('{"a": {"b": 1, "b": 2}}', "the key 'b' appears twice"),
    ],
)
def test_json_is_read_as_the_standard_has_it(tmp_path, text, said):
    p = tmp_path / "r.json"
    p.write_text(text)
    with pytest.raises(InputError, match=re.escape(said)):
        schema.read_document(p, "result file")


def test_what_cpo_writes_is_finite():
    assert schema.finite({"a": float("nan"), "b": [1.0, float("inf")], "c": "x"}) == {
        "a": None,
        "b": [1.0, None],
        "c": "x",
    }
