"""The dependency rules of docs/concepts/architecture.md, checked on the source (what may import what)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]
SERVICES = sorted(p.name for p in (ROOT / "services").iterdir() if (p / "__init__.py").exists())


def _runtime_nodes(tree: ast.AST):
    """Every node but those under ``if TYPE_CHECKING:`` (imports for annotations only)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            yield from (n for child in node.orelse for n in [child, *_runtime_nodes(child)])
            continue
        yield node
        yield from _runtime_nodes(node)


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    out = []
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the file's package
                pkg = path.parent.relative_to(ROOT).parts
                base = list(pkg[: len(pkg) - node.level + 1])
                out.append("shipsim." + ".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                out.append(node.module)
    return out


def _files(folder: str):
    return sorted((ROOT / folder).rglob("*.py"))


def test_common_imports_no_service():
    for f in _files("common"):
        bad = [m for m in _imports(f) if m.startswith(("shipsim.services", "shipsim.deploy", "services", "deploy"))]
        assert not bad, f"{f}: {bad}"


def test_a_service_imports_common_and_its_own_folder_only():
    for svc in SERVICES:
        for f in _files(f"services/{svc}"):
            for m in _imports(f):
                if m.startswith("shipsim.services."):
                    assert m.split(".")[2] == svc, f"{f} imports another service: {m}"
                assert not m.startswith(("common", "services")), f"{f}: bare import {m}"


def test_deploy_imports_no_service_code():
    for f in _files("deploy"):
        assert not [m for m in _imports(f) if m.startswith("shipsim.services")], f


#: Imports that put a module on the transport.
TRANSPORT = (
    "zenoh",
    "socket",
    "shipsim.common.bus",
    "shipsim.common.host",
    "shipsim.common.service",
    "shipsim.common.zenoh_config",
    "shipsim.deploy.launcher",
)
#: What a module's "May touch:" line says about itself -> the imports that would break the claim.
CLAIMS = {
    r"\bno zenoh\b": TRANSPORT,
    r"\bno transport\b": TRANSPORT,
    r"(^|\. |\()pure\b": TRANSPORT + ("time",),
    r"\bno clock\b": ("time",),
    r"may touch: nothing\b(?! but)": TRANSPORT + ("time",),
    r"may touch: nothing but\b": TRANSPORT,
    r"may touch: math only\b": TRANSPORT + ("time",),
}


def _modules() -> list[Path]:
    """Every module of the core packages (common, services, deploy) and of shipsim itself."""
    files = [f for folder in ("common", "services", "deploy", "shipsim") for f in _files(folder)]
    return [f for f in files if f.name not in ("__init__.py", "__main__.py")]


def _may_touch(path: Path) -> str:
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    start = doc.find("May touch:")
    return "" if start < 0 else " ".join(doc[start:].split("\n\n")[0].split())


def test_every_core_module_says_what_it_may_touch():
    missing = [
        str(f.relative_to(ROOT)) for f in _modules() if f.parts[-2] != "commands" and not _may_touch(f)
    ]  # commands: the CLI's own table
    assert not missing, f"no 'May touch:' in the first docstring of {missing}"


def test_every_module_keeps_what_its_docstring_claims():
    """A module that says it is free of Zenoh, pure, or clock-free imports none of those:
    every module is checked, not a hand-picked list."""
    import re

    checked = 0
    for f in _modules():
        claim = _may_touch(f).lower()
        banned = {m for pattern, mods in CLAIMS.items() if re.search(pattern, claim) for m in mods}
        if not banned:
            continue
        checked += 1
        bad = [m for m in _imports(f) if m in banned or m.split(".")[0] in banned]
        assert not bad, f"{f.relative_to(ROOT)} says {claim[:80]!r} but imports {bad}"
    assert checked >= 30  # the models, kernels, planners, judge, codec, messages, ...


def test_every_package_folder_is_installed():
    import tomllib

    declared = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    mapping = {
        "common": "shipsim.common",
        "services": "shipsim.services",
        "deploy": "shipsim.deploy",
        "shipsim": "shipsim",
    }
    for init in ROOT.rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT).parts
        if rel[0] not in mapping or ".venv" in rel:
            continue
        name = ".".join([mapping[rel[0]], *rel[1:]])
        assert name in declared, f"{name} is not in pyproject's packages"


def test_every_data_file_is_shipped():
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    for folder, pattern in (
        ("services/dynamics", "data/*.toml"),
        ("common", "data/*.toml"),
        ("services/world", "scenarios/*.toml"),
        ("services/autonomy", "data/*.toml"),
        ("deploy", "zenoh/*.json5"),
    ):
        assert list((ROOT / folder).glob(pattern)), folder
        assert pattern in data["shipsim." + folder.replace("/", ".")], folder
