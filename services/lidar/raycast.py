"""2-D raycasting against segments and circles, accelerated by a uniform grid.

May touch: numpy, numba (through :mod:`.jit`). Pure: no Zenoh, no files, no clock.

Paper eqs. (10)-(11) measure, per ray, the distance to the first surface it meets. Here a
ray from (ox, oy) in world direction alpha (from north, clockwise) is intersected exactly
in float64 with polygon edges and circles: the range is the smallest positive parameter t
of the ray at a crossing, up to ``r_max``; +inf if nothing is met. A sensor inside an
obstacle measures the distance to that obstacle's boundary from inside.

Static primitives are binned once into a uniform grid (:class:`Grid`); each ray walks the
cells it crosses (Amanatides & Woo 1987) and stops at the first cell that yields a hit, so
the cost grows with the primitives near the sensor, not with the size of the world.
Moving primitives (other vessels' hulls) are few and tested against every ray.
"""

from __future__ import annotations

import math

import numpy as np

from shipsim.common.jit import njit

_EPS = 1e-12
_NO_SEGMENTS = np.zeros((0, 4))


class Grid:
    """Static primitives binned into square cells.

    Parameters
    ----------
    segments : ndarray, shape (M, 4)
        Edges ``x0, y0, x1, y1``, m.
    circles : ndarray, shape (K, 3)
        ``cx, cy, r``, m.
    cell : float or None
        Cell size, m (default: about four primitives per occupied cell).
    """

    def __init__(self, segments: np.ndarray, circles: np.ndarray, cell: float | None = None) -> None:
        self.segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
        self.circles = np.ascontiguousarray(circles, dtype=np.float64).reshape(-1, 3)
        boxes = np.vstack(
            [
                np.column_stack(
                    [
                        np.minimum(self.segments[:, 0], self.segments[:, 2]),
                        np.minimum(self.segments[:, 1], self.segments[:, 3]),
                        np.maximum(self.segments[:, 0], self.segments[:, 2]),
                        np.maximum(self.segments[:, 1], self.segments[:, 3]),
                    ]
                ),
                np.column_stack(
                    [
                        self.circles[:, 0] - self.circles[:, 2],
                        self.circles[:, 1] - self.circles[:, 2],
                        self.circles[:, 0] + self.circles[:, 2],
                        self.circles[:, 1] + self.circles[:, 2],
                    ]
                ),
            ]
        )
        n_items = len(boxes)
        if n_items == 0:
            boxes = np.array([[0.0, 0.0, 1.0, 1.0]])
        x0, y0 = boxes[:, 0].min() - 1.0, boxes[:, 1].min() - 1.0
        x1, y1 = boxes[:, 2].max() + 1.0, boxes[:, 3].max() + 1.0
        if cell is None:
            sizes = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
            cell = float(max(np.median(sizes) if n_items else 1.0, math.sqrt((x1 - x0) * (y1 - y0) / 1e6), 0.25))
        self.cell = cell
        self.x0, self.y0 = x0, y0
        self.nx = max(1, int(math.ceil((x1 - x0) / cell)))
        self.ny = max(1, int(math.ceil((y1 - y0) / cell)))
        cells: list[list[int]] = [[] for _ in range(self.nx * self.ny)]
        for item in range(n_items):
            if item < len(self.segments):
                for c in self._segment_cells(self.segments[item]):
                    cells[c].append(item)
            else:
                bx0, by0, bx1, by1 = boxes[item]
                for i in range(self._ix(bx0), self._ix(bx1) + 1):
                    for j in range(self._iy(by0), self._iy(by1) + 1):
                        cells[i * self.ny + j].append(item)
        self.start = np.zeros(len(cells) + 1, dtype=np.int64)
        self.start[1:] = np.cumsum([len(c) for c in cells])
        self.items = np.array([i for c in cells for i in c], dtype=np.int64)

    def _ix(self, x: float) -> int:
        return min(self.nx - 1, max(0, int((x - self.x0) / self.cell)))

    def _iy(self, y: float) -> int:
        return min(self.ny - 1, max(0, int((y - self.y0) / self.cell)))

    def _segment_cells(self, s) -> list[int]:
        # conservative: every cell of the segment's bounding box that the segment passes near
        out = []
        i0, i1 = sorted((self._ix(s[0]), self._ix(s[2])))
        j0, j1 = sorted((self._iy(s[1]), self._iy(s[3])))
        dx, dy = s[2] - s[0], s[3] - s[1]
        norm = math.hypot(dx, dy) or 1.0
        half_diag = self.cell * math.sqrt(0.5) + 1e-9
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                cx = self.x0 + (i + 0.5) * self.cell
                cy = self.y0 + (j + 0.5) * self.cell
                if abs((cx - s[0]) * dy - (cy - s[1]) * dx) / norm <= half_diag:
                    out.append(i * self.ny + j)
        return out

    def cast(
        self,
        ox: float,
        oy: float,
        angles: np.ndarray,
        r_max: float,
        moving: np.ndarray | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Ranges of rays from (ox, oy) in world directions ``angles`` (rad), m; +inf where
        nothing is met within ``r_max``. ``moving``: extra segments (P, 4) tested by every ray."""
        angles = np.asarray(angles, dtype=np.float64)
        return self.cast_dirs(ox, oy, np.cos(angles), np.sin(angles), r_max, moving, out)

    def cast_dirs(
        self,
        ox: float,
        oy: float,
        dx: np.ndarray,
        dy: np.ndarray,
        r_max: float,
        moving: np.ndarray | None = None,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """As :meth:`cast`, with the unit direction vectors (dx north, dy east) given."""
        if out is None:
            out = np.empty(len(dx))
        mov = _NO_SEGMENTS if moving is None else np.ascontiguousarray(moving, dtype=np.float64).reshape(-1, 4)
        cast_rays(
            float(ox),
            float(oy),
            dx,
            dy,
            float(r_max),
            self.segments,
            self.circles,
            self.x0,
            self.y0,
            self.cell,
            self.nx,
            self.ny,
            self.start,
            self.items,
            mov,
            out,
        )
        return out


@njit
def _hit_segment(ox, oy, dx, dy, s):
    """Ray parameter t >= 0 where the ray meets segment s, or inf."""
    ex = s[2] - s[0]
    ey = s[3] - s[1]
    den = dx * ey - dy * ex
    if den == 0.0:
        return math.inf  # parallel (a collinear graze has zero width: no return)
    wx = s[0] - ox
    wy = s[1] - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and -_EPS <= u <= 1.0 + _EPS:
        return t
    return math.inf


@njit
def _hit_circle(ox, oy, dx, dy, c):
    """Smallest t >= 0 where the ray meets circle c, or inf (from inside: the exit)."""
    fx = ox - c[0]
    fy = oy - c[1]
    b = fx * dx + fy * dy
    cc = fx * fx + fy * fy - c[2] * c[2]
    disc = b * b - cc
    if disc < 0.0:
        return math.inf
    sq = math.sqrt(disc)
    # numerically stable roots of t^2 + 2 b t + cc = 0
    q = -b - sq if b > 0.0 else -b + sq
    t1 = q
    t2 = cc / q if q != 0.0 else -b
    lo = min(t1, t2)
    hi = max(t1, t2)
    if lo >= 0.0:
        return lo
    if hi >= 0.0:
        return hi
    return math.inf


@njit
def _test_item(item, ox, oy, dx, dy, seg, circ):
    m = seg.shape[0]
    if item < m:
        return _hit_segment(ox, oy, dx, dy, seg[item])
    return _hit_circle(ox, oy, dx, dy, circ[item - m])


@njit
def cast_rays(ox, oy, dxs, dys, r_max, seg, circ, x0, y0, h, nx, ny, start, items, moving, out):
    """Write the range of every ray (unit direction dxs[k], dys[k]) into ``out``."""
    gx1 = x0 + nx * h
    gy1 = y0 + ny * h
    for k in range(dxs.shape[0]):
        dx = dxs[k]
        dy = dys[k]
        best = math.inf
        for p in range(moving.shape[0]):
            t = _hit_segment(ox, oy, dx, dy, moving[p])
            if t < best:
                best = t
        # clip the ray to the grid box
        t_in = 0.0
        t_out = min(r_max, best)
        for axis in range(2):
            o = ox if axis == 0 else oy
            d = dx if axis == 0 else dy
            lo = x0 if axis == 0 else y0
            hi = gx1 if axis == 0 else gy1
            if abs(d) < 1e-300:
                if o < lo or o > hi:
                    t_in = math.inf
            else:
                a = (lo - o) / d
                b = (hi - o) / d
                if a > b:
                    a, b = b, a
                t_in = max(t_in, a)
                t_out = min(t_out, b)
        if t_in <= t_out:
            px = ox + dx * t_in
            py = oy + dy * t_in
            i = min(nx - 1, max(0, int((px - x0) / h)))
            j = min(ny - 1, max(0, int((py - y0) / h)))
            step_i = 1 if dx > 0 else -1
            step_j = 1 if dy > 0 else -1
            if dx != 0.0:
                nxt = x0 + (i + (1 if dx > 0 else 0)) * h
                tmax_x = (nxt - ox) / dx
                tdelta_x = h / abs(dx)
            else:
                tmax_x = math.inf
                tdelta_x = math.inf
            if dy != 0.0:
                nyt = y0 + (j + (1 if dy > 0 else 0)) * h
                tmax_y = (nyt - oy) / dy
                tdelta_y = h / abs(dy)
            else:
                tmax_y = math.inf
                tdelta_y = math.inf
            while True:
                cell = i * ny + j
                t_cell_end = min(tmax_x, tmax_y)
                for q in range(start[cell], start[cell + 1]):
                    t = _test_item(items[q], ox, oy, dx, dy, seg, circ)
                    if t < best:
                        best = t
                if best <= t_cell_end + 1e-9 or t_cell_end > t_out:
                    break
                if tmax_x < tmax_y:
                    i += step_i
                    tmax_x += tdelta_x
                else:
                    j += step_j
                    tmax_y += tdelta_y
                if i < 0 or i >= nx or j < 0 or j >= ny:
                    break
        out[k] = best if best <= r_max else math.inf
