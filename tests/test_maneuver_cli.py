"""shipsim maneuver: outputs, metrics, user parameter files, and clear errors."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from shipsim.cli import main
from shipsim.services.dynamics.params import builtin_path

COLUMNS = "t,x,y,z,phi,theta,psi,u,v,w,p,q,r"


def _run(capsys, *args):
    code = main(["maneuver", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_turning_circle_prints_metrics_and_writes_csv(tmp_path, capsys):
    out_csv = tmp_path / "tc.csv"
    code, out, _ = _run(capsys, "--vessel", "onrt", "--turning-circle", "35", "--out", str(out_csv))
    assert code == 0
    m = json.loads(out)
    for key in (
        "advance_m",
        "transfer_m",
        "tactical_diameter_m",
        "steady_turning_radius_m",
        "speed_loss",
        "advance_L",
        "tactical_diameter_L",
    ):
        assert m[key] > 0, key
    assert m["tactical_diameter_L"] == pytest.approx(m["tactical_diameter_m"] / 3.147)
    header = out_csv.read_text().splitlines()[0]
    assert header == COLUMNS + ",rudder_angle,shaft_speed"


def test_zigzag_metrics(tmp_path, capsys):
    code, out, _ = _run(capsys, "--vessel", "kvlcc2", "--zigzag", "20/20", "--out", str(tmp_path / "z.csv"))
    assert code == 0
    m = json.loads(out)
    assert 0 < m["first_overshoot_deg"] < 20 and 0 < m["second_overshoot_deg"] < 30
    assert m["time_to_second_execute_s"] == m["executes_s"][1] > 0


def test_schedule_starts_at_rest_and_holds_each_row(tmp_path, capsys):
    sched = tmp_path / "s.csv"
    sched.write_text("t,shaft_speed_port,shaft_speed_starboard\n5,60,60\n")
    out_csv = tmp_path / "o.csv"
    code, out, _ = _run(
        capsys,
        "--vessel",
        "otter",
        "--schedule",
        str(sched),
        "--duration",
        "20",
        "--sample",
        "1",
        "--set",
        "payload_weight_load=false",
        "--out",
        str(out_csv),
    )
    assert code == 0
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == 21 and rows[0]["t"] == "0.0"
    assert float(rows[5]["x"]) == 0.0 and float(rows[5]["shaft_speed_port"]) == 0.0  # nothing before t = 5
    assert float(rows[20]["x"]) > 5 and float(rows[20]["shaft_speed_port"]) == pytest.approx(60, rel=1e-3)
    assert json.loads(out)["final"]["t"] == 20.0


def test_set_overrides_a_parameter(tmp_path, capsys):
    sched = tmp_path / "s.csv"
    sched.write_text("t,shaft_speed_port,shaft_speed_starboard\n0,90,90\n")
    finals = []
    for payload in ("0", "40"):
        code, out, _ = _run(
            capsys,
            "--vessel",
            "otter",
            "--schedule",
            str(sched),
            "--duration",
            "30",
            "--set",
            f"payload_kg={payload}",
            "--set",
            "payload_weight_load=false",
            "--out",
            str(tmp_path / "o.csv"),
        )
        assert code == 0
        finals.append(json.loads(out)["final"]["x"])
    assert finals[0] > finals[1]  # the heavier boat is slower


def test_own_parameter_file(tmp_path, capsys):
    mine = tmp_path / "mine.toml"
    mine.write_text(builtin_path("onrt").read_text().replace("rudder_area = 0.024", "rudder_area = 0.048"))
    results = []
    for extra in ([], ["--params", str(mine)]):
        code, out, _ = _run(
            capsys, "--vessel", "onrt", "--turning-circle", "35", "--out", str(tmp_path / "t.csv"), *extra
        )
        assert code == 0
        results.append(json.loads(out)["tactical_diameter_m"])
    assert results[1] < results[0]  # bigger rudders turn tighter


def test_plot_writes_a_png(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    png = tmp_path / "p.png"
    code, _, _ = _run(
        capsys,
        "--vessel",
        "onrt",
        "--turning-circle",
        "20",
        "--duration",
        "60",
        "--out",
        str(tmp_path / "t.csv"),
        "--plot",
        str(png),
    )
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--vessel", "otter", "--turning-circle", "35"], "--schedule"),
        (["--vessel", "otter", "--zigzag", "20/20"], "no rudder"),
        (["--vessel", "onrt", "--zigzag", "twenty"], "A/B"),
        (["--vessel", "onrt", "--turning-circle", "50"], "within"),
        (["--vessel", "onrt", "--turning-circle", "35", "--set", "bogus=1"], "unknown parameter"),
        (["--vessel", "onrt", "--turning-circle", "35", "--set", "rudder_area=-1"], "rudder_area"),
        (["--vessel", "onrt", "--turning-circle", "35", "--dt", "0"], "--dt"),
        (["--vessel", "onrt", "--turning-circle", "35", "--sample", "0.03"], "--sample"),
    ],
)
def test_bad_usage_exits_2_with_a_message(tmp_path, capsys, args, fragment):
    code, _, err = _run(capsys, *args, "--out", str(tmp_path / "o.csv"))
    assert code == 2 and fragment in err


@pytest.mark.parametrize(
    "content, fragment",
    [
        ("t,rudder_angle\n0,1\n", "columns must be"),
        ("t,shaft_speed_port,shaft_speed_starboard\n0,abc,1\n", "number"),
        ("t,shaft_speed_port,shaft_speed_starboard\n5,1,1\n2,1,1\n", "not decrease"),
        ("t,shaft_speed_port,shaft_speed_starboard\n0,nan,1\n", "finite"),
        ("t,shaft_speed_port,shaft_speed_starboard\n", "no rows"),
    ],
)
def test_bad_schedule_files(tmp_path, capsys, content, fragment):
    sched = tmp_path / "s.csv"
    sched.write_text(content)
    code, _, err = _run(capsys, "--vessel", "otter", "--schedule", str(sched), "--out", str(tmp_path / "o.csv"))
    assert code == 2 and fragment in err and str(sched) in err


def test_bad_parameter_file_is_one_clear_message_per_problem(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[parameters]\nlength = 'long'\nwidth = 3\n")
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "shipsim",
            "maneuver",
            "--vessel",
            "kvlcc2",
            "--params",
            str(bad),
            "--turning-circle",
            "35",
            "--out",
            str(tmp_path / "o.csv"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "[source]" in p.stderr and "parameters.length" in p.stderr and "parameters.width" in p.stderr
    assert str(bad) in p.stderr
    assert not Path(tmp_path / "o.csv").exists()
