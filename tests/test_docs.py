"""The documentation site: it builds with ``mkdocs build --strict`` offline, its generated pages cover
everything they are generated from, the README is one screen with the two Quick start commands,
and every command block in docs/ is either run here or says what it needs."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.docs_pages import pages

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"

#: Fence languages whose blocks are shell commands (an untagged fence counts too).
SHELL = {"", "sh", "bash", "console", "shell"}
#: What must stand on the last non-blank line before a command block that this file does not run.
MARKER = re.compile(r"^<!-- (needs|tested): (.+?) -->$")

#: Command blocks of docs/ that test_the_cheap_command_blocks_run runs, as the page writes them.
RUN = {
    "howto/scenario.md": [
        "shipsim scenario list\nshipsim scenario show scenario1 > mine.toml\nshipsim scenario validate mine.toml"
    ],
    "howto/other-language.md": ["shipsim schema --out schemas\nshipsim keys --run demo --vessel own"],
}


def _fenced_blocks(text: str):
    """``(language, body, the last non-blank line before the fence)`` of every fenced block."""
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"^```(\w*)\s*$", lines[i])
        if m:
            j = i + 1
            while not lines[j].startswith("```"):
                j += 1
            before = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
            yield m.group(1), "\n".join(lines[i + 1 : j]), before.strip()
            i = j
        i += 1


def _command_blocks():
    for path in sorted(DOCS.rglob("*.md")):
        for lang, body, before in _fenced_blocks(path.read_text()):
            if lang in SHELL:
                yield path.relative_to(DOCS).as_posix(), body, before


@pytest.mark.timeout(240)
def test_the_site_builds_strict_and_offline(tmp_path):
    """``mkdocs build --strict`` (a warning fails it: a broken link, an unresolved API page, a bad
    docstring), with every proxy pointed at a closed port so that a plugin that fetched would fail."""
    config = (ROOT / "mkdocs.yml").read_text()
    # a link to a heading that does not exist is only "info" in mkdocs unless validation says warn
    assert re.search(r"^validation:\n  anchors: warn$", config, re.M), "mkdocs.yml: keep validation.anchors: warn"
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", DISABLE_MKDOCS_2_WARNING="true")
    for var in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "all_proxy", "ALL_PROXY"):
        env[var] = "http://127.0.0.1:9"
    env.pop("no_proxy", None), env.pop("NO_PROXY", None)
    site = tmp_path / "site"
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(site)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=220,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-5000:]
    html = (site / "index.html").read_text()
    assert "fonts.googleapis" not in html and "fonts.gstatic" not in html
    remote = re.compile(r"<(?:script|link)[^>]+(?:src|href)=\"(?:https?:)?//", re.I)
    role = re.compile(r":(?:mod|data|func|class|meth|attr):<code>")  # a docstring's Sphinx role, shown raw
    for page in site.rglob("*.html"):
        text = page.read_text()
        assert not remote.search(text), f"{page} loads an asset from another host"
        assert not role.search(text), f"{page} shows a Sphinx role's name"
    api = (site / "reference" / "api" / "shipsim.common.keys" / "index.html").read_text()
    assert "markdown_table" in api  # the API page resolved shipsim.common (package-dir common/)
    assert (site / "reference" / "schemas" / "shipsim.Tick.v1.schema.json").exists()


def test_readme_is_one_screen_with_the_two_quick_start_commands():
    text = README.read_text()
    assert len(text.encode()) <= 4096, f"README.md is {len(text.encode())} bytes; at most 4 KB"
    section = text.split("\n## Quick start\n", 1)[1].split("\n## ", 1)[0]
    blocks = list(_fenced_blocks(section))
    assert [b[1] for b in blocks] == ["scripts/quickstart\nscripts/test"]
    assert "](docs/view/" in text  # the one picture: the live view
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        if not target.startswith(("http://", "https://")):
            assert (ROOT / target).exists(), f"README links {target}, which does not exist"


def test_every_command_block_runs_in_a_test_or_says_what_it_needs():
    run = {(page, body) for page, bodies in RUN.items() for body in bodies}
    seen = set()
    for page, body, before in _command_blocks():
        seen.add((page, body))
        if (page, body) in run:
            continue
        m = MARKER.match(before)
        assert m, f"docs/{page}: a command block neither run by tests/test_docs.py nor marked:\n{body}"
        kind, what = m.groups()
        if kind == "tested":
            file, _, name = what.partition("::")
            assert re.search(rf"^def {re.escape(name)}\(", (ROOT / file).read_text(), re.M), (
                f"docs/{page}: marked as tested by {what}, which does not exist"
            )
    assert run <= seen, f"RUN lists blocks no page has: {run - seen}"


def _run_line(line: str, cwd: Path) -> tuple[int, str]:
    """One line of a command block: ``shipsim ARGS [> FILE]`` runs ``shipsim.cli.main`` (what the
    ``shipsim`` script calls) in this process, with the shell's redirection; any other line, bash."""
    m = re.fullmatch(r"shipsim ([^<>|&;$`]*?)(?: > (\S+))?", line.strip())
    if m is None:
        r = subprocess.run(["bash", "-e", "-c", line], cwd=cwd, capture_output=True, text=True, timeout=100)
        return r.returncode, r.stdout + r.stderr
    from shipsim.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(shlex.split(m.group(1)))
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
        if m.group(2):
            (cwd / m.group(2)).write_text(out.getvalue())
    finally:
        os.chdir(old)
    return code, out.getvalue()[-2000:] + err.getvalue()[-2000:]


@pytest.mark.timeout(120)
def test_the_cheap_command_blocks_run(tmp_path):
    for page, bodies in RUN.items():
        for body in bodies:
            for line in body.splitlines():
                code, output = _run_line(line, tmp_path)
                assert code == 0, f"docs/{page}: {line}\n{output}"
    assert "name = " in (tmp_path / "mine.toml").read_text()  # the redirection wrote the scenario
    assert (tmp_path / "schemas" / "shipsim.ScenarioFile.schema.json").exists()


def test_the_cli_reference_has_every_command_and_every_service():
    from shipsim.commands import COMMANDS
    from shipsim.deploy.registry import SERVICES

    gen = pages()
    progs = [prog for prog, _ in gen.shipsim_commands()]
    assert {f"shipsim {name}" for name in COMMANDS} <= set(progs)
    assert "shipsim scenario validate" in progs  # nested subcommands too
    assert {s.module for s in SERVICES.values()} <= set(gen.service_modules())
    for module in gen.service_modules():
        assert "usage:" in gen.module_help(module), module


def test_the_message_and_scenario_references_cover_every_type():
    from shipsim.common.messages import MESSAGES

    gen = pages()
    text = gen.messages_page()
    for m in MESSAGES:
        assert f"## {m.__name__} (`{m.SCHEMA}`)" in text
        for field in m.model_fields:
            assert f"| `{field}` |" in text, f"{m.__name__}.{field}"
    scenario = gen.scenario_page()
    schema = gen.scenario_schema()
    for name, sub in schema["$defs"].items():
        assert f"## `{name}`" in scenario
        for field in sub.get("properties", {}):
            assert f"| `{field}` |" in scenario, f"{name}.{field}"


def test_the_api_reference_has_a_page_per_module():
    gen = pages()
    names = set(gen.api_modules())
    for folder, package in (("common", "shipsim.common"), ("deploy", "shipsim.deploy"), ("shipsim", "shipsim")):
        for path in (ROOT / folder).glob("*.py"):
            if path.stem not in ("__init__", "__main__"):
                assert f"{package}.{path.stem}" in names
    for path in (ROOT / "services").rglob("*.py"):
        if path.stem not in ("__init__", "__main__"):
            rel = path.relative_to(ROOT / "services").with_suffix("")
            assert ".".join(("shipsim.services", *rel.parts)) in names
    assert set(gen.api_pages()) == {f"{m}.md" for m in names} | {"index.md"}


def test_an_unknown_generated_part_is_an_error():
    with pytest.raises(KeyError, match="unknown generated part"):
        pages().fill_generated("<!-- generated: no such table -->")


def test_the_benchmark_tables_render_every_row_of_the_committed_json():
    gen = pages()
    data = gen.load_benchmarks()
    text = gen.fill_generated((DOCS / "benchmarks.md").read_text())
    figures = data["tables"][0]
    assert figures["rows"] and text.count("\n| ") >= len(figures["rows"])
    modules = {p.stem for p in (ROOT / "benchmarks").glob("*.py")}
    for row in figures["rows"]:
        assert " ".join(row["what"].split()) in text
        assert row["module"] is None or row["module"] in modules, f"{row['module']} is no benchmark module"
    for run in data["runs"]:
        assert {"started", "machine", "versions", "results"} <= set(run)
        for r in run["results"]:
            assert r["module"] in modules and f"| `{r['module']}` | {r['name']} |" in text
    with pytest.raises(KeyError, match="no benchmark table"):
        gen.benchmark_table(data, "nothing")
