"""``shipsim scenario``: list, show, validate and generate scenario files (the work is
:mod:`shipsim.services.world.scenario_cli`)."""

from __future__ import annotations

import argparse

HELP = "list, show, validate and generate scenarios"
DESCRIPTION = "Scenario files: list | show NAME | validate FILE | random --seed N --out FILE."


def add_arguments(p: argparse.ArgumentParser) -> None:
    from shipsim.services.world import scenario_cli

    scenario_cli.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    from shipsim.services.world import scenario_cli

    return scenario_cli.run(args)
