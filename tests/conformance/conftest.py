"""The conformance suite runs over ``registry.methods()``; the README's "Adding a method"
example is registered here first (from the README itself), so the suite proves that a new
method file is picked up without editing any test."""

from __future__ import annotations

import importlib.util
import re
import sys
import tempfile
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def readme_example() -> str:
    """The Python block of the README's "Adding a method" section."""
    text = README.read_text()
    section = text.split("### Adding a method", 1)[1]
    m = re.search(r"```python\n(.*?)```", section, flags=re.S)
    assert m, "README: the 'Adding a method' section has no python block"
    return m.group(1)


def _register_readme_example(folder: Path) -> None:
    path = folder / "readme_top_coverage.py"
    path.write_text(readme_example())
    spec = importlib.util.spec_from_file_location("readme_top_coverage", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)


def pytest_configure(config):
    with tempfile.TemporaryDirectory() as folder:
        _register_readme_example(Path(folder))
