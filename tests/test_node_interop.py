"""Another language needs nothing but the schemas: Node.js decodes Python payloads and
validates them against the exported JSON Schemas (npm @msgpack/msgpack and ajv)."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from shipsim.common import codec
from shipsim.common.messages import MESSAGES, LidarScan, TwinShaft, VesselState
from shipsim.common.schema import write_schemas
from strategies import model_strategy

NODE_DIR = Path(__file__).parent / "node"


def _examples() -> list:
    """One drawn example of every message (deterministic: hypothesis' example database off)."""
    out = []
    for m in MESSAGES:

        @settings(max_examples=1, database=None, derandomize=True, suppress_health_check=list(HealthCheck))
        @given(model_strategy(m))
        def draw(x):
            out.append(x)

        draw()
    return out


@pytest.mark.skipif(shutil.which("node") is None, reason="Node.js is not installed")
def test_node_decodes_and_validates_python_payloads(tmp_path):
    if not (NODE_DIR / "node_modules" / "ajv").exists():
        pytest.skip("npm packages not installed (scripts/test installs them when npm exists)")
    schemas, payloads = tmp_path / "schemas", tmp_path / "payloads"
    write_schemas(schemas)
    payloads.mkdir()
    for i, msg in enumerate(_examples()):
        (payloads / f"example{i}-{type(msg).__name__}.msgpack").write_bytes(codec.encode(msg))
    # The schema fuzz's payloads (tests/helpers/schema_payloads.py), made from the schema
    # files alone: ajv must find every one valid, so the fuzz sends what the schemas allow.
    from helpers.schema_payloads import draw_payloads, load_schemas

    for name, schema in load_schemas(schemas).items():
        if schema["title"] in {m.SCHEMA for m in MESSAGES}:
            for i, raw in enumerate(draw_payloads(schema, 8, vessel_id="own")):
                (payloads / f"fuzz{i}-{name.replace('/', '.')}.msgpack").write_bytes(raw)
    ranges = np.array([1.5, np.inf, 0.25, 39.0], dtype="<f4")
    scan = LidarScan(
        stamp=0.5,
        vessel_id="onrt",
        angle_first=math.pi,
        angle_increment=-math.pi / 2,
        range_min=0.1,
        range_max=40.0,
        ranges=ranges,
    )
    (payloads / "LidarScan.msgpack").write_bytes(codec.encode(scan))
    (payloads / "LidarScan.expected.json").write_text(
        json.dumps({"ranges": [None if math.isinf(r) else float(r) for r in ranges]})
    )
    state = VesselState(
        stamp=0.5,
        vessel_id="otter",
        kind="otter",
        x=1.0,
        y=2.0,
        psi=0.5,
        actuators=TwinShaft(shaft_speed_port=3.0, shaft_speed_starboard=4.0),
    )
    (payloads / "VesselState.msgpack").write_bytes(codec.encode(state))
    env = {**os.environ, "SHIPSIM_SCHEMAS": str(schemas), "SHIPSIM_PAYLOADS": str(payloads)}
    p = subprocess.run(
        ["node", "--test", "validate.test.mjs"], cwd=NODE_DIR, env=env, capture_output=True, text=True, timeout=120
    )
    assert p.returncode == 0, p.stdout + p.stderr
    assert "# fail 0" in p.stdout and "# pass 4" in p.stdout
