"""Footprint collision (docs/SPEC.md §6.3): oriented rectangles on the floor, tested in batches.

A rectangle is a row (x, y, yaw, half_length, half_width): centre (m, world), yaw (rad) of its own x
axis, half extents (m) along its own axes. Two tests, as in the thesis:

- `overlap_quick`: do the rectangles' projections on the world axes overlap? (their axis-aligned
  bounding boxes). A "no" is a proof of no collision; a "yes" proves nothing.
- `overlap_exact`: do the rectangles share a point (boundaries touching count)? By the separating-axis
  theorem: two convex polygons are disjoint iff their projections on some edge normal of one of them are
  disjoint; a rectangle has two edge normals, so four axes decide it.

`collides` runs the quick test on every pair and the exact test only on the pairs it cannot clear.
Everything broadcasts: (N, 5) against (M, 5) gives (N, M).
"""

from __future__ import annotations

import numpy as np


def rectangle(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """(5,) rectangle from its centre (m), yaw (rad) and *full* length and width (m)."""
    return np.array([x, y, yaw, length / 2, width / 2], float)


def inflate(rects: np.ndarray, margin: float) -> np.ndarray:
    """The rectangles grown by `margin` (m) on every side (a rectangle, so it contains the Minkowski sum
    with a disc of that radius)."""
    out = np.array(rects, float, copy=True)
    out[..., 3:5] += margin
    return out


def corners(rects: np.ndarray) -> np.ndarray:
    """(..., 4, 2) corners (m, world), counter-clockwise."""
    r = np.asarray(rects, float)
    c, s = np.cos(r[..., 2]), np.sin(r[..., 2])
    hl, hw = r[..., 3], r[..., 4]
    local = np.array([(1, 1), (-1, 1), (-1, -1), (1, -1)], float)
    lx, ly = local[:, 0] * hl[..., None], local[:, 1] * hw[..., None]
    return np.stack(
        [
            r[..., 0, None] + c[..., None] * lx - s[..., None] * ly,
            r[..., 1, None] + s[..., None] * lx + c[..., None] * ly,
        ],
        axis=-1,
    )


def _half_extents_on(rects: np.ndarray, ux: np.ndarray, uy: np.ndarray) -> np.ndarray:
    """Half width of each rectangle's projection on the unit axis (ux, uy)."""
    c, s = np.cos(rects[..., 2]), np.sin(rects[..., 2])
    return rects[..., 3] * np.abs(c * ux + s * uy) + rects[..., 4] * np.abs(-s * ux + c * uy)


def overlap_quick(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) bool: the world-axis projections of a[i] and b[j] overlap (True does not mean collision)."""
    a, b = np.asarray(a, float)[:, None, :], np.asarray(b, float)[None, :, :]
    ex_a, ey_a = _half_extents_on(a, 1.0, 0.0), _half_extents_on(a, 0.0, 1.0)
    ex_b, ey_b = _half_extents_on(b, 1.0, 0.0), _half_extents_on(b, 0.0, 1.0)
    return (np.abs(a[..., 0] - b[..., 0]) <= ex_a + ex_b) & (np.abs(a[..., 1] - b[..., 1]) <= ey_a + ey_b)


def overlap_exact(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) bool: a[i] and b[j] share a point (separating axes: the four edge normals). The trigonometry
    is done once per rectangle (N + M), not per pair."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ta, tb = _trig(a), _trig(b)
    return separated_not(a[:, None, :], b[None, :, :], *(t[:, None] for t in ta), *(t[None, :] for t in tb))


def _trig(r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.cos(r[..., 2]), np.sin(r[..., 2])


def _share_a_point(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Separating-axis test of broadcastable rectangle arrays (no axis separates them: they touch)."""
    return separated_not(a, b, *_trig(a), *_trig(b))


def separated_not(a, b, ca, sa, cb, sb) -> np.ndarray:
    """The separating-axis test given each rectangle's cos and sin of its yaw."""
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    c, s = np.abs(ca * cb + sa * sb), np.abs(sa * cb - ca * sb)  # |cos|, |sin| of the relative yaw
    la, wa, lb, wb = a[..., 3], a[..., 4], b[..., 3], b[..., 4]
    # on a's axes (b's half extents projected by the relative yaw), then on b's axes
    return (
        (np.abs(dx * ca + dy * sa) <= la + lb * c + wb * s)
        & (np.abs(dy * ca - dx * sa) <= wa + lb * s + wb * c)
        & (np.abs(dx * cb + dy * sb) <= lb + la * c + wa * s)
        & (np.abs(dy * cb - dx * sb) <= wb + la * s + wa * c)
    )


def collides(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) bool, exact: the quick test clears most pairs, the exact test decides the rest."""
    a, b = np.asarray(a, float).reshape(-1, 5), np.asarray(b, float).reshape(-1, 5)
    out = overlap_quick(a, b)
    i, j = np.nonzero(out)
    if i.size:
        out[i, j] = _share_a_point(a[i], b[j])
    return out



def inside(points: np.ndarray, rects: np.ndarray, shrink_m: float = 0.0) -> np.ndarray:
    """(N,) bool: whether each point (N, 2) (m, world) lies in (or on) any of the rectangles, each shrunk by
    `shrink_m` on every side first (a small positive value: strictly inside)."""
    p = np.asarray(points, float).reshape(-1, 2)
    r = np.asarray(rects, float).reshape(-1, 5)
    if not len(r):
        return np.zeros(len(p), bool)
    d = p[:, None, :] - r[None, :, :2]
    c, s = np.cos(r[:, 2]), np.sin(r[:, 2])
    u, v = d[..., 0] * c + d[..., 1] * s, -d[..., 0] * s + d[..., 1] * c  # in each rectangle's axes
    return np.any((np.abs(u) <= r[:, 3] - shrink_m) & (np.abs(v) <= r[:, 4] - shrink_m), axis=1)


def _edges(rects: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(4K, 2) starts and (4K, 2) vectors of the rectangles' edges."""
    c = corners(rects)
    return c.reshape(-1, 2), (np.roll(c, -1, axis=1) - c).reshape(-1, 2)


def _crossings(a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(M, 2) points where two of the edges (starts `a`, vectors `e`) cross."""
    den = e[:, None, 0] * e[None, :, 1] - e[:, None, 1] * e[None, :, 0]
    d = a[None, :, :] - a[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (d[..., 0] * e[None, :, 1] - d[..., 1] * e[None, :, 0]) / den
        s2 = (d[..., 0] * e[:, None, 1] - d[..., 1] * e[:, None, 0]) / den
    ok = np.isfinite(s) & (s >= 0) & (s <= 1) & (s2 >= 0) & (s2 <= 1)
    i, _ = np.nonzero(ok)
    return a[i] + s[ok][:, None] * e[i]


def nearest_clear_point(point, rects: np.ndarray) -> np.ndarray:
    """The point (2,) m nearest `point` that lies in the interior of none of `rects` (`point` itself when
    it is clear; else a point on the boundary of their union).

    That point lies on an edge, at the foot of the perpendicular from `point`, or where two edges cross;
    the candidates are tested and the nearest clear one kept (crossings only among the rectangles that come
    nearer than the best foot)."""
    eps = 1e-9
    p = np.asarray(point, float)
    r = np.asarray(rects, float).reshape(-1, 5)
    if not inside(p, r, eps)[0]:
        return p
    a, e = _edges(r)
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
    feet = a + t[:, None] * e
    feet = feet[~inside(feet, r, eps)]
    best = np.min(np.hypot(*(feet - p).T)) if len(feet) else np.inf
    near = np.hypot(*(r[:, :2] - p).T) - np.hypot(r[:, 3], r[:, 4]) <= best
    crossings = _crossings(*_edges(r[near]))
    crossings = crossings[~inside(crossings, r, eps)]
    candidates = np.concatenate([feet, crossings])
    return candidates[np.argmin(np.hypot(*(candidates - p).T))]
