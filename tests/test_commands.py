"""The CLI is a table of subcommand modules: each has its help, its options (every one with
a help text), ``add_arguments`` and ``run``; ids on the command line are never silently empty."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest

from shipsim import cli
from shipsim.commands import COMMANDS, load


def _subparsers(parser: argparse.ArgumentParser):
    """(path, parser) of every (sub)command below ``parser``, recursively."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                for inner, subsub in _subparsers(sub):
                    yield f"{name} {inner}", subsub


@pytest.mark.parametrize("name", COMMANDS)
def test_every_subcommand_module_has_help_add_arguments_and_run(name):
    module = load(name)
    assert callable(module.add_arguments) and callable(module.run)
    assert module.HELP.strip() and module.DESCRIPTION.strip()


def test_the_parser_is_the_table():
    commands = dict(_subparsers(cli.build_parser()))
    assert [n for n in commands if " " not in n] == list(COMMANDS)
    for name in COMMANDS:
        assert commands[name].get_default("func") is load(name).run


def test_every_option_and_argument_of_every_subcommand_has_a_help_text():
    missing = []
    for path, parser in _subparsers(cli.build_parser()):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            if not action.help or action.help == argparse.SUPPRESS:
                missing.append(f"shipsim {path}: {'/'.join(action.option_strings) or action.dest}")
    assert not missing, missing


@pytest.mark.parametrize("name", COMMANDS)
def test_every_subcommand_help_works(name):
    p = subprocess.run([sys.executable, "-m", "shipsim", name, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.startswith(f"usage: shipsim {name}"), p.stderr
    assert "Traceback" not in p.stderr


def _id_options():
    """(subcommand, option) for every option of the CLI that takes an id."""
    ids = {"run", "run_id", "service"}
    for name in COMMANDS:
        parser = argparse.ArgumentParser()
        load(name).add_arguments(parser)
        for action in parser._actions:
            takes_vessel_id = action.dest == "vessel" and not action.choices  # --vessel onrt|otter is a kind
            if action.option_strings and (action.dest in ids or takes_vessel_id):
                yield name, action.option_strings[0]


ID_OPTIONS = list(_id_options())
POSITIONALS = {"run": ["scenario1"]}


def test_the_id_options_are_the_known_ones():
    assert {
        ("run", "--run-id"),
        ("status", "--run"),
        ("lockstep-check", "--run"),
        ("keys", "--run"),
        ("keys", "--vessel"),
        ("keys", "--service"),
    } == set(ID_OPTIONS)


@pytest.mark.parametrize(("command", "option"), ID_OPTIONS)
def test_an_empty_id_is_bad_usage_in_one_line(command, option, capsys, tmp_path):
    status = cli.main([command, *POSITIONALS.get(command, []), option, ""])
    err = capsys.readouterr().err
    assert status == 2
    assert len(err.strip().splitlines()) == 1 and "invalid" in err and "Traceback" not in err, err


def test_an_empty_run_id_is_refused_by_the_real_command_too():
    p = subprocess.run(
        [sys.executable, "-m", "shipsim", "run", "scenario1", "--run-id", ""],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "run id ''" in p.stderr, p.stderr


def test_the_old_module_level_names_of_the_cli_still_work():
    from shipsim.common.exit_status import ExitStatus

    assert cli.EXIT_USAGE == ExitStatus.USAGE == 2 and cli.EXIT_INFRA == ExitStatus.INFRA == 3
    assert ("shipsim/<run>/clock/tick",) == tuple(k for k, _ in cli.key_table() if k.endswith("/tick"))
