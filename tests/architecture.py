"""The import architecture of cpo, checked: every import of one cpo module by another (at
module level or inside a function) must go downwards through the layers written in
``pyproject.toml`` under ``[tool.cpo.architecture]``, and no group of modules may import
each other in a cycle. ``make lint`` runs it (``python tests/architecture.py``); the test
suite runs it too (tests/unit/test_architecture.py).

The package-dir mapping (``cpo.models`` lives in ``models/``) hides the tree from
import-linter's graph builder, which walks one package folder; this reads the same
mapping from pyproject.toml and parses the files itself with :mod:`ast`.
"""

from __future__ import annotations

import ast
import itertools
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Edge:
    importer: str
    imported: str
    line: int
    in_function: bool


@dataclass(frozen=True)
class Contract:
    """floors: top first, each a list of folders (relative to the root); inside: per folder,
    its modules' order top first (each a list of dotted names); packages: folder -> package."""

    floors: list[list[str]]
    inside: dict[str, list[list[str]]]
    packages: dict[str, str]


def contract(root: Path = ROOT) -> Contract:
    """The floors of ``pyproject.toml`` ([tool.cpo.architecture]) and the package-dir mapping."""
    cfg = tomllib.loads((root / "pyproject.toml").read_text())
    arch = cfg["tool"]["cpo"]["architecture"]
    split = lambda s: [m.strip() for m in s.split("|")]  # noqa: E731
    folders = {folder: pkg for pkg, folder in cfg["tool"]["setuptools"]["package-dir"].items()}
    inside = {folder: [split(x) for x in order] for folder, order in arch.get("inside", {}).items()}
    return Contract([split(f) for f in arch["floors"]], inside, folders)


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package: dotted name -> file, from the package-dir mapping (the
    .py files of each package folder itself; those in its subfolders are :func:`clients`
    or unplaced)."""
    out: dict[str, Path] = {}
    for folder, pkg in contract(root).packages.items():
        for sub in _subpackages(root / folder):
            dotted = ".".join([pkg, *sub.relative_to(root / folder).parts])
            for f in sorted(sub.glob("*.py")):
                out[dotted if f.stem == "__init__" else f"{dotted}.{f.stem}"] = f
    return out


def _subpackages(base: Path) -> list[Path]:
    """A package folder and its subpackages (subfolders with an ``__init__.py``, each in a
    subpackage itself): their modules belong to the package folder's floor."""
    out = [base]
    for init in sorted(base.rglob("__init__.py")):
        folder = init.parent
        if folder != base and all(
            (p / "__init__.py").is_file() for p in [folder, *folder.parents][: len(folder.relative_to(base).parts)]
        ):
            out.append(folder)
    return out


def clients(root: Path = ROOT) -> dict[str, Path]:
    """The scripts of the floors that are not package folders (analysis/bench): "folder/stem"
    -> file."""
    c = contract(root)
    out: dict[str, Path] = {}
    for floor in c.floors:
        for folder in floor:
            if folder not in c.packages:
                for f in sorted((root / folder).glob("*.py")):
                    out[f"{folder}/{f.stem}"] = f
    return out


def unplaced(root: Path = ROOT) -> list[str]:
    """Python files under a package folder that no floor places (a subfolder no floor names)."""
    c = contract(root)
    named = {f for floor in c.floors for f in floor}
    bad = []
    for folder in c.packages:
        if folder not in named:
            bad.append(f"{folder}/ (no floor names it)")
        base = root / folder
        inside = set(_subpackages(base))
        for f in sorted(base.rglob("*.py")):
            sub = f.parent.relative_to(root).as_posix()
            hidden = any(p.startswith((".", "__")) for p in f.relative_to(root).parts)
            if f.parent not in inside and sub not in named and not hidden:
                bad.append(f.relative_to(root).as_posix())
    return bad


def _targets(node, importer: str, is_pkg: bool, known) -> list[str]:
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
        return [n for n in names if n == "cpo" or n.startswith("cpo.")]
    if node.level:
        parts = importer.split(".")
        base_parts = parts if is_pkg else parts[:-1]
        base_parts = base_parts[: len(base_parts) - (node.level - 1)]
        base = ".".join(base_parts + ([node.module] if node.module else []))
    else:
        base = node.module or ""
    if base != "cpo" and not base.startswith("cpo."):
        return []
    out = []
    for a in node.names:
        sub = f"{base}.{a.name}"
        # a client's import keeps the name it takes, to be checked by private()
        out.append(sub if sub in known else f"{base}:{a.name}" if "/" in importer else base)
    return out


def edges(mods: dict[str, Path], scripts: dict[str, Path] | None = None) -> list[Edge]:
    """Every import of a cpo module by a cpo module or a client script (TYPE_CHECKING blocks
    excluded). A client's import keeps the names it takes (``module:name``) so that
    :func:`private` can see them."""
    out: list[Edge] = []
    for name, path in {**mods, **(scripts or {})}.items():
        tree = ast.parse(path.read_text(), str(path))
        is_pkg = path.stem == "__init__"

        def visit(node, in_function: bool, name=name, is_pkg=is_pkg) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    continue
                if isinstance(child, ast.Import | ast.ImportFrom):
                    for t in _targets(child, name, is_pkg, mods):
                        if t != name:
                            out.append(Edge(name, t, child.lineno, in_function))
                fn = isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
                visit(child, in_function or fn)

        visit(tree, False)
    return out


def folder_of(module: str, c: Contract, mods: dict[str, Path], root: Path = ROOT) -> str | None:
    """The folder (relative to the root) that holds a module or a client script."""
    if "/" in module:
        return module.rsplit("/", 1)[0]
    path = mods.get(module.split(":", 1)[0])
    if path is None:
        return None
    folder = path.parent.relative_to(root).as_posix()
    for package_folder in c.packages:  # a subpackage's module is its package folder's
        if folder == package_folder or (folder.startswith(package_folder + "/") and folder not in _named(c)):
            return package_folder
    return folder


def floor_of(folder: str | None, c: Contract) -> int | None:
    """The index (0 = top) of the floor that names ``folder``."""
    for i, floor in enumerate(c.floors):
        if folder in floor:
            return i
    return None


def _rank(module: str, order: list[list[str]]) -> int | None:
    """The place of ``module`` in a folder's order: its own entry's, or its package's (the
    modules of ``cpo.cli`` rank as ``cpo.cli``)."""
    for i, group in enumerate(order):
        if any(module == g or module.startswith(g + ".") for g in group if g != "cpo"):
            return i
    for i, group in enumerate(order):
        if module in group:
            return i
    return None


def _named(c: Contract) -> set[str]:
    return {f for floor in c.floors for f in floor}


def upward(all_edges: list[Edge], c: Contract, mods: dict[str, Path], root: Path = ROOT) -> list[Edge]:
    """Imports that go up the floors (or up a folder's own order), or leave or reach a
    module no floor places."""
    bad = []
    for e in all_edges:
        fa, fb = folder_of(e.importer, c, mods, root), folder_of(e.imported, c, mods, root)
        a, b = floor_of(fa, c), floor_of(fb, c)
        if a is None or b is None or b < a:
            bad.append(e)
        elif fa == fb and fa in c.inside:
            ra, rb = _rank(e.importer, c.inside[fa]), _rank(e.imported, c.inside[fa])
            if ra is None or rb is None or rb < ra:
                bad.append(e)
    return bad


def private(all_edges: list[Edge], scripts: dict[str, Path]) -> list[Edge]:
    """Imports by a client script of a name that is not public (a part beginning with "_")."""
    return [
        e
        for e in all_edges
        if e.importer in scripts and any(p.startswith("_") for p in e.imported.replace(":", ".").split("."))
    ]


def cycles(all_edges: list[Edge]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan)."""
    adj: dict[str, set[str]] = {}
    for e in all_edges:
        adj.setdefault(e.importer, set()).add(e.imported)
        adj.setdefault(e.imported, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(adj[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(adj):
        if v not in index:
            strong(v)
    return out


def own_function_imports(all_edges: list[Edge]) -> list[Edge]:
    """Imports of cpo's own modules inside functions (only heavy third-party packages may
    be imported there)."""
    return [e for e in all_edges if e.in_function]


def by_folder(all_edges: list[Edge], c: Contract, mods: dict[str, Path], root: Path = ROOT) -> list[str]:
    """One line per floor, top first: its folders and how many imports go from each to
    which folder."""
    counts: dict[str, dict[str, int]] = {}
    for e in all_edges:
        fa, fb = folder_of(e.importer, c, mods, root), folder_of(e.imported, c, mods, root)
        row = counts.setdefault(str(fa), {})
        row[str(fb)] = row.get(str(fb), 0) + 1
    lines = []
    for i, floor in enumerate(c.floors):
        for folder in floor:
            row = counts.get(folder, {})
            arrows = ", ".join(f"{to} {n}" for to, n in sorted(row.items(), key=lambda kv: floor_of(kv[0], c) or 0))
            lines.append(
                f"  floor {len(c.floors) - 1 - i}: {folder + '/':<16} -> {arrows or '(imports nothing of cpo)'}"
            )
    return lines


KINDS = ("unit", "conformance", "integration", "e2e")  # tests/<kind>/: what a test runs (pyproject's markers)
# what only an end-to-end test does: cpo in a subprocess, signals, the browser, a Dask cluster
E2E_NAMES = ("subprocess.Popen", "os.kill", "signal.SIGINT", "signal.SIGTERM", "dask_client", "LocalCluster")
E2E_MODULES = ("selenium", "browser", "distributed")


def _signs(tree: ast.AST) -> tuple[set[str], list[str]]:
    """A test module's kind marks (``pytest.mark.<kind>``) and its end-to-end signs, read
    from its code (not from its strings)."""
    marks, signs = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute | ast.Name):
            dotted = ast.unparse(node)
            if dotted.startswith("pytest.mark.") and dotted.split(".")[2] in KINDS:
                marks.add(dotted.split(".")[2])
            if dotted in E2E_NAMES or dotted.rsplit(".", 1)[-1] in E2E_NAMES[-2:]:
                signs.append(dotted)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
            signs += [n for n in names if n.split(".")[0] in E2E_MODULES]
        elif isinstance(node, ast.List | ast.Tuple):
            items = [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
            if any(a == "-m" and b.split(".")[0] == "cpo" for a, b in itertools.pairwise(items)):
                signs.append("-m cpo (cpo in a subprocess)")
    return marks, signs


def layout_problems(root: Path = ROOT) -> list[str]:
    """Where the test files stand, checked: each in tests/<kind>/ for its kind, marked only
    as that kind, the end-to-end signs only in e2e/, and a unit test file at
    tests/unit/<folder>/test_<module>[_topic].py for a module (or subpackage) of that
    source folder (tests/unit/test_<name>.py for a module of tests/ itself)."""
    tests = root / "tests"
    c = contract(root)
    bad = []
    for f in sorted(tests.rglob("test_*.py")):
        rel = f.relative_to(tests).parts
        where = f.relative_to(root).as_posix()
        kind = rel[0] if len(rel) > 1 else None
        if kind not in KINDS:
            bad.append(f"{where}: not in a kind folder ({', '.join(KINDS)})")
            continue
        marks, signs = _signs(ast.parse(f.read_text(), where))
        if marks - {kind}:
            bad.append(f"{where}: marked {', '.join(sorted(marks - {kind}))} but in {kind}/")
        if signs and kind != "e2e":
            bad.append(f"{where}: {signs[0]} is end-to-end (tests/e2e/), not {kind}")
        if kind == "unit":
            bad += _unit_home(rel, where, root, c)
    return bad


def _unit_home(rel: tuple[str, ...], where: str, root: Path, c: Contract) -> list[str]:
    name = rel[-1][len("test_") : -len(".py")]
    if len(rel) == 2:
        folder, owners = "tests", [p.stem for p in (root / "tests").glob("*.py")]
    elif len(rel) == 3 and rel[1] in c.packages:
        folder = rel[1]
        owners = [p.stem for p in (root / folder).glob("*.py")]
        owners += [p.parent.name for p in (root / folder).glob("*/__init__.py")]
    else:
        return [f"{where}: a unit test lives in tests/unit/<source folder>/ ({', '.join(sorted(c.packages))})"]
    if any(name == m or name.startswith(m + "_") for m in owners if m != "__init__"):
        return []
    return [f"{where}: names no module of {folder}/ (test_<module>.py or test_<module>_<topic>.py)"]


MAX_FUNCTION_LINES = 80  # outside compiled kernels (numba's njit and jit)
MAX_FACE_LINES = (
    300  # a module of the faces' folder (pyproject's "cpo" package: the command line, the designer, the API)
)


def long_functions(root: Path = ROOT, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """Functions of the package and its client scripts longer than ``limit`` lines (their
    docstrings included), except compiled kernels: "file:line name (N lines)"; and the
    faces' modules longer than MAX_FACE_LINES."""
    out = []
    for path in sorted({*modules(root).values(), *clients(root).values()}):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            compiled = any("jit" in ast.unparse(d) for d in node.decorator_list)
            lines = node.end_lineno - node.lineno + 1
            if lines > limit and not compiled:
                out.append(f"{path.relative_to(root).as_posix()}:{node.lineno} {node.name} ({lines} lines)")
    faces = tuple(f for f, pkg in contract(root).packages.items() if pkg == "cpo")
    for path in modules(root).values():
        n = len(path.read_text().splitlines())
        if path.parent.relative_to(root).parts[:1] == faces[:1] and n > MAX_FACE_LINES:
            out.append(f"{path.relative_to(root).as_posix()}: a face module of {n} lines (at most {MAX_FACE_LINES})")
    return out


def report(root: Path = ROOT) -> tuple[str, bool]:
    mods, scripts, c = modules(root), clients(root), contract(root)
    es = edges(mods, scripts)
    bad, cyc = upward(es, c, mods, root), cycles(es)
    inner = own_function_imports([e for e in es if e.importer in mods])
    priv, lost = private(es, scripts), unplaced(root)
    placed = layout_problems(root) if (root / "tests").is_dir() else []
    longer = long_functions(root)
    lines = [
        f"{len(mods)} modules and {len(scripts)} client scripts, {len(es)} imports of cpo modules; "
        f"{len(c.floors)} floors, top first (imports by folder):",
        *by_folder(es, c, mods, root),
        f"upward imports: {len(bad)}",
        *(f"  {e.importer}:{e.line} imports {e.imported}" for e in bad),
        f"cycles: {len(cyc)}",
        *(f"  {' <-> '.join(c)}" for c in cyc),
        f"function-level imports of cpo modules: {len(inner)}",
        *(f"  {e.importer}:{e.line} imports {e.imported}" for e in inner),
        f"private names imported by clients: {len(priv)}",
        *(f"  {e.importer}:{e.line} imports {e.imported}" for e in priv),
        f"files no floor places: {len(lost)}",
        *(f"  {f}" for f in lost),
        f"test files out of place: {len(placed)}",
        *(f"  {f}" for f in placed),
        f"functions over {MAX_FUNCTION_LINES} lines (kernels aside), faces over {MAX_FACE_LINES}: {len(longer)}",
        *(f"  {f}" for f in longer),
    ]
    return "\n".join(lines), not (bad or cyc or inner or priv or lost or placed or longer)


if __name__ == "__main__":
    text, ok = report()
    if ok and "--quiet" in sys.argv:
        counts = "upward 0, cycles 0, in functions 0, private 0, unplaced 0, tests out of place 0, long functions 0"
        print(text.split("\n", 1)[0].rsplit(";", 1)[0] + f" ({counts})")
    else:
        print(text)
    print("architecture: kept" if ok else "architecture: BROKEN")
    sys.exit(0 if ok else 1)
