"""mkdocs-gen-files script: writes the generated reference pages into the site at build time.

May touch: the files of the site being built (through mkdocs_gen_files); nothing is downloaded.
(``docs/gen/hooks.py`` lays out the package tree that mkdocstrings reads.)
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import mkdocs_gen_files

HERE = Path(__file__).resolve().parent
spec = importlib.util.spec_from_file_location("shipsim_docs_pages", HERE / "pages.py")
pages = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = pages
spec.loader.exec_module(pages)


def write(name: str, text: str) -> None:
    with mkdocs_gen_files.open(name, "w") as f:
        f.write(text)


write("reference/keys.md", pages.keys_page())
write("reference/cli.md", pages.cli_page())
write("reference/messages.md", pages.messages_page())
write("reference/scenario.md", pages.scenario_page())
for name, schema in pages.message_schemas().items():
    write(f"reference/schemas/{name}", json.dumps(schema, indent=2) + "\n")
write("reference/schemas/shipsim.ScenarioFile.schema.json", json.dumps(pages.scenario_schema(), indent=2) + "\n")
for name, text in pages.api_pages().items():
    write(f"reference/api/{name}", text)
# Hand-written pages that hold a generated part: `<!-- generated: NAME ... -->` is replaced by it.
for path in sorted((pages.ROOT / "docs").rglob("*.md")):
    text = path.read_text()
    if "<!-- generated:" in text:
        write(path.relative_to(pages.ROOT / "docs").as_posix(), pages.fill_generated(text))
