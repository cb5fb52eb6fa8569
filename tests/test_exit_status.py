"""One exit-status enum: every module-level ``EXIT_*`` name in the code means what the enum says."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

from shipsim.common.exit_status import ExitStatus

ROOT = Path(__file__).parents[1]
MEANING = {
    "EXIT_OK": ExitStatus.OK,
    "EXIT_GOAL": ExitStatus.GOAL_NOT_MET,
    "EXIT_USAGE": ExitStatus.USAGE,
    "EXIT_INFRA": ExitStatus.INFRA,
}
PACKAGES = {
    "common": "shipsim.common",
    "services": "shipsim.services",
    "deploy": "shipsim.deploy",
    "shipsim": "shipsim",
}


def _modules_defining_exit_names():
    for folder, package in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(path.read_text())
            names = {
                t.id
                for node in tree.body
                if isinstance(node, ast.Assign)
                for target in node.targets
                for t in ast.walk(target)
                if isinstance(t, ast.Name) and t.id.startswith("EXIT_")
            }
            if names:
                rel = path.relative_to(ROOT / folder).with_suffix("")
                parts = [p for p in rel.parts if p != "__init__"]
                yield ".".join([package, *parts]), names


def test_the_values_are_the_documented_exit_statuses():
    assert [int(s) for s in ExitStatus] == [0, 1, 2, 3, 130]


def test_every_exit_name_in_the_code_has_the_enum_value_of_its_meaning():
    found = dict(_modules_defining_exit_names())
    assert "shipsim.common.service" in found  # EXIT_USAGE, EXIT_INFRA: the services' names
    for module, names in found.items():
        mod = importlib.import_module(module)
        for name in names:
            assert getattr(mod, name) == MEANING[name], f"{module}.{name}"


def test_the_commands_return_the_enum(capsys):
    import argparse

    from shipsim.commands import load

    args = argparse.Namespace(markdown=False, run=None, vessel=None, service="")
    assert load("keys").run(args) is ExitStatus.USAGE
    args.service = None
    assert load("keys").run(args) is ExitStatus.OK
