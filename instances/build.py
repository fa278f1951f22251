"""Building instances: resolve a name, folder or file into a source and parameters, reuse the
cached folder when nothing changed, otherwise check the resources, generate, and write
atomically.

Where an instance lives: ``<instance dir>/<folder>`` with the instance dir from
:func:`cpo.core.paths.instance_dir`. The folder of a catalog entry built with its defaults is its
name (``bulldozer-32``; ``bulldozer-32-physical`` with the other profile); built with a
preset or any parameter override it is ``<name>-<digest>``, the digest being the first 10
hex digits of the build's parameter digest, so that non-default builds never overwrite the
default one. ``--name`` chooses the folder; a folder built with other parameters is then
refused unless ``--force``. Two processes building the same folder take turns (a lock
file); the second finds the first's instance.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
import re
import time
import typing
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from cpo.core.checksum import sha256_of
from cpo.core.errors import InputError
from cpo.core.instance import Instance, _thaw, load_instance_folder, read_meta, save_instance
from cpo.core.params import apply_overrides, to_dict
from cpo.core.paths import instance_dir, sanitize
from cpo.core.provenance import package_versions
from cpo.generators.mesh_io import part_mesh
from cpo.generators.mesh_parts import check_model_path, model_digest, mountable_parts
from cpo.generators.physical import PhysicalParams
from cpo.generators.pub1 import Pub1Params
from cpo.generators.pub4 import Pub4Params
from cpo.generators.scene import load_scene
from cpo.generators.scene_spec import SceneSpec
from cpo.generators.scenes import BUILTINS, builtin_spec
from cpo.generators.simulated import SimulatedParams
from cpo.generators.thesis import ThesisParams

from .catalog import CATALOG, PROFILES, CatalogEntry, entry, folder_name, suggestions
from .data import DataStore
from .parameters import SHORTCUTS
from .presets import PRESETS, preset_overrides
from .profiles import PROFILE_BUILDERS, UNITS, Source, SourceParams, read_vehicle

# bump when a generator's output changes for the same parameters
GENERATOR_VERSION = "3"
# bump one variant's entry when only that variant's output changes (other digests stay)
# code-1: the Pub1 code's rules (spec section 13); scene-2: scene poses carry yaw_offset_deg
VARIANT_VERSIONS = {"pub1": "code-1", "scene": "scene-2"}


@dataclass(frozen=True)
class BuildResult:
    """The instance, its folder, whether it was read from the cache, and why a cached folder
    was not used (damaged or unreadable: which file and what is wrong; None otherwise)."""

    instance: Instance
    folder: Path
    cache_hit: bool
    rebuilt: str | None = None


PROFILE_PARAMS = {
    "thesis": ThesisParams,
    "pub1": Pub1Params,
    "simulated": SimulatedParams,
    "physical": PhysicalParams,
    "pub4": Pub4Params,
}


def parameter_table(profile: str) -> list[tuple[str, str, str, object]]:
    """Every instance parameter of a profile (``-s KEY=VALUE``, ``cpo params PROFILE``):
    (dotted key, short name or "", type, default); the thesis profile lists the Pub1 and
    simulated variants' keys too. The scene profile's parameters are its scene file's keys."""
    if profile == "scene":
        return [*_fields_of(SceneSpec), *_fields_of(SourceParams, "source.")]
    classes = [PROFILE_PARAMS[profile]] + ([Pub1Params, SimulatedParams] if profile == "thesis" else [])
    rows = {}
    for cls in [*classes, SourceParams]:
        for row in _fields_of(cls, "source." if cls is SourceParams else ""):
            rows.setdefault(row[0], row)
    return list(rows.values())


def _fields_of(cls, prefix: str = "") -> list[tuple[str, str, str, object]]:
    short = {v: k for k, v in SHORTCUTS.items()}
    out = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key, hint = prefix + f.name, hints[f.name]
        if dataclasses.is_dataclass(hint):
            out += _fields_of(hint, key + ".")
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        name = getattr(hint, "__name__", None) or str(hint).replace("typing.", "")
        out.append((key, short.get(key, ""), name, default))
    return out


def _profile_params(profile: str, variant: str, kind: str, source: str = ""):
    if (profile == "scene") != (kind == "scene"):
        raise InputError(
            "the scene profile builds scenes (office, crane, --scene FILE) and scenes build only with it; "
            f"got profile {profile!r} for a {kind} source"
        )
    if profile == "scene":
        return builtin_spec(source) if source in BUILTINS else load_scene(source)
    if profile == "pub4":
        return Pub4Params()
    if profile == "physical":
        return PhysicalParams()
    if variant == "pub1":
        return Pub1Params()
    if kind == "simulated":
        return SimulatedParams()

    return ThesisParams()


def _split_overrides(overrides: dict[str, Any] | None) -> tuple[dict, dict]:
    src, prof = {}, {}
    for k, v in (overrides or {}).items():
        if k.startswith("source."):
            src[k[len("source.") :]] = v
        else:
            prof[k] = v
    return src, prof


def _digest(payload: dict) -> str:
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@contextlib.contextmanager
def _lock(root: Path, folder: str):
    """An exclusive lock on building ``folder`` (an empty file in ``<root>/.locks``); a no-op
    where the instance dir cannot be written (then only reading a finished instance works).
    The lock is held on the file the name still refers to (a lock file that
    :func:`_remove_stale_locks` unlinked meanwhile is opened again)."""
    path = root / ".locks" / f"{folder}.lock"
    while True:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(path, "a")  # noqa: SIM115 - held for the block
        except OSError:
            yield False
            return
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            same = os.stat(path).st_ino == os.fstat(fh.fileno()).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()
    try:
        yield True
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _remove_stale_locks(root: Path) -> None:
    """Unlink the lock files of instance folders that no longer exist and that nobody holds."""
    locks = root / ".locks"
    try:
        files = list(locks.glob("*.lock"))
    except OSError:
        return
    for p in files:
        if (root / p.stem).exists():
            continue
        try:
            with open(p, "a") as fh:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
                if os.stat(p).st_ino == os.fstat(fh.fileno()).st_ino:
                    p.unlink()
        except OSError:  # held by a builder, or gone already
            continue


@dataclass(frozen=True)
class Resolved:
    """What a build request names, resolved: the catalog entry (or one made for a user's
    file), the profile and its variant, the profile's and the source's parameters with
    every override applied, the overrides themselves, and the default folder name."""

    entry: CatalogEntry
    profile: str
    variant: str
    params: Any
    source_params: SourceParams
    overrides: dict
    base: str
    from_catalog: bool


def _check_front(front: str, profile: str) -> None:
    """A vehicle's front is a horizontal axis of its instance's frame (z up; the thesis's
    grids y up); a scene has none."""
    if not front:
        return
    if profile == "scene":
        raise InputError(f"front {front}: a scene has no vehicle front (it is for vehicle instances)")
    up = "y" if profile == "thesis" else "z"
    if front[1] == up:
        across = " or ".join(f"{sign}{a}" for a in "xyz" if a != up for sign in "+-")
        raise InputError(f"front {front}: that is the {profile} frame's up axis; expected a horizontal one ({across})")


def resolve(
    name: str | None = None,
    *,
    voxels: str | Path | None = None,
    mesh: str | Path | None = None,
    scene: str | Path | None = None,
    profile: str | None = None,
    overrides: dict[str, Any] | None = None,
    preset: str | None = None,
    instance_name: str | None = None,
) -> Resolved:
    """Step 1 of a build: the request, checked and resolved (see :func:`build_instance`)."""
    given = [x is not None for x in (name, voxels, mesh, scene)]
    if sum(given) != 1:
        raise InputError("give exactly one of an instance name, --voxels FILE, --mesh FILE or --scene FILE")
    over = dict(overrides or {})
    if preset is not None:
        pre_profile, pre_over = preset_overrides(preset)
        profile = profile or pre_profile
        over = pre_over | over
    src_over, prof_over = _split_overrides(over)
    if name is not None:
        e = entry(name)
        profile = profile or e.default_profile
        base = folder_name(name, profile)
        src_defaults = {"up_axis": e.up_axis, "length_m": e.length_m}
        if e.kind == "synthetic" and e.size:
            src_defaults["cube_size"] = int(e.size)
    else:
        path = Path(next(x for x in (voxels, mesh, scene) if x is not None))
        kind_of = "voxel" if voxels is not None else "mesh" if mesh is not None else "scene"
        check_model_path(path, kind_of, folder=mesh is not None)
        kind = "voxels" if voxels is not None else "mesh" if mesh is not None else "scene"
        profile = profile or ("scene" if kind == "scene" else "physical")
        e = CatalogEntry(
            sanitize(instance_name or path.stem), kind, str(path.resolve()), profile, f"user {kind} file {path.name}"
        )
        base = f"{e.name}-{profile}"
        src_defaults = {}
    if profile not in PROFILES:
        raise InputError(f"unknown profile {profile!r}; expected one of {', '.join(PROFILES)}")
    source_params = apply_overrides(apply_overrides(SourceParams(), src_defaults), src_over)
    _check_front(source_params.front, profile)
    variant = e.variant if profile == "thesis" else profile
    params = _profile_params(profile, variant, e.kind, e.source)
    if profile == "physical":
        entry_defaults = dict(e.physical)
        if e.kind == "voxels":
            entry_defaults.setdefault("mounts.normals", "grid")
        params = apply_overrides(params, entry_defaults)
    params = apply_overrides(params, prof_over)
    return Resolved(e, profile, variant, params, source_params, over, base, name is not None)


def _locate(r: Resolved, store: DataStore) -> tuple[Path | None, dict]:
    """Step 2: the source file (downloaded when needed) and its description with checksums."""
    e = r.entry
    if e.kind == "scene" and r.params.mesh is not None:  # a user's scene: its file and its mesh
        src_path = Path(e.source)
        return src_path, {
            "kind": "scene",
            "file": str(src_path),
            "sha256": sha256_of(src_path),
            "mesh": r.params.mesh,
            "mesh_sha256": sha256_of(Path(r.params.mesh)),
        }
    if e.kind in ("voxels", "mesh"):
        src_path = store.path(e.source) if r.from_catalog else Path(e.source)
        file = e.source if r.from_catalog else str(src_path)
        digest = model_digest(src_path) if e.kind == "mesh" and not r.from_catalog else sha256_of(src_path)
        out = {"kind": e.kind, "file": file, "sha256": digest}
        surface = getattr(getattr(r.params, "mounts", None), "surface", "")
        if surface:  # the mountable surface decides the instance too
            out["mount_surface_sha256"] = model_digest(surface)
        return src_path, out
    return None, {"kind": e.kind, "shape": e.source, "size": e.size}


def cache_key(r: Resolved, source: dict) -> str:
    """The digest of everything that decides the instance (generator version, profile,
    source and its checksum, parameters): equal keys, equal instances."""
    identity = {
        "generator": GENERATOR_VERSION,
        "profile": r.profile,
        "variant": r.variant,
        "source": source,
        "params": to_dict(r.params),
        "source_params": to_dict(r.source_params),
    }
    if r.variant in VARIANT_VERSIONS:
        identity["variant_version"] = VARIANT_VERSIONS[r.variant]
    return _digest(identity)


def _cached(target: Path, key: str, instance_name: str | None) -> tuple[BuildResult | None, str | None]:
    """Step 3: the instance in ``target`` when it was built from the same key (None: build),
    and why a folder that is there cannot be used (its damaged file and what is wrong)."""
    if not (target / "meta.json").is_file():
        return None, None
    try:
        meta = read_meta(target)
    except InputError as e:
        return None, str(e)  # unreadable: regenerate
    if meta.get("cache_key") == key:
        try:
            return BuildResult(load_instance_folder(target), target, True), None
        except InputError as e:
            return None, str(e)  # damaged or from another format: regenerate
    if instance_name and meta.get("cache_key"):
        raise InputError(
            f"{target}: this folder holds an instance built with other parameters (digest "
            f"{str(meta['cache_key'])[:10]}, asked {key[:10]}); choose another --name or rebuild it with --force"
        )
    return None, None


def build_instance(
    name: str | None = None,
    *,
    voxels: str | Path | None = None,
    mesh: str | Path | None = None,
    scene: str | Path | None = None,
    profile: str | None = None,
    overrides: dict[str, Any] | None = None,
    preset: str | None = None,
    out_dir: str | Path | None = None,
    instance_name: str | None = None,
    force: bool = False,
    store: DataStore | None = None,
    client=None,
) -> BuildResult:
    """Build (or load from the cache) an instance: resolve the request, locate the source,
    reuse the cached folder of the same key, else build with the profile and save.

    name: a catalog entry; or voxels / mesh: a user's file; or scene: a scene description
    (TOML/JSON, :func:`cpo.generators.scene.load_scene`). profile: "thesis", "physical",
    "pub4" or "scene" (default: the entry's or the preset's, physical for user files). overrides:
    dotted parameter keys ({"camera.far_m": 15, "source.length_m": 7.5}); preset: a named
    set of overrides (:mod:`cpo.instances.presets`). out_dir: where the instance folder
    goes (default :func:`cpo.core.paths.instance_dir`). force: regenerate. client: a
    distributed.Client on which the physical profile builds its poses in blocks of mounts
    (:mod:`cpo.generators.pose_blocks`; the same instance, so the same cache entry).
    """
    r = resolve(
        name,
        voxels=voxels,
        mesh=mesh,
        scene=scene,
        profile=profile,
        overrides=overrides,
        preset=preset,
        instance_name=instance_name,
    )
    t0 = time.perf_counter()
    src_path, source = _locate(r, store or DataStore())
    locate_s = time.perf_counter() - t0
    key = cache_key(r, source)
    folder = sanitize(instance_name) if instance_name else f"{r.base}-{key[:10]}" if r.overrides else r.base
    root = Path(out_dir) if out_dir is not None else instance_dir()
    target = root / folder
    with _lock(root, folder) as locked:
        if locked:  # what killed builders of this folder left, before it is read or rebuilt
            _remove_stale(root, folder)
        hit, damaged = (None, None) if force else _cached(target, key, instance_name)
        if hit is not None:
            return hit
        if not locked:
            raise InputError(
                f"{root}: cannot write instances here (read-only?); set CPO_INSTANCE_DIR to a writable folder"
            )
        t1 = time.perf_counter()
        inst, load_s, report = _generate(r.entry, r.profile, r.variant, r.params, r.source_params, src_path, client)
        meta_extra = {
            "name": folder,
            "catalog_entry": r.entry.name if r.from_catalog else None,
            "description": r.entry.description,
            "preset": preset,
            "overrides": {k: str(v) for k, v in r.overrides.items()},
            "source": source | ({"mesh_report": report} if report else {}),
            "source_params": to_dict(r.source_params),
            "cache_key": key,
            "generator_version": GENERATOR_VERSION,
            "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "versions": package_versions(),
        }
        timings = {"locate_source": round(locate_s, 4), "load_source": round(load_s, 4)}
        timings |= dict(inst.meta.get("timings_s", {}))
        timings["generate_total"] = round(time.perf_counter() - t1, 4)
        done = _save(inst, target, meta_extra, r.params, timings)
    _remove_stale_locks(root)
    return dataclasses.replace(done, rebuilt=damaged)


def _save(inst: Instance, target: Path, meta_extra: dict, params, timings: dict) -> BuildResult:
    """Step 4: the built instance with its metadata, written atomically to ``target``."""
    meta = dict(inst.meta) | meta_extra
    meta["params"] = to_dict(params) | _thaw(inst.meta.get("params", {}))
    meta["timings_s"] = timings
    inst = inst.with_meta(**meta)
    try:
        save_instance(inst, target)
    except OSError as e:
        raise InputError(
            f"{target}: cannot write the instance ({e.strerror or e}); nothing was left there "
            "(CPO_INSTANCE_DIR chooses another folder)"
        ) from None
    return BuildResult(inst.with_meta(folder=str(target.resolve())), target, False)


def _remove_stale(root: Path, folder: str) -> None:
    """Remove what a builder of ``folder`` killed mid-write left (its temporary folders); safe
    under the folder's lock, since no other builder of it is running."""
    import shutil

    own = re.compile(rf"\.{re.escape(folder)}\.[a-z0-9_]{{8}}\.(tmp|old)")  # tempfile.mkdtemp's names
    for p in root.glob(f".{folder}.*"):
        if own.fullmatch(p.name):
            shutil.rmtree(p, ignore_errors=True)


def _generate(
    e: CatalogEntry, profile: str, variant: str, params, sp: SourceParams, src_path: Path | None, client=None
):
    """Run the profile on the located source. Returns (instance, load seconds, mesh report)."""
    source = Source(e.kind, e.source, src_path, e.size, sp, variant)
    return PROFILE_BUILDERS[profile].build(source, params, client=client)


def _built_folder(target: str, root: Path) -> Path | None:
    """An instance folder named by ``target``: a path to one, or a folder of the instance dir."""
    p = Path(target).expanduser()
    if (p / "meta.json").is_file():
        return p
    if "/" not in target and (root / target / "meta.json").is_file():
        return root / target
    return None


def open_instance(
    target: str | os.PathLike,
    profile: str | None = None,
    overrides: dict[str, Any] | None = None,
    preset: str | None = None,
    **kw,
) -> BuildResult:
    """An instance by catalog name (built or loaded), by the path of an instance folder, or
    by the name of any instance folder built earlier (e.g. ``--mesh crane.obj --name crane``)."""

    target = str(target)
    if target in CATALOG:
        return build_instance(target, profile=profile, overrides=overrides, preset=preset, **kw)
    folder = _built_folder(target, Path(kw.get("out_dir") or instance_dir()))
    if folder is None:
        close = suggestions(target)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise InputError(
            f"unknown instance {target!r}: not in the catalog (`cpo list`){hint}, not an instance folder, and no "
            f"instance was built under that name in {instance_dir()}"
        )
    if overrides or preset or profile:
        raise InputError(
            f"{target}: a built instance folder is loaded as it is; to change its parameters, rebuild it from its "
            "source (cpo instance --mesh/--voxels ... --name NAME --force)"
        )
    return BuildResult(load_instance_folder(folder), folder, True)


def instance_of_result(provenance: dict) -> Instance:
    """The instance a Result was computed on, from its provenance: its folder when it is
    still there, else rebuilt from the catalog entry with the same parameters (the
    parameter digest must match)."""
    if not isinstance(provenance, dict) or not isinstance(provenance.get("params_digest"), str):
        raise InputError(
            "this result names no parameter digest (provenance.params_digest), so no instance can be matched to it; "
            "a Result written by cpo always has one"
        )
    folder = provenance.get("folder")
    digest = provenance["params_digest"]
    if isinstance(folder, str) and folder and (Path(folder) / "meta.json").is_file():
        inst = load_instance_folder(folder)
        if inst.meta.get("cache_key") == digest:  # a folder is followed only when its instance matches
            return inst
    entry_name = provenance.get("catalog_entry")
    if entry_name:
        inst = build_instance(
            entry_name,
            profile=provenance.get("profile"),
            overrides=provenance.get("overrides") or None,
            preset=provenance.get("preset"),
        ).instance
        if inst.meta.get("cache_key") == digest:
            return inst
    raise InputError(
        f"the instance of this result ({provenance.get('instance')!r}, parameters {str(digest)[:10]}) is neither in "
        f"{folder!r} nor rebuildable from the catalog with the same parameters"
    )


def get_instance(name: str, profile: str | None = None, **kw) -> Instance:
    """Build or load a catalog instance (the common entry point for models and solvers)."""
    return build_instance(name, profile=profile, **kw).instance


__all__ = ["PRESETS", "UNITS", "BuildResult", "SourceParams", "build_instance", "get_instance", "open_instance"]


def model_parts(mesh: str | os.PathLike, overrides: dict[str, Any] | None = None) -> tuple[list[dict], dict]:
    """The parts of a vehicle model before anything is built: (one row per part: name,
    material, triangles, extents in metres after the physical profile's normalization
    (``source.*`` overrides: unit, up axis, length), mountable under the ``mounts.*``
    overrides (parts, exclude_parts); the mesh report)."""
    path = Path(mesh)
    if not (path.is_file() or path.is_dir()):
        raise InputError(f"{path}: no such mesh file or folder")
    src_over, prof_over = _split_overrides(overrides)
    sp = apply_overrides(SourceParams(), src_over)
    params = apply_overrides(PhysicalParams(), prof_over)
    norm, report = read_vehicle(path, sp, physical=True, size_refused=False)  # as the physical profile reads it
    pm = part_mesh(norm)
    ok, notes = mountable_parts(pm, params.mounts.parts, params.mounts.exclude_parts)
    rows = [r | {"mountable": bool(o)} for r, o in zip(pm.table(), ok, strict=True)]
    report["notes"] += notes
    return rows, report
