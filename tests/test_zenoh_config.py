"""Session configuration: loopback-only defaults, files, environment, clear errors."""

from __future__ import annotations

import json

import pytest
import zenoh

from shipsim.common.zenoh_config import BusConfig, ConfigError


def _get(conf: zenoh.Config, key: str):
    return json.loads(conf.get_json(key))


def test_default_peer_is_loopback_only_without_multicast():
    conf = BusConfig().build()
    assert _get(conf, "mode") == "peer"
    assert _get(conf, "scouting/multicast/enabled") is False
    assert _get(conf, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert _get(conf, "connect/endpoints") == []


def test_router_and_client_defaults():
    assert _get(BusConfig(mode="router").build(), "listen/endpoints") == ["tcp/127.0.0.1:7447"]
    client = BusConfig(mode="client", connect=["tcp/127.0.0.1:7447"]).build()
    assert _get(client, "listen/endpoints") == [] and _get(client, "connect/endpoints") == ["tcp/127.0.0.1:7447"]


def test_no_default_ever_listens_on_every_interface():
    for mode in ("peer", "client", "router"):
        listen = _get(BusConfig(mode=mode).build(), "listen/endpoints")
        assert all("127.0.0.1" in ep for ep in listen)


def test_bad_mode_and_endpoint_are_clear_errors():
    with pytest.raises(ConfigError, match="mode"):
        BusConfig(mode="server")
    with pytest.raises(ConfigError, match="endpoint"):
        BusConfig(connect=["localhost"])


def test_config_file_and_environment(tmp_path, monkeypatch):
    f = tmp_path / "z.json5"
    f.write_text(
        '{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7999"] }, '
        "scouting: { multicast: { enabled: false } } }"
    )
    conf = BusConfig(mode="client", config_file=str(f)).build()
    assert _get(conf, "connect/endpoints") == ["tcp/127.0.0.1:7999"]
    monkeypatch.setenv("ZENOH_CONFIG", str(f))
    assert _get(BusConfig(mode="client").build(), "connect/endpoints") == ["tcp/127.0.0.1:7999"]
    # explicit --connect still wins over the file
    assert _get(BusConfig(mode="client", connect=["tcp/127.0.0.1:7000"]).build(), "connect/endpoints") == [
        "tcp/127.0.0.1:7000"
    ]


def test_missing_or_broken_config_file(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        BusConfig(config_file=str(tmp_path / "nope.json5")).build()
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(ConfigError, match="bad.json5"):
        BusConfig(config_file=str(bad)).build()


def test_to_args_round_trips():
    import argparse

    from shipsim.common.zenoh_config import add_bus_arguments, bus_config_from_args

    cfg = BusConfig(mode="client", connect=["tcp/127.0.0.1:1"], listen=["tcp/127.0.0.1:2"], config_file="f.json5")
    p = argparse.ArgumentParser()
    add_bus_arguments(p)
    assert bus_config_from_args(p.parse_args(cfg.to_args())) == cfg


def test_shipped_config_files_load():
    from pathlib import Path

    import shipsim.deploy

    folder = Path(shipsim.deploy.__file__).parent / "zenoh"
    files = sorted(folder.glob("*.json5"))
    assert files
    for f in files:
        conf = BusConfig(mode=json.loads(zenoh.Config.from_file(str(f)).get_json("mode")), config_file=str(f)).build()
        assert _get(conf, "scouting/multicast/enabled") is False
        assert all("0.0.0.0" not in ep for ep in _get(conf, "listen/endpoints"))


def test_a_config_file_keeps_its_own_mode_unless_the_command_line_says_otherwise(tmp_path):
    import argparse

    from shipsim.common.zenoh_config import add_bus_arguments, bus_config_from_args

    f = tmp_path / "client.json5"
    f.write_text(
        '{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7447"] }, '
        "scouting: { multicast: { enabled: false } } }"
    )
    p = argparse.ArgumentParser()
    add_bus_arguments(p)
    mode = lambda *argv: json.loads(bus_config_from_args(p.parse_args(list(argv))).build().get_json("mode"))  # noqa: E731
    assert mode("--zenoh-config", str(f)) == "client"  # a secure-client file makes a client
    assert mode("--zenoh-config", str(f), "--zenoh-mode", "peer") == "peer"
    assert mode() == "peer"  # no file: the service's default
    r = argparse.ArgumentParser()
    add_bus_arguments(r, default_mode="router")
    assert json.loads(bus_config_from_args(r.parse_args([])).build().get_json("mode")) == "router"
