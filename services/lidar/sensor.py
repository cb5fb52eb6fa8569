"""One vessel's LiDAR: ray bearings (paper eq. 11), mount offset, noise and dropout.

May touch: numpy. Pure: the random generator is handed in (seeded by the caller).
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from shipsim.common.geometry import body_to_world, hull_outline, polygon_segments
from shipsim.common.messages import LidarConfig

from .raycast import Grid


def ray_count(cfg: LidarConfig) -> int:
    """N = fov / R for a full turn (no duplicate ray), fov / R + 1 otherwise."""
    ratio = cfg.fov / cfg.resolution
    n = round(ratio)
    if abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ValueError(
            f"fov {math.degrees(cfg.fov):g} deg is not a whole number of {math.degrees(cfg.resolution):g} deg steps"
        )
    full = abs(cfg.fov - 2 * math.pi) < 1e-9
    return n if full else n + 1


def bearings(cfg: LidarConfig) -> np.ndarray:
    """Body-frame bearing of every ray, rad: theta_k = fov/2 - k R (paper eq. 11)."""
    return cfg.fov / 2 - np.arange(ray_count(cfg)) * cfg.resolution


def generator(seed: int, vessel_id: str) -> np.random.Generator:
    """The noise generator of one vessel's LiDAR: SeedSequence(seed) with the vessel's id
    in the spawn key, so each vessel draws an independent, reproducible stream."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(zlib.crc32(vessel_id.encode()),)))


class Lidar:
    """Casts the scans of one vessel's LiDAR against a world.

    Parameters
    ----------
    cfg : LidarConfig
        The sensor.
    rng : numpy.random.Generator or None
        Noise and dropout source (required when the config asks for either).
    """

    def __init__(self, cfg: LidarConfig, rng: np.random.Generator | None = None) -> None:
        self.cfg = cfg
        self.bearings = bearings(cfg)
        self.rng = rng
        if (cfg.noise_std > 0 or cfg.dropout > 0) and rng is None:
            raise ValueError("a noisy LiDAR needs a seeded generator")
        self._out = np.empty(len(self.bearings))
        self._cos = np.cos(self.bearings)
        self._sin = np.sin(self.bearings)

    def origin(self, x: float, y: float, psi: float) -> tuple[float, float]:
        """World position of the sensor on a hull at (x, y, psi), m."""
        c, s = math.cos(psi), math.sin(psi)
        mx, my = self.cfg.mount_x, self.cfg.mount_y
        return x + mx * c - my * s, y + mx * s + my * c

    def scan(self, grid: Grid, x: float, y: float, psi: float, others: np.ndarray | None = None) -> np.ndarray:
        """Ranges of one scan from a hull at (x, y, psi), m, as float64: +inf no return,
        -inf nearer than range_min. ``others``: hull segments of the other vessels."""
        ox, oy = self.origin(x, y, psi)
        c, s = math.cos(psi), math.sin(psi)  # world direction of bearing b: psi + b
        dx = c * self._cos - s * self._sin
        dy = s * self._cos + c * self._sin
        r = grid.cast_dirs(ox, oy, dx, dy, self.cfg.range_max, others, self._out).copy()
        if self.cfg.noise_std > 0:
            finite = np.isfinite(r)
            r[finite] += self.rng.normal(0.0, self.cfg.noise_std, int(finite.sum()))
            r[finite & (r > self.cfg.range_max)] = np.inf
        if self.cfg.dropout > 0:
            r[self.rng.random(len(r)) < self.cfg.dropout] = np.inf
        r[r < self.cfg.range_min] = -np.inf
        return r


def hull_segments(x: float, y: float, psi: float, length: float, beam: float) -> np.ndarray:
    """Edges (N, 4) of a vessel's hull footprint in the world: what other LiDARs see."""
    return polygon_segments(body_to_world(x, y, psi, hull_outline(length, beam)))
