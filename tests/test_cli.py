"""The command line: helpful --help, unknown options and bad values rejected with exit 2."""

from __future__ import annotations

import subprocess
import sys

import pytest


def shipsim(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "shipsim", *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("cmd", [[], ["schema"], ["keys"], ["lockstep-check"]])
def test_help_describes_each_command(cmd):
    p = shipsim(*cmd, "--help")
    assert p.returncode == 0 and "usage: shipsim" in p.stdout and len(p.stdout) > 200


@pytest.mark.parametrize(
    "module",
    ["shipsim.services.clock", "shipsim.services.clock.echo", "shipsim.deploy.router", "shipsim.services.dynamics"],
)
def test_every_entry_point_has_help_with_the_zenoh_options(module):
    p = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0
    for opt in ("--zenoh-mode", "--connect", "--listen", "--zenoh-config"):
        assert opt in p.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--bogus"],
        ["schema"],
        ["schema", "--out", "x", "--bogus"],
        ["nope"],
        ["lockstep-check", "--steps", "many"],
        ["lockstep-check", "--steps", "0"],
        ["lockstep-check", "--run", "a/b"],
        ["run", "scenario1", "--window", "0"],
        ["run", "scenario1", "--window", "51"],
        ["run", "scenario1", "--window", "x"],
    ],
)
def test_bad_usage_exits_2_without_traceback(args):
    p = shipsim(*args)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and p.stderr.strip()


def test_run_help_states_the_window_limits_the_code_uses():
    from shipsim.common.lockstep import DEFAULT_WINDOW, MAX_WINDOW

    help_text = " ".join(shipsim("run", "--help").stdout.split())
    assert f"1 .. {MAX_WINDOW} (default {DEFAULT_WINDOW})" in help_text


def test_keys_command_fills_in_ids():
    p = shipsim("keys", "--run", "r7", "--vessel", "otter1")
    assert p.returncode == 0 and "shipsim/r7/vessel/otter1/cmd" in p.stdout


def test_version():
    p = shipsim("--version")
    assert p.returncode == 0 and p.stdout.startswith("shipsim ")


def test_clock_rejects_bad_values():
    p = subprocess.run(
        [sys.executable, "-m", "shipsim.services.clock", "--run", "r", "--participant", "a", "--dt", "-1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2 and "--dt" in p.stderr


@pytest.mark.parametrize(
    "argv",
    [
        ["shipsim.services.dynamics", "--run", "r", "--vessel", "o1:otter", "--connect", "foo"],
        ["shipsim.services.dynamics", "--run", "r/x", "--vessel", "o1:otter"],
        ["shipsim.services.dynamics", "--run", "r", "--vessel", "o1:otter", "--zenoh-config", "/nonexistent.json5"],
        ["shipsim.services.dynamics", "--run", "r", "--vessel", "o1:otter", "--mode", "realtime", "--rate", "inf"],
        ["shipsim.services.dynamics", "--run", "r", "--vessel", "o1:otter", "--params", "o1=/"],
        ["shipsim.services.clock", "--run", "r", "--participant", "a", "--connect", "foo"],
        ["shipsim.services.clock", "--run", "r", "--participant", "a/b"],
        ["shipsim.services.clock", "--run", "r", "--participant", "a", "--dt", "nan"],
        ["shipsim.services.clock", "--run", "r", "--participant", "a", "--step-timeout", "-1"],
        ["shipsim.services.clock", "--run", "r", "--participant", "a", "--window", "0"],
        ["shipsim.services.viewer", "--run", "r", "--rrd", "v.rrd", "--nice", "20"],
        ["shipsim.services.clock.echo", "--run", "r*", "--name", "a"],
        ["shipsim.deploy.router", "--listen", "nonsense"],
    ],
)
def test_services_refuse_bad_configuration_with_exit_2(argv):
    p = subprocess.run([sys.executable, "-m", *argv], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and p.stderr.strip()


def test_unwritable_outputs_are_usage_errors(tmp_path):
    p = shipsim("schema", "--out", "/proc/nonexistent/dir")
    assert p.returncode == 2 and "cannot write" in p.stderr and "Traceback" not in p.stderr
    p = shipsim(
        "maneuver",
        "--vessel",
        "onrt",
        "--turning-circle",
        "10",
        "--duration",
        "5",
        "--out",
        str(tmp_path / "missing" / "x.csv"),
    )
    assert p.returncode == 2 and "cannot write" in p.stderr and "Traceback" not in p.stderr
