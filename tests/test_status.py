"""``shipsim status`` joins where it is told: a Zenoh config file's own endpoints; a network
that cannot be reached is one line and exit 3, never a traceback."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from shipsim.common.bus import Bus
from shipsim.common.zenoh_config import BusConfig, file_endpoints
from shipsim.deploy.launcher import free_port
from shipsim.deploy.status import Target


def _client_file(tmp_path, endpoint: str, mode: str = "client"):
    path = tmp_path / f"{mode}.json5"
    path.write_text(
        f'{{ mode: "{mode}", connect: {{ endpoints: ["{endpoint}"] }}, listen: {{ endpoints: [] }},\n'
        "  scouting: { multicast: { enabled: false } } }\n"
    )
    return path


def _status(*args):
    return subprocess.run(
        [sys.executable, "-m", "shipsim", "status", *args], capture_output=True, text=True, timeout=60
    )


def test_a_target_takes_the_endpoints_of_its_config_file(tmp_path):
    path = _client_file(tmp_path, "tcp/127.0.0.1:7999")
    assert file_endpoints(str(path)) == ["tcp/127.0.0.1:7999"]
    assert Target(None, str(path)).endpoints() == ["tcp/127.0.0.1:7999"]
    assert Target("tcp/127.0.0.1:8000", str(path)).endpoints() == ["tcp/127.0.0.1:8000"]  # --connect wins
    assert Target().endpoints() == ["tcp/127.0.0.1:7447"]
    config = Target(None, str(path)).bus_config()
    assert config.connect == [] and config.config_file == str(path) and config.mode is None  # the file's, as written
    assert json.loads(config.build().get_json("connect/endpoints")) == ["tcp/127.0.0.1:7999"]
    assert json.loads(config.build().get_json("mode")) == "client"


@pytest.mark.integration
def test_status_joins_where_the_zenoh_config_file_says(tmp_path, router):
    with Bus("probe", "st1", BusConfig(connect=[router])) as service:
        service.announce()
        st = None
        for _ in range(5):  # the router learns the service's queryable a moment after it joins
            st = _status("--zenoh-config", str(_client_file(tmp_path, router)), "--run", "st1", "--json")
            if st.returncode == 0:
                break
        assert st.returncode == 0, st.stderr
        assert [r["service"] for r in json.loads(st.stdout)] == ["probe"]


@pytest.mark.integration
def test_a_network_that_cannot_be_reached_is_one_line_and_exit_3(tmp_path):
    nobody = f"tcp/127.0.0.1:{free_port()}"
    st = _status("--zenoh-config", str(_client_file(tmp_path, nobody)), "--run", "st2")
    assert st.returncode == 3, st.stderr
    assert "Traceback" not in st.stderr and len(st.stderr.strip().splitlines()) == 1
    assert nobody in st.stderr and "cannot join" in st.stderr


def test_a_config_file_that_does_not_exist_is_bad_usage(tmp_path):
    st = _status("--zenoh-config", str(tmp_path / "missing.json5"))
    assert st.returncode == 2 and "does not exist" in st.stderr and "Traceback" not in st.stderr
