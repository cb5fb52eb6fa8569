"""The documentation site's reference pages, generated from the code so they cannot drift.

May touch: shipsim's own registries and parsers (imported, read only), pyproject.toml and the
benchmark JSON in ``docs/data/`` (read); writes nothing but the symbolic links of
:func:`api_source_tree`; no Zenoh, no network. ``docs/gen/build.py`` writes the pages through
mkdocs-gen-files, ``docs/gen/hooks.py`` lays out the package tree; the tests call these
functions directly.

Each function returns the text of one page (Markdown) or a mapping of file name to text.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS_JSON = ROOT / "docs" / "data" / "benchmarks.json"


# --- keys --------------------------------------------------------------------------------


def keys_page() -> str:
    """The key table of ``common/keys.py`` (``KEYS``), with what a key id may be."""
    from shipsim.common import keys

    return (
        "# Key expressions (reference)\n\n"
        "Generated from `common/keys.py` (`KEYS`: each key with its message type, who puts it and who\n"
        "takes it) when the site is built. `shipsim keys --run R --vessel V` prints it filled in,\n"
        "`shipsim keys --markdown` prints this table. See [Key expressions](../concepts/keys.md).\n\n"
        f"{keys.markdown_table()}"
    )


def key_table() -> str:
    from shipsim.common import keys

    return keys.markdown_table()


#: What a hand-written page may ask to have inserted: ``<!-- generated: NAME ... -->``.
GENERATED = {"key table": key_table}
_MARKER = re.compile(r"<!-- generated: ([^()>]+?)(?: \(.*?\))? -->")


def usage_of(command: str) -> str:
    """The usage lines of ``shipsim SUBCOMMAND ...`` (what its ``--help`` starts with), as a text block."""
    from shipsim.cli import build_parser

    for prog, parser in _walk(build_parser(), "shipsim"):
        if prog == command:
            with _columns(100):
                return f"```text\n{parser.format_usage().rstrip()}\n```\n"
    raise KeyError(f"unknown generated part 'usage {command}': no such command")


def fill_generated(text: str) -> str:
    """``text`` with every ``<!-- generated: NAME -->`` marker replaced by its generator's output
    (``usage shipsim CMD``: that command's usage lines)."""

    def one(match: re.Match) -> str:
        name = match.group(1).strip()
        if name.startswith("usage shipsim"):
            return usage_of(name.removeprefix("usage ")).rstrip("\n")
        if name not in GENERATED:
            raise KeyError(f"unknown generated part {name!r}; one of {sorted(GENERATED)}")
        return GENERATED[name]().rstrip("\n")

    return _MARKER.sub(one, text)


# --- command-line help -------------------------------------------------------------------


def _help_of(parser: argparse.ArgumentParser) -> str:
    with _columns(100):
        return parser.format_help()


@contextlib.contextmanager
def _columns(n: int):
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(n)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:  # argparse keeps no public list of its subparsers
        if isinstance(action, argparse._SubParsersAction):
            yield from action.choices.items()


def _walk(parser: argparse.ArgumentParser, prog: str):
    yield prog, parser
    for name, sub in _subparsers(parser):
        yield from _walk(sub, f"{prog} {name}")


def shipsim_commands() -> list[tuple[str, str]]:
    """``(command line, --help text)`` of ``shipsim`` and every subcommand, nested ones included."""
    from shipsim.cli import build_parser

    return [(prog, _help_of(p)) for prog, p in _walk(build_parser(), "shipsim")]


def service_modules() -> list[str]:
    """Every module that runs alone with ``python -m``: the registry's services, the router and groups."""
    from shipsim.deploy.registry import SERVICES

    return [s.module for s in SERVICES.values()] + ["shipsim.deploy.router", "shipsim.deploy.group"]


def module_help(module: str) -> str:
    """``python -m MODULE --help``, run in this process (its ``main(["--help"])``)."""
    try:
        mod = importlib.import_module(f"{module}.node")
    except ModuleNotFoundError:
        mod = importlib.import_module(module)
    out = io.StringIO()
    with _columns(100), contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        mod.main(["--help"])
    text = out.getvalue()
    if not text.strip():
        raise RuntimeError(f"python -m {module} --help printed nothing")
    return text


def cli_page() -> str:
    """Every command's ``--help``: the ``shipsim`` subcommands and every service run alone."""
    parts = [
        "# Command-line reference\n",
        "Generated when the site is built from the parsers themselves (`shipsim.cli.build_parser` and\n"
        "each service's `main`), so it is what `--help` prints. Exit status: see "
        "[Exit status](exit-status.md).\n",
        "## `shipsim`\n",
    ]
    for prog, text in shipsim_commands():
        parts.append(f"### `{prog}`\n\n```text\n{text.rstrip()}\n```\n")
    parts.append("## Services run alone\n")
    for module in service_modules():
        parts.append(f"### `python -m {module}`\n\n```text\n{module_help(module).rstrip()}\n```\n")
    return "\n".join(parts)


# --- JSON Schemas: messages and the scenario file ----------------------------------------


def _ref_name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def _type_of(node: dict) -> str:
    """A short type for a JSON Schema node: ``number``, ``[VesselSpec]``, ``string | null``..."""
    if "$ref" in node:
        return f"`{_ref_name(node['$ref'])}`"
    if "const" in node:
        return f"`{json.dumps(node['const'])}`"
    if "enum" in node:
        return " \\| ".join(f"`{json.dumps(v)}`" for v in node["enum"])
    for key in ("anyOf", "oneOf"):
        if key in node:
            return " \\| ".join(_type_of(n) for n in node[key])
    t = node.get("type")
    props = node.get("properties", {})
    if t == "object" and {"dtype", "shape", "data"} <= set(props):
        dtypes = " or ".join(props["dtype"].get("enum", [props["dtype"].get("const", "?")]))
        shape = ", ".join(_dim(d) for d in props["shape"].get("prefixItems", []))
        return f"array of dtype {dtypes}, shape [{shape}] (msgpack bin)".replace("|", "\\|").replace("<", "&lt;")
    if t == "array":
        if "prefixItems" in node:
            return "[" + ", ".join(_type_of(n) for n in node["prefixItems"]) + "]"
        return "[" + (_type_of(node["items"]) if "items" in node else "any") + "]"
    if isinstance(t, list):
        return " \\| ".join(t)
    if t == "object" and "additionalProperties" in node and isinstance(node["additionalProperties"], dict):
        return "{string: " + _type_of(node["additionalProperties"]) + "}"
    return t or "any"


def _dim(node: dict) -> str:
    if "const" in node:
        return str(node["const"])
    return f"{node.get('minimum', 0)}..{node.get('maximum', '')}"


def _bounds(node: dict) -> str:
    out = []
    for key, sign in (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<")):
        if key in node:
            out.append(f"{sign} {node[key]:g}" if isinstance(node[key], float) else f"{sign} {node[key]}")
    for key, word in (("maxItems", "at most {} items"), ("maxLength", "at most {} characters")):
        if key in node:
            out.append(word.format(node[key]))
    if "pattern" in node:
        out.append(f"pattern `{node['pattern']}`")
    return ", ".join(out)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _fields_table(node: dict) -> str:
    required = set(node.get("required", ()))
    rows = ["| field | type | required | bounds | default | meaning |", "|---|---|---|---|---|---|"]
    for name, prop in node.get("properties", {}).items():
        default = f"`{json.dumps(prop['default'])}`" if "default" in prop else ""
        rows.append(
            f"| `{name}` | {_type_of(prop)} | {'yes' if name in required else ''} | {_cell(_bounds(prop))} "
            f"| {_cell(default)} | {_cell(prop.get('description', ''))} |"
        )
    return "\n".join(rows) + "\n"


def _schema_sections(schema: dict, level: str) -> list[str]:
    parts = [_cell(schema.get("description", "")) + "\n", _fields_table(schema)]
    for name, sub in schema.get("$defs", {}).items():
        parts.append(f"{level} `{name}`\n\n{_cell(sub.get('description', ''))}\n")
        if "properties" in sub:
            parts.append(_fields_table(sub))
        else:
            parts.append(f"Type: {_type_of(sub)}\n")
    return parts


def message_schemas() -> dict[str, dict]:
    """File name -> JSON Schema of every message (what ``shipsim schema`` writes)."""
    from shipsim.common.messages import MESSAGES
    from shipsim.common.schema import json_schema, schema_filename

    return {schema_filename(m): json_schema(m) for m in MESSAGES}


def scenario_schema() -> dict:
    from shipsim.services.world.scenario import json_schema

    return json_schema()


def messages_page() -> str:
    """One section per message: its schema name, its fields with types, bounds and units."""
    from shipsim.common.messages import MESSAGES
    from shipsim.common.schema import json_schema, schema_filename

    parts = [
        "# Messages (reference)\n",
        "Generated from `common/messages.py` (the pydantic models) through the same JSON Schemas that\n"
        "`shipsim schema --out DIR` writes; each heading links its schema file. The wire format is in\n"
        "[Messages](../concepts/messages.md). Every payload also carries `schema`, `stamp` and `seq`.\n",
    ]
    for m in MESSAGES:
        schema = json_schema(m)
        name = schema_filename(m)
        parts.append(f"## {m.__name__} (`{m.SCHEMA}`)\n\nJSON Schema: [{name}](schemas/{name})\n")
        parts += _schema_sections(schema, "###")
    return "\n".join(parts)


def scenario_page() -> str:
    """The scenario file format, every table and field, from the scenario file's JSON Schema."""
    parts = [
        "# Scenario file format (reference)\n",
        "Generated from the scenario models of `services/world/scenario.py` (their JSON Schema is\n"
        "[shipsim.ScenarioFile.schema.json](schemas/shipsim.ScenarioFile.schema.json), also written by\n"
        "`shipsim schema`). A how-to with a full example: [Write a scenario](../howto/scenario.md).\n"
        "Positions are `[north, east]` in metres, angles `*_deg` from north, clockwise.\n",
        "## The file (top level)\n",
    ]
    parts += _schema_sections(scenario_schema(), "##")
    return "\n".join(parts)


# --- the Python API (mkdocstrings) -------------------------------------------------------


def _package_folders() -> dict[str, Path]:
    """Every package pyproject.toml installs, and the folder it comes from (``package-dir``)."""
    import tomllib

    setup = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping = setup["package-dir"]
    out = {}
    for package in setup["packages"]:
        base = max((k for k in mapping if package == k or package.startswith(k + ".")), key=len)
        out[package] = (
            ROOT / mapping[base] / Path(*package[len(base) :].lstrip(".").split(".") if package != base else ())
        )
    return out


def api_modules() -> list[str]:
    """Every module the package installs, by its dotted name (``shipsim.common.keys``...): the
    packages of pyproject.toml and their ``.py`` files, ``__main__`` left out."""
    out = []
    for package, folder in _package_folders().items():
        for path in sorted(folder.glob("*.py")):
            if path.name != "__main__.py":
                out.append(package if path.name == "__init__.py" else f"{package}.{path.stem}")
    return sorted(out)


def api_pages() -> dict[str, str]:
    """``reference/api/<module>.md`` -> a mkdocstrings page, and the index linking them all."""
    pages = {f"{m}.md": f"# `{m}`\n\n::: {m}\n" for m in api_modules()}
    rows = "\n".join(f"- [`{m}`]({m}.md)" for m in api_modules())
    pages["index.md"] = (
        "# Python API\n\n"
        "Generated by mkdocstrings from the docstrings (numpydoc, with units). The repository keeps short\n"
        "folder names (`common/`, `services/`, `deploy/`) that install as `shipsim.common`,\n"
        "`shipsim.services` and `shipsim.deploy` (pyproject's `[tool.setuptools] package-dir`); the\n"
        "site's build lays that tree out for griffe (`docs/gen/hooks.py`).\n\n"
        f"{rows}\n"
    )
    return pages


def api_source_tree(dest: Path) -> Path:
    """Lay out ``dest/shipsim`` as it installs (symbolic links), for griffe's static loader.

    griffe finds ``shipsim`` in ``shipsim/`` but not ``shipsim.common`` in ``common/``: the package-dir
    mapping of pyproject.toml is setuptools', not a Python path. Returns ``dest``.
    """
    pkg = dest / "shipsim"
    if pkg.exists():
        for link in pkg.iterdir():
            link.unlink()
    pkg.mkdir(parents=True, exist_ok=True)
    for entry in (ROOT / "shipsim").iterdir():
        if entry.name != "__pycache__":
            (pkg / entry.name).symlink_to(entry)
    for name in ("common", "services", "deploy"):
        (pkg / name).symlink_to(ROOT / name)
    return dest


# --- benchmarks --------------------------------------------------------------------------


def load_benchmarks(path: Path = BENCHMARKS_JSON) -> dict:
    """The committed benchmark JSON: ``tables`` (curated rows) and ``runs`` (bench-results.json documents)."""
    return json.loads(path.read_text())


def benchmark_table(data: dict, table_id: str) -> str:
    """One curated table of the benchmark JSON, its columns in the order the file gives."""
    table = next((t for t in data["tables"] if t["id"] == table_id), None)
    if table is None:
        raise KeyError(f"no benchmark table {table_id!r}; {[t['id'] for t in data['tables']]}")
    columns = table["columns"]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in table["rows"]:
        missing = set(columns.values()) - set(row)
        if missing:
            raise ValueError(f"benchmark row {row} lacks {sorted(missing)}")
        lines.append("| " + " | ".join(_cell(row[key]) for key in columns.values()) + " |")
    return "\n".join(lines) + "\n"


def _number(value) -> str:
    if value is None:
        return ""
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def benchmark_runs(data: dict) -> str:
    """Every ``python -m benchmarks`` run in the JSON: when, where, what it measured, line by line."""
    parts = []
    for run in data["runs"]:
        m = run.get("machine", {})
        where = ", ".join(f"{k} {v}" for k, v in m.items() if not isinstance(v, dict | list))
        versions = ", ".join(f"{k} {v}" for k, v in run.get("versions", {}).items() if v)
        parts.append(
            f"**Run of {run['started']}** ({'--quick' if run.get('quick') else 'full'}, {run.get('wall_time_s')} s;"
            f" {where}; {versions}){': problems: ' + '; '.join(run['problems']) if run.get('problems') else ''}\n"
        )
        if run.get("note"):
            parts.append(f"{run['note']}\n")
        parts.append("| module | name | metric | value | unit | baseline | ratio | params |")
        parts.append("|---|---|---|---|---|---|---|---|")
        for r in run["results"]:
            params = ", ".join(f"{k}={v}" for k, v in r.get("params", {}).items())
            parts.append(
                f"| `{r.get('module', '')}` | {_cell(r['name'])} | {_cell(r['metric'])} | {_number(r['value'])} "
                f"| {_cell(r.get('unit', ''))} | {_number(r.get('baseline'))} | {_number(r.get('ratio'))} "
                f"| {_cell(params)} |"
            )
        parts.append("")
    return "\n".join(parts) if parts else "(no run in docs/data/benchmarks.json)\n"


GENERATED["benchmark figures"] = lambda: benchmark_table(load_benchmarks(), "figures")
GENERATED["benchmark runs"] = lambda: benchmark_runs(load_benchmarks())
