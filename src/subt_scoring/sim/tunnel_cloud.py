"""The surveyed-cloud stand-in of the sample runs: the sim tunnel's surfaces, sampled.

DARPA ships each course's ground truth as a surveyed point cloud; the sample runs have the
`sim.tunnel` geometry instead, and `surface_points` samples it the way a survey would,
on the same rough surfaces the simulated LiDAR sees (`Tunnel.cast`):

- walls: each side of every free rectangle (drift piece or niche), on a grid of about
  `spacing` along the side and up the wall, each sample moved along the wall's outward
  normal into the rock by the roughness h(p), solved at the moved point (Newton's method
  on d = h(q + d n), as the caster solves its rays);
- floor and ceiling: a grid of about `spacing` over each rectangle, moved vertically
  (floor z = f - h(p), ceiling z = f + HEIGHT + h(p));
- only the boundary of the union: a wall sample of one rectangle strictly inside another
  rectangle is open drift, not rock, and is left out; a floor or ceiling sample inside an
  earlier rectangle was sampled there already, and is left out;
- where two rough surfaces meet, each stops at the other: a wall runs from the rough
  floor to the rough ceiling (sampled from the deepest the roughness reaches, then
  trimmed), and a sample behind another rough surface (a wall sample above the ceiling,
  a floor sample under a wall that bulges over it, a wall past the corner wall it meets)
  is in the rock and left out. The tests are the implicit ones at the sample itself
  (z < f - h(p) is under the floor...), so they are exact where the caster's are;
- timber (on by default): the faces of each timber box that lie in the free space and
  outside every other box (posts: the three faces off the wall; cap beams: the bottom and
  the two faces across the drift), on a grid of about `spacing`, not roughened (the
  timber is smooth). Rock samples inside a timber box are left out: the timber hides
  them. Where the rough rock bulges over a timber face (a few cm), the face's samples
  stay: a survey would not see them and the LiDAR cannot either, so they can only lower
  coverage, never raise deviation. `timber=False` leaves the timber out (the rock
  behind it stays out too).

Sample positions are cell centres of each face's grid, the grid's step the face's length
divided by ceil(length / spacing): deterministic, uniform to within a few percent on the
smooth surface (the roughness stretches it by ~8 % on average). Coordinates are rounded
to 1 mm, a real survey's resolution. Rounding alone would not make the bytes the same
on every x86-64 processor (a value a last bit from a millimetre boundary rounds either
way), so the arithmetic is `core.portable`'s, which does not depend on the processor.
"""

import math

import numpy as np

from ..core import portable
from ..core.portable import matmul

DEFAULT_SPACING = 0.1
#: metres a point must be inside a rectangle or box to be inside it (boundaries are not)
_MARGIN = 1e-9
NEWTON_ITERATIONS = 6


def _grid(n):
    """Cell centres of n equal cells of [0, 1]."""
    return (np.arange(n) + 0.5) / n


def _cells(length, spacing):
    return max(1, int(math.ceil(length / spacing - 1e-9)))


def _in_rects(xy, rects, margin=_MARGIN):
    """True for the points (N, 2) inside one of `rects` by more than `margin`
    (margin < 0: inside or within -margin of the boundary)."""
    inside = np.zeros(len(xy), dtype=bool)
    for r in rects:
        d = xy - r.c
        inside |= (np.abs(portable.dot(d, r.u)) < r.a - margin) & \
            (np.abs(portable.dot(d, r.v)) < r.b - margin)
    return inside


def _in_boxes(p, boxes, margin=_MARGIN):
    inside = np.zeros(len(p), dtype=bool)
    for b in boxes:
        local = matmul(p - b.c, b.R)
        inside |= np.all(np.abs(local) < b.h - margin, axis=1)
    return inside


def _near(items, centre, radius, item_radius):
    return [it for it in items
            if portable.norm(np.asarray(it.c[:2]) - centre[:2]) <= radius + item_radius(it)]


def _rect_radius(r):
    return portable.hypot(r.a, r.b)


def _h_and_gradient(roughness, p):
    """h(p) and its gradient in float64 (the surface, not the caster's float32 steps), by
    `portable` arithmetic (the same bits on every processor)."""
    sin, cos = portable.sincos(matmul(p, roughness.k.T) + roughness.phase)
    return matmul(sin, roughness.amp), matmul(cos * roughness.amp, roughness.k)


def _displace_walls(roughness, q, n):
    """q + d n with d = h(q + d n): the rough wall over the smooth wall point q (outward
    normal n, horizontal)."""
    d = roughness(q)
    for _ in range(NEWTON_ITERATIONS):
        h, g = _h_and_gradient(roughness, q + d[:, None] * n)
        slope = portable.dot(g, n)
        d = d - (d - h) / np.where(np.abs(1.0 - slope) > 1e-6, 1.0 - slope, 1.0)
    return q + d[:, None] * n


def _displace_vertically(roughness, xy, z0, sign):
    """Points over xy at z with z = z0 + sign * h(x, y, z): the floor (sign -1, z0 = f)
    or the ceiling (sign +1, z0 = f + HEIGHT)."""
    p = np.column_stack([xy, z0])
    z = z0 + sign * roughness(p)
    for _ in range(NEWTON_ITERATIONS):
        p[:, 2] = z
        h, g = _h_and_gradient(roughness, p)
        dg = 1.0 - sign * g[:, 2]
        z = z - (z - z0 - sign * h) / np.where(np.abs(dg) > 1e-6, dg, 1.0)
    p[:, 2] = z
    return p


def _in_region(xy, region):
    if region is None:
        return np.ones(len(xy), dtype=bool)
    x0, y0, x1, y1 = region
    return (xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)


def _sides(r):
    """The four walls of rectangle r: (centre, direction along it, length, outward normal)."""
    return ((r.c + r.b * r.v, r.u, 2 * r.a, r.v), (r.c - r.b * r.v, r.u, 2 * r.a, -r.v),
            (r.c + r.a * r.u, r.v, 2 * r.b, r.u), (r.c - r.a * r.u, r.v, 2 * r.b, -r.u))


def _in_rock(p, h, tunnel, r, others, skip=None, vertical=True):
    """True for the points p (with h = h(p)) in the rock: below the rough floor, above the
    rough ceiling, or behind one of r's rough walls where that wall is rock (its smooth
    wall not inside another rectangle). Implicit tests at the point itself: the rough
    floor is z = f - h(p), the ceiling z = f + HEIGHT + h(p), a wall n.(p - wall) = h(p).
    `skip`: the index of a wall of r not to test (the one p is on); `vertical` False: no
    floor and ceiling tests (p is on one of them)."""
    rock = np.zeros(len(p), dtype=bool)
    if vertical:
        f = tunnel.floor(p[:, 0], p[:, 1])[0]
        rock = (p[:, 2] < f - h) | (p[:, 2] > f + tunnel.height + h)
    for k, (centre, along, length, normal) in enumerate(_sides(r)):
        if k == skip:
            continue
        rel = p[:, :2] - centre
        beyond = portable.dot(rel, normal)
        near = beyond >= h
        if not near.any():
            continue
        foot = centre + np.clip(portable.dot(rel[near], along), -length / 2, length / 2)[:, None] * along
        idx = np.flatnonzero(near)
        rock[idx[~_in_rects(foot, others)]] = True
    return rock


def _rect_surfaces(tunnel, i, spacing, region):
    """The kept rough samples of rectangle i's walls, floor and ceiling."""
    r = tunnel.rects[i]
    rough = tunnel.roughness
    reach = math.fsum(rough.amp.tolist())     # |h| <= the sum of the amplitudes
    radius = _rect_radius(r) + spacing
    others = _near([o for j, o in enumerate(tunnel.rects) if j != i], r.c, radius, _rect_radius)
    earlier = _near(tunnel.rects[:i], r.c, radius, _rect_radius)
    boxes = _near(tunnel.boxes, r.c, radius, lambda b: b.radius)
    out = []
    # walls, from `reach` below the smooth floor to `reach` above the smooth ceiling, then
    # trimmed to the rough floor and ceiling (and to the rough walls they meet at corners)
    span = tunnel.height + 2 * reach
    n_h = _cells(span, spacing)
    for k, (centre, along, length, normal) in enumerate(_sides(r)):
        s = (_grid(_cells(length, spacing)) - 0.5) * length
        xy = centre + s[:, None] * along
        xy = xy[~_in_rects(xy, others) & _in_region(xy, region)]
        if not len(xy):
            continue
        f = tunnel.floor(xy[:, 0], xy[:, 1])[0]
        t = _grid(n_h) * span - reach
        q = np.column_stack([np.repeat(xy, n_h, axis=0), (f[:, None] + t[None, :]).ravel()])
        n3 = np.array([normal[0], normal[1], 0.0])
        p = _displace_walls(rough, q, np.broadcast_to(n3, q.shape))
        out.append(p[~_in_rock(p, rough(p), tunnel, r, others, skip=k)])
    # floor and ceiling, once over the union, where no rough wall bulges over them
    na, nb = _cells(2 * r.a, spacing), _cells(2 * r.b, spacing)
    A, B = np.meshgrid((_grid(na) - 0.5) * 2 * r.a, (_grid(nb) - 0.5) * 2 * r.b, indexing='ij')
    xy = r.c + A.ravel()[:, None] * r.u + B.ravel()[:, None] * r.v
    xy = xy[~_in_rects(xy, earlier, margin=-_MARGIN) & _in_region(xy, region)]
    if len(xy):
        f = tunnel.floor(xy[:, 0], xy[:, 1])[0]
        for z0, sign in ((f, -1.0), (f + tunnel.height, 1.0)):
            p = _displace_vertically(rough, xy, z0, sign)
            out.append(p[~_in_rock(p, rough(p), tunnel, r, others, vertical=False)])
    if not out:
        return np.zeros((0, 3))
    p = np.concatenate(out)
    return p[~_in_boxes(p, boxes)] if boxes else p


def _box_faces(tunnel, k, spacing, region):
    """Samples of timber box k's faces that lie in the (smooth) free space and outside
    every other box."""
    b = tunnel.boxes[k]
    out = []
    for axis in range(3):
        a1, a2 = [i for i in range(3) if i != axis]
        n1, n2 = _cells(2 * b.h[a1], spacing), _cells(2 * b.h[a2], spacing)
        U, V = np.meshgrid((_grid(n1) - 0.5) * 2 * b.h[a1], (_grid(n2) - 0.5) * 2 * b.h[a2],
                           indexing='ij')
        for side in (-1.0, 1.0):
            local = np.zeros((U.size, 3))
            local[:, axis] = side * b.h[axis]
            local[:, a1], local[:, a2] = U.ravel(), V.ravel()
            out.append(b.c + matmul(local, b.R.T))
    p = np.concatenate(out)
    f = tunnel.floor(p[:, 0], p[:, 1])[0]
    rects = _near(tunnel.rects, b.c, b.radius + spacing, _rect_radius)
    keep = (_in_rects(p[:, :2], rects) & (p[:, 2] > f + _MARGIN)
            & (p[:, 2] < f + tunnel.height - _MARGIN) & _in_region(p[:, :2], region))
    others = _near([o for j, o in enumerate(tunnel.boxes) if j != k], b.c, b.radius,
                   lambda o: o.radius)
    p = p[keep]
    return p[~_in_boxes(p, others)] if others and len(p) else p


def surface_points(tunnel, spacing=DEFAULT_SPACING, timber=True, region=None):
    """(N, 3) float64 samples of the tunnel's surfaces (world frame, metres, rounded to
    1 mm), about `spacing` apart (see the module docstring). `region` (xmin, ymin, xmax,
    ymax), when given, samples only what lies over it (a piece of the course, for
    tests). The order is deterministic: rectangle by rectangle (walls, floor, ceiling),
    then the timber boxes."""
    spacing = float(spacing)
    if not (spacing > 0.0 and math.isfinite(spacing)):
        raise ValueError('spacing: expected metres > 0, got %r' % (spacing,))
    parts = [_rect_surfaces(tunnel, i, spacing, region) for i in range(len(tunnel.rects))]
    if timber:
        parts += [_box_faces(tunnel, k, spacing, region) for k in range(len(tunnel.boxes))]
    p = np.concatenate(parts) if parts else np.zeros((0, 3))
    # 1 mm, as a survey
    return np.round(p, 3)
