"""``shipsim maneuver``: one vessel model alone, no bus (the work is
:mod:`shipsim.services.dynamics.maneuver_cli`)."""

from __future__ import annotations

import argparse

from shipsim.services.dynamics import maneuver_cli

HELP = "simulate one vessel model: schedule, turning circle, zigzag"
DESCRIPTION = maneuver_cli.DESCRIPTION


def add_arguments(p: argparse.ArgumentParser) -> None:
    maneuver_cli.add_arguments(p)


def run(args: argparse.Namespace) -> int:
    return maneuver_cli.run(args)
