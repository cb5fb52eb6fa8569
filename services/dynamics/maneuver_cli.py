"""``shipsim maneuver``: the naval architect's tool. Runs one vessel model alone, no bus.

May touch: the files named on the command line (schedule in, CSV and PNG out), stdout.

Exit status: 0 done; 2 bad usage or a bad input file (one message per problem, no traceback).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from shipsim.common import vessels
from shipsim.common.exit_status import ExitStatus

from . import maneuvers
from .params import ParamsError, parse_overrides
from .vessel import STATE_NAMES, CommandError, Vessel, load_params

EXIT_USAGE = ExitStatus.USAGE


class UsageError(Exception):
    """Bad arguments or input file: printed as one message, exit status 2."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vessel",
        required=True,
        choices=vessels.names(),
        help="vessel model: " + "; ".join(f"{k.name}: {k.description}" for k in vessels.KINDS.values()),
    )
    p.add_argument(
        "--params",
        type=Path,
        default=None,
        metavar="FILE",
        help="parameter file (TOML) to use instead of the built-in one (see services/dynamics/data/)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one parameter by name, repeatable (e.g. payload_kg=25)",
    )
    p.add_argument("--dt", type=float, default=None, metavar="S", help="integration step, s (default: the model's)")
    p.add_argument(
        "--integrator",
        choices=("rk4", "euler"),
        default="rk4",
        help="rk4 (default) or forward Euler as in Fossen's simulator",
    )
    p.add_argument(
        "--sample",
        type=float,
        default=None,
        metavar="S",
        help="output interval, s, a multiple of the step (default 0.1 s, or the step if larger)",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated time, s (default: schedule's last time + 30 s; turning circle 300 s; zigzag 200 s)",
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument(
        "--schedule",
        type=Path,
        metavar="FILE.csv",
        help="commands over time: a column t (s) and one column per command field "
        "(Otter: shaft_speed_port, shaft_speed_starboard in rad/s; MMG ships: rudder_angle "
        "in rad, shaft_speed in rad/s); each row holds until the next; starts at rest at the "
        "origin heading north",
    )
    g.add_argument(
        "--turning-circle",
        type=float,
        metavar="DEG",
        help="turning circle with this rudder angle (positive: to starboard) from steady approach",
    )
    g.add_argument("--zigzag", metavar="A/B", help="zigzag test, rudder A deg, heading change B deg (e.g. 20/20)")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE.csv",
        help="trajectory CSV: t,x,y,z,phi,theta,psi,u,v,w,p,q,r, then the actual actuator states "
        "(psi is continuous, not wrapped)",
    )
    p.add_argument(
        "--plot",
        type=Path,
        default=None,
        metavar="FILE.png",
        help="also draw trajectory, heading and actuators (needs matplotlib: pip install shipsim[report])",
    )


DESCRIPTION = (
    "Simulate one vessel model: a command schedule, a turning circle or a zigzag test. "
    "Writes the trajectory as CSV; turning circle and zigzag print their metrics as JSON."
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="shipsim maneuver", description=DESCRIPTION)
    add_arguments(p)
    return p


def read_schedule(path: Path, fields: tuple[str, ...]) -> list[tuple[float, dict[str, float]]]:
    """Rows of a schedule CSV, checked: numbers, finite, times non-decreasing from >= 0."""
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            want = ["t", *fields]
            if sorted(header) != sorted(want):
                raise UsageError(f"{path}: columns must be {', '.join(want)} (got {', '.join(header) or 'none'})")
            rows = []
            for line, row in enumerate(reader, start=2):
                try:
                    values = {k.strip(): float(v) for k, v in row.items()}
                except (TypeError, ValueError):
                    raise UsageError(f"{path}:{line}: every value must be a number") from None
                if not all(math.isfinite(x) for x in values.values()):
                    raise UsageError(f"{path}:{line}: values must be finite")
                t = values.pop("t")
                if t < 0 or (rows and t < rows[-1][0]):
                    raise UsageError(f"{path}:{line}: t must be >= 0 and not decrease")
                rows.append((t, values))
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise UsageError(f"{path}: not a text CSV file") from None
    if not rows:
        raise UsageError(f"{path}: no rows")
    return rows


def write_csv(path: Path, traj: maneuvers.Trajectory, fields: tuple[str, ...]) -> None:
    columns = ("t", *STATE_NAMES, *fields)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in traj.data:
            w.writerow([repr(float(x)) for x in row])


def plot(path: Path, traj: maneuvers.Trajectory, fields: tuple[str, ...], title: str) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise UsageError("--plot needs matplotlib: pip install 'shipsim[report]'") from None
    fig, (ax0, ax1, ax2) = plt.subplots(1, 3, figsize=(15, 4.8))
    ax0.plot(traj["y"], traj["x"])
    ax0.set(xlabel="east y (m)", ylabel="north x (m)", title="trajectory", aspect="equal")
    ax1.plot(traj["t"], [math.degrees(a) for a in traj["psi"]])
    ax1.set(xlabel="t (s)", ylabel="heading psi (deg)", title="heading")
    for name in fields:
        values = traj[name]
        if name == "rudder_angle":
            values = [math.degrees(a) for a in values]
        ax2.plot(traj["t"], values, label=name + (" (deg)" if name == "rudder_angle" else " (rad/s)"))
    ax2.set(xlabel="t (s)", title="actuators")
    ax2.legend()
    for ax in (ax0, ax1, ax2):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except (UsageError, ParamsError, CommandError) as exc:
        print(f"shipsim maneuver: {exc}", file=sys.stderr)
        return EXIT_USAGE


def _run(args: argparse.Namespace) -> int:
    ps = load_params(args.vessel, args.params, parse_overrides(args.set))
    if args.dt is not None and not (args.dt > 0 and math.isfinite(args.dt)):
        raise UsageError("--dt must be a positive number of seconds")
    vessel = Vessel(args.vessel, ps, method=args.integrator, dt=args.dt)
    sample = args.sample if args.sample is not None else max(0.1, vessel.dt)
    if not (sample > 0 and math.isfinite(sample)) or abs(round(sample / vessel.dt) * vessel.dt - sample) > 1e-9:
        raise UsageError(f"--sample {sample} must be a positive multiple of the step {vessel.dt} s")
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise UsageError("--duration must be a positive number of seconds")
    rudder = "rudder_angle" in vessel.fields
    length = ps.values.length
    if args.schedule is not None:
        schedule = read_schedule(args.schedule, vessel.fields)
        if schedule[0][0] > 0:
            schedule.insert(0, (0.0, {f: 0.0 for f in vessel.fields}))
        duration = args.duration if args.duration is not None else schedule[-1][0] + 30.0
        traj = maneuvers.run_schedule(vessel, schedule, duration, sample)
        result = {
            "vessel": args.vessel,
            "duration_s": duration,
            "rows": len(traj.data),
            "saturated_commands": vessel.saturated,
            "final": {k: float(traj[k][-1]) for k in ("t", "x", "y", "psi", "u", "v", "r")},
        }
        title = f"{args.vessel}: schedule {args.schedule.name}"
    else:
        if not rudder:
            raise UsageError(
                f"the {args.vessel} has no rudder: --turning-circle and --zigzag need one; "
                "use --schedule with shaft_speed_port and shaft_speed_starboard"
            )
        u0 = maneuvers.approach(vessel)
        if args.turning_circle is not None:
            if not 0 < abs(args.turning_circle) <= ps.values.rudder_max_deg:
                raise UsageError(f"--turning-circle must be non-zero and within +/-{ps.values.rudder_max_deg:g} deg")
            duration = args.duration or 300.0
            traj = maneuvers.turning_circle(vessel, args.turning_circle, duration, sample)
            result = maneuvers.turning_metrics(traj, length)
            title = f"{args.vessel}: turning circle {args.turning_circle:g} deg"
        else:
            try:
                a_s, b_s = args.zigzag.split("/")
                a, b = float(a_s), float(b_s)
            except ValueError:
                raise UsageError(f"--zigzag {args.zigzag!r}: expected A/B in degrees, e.g. 20/20") from None
            if not (0 < abs(a) <= ps.values.rudder_max_deg and 0 < b < 180):
                raise UsageError("--zigzag A/B: 0 < |A| <= rudder limit, 0 < B < 180")
            duration = args.duration or 200.0
            traj, executes = maneuvers.zigzag(vessel, a, b, duration, sample)
            result = maneuvers.zigzag_metrics(traj, executes, b, length, u0)
            title = f"{args.vessel}: zigzag {a:g}/{b:g}"
        result = {"vessel": args.vessel, "length_m": length, **result}
    try:
        write_csv(args.out, traj, vessel.fields)
        if args.plot:
            plot(args.plot, traj, vessel.fields, title)
    except OSError as exc:
        raise UsageError(f"cannot write {exc.filename}: {exc.strerror or exc}") from None
    print(json.dumps(result, indent=2))
    return ExitStatus.OK


def main(argv: list[str] | None = None) -> int:
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
