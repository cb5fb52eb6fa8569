"""KVLCC2: shipsim's MMG model against the peer implementation shipmmg (PyPI), same inputs.

Run: ``python -m benchmarks.compare_kvlcc2_shipmmg`` (needs the test extra). Prints one
JSON line per metric and formulation: shipsim's value, shipmmg's, and the difference.

Formulations: ``standard`` is the MMG standard method (Yasukawa & Yoshimura 2015) as
shipsim implements it. shipmmg departs from it in two places: its wake fraction is
w_P0 exp(-4 beta_P^2) instead of the C_1/C_2 model, and its speed and drift angle use
v - x_G r where the standard uses the midship sway velocity. ``peer_wake`` switches
shipsim to shipmmg's wake model; ``same`` also sets x_G = 0, where both formulations
coincide: that row isolates implementation differences.
"""

from __future__ import annotations

import json

from benchmarks.peer_shipmmg import run_peer
from shipsim.services.dynamics import maneuvers
from shipsim.services.dynamics.vessel import Vessel, load_params

FORMULATIONS = {
    "standard": {},
    "peer_wake": {"wake_model": "exponential"},
    "same": {"wake_model": "exponential", "x_g": 0.0},
}


def compare(overrides: dict) -> list[dict]:
    rows = []
    v = Vessel("kvlcc2", load_params("kvlcc2", overrides=overrides))
    u0 = maneuvers.approach(v)
    ours = maneuvers.turning_circle(v, 35.0, 300.0, 0.1)
    peer = run_peer(v.parameters.values, u0, ours)
    a, b = maneuvers.turning_metrics(ours, 7.0), maneuvers.turning_metrics(peer, 7.0)
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_turning_radius_m", "speed_loss"):
        rows.append(("turning_circle_35", key, a[key], b[key]))
    v = Vessel("kvlcc2", load_params("kvlcc2", overrides=overrides))
    u0 = maneuvers.approach(v)
    ours, executes = maneuvers.zigzag(v, 20.0, 20.0, 150.0, 0.1)
    peer = run_peer(v.parameters.values, u0, ours)
    a = maneuvers.zigzag_metrics(ours, executes, 20.0, 7.0, u0)
    b = maneuvers.zigzag_metrics(peer, executes, 20.0, 7.0, u0)
    for key in ("first_overshoot_deg", "second_overshoot_deg"):
        rows.append(("zigzag_20_20", key, a[key], b[key]))
    return [
        {
            "maneuver": m,
            "metric": k,
            "shipsim": round(x, 4),
            "shipmmg": round(y, 4),
            "difference_pct": round(100 * (x - y) / y, 2),
        }
        for m, k, x, y in rows
    ]


def main() -> None:
    for name, over in FORMULATIONS.items():
        for row in compare(over):
            print(json.dumps({"formulation": name, **row}), flush=True)


if __name__ == "__main__":
    main()
