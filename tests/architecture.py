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


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the package: dotted name -> file, from the package-dir mapping."""
    cfg = tomllib.loads((root / "pyproject.toml").read_text())
    out: dict[str, Path] = {}
    for pkg, folder in cfg["tool"]["setuptools"]["package-dir"].items():
        for f in sorted((root / folder).glob("*.py")):
            out[pkg if f.stem == "__init__" else f"{pkg}.{f.stem}"] = f
    return out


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
        out.append(sub if sub in known else base)
    return out


def edges(mods: dict[str, Path]) -> list[Edge]:
    """Every import of a cpo module by a cpo module (TYPE_CHECKING blocks excluded)."""
    out: list[Edge] = []
    for name, path in mods.items():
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


def layers(root: Path = ROOT) -> list[list[str]]:
    """The layer contract, top first: each layer a list of module prefixes."""
    cfg = tomllib.loads((root / "pyproject.toml").read_text())
    return [[m.strip() for m in layer.split("|")] for layer in cfg["tool"]["cpo"]["architecture"]["layers"]]


def layer_of(module: str, contract: list[list[str]]) -> int | None:
    """The index (0 = top) of the most specific prefix that holds ``module``."""
    best, depth = None, -1
    for i, layer in enumerate(contract):
        for p in layer:
            inside = module == p or (module.startswith(p + ".") and "." in p)  # "cpo" holds only itself
            if inside and p.count(".") > depth:
                best, depth = i, p.count(".")
    return best


def upward(all_edges: list[Edge], contract) -> list[Edge]:
    """Imports that go up the layers (or leave a module no layer names)."""
    bad = []
    for e in all_edges:
        a, b = layer_of(e.importer, contract), layer_of(e.imported, contract)
        if a is None or b is None or b < a:
            bad.append(e)
    return bad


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


def report(root: Path = ROOT) -> tuple[str, bool]:
    mods = modules(root)
    es = edges(mods)
    contract = layers(root)
    bad, cyc, inner = upward(es, contract), cycles(es), own_function_imports(es)
    lines = [
        f"{len(mods)} modules, {len(es)} imports of cpo modules; contract of {len(contract)} layers:",
        *(f"  {i}. {' | '.join(layer)}" for i, layer in enumerate(contract)),
        f"upward imports: {len(bad)}",
        *(f"  {e.importer}:{e.line} imports {e.imported}" for e in bad),
        f"cycles: {len(cyc)}",
        *(f"  {' <-> '.join(c)}" for c in cyc),
        f"function-level imports of cpo modules: {len(inner)}",
        *(f"  {e.importer}:{e.line} imports {e.imported}" for e in inner),
    ]
    return "\n".join(lines), not (bad or cyc or inner)


if __name__ == "__main__":
    text, ok = report()
    print(text.split("\n", 1)[0] + " (upward 0, cycles 0, in functions 0)" if ok and "--quiet" in sys.argv else text)
    print("architecture: kept" if ok else "architecture: BROKEN")
    sys.exit(0 if ok else 1)
