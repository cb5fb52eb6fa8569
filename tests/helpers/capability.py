"""A vessel's stopping and turning, measured on its dynamics model (for the safety governor's
parameter files, ``services/autonomy/data/governor_<kind>.toml``, and the test that checks them).

May touch: the dynamics models. Each measurement starts in steady straight running.
"""

from __future__ import annotations

import math


from shipsim.services.dynamics.vessel import Vessel, load_params

#: Shaft speed limits of the Otter's command (rad/s), as the autonomy's parameter file has them.
OTTER_ASTERN = -101.7


def _steady(kind: str, shaft: float, seconds: float = 90.0) -> Vessel:
    v = Vessel(kind, load_params(kind))
    v.command(_ahead(kind, shaft))
    v.set_state(
        **({"shaft_speed_port": shaft, "shaft_speed_starboard": shaft} if kind == "otter" else {"shaft_speed": shaft})
    )
    v.step(seconds)
    return v


def _ahead(kind: str, shaft: float, turn: float = 0.0) -> dict[str, float]:
    if kind == "otter":
        return {"shaft_speed_port": shaft + turn, "shaft_speed_starboard": shaft - turn}
    return {"rudder_angle": turn, "shaft_speed": shaft}


def steady_speed(kind: str, shaft: float) -> float:
    """Steady surge speed at ``shaft`` rad/s (both shafts for the Otter), m/s."""
    return _steady(kind, shaft).state()["u"]


def stop_distance(kind: str, shaft: float, stopped_speed: float, dt: float = 0.05) -> tuple[float, float]:
    """(speed before, m/s; distance run until the surge speed is below ``stopped_speed``, m)
    from steady running at ``shaft``, with the best braking the vessel has: the Otter full
    astern on both shafts, an ahead-only MMG ship coasting with its propeller stopped."""
    v = _steady(kind, shaft)
    s0 = v.state()
    v.command(_ahead(kind, OTTER_ASTERN) if kind == "otter" else _ahead(kind, 0.0))
    t = 0.0
    while v.state()["u"] > stopped_speed and t < 600.0:
        v.step(dt)
        t += dt
    s = v.state()
    return s0["u"], math.hypot(s["x"] - s0["x"], s["y"] - s0["y"])


def turn_advance(kind: str, shaft: float, heading_change_deg: float = 90.0, dt: float = 0.05) -> float:
    """Advance, m: :func:`turn` [0]."""
    return turn(kind, shaft, heading_change_deg, dt)[0]


def turn(kind: str, shaft: float, heading_change_deg: float = 90.0, dt: float = 0.05) -> tuple[float, float]:
    """(advance, transfer), m: the distance along and across the first heading until the heading has changed by
    ``heading_change_deg``, from steady running at ``shaft`` with full helm: 35 deg of rudder
    (MMG), or for the Otter the shaft difference of the autonomy's largest yaw moment at that
    base (each shaft +-27 rad/s about it, kept within the shaft limits)."""
    v = _steady(kind, shaft)
    s0 = v.state()
    v.command(_ahead(kind, shaft, 27.0 if kind == "otter" else math.radians(35.0)))
    t = 0.0
    while abs(v.state()["psi"] - s0["psi"]) < math.radians(heading_change_deg) and t < 120.0:
        v.step(dt)
        t += dt
    s = v.state()
    return float(s["x"] - s0["x"]), float(s["y"] - s0["y"])
