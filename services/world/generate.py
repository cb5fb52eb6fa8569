"""Random scenarios: seeded, mixed shapes, free start and goal; written as scenario TOML.

May touch: numpy, shapely, tomli_w. Pure: returns text; the CLI writes the file.
"""

from __future__ import annotations

import math

import numpy as np
import tomli_w
from shapely.geometry import MultiPoint, Point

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
            spec = {"kind": k, "id": oid, "center": [cx, cy], "length": float(rng.uniform(5, 20)),
                    "width": float(rng.uniform(2, 6)), "heading_deg": float(rng.uniform(0, 180))}
        elif k == "polygon":
            r = float(rng.uniform(3, 10))
            a = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(5, 9))))
            pts = np.column_stack([cx + r * np.cos(a) * rng.uniform(0.6, 1, len(a)),
                                   cy + r * np.sin(a) * rng.uniform(0.6, 1, len(a))])
            hull = MultiPoint([tuple(p) for p in pts]).convex_hull
            if hull.geom_type != "Polygon":
                continue
            spec = {"kind": k, "id": oid, "vertices": [list(map(float, c)) for c in list(hull.exterior.coords)[:-1]]}
        else:
            h = float(rng.uniform(0, np.pi))
            half = float(rng.uniform(5, 15))
            spec = {"kind": k, "id": oid, "points": [[cx - half * math.cos(h), cy - half * math.sin(h)],
                                                    [cx + half * math.cos(h), cy + half * math.sin(h)]],
                    "thickness": float(rng.uniform(1.0, 2.0))}
        try:
            shape = sc.parse(to_toml({"name": "probe", "obstacles": [spec], "vessels": [
                {"id": "v", "kind": kind, "start": [-1e4, -1e4], "mission": {"goal": [-1e4, -1e4]}}]})).shapes()[0]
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
        "vessels": [{"id": "own", "kind": kind, "start": list(start), "heading_deg": 0.0, "speed": 1.0,
                     "mission": {"waypoints": [], "goal": list(goal), "acceptance_radius": 3.0}}],
    }
    return to_toml(doc)
