"""The conformance suite runs over ``registry.methods()``; the README's "Adding a method"
and "Adding a backend" examples are registered here first (from the README itself), so the
suite proves that a new method file, and a new backend file, are picked up without editing
any test."""

from __future__ import annotations

import importlib.util
import re
import sys
import tempfile
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_example(section: str = "Adding a method") -> str:
    """The Python block of a README section ("Adding a method", "Adding a backend")."""
    text = README.read_text()
    part = text.split(f"### {section}", 1)[1]
    m = re.search(r"```python\n(.*?)```", part, flags=re.S)
    assert m, f"README: the {section!r} section has no python block"
    return m.group(1)


def _register_readme_example(folder: Path, section: str, name: str) -> None:
    path = folder / f"{name}.py"
    path.write_text(readme_example(section))
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)


def pytest_configure(config):
    with tempfile.TemporaryDirectory() as folder:
        _register_readme_example(Path(folder), "Adding a method", "readme_top_coverage")
        _register_readme_example(Path(folder), "Adding a backend", "readme_highs_heuristic")
