"""mkdocs hooks: lay out the package tree for griffe before mkdocstrings looks for it, and drop the
Sphinx roles of the docstrings from the rendered pages.

May touch: ``build/docs-src/`` (symbolic links only).

mkdocstrings keeps only the ``paths`` that exist when its handler starts, so the tree is made in
``on_config``, ahead of every plugin.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

from mkdocs.plugins import event_priority

HERE = Path(__file__).resolve().parent


def _pages():
    spec = importlib.util.spec_from_file_location("shipsim_docs_pages", HERE / "pages.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@event_priority(100)
def on_config(config):
    pages = _pages()
    pages.api_source_tree(pages.ROOT / "build" / "docs-src")
    return config


#: A Sphinx role before inline code (``:class:`Foo``` renders as ``:class:<code>Foo</code>``):
#: mkdocstrings does not read roles, so the page would show the role's name.
_ROLE = re.compile(r":(?:py:)?(?:mod|data|func|class|meth|attr|obj|exc|const):(?=<code>)")


def on_page_content(html, page, config, files):
    """The page's HTML without the role names before inline code (the code itself stays)."""
    return _ROLE.sub("", html)
