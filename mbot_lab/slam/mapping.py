"""Log-odds occupancy mapping with Bresenham rays and moving-scan correction (report II.B.1).

For every beam of a scan (each from its own interpolated origin, `mbot_lab.slam.moving_scan`), the
cells of the Bresenham line from the origin cell to the endpoint cell are updated:

    l(c) ← clamp(l(c) − miss)     for every cell of the line except the endpoint cell,
    l(e) ← clamp(l(e) + hit)      for the endpoint cell e when the beam hit something,
    (a max-range beam — no return within max_range — changes nothing at its endpoint cell)

with int8 log-odds clamped to [−127, 127] (BotLab: hit = +3, miss = −1). All beams of a scan are
applied at once: each cell receives the sum of its updates, then is clamped once (a cell crossed
by k rays and hit by j gets ``j·hit − k·miss``, as the sequential C++ does away from saturation).

Rays are traced for all beams together: a ray from cell (x0, y0) to (x1, y1) has n = max(|Δx|, |Δy|)
cells before its endpoint, at k = 0 … n−1: ``(x0 + round(k·Δx/n), y0 + round(k·Δy/n))`` with
round-half-up in integers — exactly the cells of Bresenham's line (without the endpoint).

The moving-scan correction (`moving_scan`, defined in `mbot_lab.slam.moving_scan`) is part of this
component: it gives each beam its origin at the beam's own time.

`plain_update_map` is the update written out as above (`bresenham_rays`, one `np.add.at` per kind
of update, a clamp of the touched cells). `update_map` computes the same cells in fewer passes over
the scan's K ray cells (K is the total length of the rays, thousands), in the scan's bounding box
of cells (every ray cell lies between its ray's ends) instead of the map:

* each ray is traced with its endpoint as a last step (k = n: the same formula lands on the end
  cell), so the ray cells and the end cells are one stream of box-local flat indices
  ``y·width + x``; the float formula is shifted by the ray's first slot f in the stream,
  ``⌊(x0 + ½ + ε − f·Δx/n) + j·Δx/n⌋`` at slot j = f + k, which moves the value by a few ulps
  of K (≪ ε while K < 2²⁶), and truncates it (the box's coordinates are ≥ 0);
* a box cell holding l counts its updates in the low bits of one integer: it starts at
  ``2^b·(l + 129) − 1`` and every update d (−miss on a ray cell, +hit on a hit endpoint) adds
  ``2^b·d + 1``. A max-range endpoint's step is taken back (``−2^b·(−miss) − 1``). With c < 2^(b−1)
  updates, ``v >> (b − 1)`` is then ``2(l + 129) − 1`` (odd) for a cell no ray touched and
  ``2(l + Σd + 129)`` (even) for a touched one, so one table read gives l, or the clamped sum, and
  a cell of −128 that no ray touched keeps it (the clamp applies to touched cells only).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from mbot_lab.slam.moving_scan import MovingScan, moving_scan
from mbot_lab.occupancy_grid import OccupancyGrid

__all__ = ["MappingParams", "MovingScan", "bresenham_rays", "moving_scan", "update_map"]

LOG_ODDS_CLAMP = 127


@dataclass(frozen=True)
class MappingParams:
    """Log-odds mapping settings.

    Args:
        hit: log-odds added at a hit endpoint (≥ 0).
        miss: log-odds removed along a ray (≥ 0).
    """

    hit: int = 3
    miss: int = 1


def bresenham_rays(x0, y0, x1, y1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Bresenham cells of many rays at once, each ray without its endpoint cell.

    Args:
        x0, y0, x1, y1: (M,) int cell indices of the ray starts and ends.

    Returns:
        (ray, cx, cy): (K,) int64 arrays; ray[k] is the index of the ray cell k belongs to. A ray
        whose start and end are the same cell has no cells.

    Cell k of a ray is x0 + round(k·Δx/n) with round half up, computed as
    ⌊x0 + ½ + ε + k·(Δx/n)⌋ in float64 with ε = 10⁻⁶: k·Δx/n is a multiple of 1/n, so it is
    either a half exactly (ε lifts it over the floor's edge, as rounding half up does) or at least
    1/(2n) ≫ ε away from one, and float64's error on it (≈ n·2⁻⁵²) is far below ε for any grid
    of fewer than 10⁵ cells a side — the integer formula ⌊(2k·Δx + n) / 2n⌋, exactly.
    """
    x0, y0, x1, y1 = (np.asarray(a, dtype=np.int64).reshape(-1) for a in (x0, y0, x1, y1))
    dx, dy = x1 - x0, y1 - y0
    n = np.maximum(np.abs(dx), np.abs(dy))
    ray = np.repeat(np.arange(n.shape[0]), n)
    per_ray = np.empty((n.shape[0], 5))          # repeated together: one pass over the cells
    per_ray[:, 0] = x0 + (0.5 + ROUNDING)
    per_ray[:, 1] = dx / np.maximum(n, 1)
    per_ray[:, 2] = y0 + (0.5 + ROUNDING)
    per_ray[:, 3] = dy / np.maximum(n, 1)
    per_ray[:, 4] = np.cumsum(n) - n             # the ray's first cell in the output
    cell = np.repeat(per_ray, n, axis=0)
    k = np.arange(cell.shape[0], dtype=np.float64) - cell[:, 4]
    cx = np.floor(cell[:, 0] + k * cell[:, 1]).astype(np.int64)
    cy = np.floor(cell[:, 2] + k * cell[:, 3]).astype(np.int64)
    return ray, cx, cy


ROUNDING = 1e-6   # ε of `bresenham_rays`' round half up


class _Sums(threading.local):
    """Per-thread int32 zeros the size of the last map, for summing a scan's updates per cell:
    written at the touched cells, read there and zeroed again, so a scan costs its cells, not
    the map's."""

    zeros = np.zeros(0, dtype=np.int32)

    def get(self, size: int) -> np.ndarray:
        if self.zeros.size != size:
            self.zeros = np.zeros(size, dtype=np.int32)
        return self.zeros


_SUMS = _Sums()


def plain_update_map(grid: OccupancyGrid, beams: MovingScan, params: MappingParams = MappingParams()) -> None:
    """`update_map` written out as the module's docstring states it (`bresenham_rays`, the updates
    summed per cell with `np.add.at`, the touched cells clamped once); `update_map` is proven equal
    to it cell for cell (tests/slam/test_mapping.py) and falls back to it for scans it does not
    cover."""
    if len(beams) == 0:
        return
    ox, oy = grid.world_to_cell(beams.origins[:, 0], beams.origins[:, 1])
    ex, ey = grid.world_to_cell(beams.endpoints[:, 0], beams.endpoints[:, 1])
    _, cx, cy = bresenham_rays(ox, oy, ex, ey)
    h, w = grid.height, grid.width
    inside = (cx >= 0) & (cx < w) & (cy >= 0) & (cy < h)
    hx, hy = ex[beams.hit], ey[beams.hit]
    hit_inside = (hx >= 0) & (hx < w) & (hy >= 0) & (hy < h)
    missed = cy[inside] * w + cx[inside]
    hits = hy[hit_inside] * w + hx[hit_inside]
    # sum the updates per cell (np.add.at adds a repeated cell once per repeat), then clamp once
    flat = grid.cells.reshape(-1)
    sums = _SUMS.get(flat.size)
    np.add.at(sums, missed, np.int32(-int(params.miss)))
    np.add.at(sums, hits, np.int32(int(params.hit)))
    touched = np.concatenate((missed, hits))
    flat[touched] = np.clip(flat[touched] + sums[touched], -LOG_ODDS_CLAMP, LOG_ODDS_CLAMP)
    sums[touched] = 0


class _Steps(threading.local):
    """Per-thread 0, 1, 2, … [float64], the slot numbers j of a scan's ray cells, grown on demand."""

    steps = np.zeros(0)

    def get(self, count: int) -> np.ndarray:
        if self.steps.size < count:
            self.steps = np.arange(max(count, 2 * self.steps.size), dtype=np.float64)
        return self.steps[:count]


_STEPS = _Steps()

#: A packed cell's code ``v >> (b − 1)`` to its int8: ``2(l + 129) − 1 → l`` for a cell no ray
#: touched, ``2(s + 129) → clamp(s)`` for a touched cell whose sum is s (a code below 0 or above
#: 512 is read as 0 or 512: it clamps alike).
_DECODE = np.array([(code + 1) // 2 - 129 if code % 2 else max(-LOG_ODDS_CLAMP, min(LOG_ODDS_CLAMP, code // 2 - 129))
                    for code in range(513)], dtype=np.int8)

#: Ray cells per scan beyond which the shifted float formula's rounding (a few ulps of their
#: count) would near ε.
_MAX_SLOTS = 1 << 26


def update_map(grid: OccupancyGrid, beams: MovingScan, params: MappingParams = MappingParams()) -> None:
    """Apply one scan's beams to `grid` in place (cells outside the grid are ignored).

    The cells of `plain_update_map`, through the scan's bounding box (module docstring): the
    stream of ray and end cells, one `np.add.at` of the packed update over it and one of the
    endpoints' corrections, one table read per box cell. A scan the box does not suit (an
    endpoint far beyond the others, a non-finite one, steps too large to pack) takes
    `plain_update_map`.
    """
    m = len(beams)
    if m == 0:
        return
    ends = _cells(grid, beams)
    bx, by = np.minimum.reduce(ends.reshape(2, 2, m), axis=(0, 2)).tolist()
    tx, ty = np.maximum.reduce(ends.reshape(2, 2, m), axis=(0, 2)).tolist()
    hit, miss = int(params.hit), int(params.miss)
    # the low bits count a cell's updates (at most one per ray and one per endpoint): 2^(b−1) > 2m;
    # the high bits hold l + 129 + Σd, within int64
    bits = (2 * m).bit_length() + 1
    if not (math.isfinite(bx + by + tx + ty) and (abs(hit) + abs(miss) + 256) * m << bits < 1 << 62):
        plain_update_map(grid, beams, params)
        return
    bw, bh = int(tx - bx) + 1, int(ty - by) + 1
    slots, last = _ray_slots(ends, bx, by, bw)
    if slots.size >= _MAX_SLOTS or bw * bh > 8 * slots.size + 4096:
        plain_update_map(grid, beams, params)       # a far endpoint: the box would outgrow the rays
        return
    # the part of the box inside the grid, in grid cells
    x0, y0 = max(int(bx), 0), max(int(by), 0)
    x1, y1 = min(int(tx), grid.width - 1), min(int(ty), grid.height - 1)
    if x1 < x0 or y1 < y0:
        return
    window = grid.cells[y0:y1 + 1, x0:x1 + 1]
    start = (129 << bits) - 1
    if window.shape == (bh, bw):
        packed = inside = np.left_shift(window, bits, dtype=np.int64)
        packed += start
    else:   # rays leave the grid: their cells outside it are summed and dropped
        packed = np.full((bh, bw), start, dtype=np.int64)
        inside = packed[y0 - int(by):y1 - int(by) + 1, x0 - int(bx):x1 - int(bx) + 1]
        inside += np.left_shift(window, bits, dtype=np.int64)
    miss_step, hit_step = 1 - (miss << bits), 1 + (hit << bits)
    flat = packed.reshape(-1)
    np.add.at(flat, slots, miss_step)
    # each ray's last slot is its endpoint: a hit there, nothing on a max-range beam
    np.add.at(flat, slots.take(last - 1), np.where(beams.hit, hit_step - miss_step, -miss_step))
    inside >>= bits - 1
    np.copyto(window, _DECODE.take(inside, mode="clip"))


def _cells(grid: OccupancyGrid, beams: MovingScan) -> np.ndarray:
    """(4, M) float64 rows origin x, origin y, endpoint x, endpoint y of the beams' cells:
    floor((p − origin) / meters_per_cell), `OccupancyGrid.world_to_cell` exactly."""
    ends = np.empty((4, len(beams)))
    gx, gy = grid.origin_x, grid.origin_y
    np.subtract(beams.origins[:, 0], gx, out=ends[0])
    np.subtract(beams.origins[:, 1], gy, out=ends[1])
    np.subtract(beams.endpoints[:, 0], gx, out=ends[2])
    np.subtract(beams.endpoints[:, 1], gy, out=ends[3])
    ends /= grid.meters_per_cell
    return np.floor(ends, out=ends)


def _ray_slots(ends: np.ndarray, bx: float, by: float, width: int) -> tuple[np.ndarray, np.ndarray]:
    """The box-local flat index ``(y − by)·width + (x − bx)`` of every cell of every ray, ray
    after ray, each ray's n cells followed by its end cell, and (M,) the slot after each ray's
    end (its cumulative count).

    Cell k of a ray (k = 0 … n) is ⌊x0 + ½ + ε + k·Δx/n⌋ (`bresenham_rays`), written with the slot
    j = f + k of the stream as ⌊(x0 + ½ + ε − f·Δx/n) + j·Δx/n⌋ so that the per-ray values are
    repeated once and multiplied by a kept 0, 1, 2, …
    """
    rays = np.empty((4, ends.shape[1]))             # rows: x and y at slot 0, Δx/n, Δy/n
    slope = np.subtract(ends[2:], ends[:2], out=rays[2:])
    size = np.abs(slope)
    n = np.maximum(size[0], size[1])
    slope /= np.maximum(n, 1.0)
    counts = n.astype(np.intp)
    counts += 1                                     # the end cell
    last = np.add.accumulate(counts)
    np.multiply(slope, last - counts, out=rays[:2])
    np.subtract(ends[:2], rays[:2], out=rays[:2])
    rays[0] += 0.5 + ROUNDING - bx                 # box-local, plus ½ + ε
    rays[1] += 0.5 + ROUNDING - by
    per_slot = np.repeat(rays, counts, axis=1)
    xy = per_slot[2:]
    xy *= _STEPS.get(per_slot.shape[1])
    xy += per_slot[:2]
    cells = xy.astype(np.intp)                      # ≥ 0 in the box: truncation is the floor
    slots = cells[1] * width
    slots += cells[0]
    return slots, last
