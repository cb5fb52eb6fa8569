"""The dependency rules of README "Architecture", checked on the source (what may import what)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]
SERVICES = sorted(p.name for p in (ROOT / "services").iterdir() if (p / "__init__.py").exists())


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    out = []
    for node in ast.walk(tree):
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


def test_cores_are_free_of_zenoh_files_and_clocks():
    cores = ["services/dynamics/otter.py", "services/dynamics/mmg.py", "services/dynamics/integrators.py",
             "services/dynamics/kinematics.py", "services/dynamics/vessel.py", "services/dynamics/maneuvers.py",
             "services/lidar/raycast.py", "services/lidar/sensor.py", "services/world/judge.py",
             "services/world/paths.py", "common/geometry.py", "common/messages.py", "common/codec.py"]
    for c in cores:
        mods = _imports(ROOT / c)
        assert not [m for m in mods if m.split(".")[0] in ("zenoh", "time", "socket")], (c, mods)
        assert "shipsim.common.bus" not in mods, c


def test_every_package_folder_is_installed():
    import tomllib

    declared = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    mapping = {"common": "shipsim.common", "services": "shipsim.services", "deploy": "shipsim.deploy",
               "shipsim": "shipsim"}
    for init in ROOT.rglob("__init__.py"):
        rel = init.parent.relative_to(ROOT).parts
        if rel[0] not in mapping or ".venv" in rel:
            continue
        name = ".".join([mapping[rel[0]], *rel[1:]])
        assert name in declared, f"{name} is not in pyproject's packages"


def test_every_data_file_is_shipped():
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    for folder, pattern in (("services/dynamics", "data/*.toml"), ("services/world", "scenarios/*.toml"),
                            ("services/autonomy", "data/*.toml"), ("deploy", "zenoh/*.json5")):
        assert list((ROOT / folder).glob(pattern)), folder
        assert pattern in data["shipsim." + folder.replace("/", ".")], folder
