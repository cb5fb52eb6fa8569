"""The dynamics service: :class:`~.component.Dynamics` in its own process (``python -m shipsim.services.dynamics``).

May touch: the command line, the parameter files it names, the component host.
"""

from __future__ import annotations

import argparse
import math

from shipsim.common import keys, vessels
from shipsim.common.service import Hosted, UsageError, add_clock_mode, service_main
from shipsim.common.zenoh_config import add_bus_arguments

from .component import Dynamics
from .params import ParamsError, parse_overrides
from .vessel import Vessel, load_params

SERVICE = Dynamics.name


class VesselSpec:
    """``ID:KIND[:x,y,psi_deg[,u]]`` from the command line."""

    def __init__(self, text: str) -> None:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise ValueError(f"--vessel {text!r}: expected ID:KIND or ID:KIND:x,y,psi_deg[,u]")
        self.vid = keys.check_id(parts[0], "vessel id")
        self.kind = parts[1]
        if self.kind not in vessels.KINDS:
            raise ValueError(f"--vessel {text!r}: kind must be one of {', '.join(vessels.names())}")
        self.pose = (0.0, 0.0, 0.0, 0.0)
        if len(parts) == 3:
            try:
                nums = [float(s) for s in parts[2].split(",")]
            except ValueError:
                raise ValueError(f"--vessel {text!r}: pose must be numbers x,y,psi_deg[,u]") from None
            if len(nums) not in (3, 4) or not all(math.isfinite(n) for n in nums):
                raise ValueError(f"--vessel {text!r}: pose is x,y,psi_deg[,u] (finite numbers)")
            self.pose = (nums[0], nums[1], math.radians(nums[2]), nums[3] if len(nums) == 4 else 0.0)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m shipsim.services.dynamics",
        description="Vessel dynamics service: publishes vessel/<id>/state, takes vessel/<id>/cmd.",
    )
    p.add_argument("--run", required=True, help="run id")
    p.add_argument(
        "--name",
        default=SERVICE,
        help="service name: health, liveliness and lockstep done keys (default %(default)s; give each "
        "dynamics process of a run its own)",
    )
    p.add_argument(
        "--from-world",
        action="store_true",
        help="take the vessels (kind, start state, parameter overrides) from the world's fleet",
    )
    p.add_argument(
        "--world-timeout",
        type=float,
        default=60.0,
        help="with --from-world: longest wait for the fleet, s (default %(default)s)",
    )
    p.add_argument(
        "--vessel",
        action="append",
        default=[],
        metavar="ID:KIND[:x,y,psi_deg[,u]]",
        help=f"a vessel to simulate (repeatable): id, kind ({', '.join(vessels.names())}), optional start "
        "pose in m and degrees from north and surge speed in m/s",
    )
    p.add_argument(
        "--params",
        action="append",
        default=[],
        metavar="ID=FILE",
        help="parameter file of one vessel (default: the built-in one of its kind)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="ID:KEY=VALUE",
        help="override one parameter of one vessel, repeatable",
    )
    p.add_argument("--integrator", choices=("rk4", "euler"), default="rk4")
    p.add_argument("--dt", type=float, default=None, help="integration step, s (default: each model's)")
    add_clock_mode(p)
    p.add_argument("--rate", type=float, default=10.0, help="realtime state rate, Hz (default %(default)s)")
    p.add_argument(
        "--cmd-timeout",
        type=float,
        default=1.0,
        help="realtime failsafe: no command for this long stops the vessel, s (default %(default)s)",
    )
    p.add_argument(
        "--no-await",
        action="append",
        default=[],
        metavar="ID",
        help="lockstep: do not wait for commands of this vessel (nobody commands it; with --from-world "
        "the fleet's vessels that are not autonomous are not waited for either)",
    )
    p.add_argument("--log-level", default="INFO")
    add_bus_arguments(p)
    return p


def build_vessels(args) -> dict[str, Vessel]:
    specs = [VesselSpec(text) for text in args.vessel]
    ids = [s.vid for s in specs]
    if len(set(ids)) != len(ids):
        raise ValueError("vessel ids must be unique")
    files = {}
    for item in args.params:
        vid, sep, path = item.partition("=")
        if not sep or vid not in ids:
            raise ValueError(f"--params {item!r}: expected ID=FILE for one of {', '.join(ids)}")
        files[vid] = path
    overrides: dict[str, list[str]] = {vid: [] for vid in ids}
    for item in args.set:
        vid, sep, kv = item.partition(":")
        if not sep or vid not in ids:
            raise ValueError(f"--set {item!r}: expected ID:KEY=VALUE for one of {', '.join(ids)}")
        overrides[vid].append(kv)
    vessels = {}
    for s in specs:
        ps = load_params(s.kind, files.get(s.vid), parse_overrides(overrides[s.vid]))
        v = Vessel(s.kind, ps, method=args.integrator, dt=args.dt)
        x, y, psi, u = s.pose
        v.set_state(x=x, y=y, psi=psi, u=u)
        vessels[s.vid] = v
    return vessels


def hosted(argv: list[str] | None = None) -> Hosted:
    """The dynamics component from its command line (:class:`UsageError` for bad usage)."""
    args = build_parser().parse_args(argv)
    try:
        if args.from_world == bool(args.vessel):
            raise ValueError("give either --vessel (one or more) or --from-world")
        vessels = build_vessels(args) if args.vessel else {}
        unknown = set(args.no_await) - set(vessels)
        if unknown and not args.from_world:
            raise ValueError(f"--no-await: unknown vessel {', '.join(sorted(unknown))}")
        if not (0 < args.rate < math.inf and 0 < args.cmd_timeout < math.inf):
            raise ValueError("--rate and --cmd-timeout must be finite and > 0")
        if args.dt is not None and not (0 < args.dt < math.inf):
            raise ValueError("--dt must be finite and > 0")
        keys.check_id(args.run, "run id")
        keys.check_id(args.name, "--name")
    except (ValueError, ParamsError) as exc:  # InvalidIdError is a ValueError
        raise UsageError([f"dynamics: {exc}"]) from None
    node = Dynamics(
        vessels or None,
        args.clock_mode,
        no_await=args.no_await,
        cmd_timeout=args.cmd_timeout,
        rate=args.rate,
        integrator=args.integrator,
        dt=args.dt,
        world_timeout=args.world_timeout,
    )
    return Hosted.clocked(node, args, name=args.name)


def main(argv: list[str] | None = None) -> int:
    return service_main(hosted, argv)
