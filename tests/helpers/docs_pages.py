"""The site's page generators (docs/gen/pages.py), loaded for the tests (docs/ is no package)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

PATH = Path(__file__).resolve().parents[2] / "docs" / "gen" / "pages.py"


def pages():
    """The module docs/gen/pages.py (loaded once)."""
    name = "shipsim_docs_pages"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, PATH)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]
