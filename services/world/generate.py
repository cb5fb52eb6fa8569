"""Random scenarios: seeded, mixed shapes, free start and goal; and benchmark worlds by level
(easy, medium, hard, trap); written as scenario TOML.

May touch: numpy, shapely, pydantic, tomli_w, the levels file ``data/levels.toml``, the vessel
registry (hull sizes). Pure: returns text; the CLI writes the file.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import shapely
import tomli_w
from pydantic import BaseModel, ConfigDict, Field
from shapely.geometry import LineString, MultiPoint, Point, Polygon

from shipsim.common import vessels

from . import scenario as sc

#: Area of a random world: [north, east] extents, m.
AREA = (0.0, 200.0, -100.0, 100.0)
#: Nothing closer than this to the start or the goal, m.
FREE_RADIUS = 12.0
#: Least gap between two obstacles, m (keeps the world passable for both vessels).
MIN_GAP = 8.0


def _plain(v):
    """``v`` with numpy scalars made Python ones and floats rounded to 1 mm / 0.001 unit
    (the files stay short and the same seed gives the same bytes on every platform)."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return round(float(v), 3)
    return v


def to_toml(doc: dict) -> str:
    """TOML text of a scenario document (written by ``tomli_w``)."""
    return tomli_w.dumps(_plain(doc))


def random_scenario(seed: int, density: float = 5.0, kind: str = "onrt") -> str:
    """A random scenario as TOML text.

    Parameters
    ----------
    seed : int
        Seed (numpy SeedSequence): the same seed gives the same file.
    density : float
        Obstacles per hectare (10 000 m^2) attempted; 5 gives about 20 in the 4 ha area.
    kind : str
        Vessel kind of the single autonomous vessel.
    """
    if not (density > 0 and math.isfinite(density)):
        raise ValueError("density must be a positive number of obstacles per hectare")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    x0, x1, y0, y1 = AREA
    start = (x0 + 10.0, 0.0)
    goal = (x1 - 10.0, float(rng.uniform(y0 + 30, y1 - 30)))
    target = int(round(density * (x1 - x0) * (y1 - y0) / 10_000))
    keep_out = [Point(start).buffer(FREE_RADIUS), Point(goal).buffer(FREE_RADIUS)]
    placed: list = []
    obstacles: list[dict] = []
    kinds = ("circle", "rectangle", "polygon", "wall")
    attempts = 0
    while len(obstacles) < target and attempts < 50 * max(target, 1):
        attempts += 1
        k = kinds[len(obstacles) % 4] if rng.random() < 0.5 else kinds[int(rng.integers(4))]
        cx, cy = float(rng.uniform(x0 + 15, x1 - 15)), float(rng.uniform(y0 + 5, y1 - 5))
        oid = f"{k}-{len(obstacles)}"
        if k == "circle":
            spec = {"kind": k, "id": oid, "center": [cx, cy], "radius": float(rng.uniform(1.5, 6.0))}
        elif k == "rectangle":
            spec = {
                "kind": k,
                "id": oid,
                "center": [cx, cy],
                "length": float(rng.uniform(5, 20)),
                "width": float(rng.uniform(2, 6)),
                "heading_deg": float(rng.uniform(0, 180)),
            }
        elif k == "polygon":
            r = float(rng.uniform(3, 10))
            a = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(5, 9))))
            pts = np.column_stack(
                [cx + r * np.cos(a) * rng.uniform(0.6, 1, len(a)), cy + r * np.sin(a) * rng.uniform(0.6, 1, len(a))]
            )
            hull = MultiPoint([tuple(p) for p in pts]).convex_hull
            if hull.geom_type != "Polygon":
                continue
            spec = {"kind": k, "id": oid, "vertices": [list(map(float, c)) for c in list(hull.exterior.coords)[:-1]]}
        else:
            h = float(rng.uniform(0, np.pi))
            half = float(rng.uniform(5, 15))
            spec = {
                "kind": k,
                "id": oid,
                "points": [
                    [cx - half * math.cos(h), cy - half * math.sin(h)],
                    [cx + half * math.cos(h), cy + half * math.sin(h)],
                ],
                "thickness": float(rng.uniform(1.0, 2.0)),
            }
        try:
            shape = sc.parse(
                to_toml(
                    {
                        "name": "probe",
                        "obstacles": [spec],
                        "vessels": [
                            {"id": "v", "kind": kind, "start": [-1e4, -1e4], "mission": {"goal": [-1e4, -1e4]}}
                        ],
                    }
                )
            ).shapes()[0]
        except sc.ScenarioError:
            continue
        if any(shape.intersects(z) for z in keep_out) or any(shape.distance(p) < MIN_GAP for p in placed):
            continue
        placed.append(shape)
        obstacles.append(spec)
    doc = {
        "name": f"random-{seed}",
        "description": f"Random world, seed {seed}, density {density:g} per ha: {len(obstacles)} obstacles.",
        "seed": int(seed),
        "time_limit": 600.0,
        "control_hz": 10.0,
        "area": {"x_min": x0 - 10, "x_max": x1 + 10, "y_min": y0 - 10, "y_max": y1 + 10},
        "obstacles": obstacles,
        "vessels": [
            {
                "id": "own",
                "kind": kind,
                "start": list(start),
                "heading_deg": 0.0,
                "speed": 1.0,
                "mission": {"waypoints": [], "goal": list(goal), "acceptance_radius": 3.0},
            }
        ],
    }
    return to_toml(doc)


# --- benchmark worlds by level -------------------------------------------------------------

#: Parameter file of the benchmark levels (units and meaning in its comments).
LEVELS_FILE = Path(__file__).parent / "data" / "levels.toml"
#: The levels, in order (each seeds its own stream: the same seed gives unrelated worlds).
LEVELS = ("easy", "medium", "hard", "trap")
#: Largest hull half-beam of the autonomous kinds, m: a level world is passable by all of them.
HALF_BEAM = max(vessels.get(k).beam / 2 for k in vessels.autonomous_names())


class _Params(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class WorldParams(_Params):
    length: float = Field(gt=0)
    width: float = Field(gt=0)
    behind: float = Field(gt=0)
    bank_thickness: float = Field(gt=0)
    free_radius: float = Field(gt=0)
    path_margin: float = Field(ge=0)
    time_limit: float = Field(gt=0)
    control_hz: float = Field(gt=0)
    start_speed: float = Field(ge=0)
    acceptance_radius: float = Field(gt=0)


class LevelParams(_Params):
    blockers: int = Field(ge=0)
    obstacles: tuple[int, int]
    size: tuple[float, float]
    min_gap: float = Field(gt=0)
    bay_width: tuple[float, float] | None = None
    bay_depth: tuple[float, float] | None = None
    bay_back: tuple[float, float] | None = None
    bay_thickness: float | None = None


class LevelsFile(_Params):
    source: dict[str, str]
    world: WorldParams
    levels: dict[str, LevelParams]


def levels(path: Path = LEVELS_FILE) -> LevelsFile:
    """The benchmark levels' parameters (``data/levels.toml``)."""
    return LevelsFile.model_validate(tomllib.loads(path.read_text()))


def _level_shape(
    rng: np.random.Generator, cx: float, cy: float, size: tuple[float, float], oid: str, across: bool = False
) -> dict:
    """A random obstacle spec of characteristic size in ``size`` (m) at (cx, cy); ``across``:
    elongated shapes lie roughly across the north-south line."""
    k = ("circle", "rectangle", "polygon", "wall")[int(rng.integers(4))]
    s = float(rng.uniform(*size))
    heading = float(rng.uniform(60, 120)) if across else float(rng.uniform(0, 180))
    if k == "circle":
        return {"kind": k, "id": f"{k}-{oid}", "center": [cx, cy], "radius": s}
    if k == "rectangle":
        return {
            "kind": k,
            "id": f"{k}-{oid}",
            "center": [cx, cy],
            "length": 2 * s,
            "width": float(rng.uniform(2, 6)),
            "heading_deg": heading,
        }
    if k == "polygon":
        a = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(5, 9))))
        f = rng.uniform(0.6, 1, (2, len(a)))
        pts = np.column_stack([cx + s * np.cos(a) * f[0], cy + s * np.sin(a) * f[1]])
        hull = MultiPoint([tuple(p) for p in pts]).convex_hull
        return {
            "kind": k,
            "id": f"{k}-{oid}",
            "vertices": [[float(x), float(y)] for x, y in list(hull.exterior.coords)[:-1]],
        }
    h = math.radians(heading)
    return {
        "kind": k,
        "id": f"{k}-{oid}",
        "thickness": float(rng.uniform(1.0, 2.0)),
        "points": [[cx - s * math.cos(h), cy - s * math.sin(h)], [cx + s * math.cos(h), cy + s * math.sin(h)]],
    }


def _shape_of(spec: dict, kind: str = ""):
    """The shapely geometry of one obstacle spec as the scenario parser builds it (circles as
    64-gons), or None for one it would refuse."""
    if spec["kind"] == "circle":
        return Point(spec["center"]).buffer(spec["radius"], quad_segs=16)
    if spec["kind"] == "rectangle":
        return sc._rectangle(sc.RectangleSpec(**spec))
    shape = Polygon(spec["vertices"]) if spec["kind"] == "polygon" else sc._thicken(spec["points"], spec["thickness"])
    return shape if shape.is_valid and shape.area > 0 and shape.geom_type == "Polygon" else None


def level_scenario(seed: int, level: str, kind: str = "onrt", params: LevelsFile | None = None) -> str:
    """A benchmark world of ``level`` (easy, medium, hard, trap) as scenario TOML text.

    A basin ``width`` wide with banks and end walls; the start at (0, 0) heading north, the
    goal ``length`` ahead at (length, 0); the direct line always blocked (``blockers``
    obstacles across it, or the trap's bay); further obstacles at least ``min_gap`` from each
    other and from the banks, none within ``free_radius`` of the start or the goal; and a
    collision-free path at ``HALF_BEAM + path_margin`` always exists (checked with
    :func:`shipsim.services.world.paths.shortest_path`). A trap is a U-shaped bay (a wall
    polyline) across the direct line, its open side toward the start.

    Parameters
    ----------
    seed : int
        Seed (numpy SeedSequence of (seed, level index)): the same seed and level give the
        same file.
    level : str
        One of :data:`LEVELS`.
    kind : str
        Vessel kind of the single autonomous vessel (the world does not depend on it).
    params : LevelsFile, optional
        The levels' parameters (default: ``data/levels.toml``).
    """
    from . import paths

    if level not in LEVELS:
        raise ValueError(f"level must be one of {', '.join(LEVELS)}, not {level!r}")
    if seed < 0:
        raise ValueError("seed must be >= 0")
    p = params or levels()
    w, lv = p.world, p.levels[level]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), LEVELS.index(level)]))
    start, goal = (0.0, 0.0), (w.length, 0.0)
    half_w, t = w.width / 2, w.bank_thickness
    x_lo, x_hi = -w.behind, w.length + w.behind

    def bank(oid: str, a, b) -> dict:
        return {"kind": "wall", "id": oid, "thickness": t, "points": [list(a), list(b)]}

    banks = [
        bank("bank-west", (x_lo - t, -half_w - t / 2), (x_hi + t, -half_w - t / 2)),
        bank("bank-east", (x_lo - t, half_w + t / 2), (x_hi + t, half_w + t / 2)),
        bank("end-south", (x_lo - t / 2, -half_w - t), (x_lo - t / 2, half_w + t)),
        bank("end-north", (x_hi + t / 2, -half_w - t), (x_hi + t / 2, half_w + t)),
    ]
    water = shapely.box(x_lo, -half_w, x_hi, half_w)
    keep_out = [Point(start).buffer(w.free_radius), Point(goal).buffer(w.free_radius)]
    line = LineString([start, goal])
    obstacles: list[dict] = []
    placed: list = []
    slack = 0.05  # m: the file rounds coordinates to mm

    inside = water.buffer(-(lv.min_gap + slack), join_style="mitre")
    ends = shapely.union_all(keep_out)

    def fits(shape) -> bool:
        return (
            shape is not None
            and inside.contains(shape)
            and not shape.intersects(ends)
            and bool(np.all(shapely.distance(shape, np.array(placed, dtype=object)) >= lv.min_gap + slack))
        )

    if lv.bay_width is not None:  # the trap: a U across the line, open toward the start
        bw, depth = float(rng.uniform(*lv.bay_width)), float(rng.uniform(*lv.bay_depth))
        back, c = float(rng.uniform(*lv.bay_back)), float(rng.uniform(-bw / 6, bw / 6))
        mouth = back - depth
        spec = {
            "kind": "wall",
            "id": "trap-bay",
            "thickness": lv.bay_thickness,
            "points": [[mouth, c - bw / 2], [back, c - bw / 2], [back, c + bw / 2], [mouth, c + bw / 2]],
        }
        obstacles.append(spec)
        bay = _shape_of(spec, kind)
        placed.append(shapely.convex_hull(bay))  # nothing else inside the bay
    tries = 0
    while sum(o["id"].startswith("block") for o in obstacles) < lv.blockers and tries < 1000:
        tries += 1
        n = sum(o["id"].startswith("block") for o in obstacles)
        span = (w.length - 2 * w.free_radius - 2 * lv.size[1]) / lv.blockers
        cx = float(w.free_radius + lv.size[1] + span * (n + rng.uniform(0.2, 0.8)))
        spec = _level_shape(rng, cx, float(rng.uniform(-1.5, 1.5)), lv.size, f"block-{n}", across=True)
        spec["id"] = f"block-{n}-{spec['kind']}"
        shape = _shape_of(spec, kind)
        if fits(shape) and shape.intersects(line):
            placed.append(shape)
            obstacles.append(spec)
    target = int(rng.integers(lv.obstacles[0], lv.obstacles[1] + 1))
    extra, tries = 0, 0
    while extra < target and tries < 200 * max(target, 1):
        tries += 1
        cx, cy = float(rng.uniform(x_lo, x_hi)), float(rng.uniform(-half_w, half_w))
        spec = _level_shape(rng, cx, cy, lv.size, str(extra))
        shape = _shape_of(spec, kind)
        if fits(shape):
            placed.append(shape)
            obstacles.append(spec)
            extra += 1
    doc = {
        "name": f"{level}-{seed}",
        "description": f"Benchmark world, level {level}, seed {seed}: {len(obstacles)} obstacles in a "
        f"{w.length:g} m x {w.width:g} m basin, the direct line blocked.",
        "seed": int(seed),
        "time_limit": w.time_limit,
        "control_hz": w.control_hz,
        "area": {"x_min": x_lo - 2 * t, "x_max": x_hi + 2 * t, "y_min": -half_w - 2 * t, "y_max": half_w + 2 * t},
        "obstacles": banks + obstacles,
        "vessels": [
            {
                "id": "own",
                "kind": kind,
                "start": list(start),
                "heading_deg": 0.0,
                "speed": w.start_speed,
                "mission": {"waypoints": [], "goal": list(goal), "acceptance_radius": w.acceptance_radius},
            }
        ],
    }
    text = to_toml(doc)
    world = sc.parse(text, doc["name"])
    geoms = paths.geometries(world)
    if not any(g.intersects(line) for g in world.shapes(quad_segs=16)[len(banks) :]):
        raise RuntimeError(f"{doc['name']}: the direct line is not blocked (levels.toml leaves no room?)")
    if not math.isfinite(paths.shortest_path(geoms, start, goal, HALF_BEAM + w.path_margin)[0]):
        raise RuntimeError(f"{doc['name']}: no collision-free path (min_gap in levels.toml too small?)")
    return text
