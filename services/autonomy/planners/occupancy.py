"""An occupancy grid that grows as the vessel goes, built only from the vessel's own scans
(for the ``map`` planner).

May touch: numpy, numba (through :mod:`shipsim.common.jit`). Pure: scans in, a grid out.

Cells are ``cell`` m squares in the world frame (x north, y east); cell (i, j) covers
[x0 + i cell, x0 + (i + 1) cell) x [y0 + j cell, y0 + (j + 1) cell). A LiDAR return (a finite
range) marks the cell it falls in occupied; nothing is ever cleared (the benchmark worlds are
static; see docs/autonomy/map.md). Beside the occupancy the grid keeps, per cell, the distance
from its centre to the nearest occupied cell's centre, capped at ``reach`` m (``clear``): the
inflation of the planner is a threshold on it (half the beam plus a margin), its soft cost a
function of it. When a cell becomes occupied, the disc of radius ``reach`` around it is
stamped into ``clear`` (an incremental distance transform, exact on the cell centres).

The grid is never sized from the world: it starts around the first pose and target and grows
by ``grow`` m beyond whatever must fit (the pose, the target, the scan's returns). Space never
seen is free (optimistic): ``clear`` = ``reach`` there, and outside the grid.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common.jit import njit


@njit
def _stamp(clear, i, j, cell, reach):
    """``clear`` = min(clear, distance to the centre of cell (i, j)) within ``reach`` m."""
    nx, ny = clear.shape
    k = int(math.ceil(reach / cell))
    for a in range(max(0, i - k), min(nx, i + k + 1)):
        for b in range(max(0, j - k), min(ny, j + k + 1)):
            d = cell * math.sqrt((a - i) * (a - i) + (b - j) * (b - j))
            if d < clear[a, b]:
                clear[a, b] = d


@njit
def _add_hits(occ, clear, x0, y0, cell, reach, x, y, psi, ranges, bearings):
    """Mark the cells of the finite returns of one scan taken at (x, y, psi) occupied and stamp
    each new one; returns the count of new occupied cells."""
    nx, ny = occ.shape
    new = 0
    for k in range(ranges.shape[0]):
        r = ranges[k]
        if not (r > 0.0 and r < np.inf):
            continue
        a = psi + bearings[k]
        hx = x + r * math.cos(a)
        hy = y + r * math.sin(a)
        i = int(math.floor((hx - x0) / cell))
        j = int(math.floor((hy - y0) / cell))
        if i < 0 or j < 0 or i >= nx or j >= ny or occ[i, j]:
            continue
        occ[i, j] = 1
        new += 1
        _stamp(clear, i, j, cell, reach)
    return new


@njit
def _restamp(occ, clear, cell, reach):
    """Stamp every occupied cell again (after the grid grew: discs cut at the old border)."""
    nx, ny = occ.shape
    for i in range(nx):
        for j in range(ny):
            if occ[i, j]:
                _stamp(clear, i, j, cell, reach)


class OccupancyGrid:
    """Parameters: ``cell`` (m), ``reach`` (m: ``clear`` is exact up to this distance) and
    ``grow`` (m of free margin added beyond what must fit when the grid grows)."""

    def __init__(self, cell: float, reach: float, grow: float) -> None:
        if not (cell > 0 and reach > 0 and grow > 0):
            raise ValueError(f"cell, reach and grow must be positive: {cell}, {reach}, {grow}")
        self.cell, self.reach, self.grow = float(cell), float(reach), float(grow)
        self.x0 = self.y0 = 0.0
        self.occ = np.zeros((0, 0), dtype=np.uint8)
        self.clear = np.zeros((0, 0), dtype=np.float64)
        self.occupied = 0
        """Occupied cells so far."""
        self.version = 0
        """Grows by one whenever a cell becomes occupied or the grid grows."""

    @property
    def shape(self) -> tuple[int, int]:
        return self.occ.shape

    def covers(self, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
        """Whether the box (m) lies inside the grid."""
        nx, ny = self.occ.shape
        return (
            nx > 0
            and xmin >= self.x0
            and ymin >= self.y0
            and xmax < self.x0 + nx * self.cell
            and ymax < self.y0 + ny * self.cell
        )

    def ensure(self, xmin: float, xmax: float, ymin: float, ymax: float) -> bool:
        """Grow the grid (by ``grow`` m beyond the box, on the same cell lattice) unless it
        already covers the box (m); True if it grew."""
        if self.covers(xmin, xmax, ymin, ymax):
            return False
        c, g = self.cell, self.grow
        nx, ny = self.occ.shape
        if nx == 0:
            lo_x = math.floor((xmin - g) / c) * c
            lo_y = math.floor((ymin - g) / c) * c
            hi_x, hi_y = xmax + g, ymax + g
        else:
            hi_x0, hi_y0 = self.x0 + nx * c, self.y0 + ny * c
            lo_x = self.x0 - math.ceil(max(0.0, self.x0 - (xmin - g)) / c) * c if xmin < self.x0 else self.x0
            lo_y = self.y0 - math.ceil(max(0.0, self.y0 - (ymin - g)) / c) * c if ymin < self.y0 else self.y0
            hi_x = max(hi_x0, xmax + g) if xmax >= hi_x0 else hi_x0
            hi_y = max(hi_y0, ymax + g) if ymax >= hi_y0 else hi_y0
        mx = int(math.ceil((hi_x - lo_x) / c - 1e-9))
        my = int(math.ceil((hi_y - lo_y) / c - 1e-9))
        occ = np.zeros((mx, my), dtype=np.uint8)
        clear = np.full((mx, my), self.reach)
        if nx:
            di, dj = int(round((self.x0 - lo_x) / c)), int(round((self.y0 - lo_y) / c))
            occ[di : di + nx, dj : dj + ny] = self.occ
            clear[di : di + nx, dj : dj + ny] = self.clear
        self.x0, self.y0, self.occ, self.clear = float(lo_x), float(lo_y), occ, clear
        if nx and self.occupied:
            _restamp(self.occ, self.clear, c, self.reach)
        self.version += 1
        return True

    def add_scan(self, x: float, y: float, psi: float, ranges: np.ndarray, bearings: np.ndarray) -> int:
        """Accumulate one scan taken at (x, y) m with heading ``psi`` rad: ``ranges`` (m; +inf
        no return, -inf nearer than the minimum: both skipped) at body-frame ``bearings`` (rad,
        + to starboard). The grid grows first to hold every return. Returns the new occupied
        cells."""
        r = np.ascontiguousarray(ranges, dtype=float)
        b = np.ascontiguousarray(bearings, dtype=float)
        hit = np.isfinite(r) & (r > 0)
        far = float(r[hit].max()) if hit.any() else 0.0
        self.ensure(x - far, x + far, y - far, y + far)
        new = int(_add_hits(self.occ, self.clear, self.x0, self.y0, self.cell, self.reach, x, y, psi, r, b))
        if new:
            self.occupied += new
            self.version += 1
        return new

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The cell (i, j) holding the point (x, y) m (may lie outside the grid)."""
        return int(math.floor((x - self.x0) / self.cell)), int(math.floor((y - self.y0) / self.cell))

    def clearance(self, x: float, y: float) -> float:
        """``clear`` at the point (x, y) m: ``reach`` outside the grid (unknown is free)."""
        i, j = self.index(x, y)
        nx, ny = self.occ.shape
        if 0 <= i < nx and 0 <= j < ny:
            return float(self.clear[i, j])
        return self.reach
