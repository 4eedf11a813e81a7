"""Tunnel geometry for the simulated LiDAR: the drifts of `core.course` as rock surfaces.

Deterministic from a seed. The free space is a union of drift pieces, each an oriented
rectangle in the horizontal plane (one per centre-line segment, lengthened by half a
width at both ends so bends and junctions are filled), between the floor z = f(x, y)
(the course's floor, `sr_floor` for SR) and the ceiling z = f(x, y) + HEIGHT. Where two
drifts meet, their rectangles overlap: the union has the cross-cut's opening in the
wall, so intersections come out as they are. Niches (small rectangles, 1.2 m deep and
2 m long, on alternate sides every 25-40 m) are further pieces of free space.

Geometry (documented choice): drift WIDTH 4.0 m wall to wall (each drift jittered by
+-0.3 m from the seed) and HEIGHT 3.0 m. `course.DRIFT_WIDTH` (6 m) is the corridor the
routes must stay in; the NIOSH entries are narrower between their ribs in most places,
and 4 m keeps the walls at 1.5-2.5 m from a robot on the centre-line, as in the bags.

Roughness: every wall, floor and ceiling is displaced into the rock (walls along their
normal, floor and ceiling vertically) by one deterministic noise field h(x, y, z) of
WORLD coordinates: a sum of 24 plane waves with seeded directions, wavelengths 0.3-8 m,
amplitudes in proportion to wavelength^0.75 and phases; RMS 15 cm, slope RMS about 0.4.
The caster solves for the rough surface exactly (Newton's method from the smooth hit),
so every pose sees the same surface; one limit: a ray grazing the surface more shallowly
than its local slope may pass a bump protruding before its smooth hit (the root found
is the one near the smooth surface), and a ray that does not converge gives no return.
The fine waves matter: with wavelengths from 0.5 m and amplitudes in proportion (slope
RMS 0.27), KISS-ICP lost 8 m over the sr_lidar run. Structure (so a straight drift is
not degenerate along its axis): timber sets every 12-18 m along each segment (two
0.25 m posts against the walls and a cap beam under the ceiling, solid boxes, smooth),
plus the niches.

`Tunnel.cast(origins, directions, max_range)` returns the range of each ray (inf when
nothing is hit within max_range), vectorised over the rays and over the pieces of
geometry within reach of the origin only.
"""

import math

import numpy as np

from ..core import course
from ..core import portable
from ..core.portable import matmul

WIDTH = 4.0
WIDTH_JITTER = 0.3
HEIGHT = 3.0
TIMBER_SPACING = (12.0, 18.0)
TIMBER_SECTION = 0.25
NICHE_SPACING = (25.0, 40.0)
NICHE_DEPTH = 1.2
NICHE_LENGTH = 2.0
ROUGHNESS_WAVES = 24
ROUGHNESS_RMS = 0.15
ROUGHNESS_WAVELENGTHS = (0.3, 8.0)
#: Newton iterations of the rough-surface intersection, and its tolerance (m): a ray
#: whose residual stays above it (grazing a bump) gives no return
ROUGHNESS_ITERATIONS = 5
CONVERGED = 0.002


def sr_floor(x, y):
    """Vectorised `run.floor_height` (the SR floor): (z, dz/dx, dz/dy) arrays.
    test_tunnel checks that the two agree."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)

    def rise(u):
        return 1.6 / (1.0 + portable.exp(-(u - 55.0) / 14.0))

    r = rise(x)
    dr = r * (1.0 - r / 1.6) / 14.0
    g = r - 1.6 / (1.0 + portable.exp(55.0 / 14.0))
    sin, cos = portable.sincos(x / 8.0)
    wave, dwave = 0.1 * sin, 0.1 * cos / 8.0
    env, denv = r / 1.6, dr / 1.6
    z = g + 0.015 * y + wave * env
    return z, dr + dwave * env + wave * denv, np.full_like(z, 0.015)


def ex_floor(x, y):
    """Vectorised `course.floor_height_ex` (the EX floor): (z, dz/dx, dz/dy) arrays."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    sin, cos = portable.sincos(x / 9.0)
    z = 0.009 * x + 0.08 * sin + 0.01 * y
    return z, 0.009 + 0.08 * cos / 9.0, np.full_like(z, 0.01)


def flat_floor(x, y):
    z = np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
    return z, z.copy(), z.copy()


FLOORS = {'sr': sr_floor, 'ex': ex_floor}


class Rect:
    """Free space: an oriented rectangle, centre c (2), unit axis u (2), half-length a
    along u, half-width b across."""

    def __init__(self, c, u, a, b, name):
        self.c = np.asarray(c, dtype=float)
        self.u = np.asarray(u, dtype=float) / portable.norm(u)
        self.v = np.array([-self.u[1], self.u[0]])
        self.a, self.b, self.name = float(a), float(b), name

    def distance(self, p):
        d = np.asarray(p[:2], dtype=float) - self.c
        q = np.maximum(np.abs([portable.dot(d, self.u), portable.dot(d, self.v)])
                       - [self.a, self.b], 0.0)
        return float(portable.hypot(float(q[0]), float(q[1])))


class Box:
    """A solid oriented box (world): centre (3), rotation R (columns: the box axes),
    half-extents (3)."""

    def __init__(self, c, R, h, name):
        self.c = np.asarray(c, dtype=float)
        self.R = np.asarray(R, dtype=float)
        self.h = np.asarray(h, dtype=float)
        self.name = name
        self.radius = portable.norm(self.h)


class Roughness:
    """h(p): a deterministic sum of plane waves of world coordinates, RMS `rms` metres."""

    def __init__(self, seed, n=ROUGHNESS_WAVES, rms=ROUGHNESS_RMS):
        rng = np.random.RandomState(seed + 4001)
        dirs = portable.standard_normal(rng, (n, 3))
        dirs /= portable.norm(dirs, axis=-1)[:, None]
        wl = portable.exp(rng.uniform(portable.log(ROUGHNESS_WAVELENGTHS[0]),
                                      portable.log(ROUGHNESS_WAVELENGTHS[1]), n))
        self.k = dirs * (2.0 * math.pi / wl)[:, None]
        self.phase = rng.uniform(0.0, 2.0 * math.pi, n)
        # amplitude in proportion to the wavelength: every wave has the same slope, and
        # the surface's slope stays moderate (|grad h| RMS ~0.27 at 15 cm RMS)
        amp = portable.power(wl, 0.75)
        self.amp = amp * rms / math.sqrt(0.5 * float(portable.dot(amp, amp))) if n else amp
        self.amp32 = self.amp.astype(np.float32)
        self.k32 = self.k.astype(np.float32)

    def __call__(self, p):
        p = np.asarray(p, dtype=float)
        return matmul(portable.sin(matmul(p, self.k.T) + self.phase), self.amp)

    def value_and_gradient(self, p):
        """h and its gradient, in float32 (the caster's inner loop; errors ~1e-6 m), by
        `portable` arithmetic: the same bits on every processor."""
        s, c = portable.sincos32(matmul(np.asarray(p, dtype=float), self.k.T) + self.phase)
        c *= self.amp32
        return matmul(s, self.amp32).astype(float), matmul(c, self.k32)


class Tunnel:
    def __init__(self, drifts, floor=sr_floor, seed=1, width=WIDTH, height=HEIGHT):
        rng = np.random.RandomState(seed + 3001)
        self.seed = seed
        self.floor = floor
        self.height = float(height)
        self.roughness = Roughness(seed)
        self.rects, self.boxes, self.drift_widths = [], [], {}
        for drift in drifts:
            w = width + rng.uniform(-WIDTH_JITTER, WIDTH_JITTER)
            self.drift_widths[drift.name] = w
            pts = np.asarray(drift.points)
            for i, (A, B) in enumerate(zip(pts[:-1], pts[1:])):
                L = portable.norm(B - A)
                u = (B - A) / L
                name = '%s/%d' % (drift.name, i)
                self.rects.append(Rect((A + B) / 2.0, u, L / 2.0 + w / 2.0, w / 2.0, name))
                self._timber(rng, A, u, L, w, name)
                self._niches(rng, A, u, L, w, name)

    def _timber(self, rng, A, u, L, w, name):
        v = np.array([-u[1], u[0]])
        yaw = portable.atan2(float(u[1]), float(u[0]))
        s, c = portable.sincos(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        half = TIMBER_SECTION / 2.0
        s_along = 3.0 + rng.uniform(0.0, TIMBER_SPACING[1] - TIMBER_SPACING[0])
        while s_along < L - 3.0:
            xy = A + u * s_along
            z0 = float(self.floor(xy[0], xy[1])[0])
            for side in (-1.0, 1.0):
                p = xy + v * side * (w / 2.0 - half)
                self.boxes.append(Box((p[0], p[1], z0 + self.height / 2.0), R,
                                      (half, half, self.height / 2.0 + 0.3),
                                      '%s post %.0f' % (name, s_along)))
            self.boxes.append(Box((xy[0], xy[1], z0 + self.height - half), R,
                                  (half, w / 2.0, half), '%s cap %.0f' % (name, s_along)))
            s_along += rng.uniform(*TIMBER_SPACING)

    def _niches(self, rng, A, u, L, w, name):
        v = np.array([-u[1], u[0]])
        s_along = rng.uniform(*NICHE_SPACING) / 2.0
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        while s_along < L - NICHE_LENGTH:
            c = A + u * s_along + v * side * (w / 2.0 + NICHE_DEPTH / 2.0 - 0.1)
            self.rects.append(Rect(c, u, NICHE_LENGTH / 2.0, NICHE_DEPTH / 2.0 + 0.1,
                                   '%s niche %.0f' % (name, s_along)))
            side = -side
            s_along += rng.uniform(*NICHE_SPACING)

    # ------------------------------------------------------------------ queries
    def inside(self, p):
        """True when p (x, y, z) is in the free space (ignoring roughness and timber)."""
        z = float(self.floor(p[0], p[1])[0])
        in_rect = any(abs((p[0] - r.c[0]) * r.u[0] + (p[1] - r.c[1]) * r.u[1]) <= r.a and
                      abs((p[0] - r.c[0]) * r.v[0] + (p[1] - r.c[1]) * r.v[1]) <= r.b
                      for r in self.rects)
        return in_rect and z < p[2] < z + self.height

    def cast(self, origin, directions, max_range=60.0):
        """Ranges (m) along unit `directions` (N x 3) from one `origin` (3): the first
        rough surface or timber hit, inf when nothing within max_range."""
        o = np.asarray(origin, dtype=float)
        d = np.asarray(directions, dtype=float)
        t_w, n_w = self._walls(o, d, max_range)
        t_f, n_f = self._floor_ceiling(o, d, max_range)
        use_f = t_f < t_w
        t = np.where(use_f, t_f, t_w)
        n = np.where(use_f[:, None], n_f, n_w)
        # roughness: every surface is displaced into the rock by h(p), p in world
        # coordinates (walls along their normal: y' = y + h; floor down: z = f - h;
        # ceiling up: z = f + HEIGHT + h). Newton's method on the exact rough surface
        # from the smooth hit t0; a ray that does not converge (grazing a bump) gives no
        # return.
        idx = np.flatnonzero(np.isfinite(t))
        df, t0 = d[idx], t[idx]
        cf = np.abs(portable.dot(n[idx], df))
        kind = np.where(use_f[idx], np.where(df[:, 2] < 0.0, -1.0, 1.0), 0.0)  # -1 floor, 1 ceiling
        wall, flo = kind == 0.0, kind != 0.0
        offset = np.where(kind > 0.0, self.height, 0.0)

        def residual(tr, gradient):
            p = o + tr[:, None] * df
            h, gh = self.roughness.value_and_gradient(p)
            z, fx, fy = self.floor(p[:, 0], p[:, 1])
            g = np.where(wall, cf * (tr - t0) - h, p[:, 2] - z - offset - kind * h)
            if not gradient:
                return g
            ghd = portable.dot(gh, df)
            dg = np.where(wall, cf - ghd,
                          df[:, 2] - fx * df[:, 0] - fy * df[:, 1] - kind * ghd)
            return g, dg

        tr = t0.copy()
        for _ in range(ROUGHNESS_ITERATIONS):
            g, dg = residual(tr, True)
            with np.errstate(divide='ignore', invalid='ignore'):
                step = np.where(np.abs(dg) > 1e-6, g / dg, 0.0)
            tr = tr - np.clip(step, -0.5, 0.5)
        ok = (np.abs(residual(tr, False)) < CONVERGED * np.where(wall, 1.0, np.abs(df[:, 2]) + 1e-3)) \
            & (tr > 0.0)
        t = np.full(len(d), np.inf)
        t[idx[ok]] = tr[ok]
        t = np.minimum(t, self._timber_hits(o, d, max_range))
        return np.where(t <= max_range, t, np.inf)

    def _walls(self, o, d, max_range):
        """Exit distance of each ray from the union of the free rectangles holding o, and
        the exit face's outward normal (horizontal)."""
        rects = [r for r in self.rects if r.distance(o) <= max_range]
        N = len(d)
        if not rects:
            return np.full(N, np.inf), np.zeros((N, 3))
        C = np.array([r.c for r in rects])
        U = np.array([r.u for r in rects])
        V = np.array([r.v for r in rects])
        H = np.array([[r.a, r.b] for r in rects])
        rel = o[:2] - C                                   # M x 2
        p0 = np.stack([portable.dot(rel, U), portable.dot(rel, V)], axis=1)  # M x 2
        dd = np.stack([matmul(d[:, :2], U.T), matmul(d[:, :2], V.T)], axis=2)  # N x M x 2
        with np.errstate(divide='ignore', invalid='ignore'):
            t1 = (-H - p0) / dd
            t2 = (H - p0) / dd
        par = np.abs(dd) < 1e-12
        inside_slab = np.abs(p0) <= H
        lo = np.where(par, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
        hi = np.where(par, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
        t_in = lo.max(axis=2)
        t_out = hi.min(axis=2)
        axis = hi.argmin(axis=2)                          # 0: along, 1: across
        t_cur = np.zeros(N)
        best = np.full(N, -1)
        for _ in range(len(rects)):
            ok = (t_in <= t_cur[:, None] + 1e-9) & (t_out > t_cur[:, None] + 1e-9)
            cand = np.where(ok, t_out, -np.inf)
            j = cand.argmax(axis=1)
            tj = cand[np.arange(N), j]
            grow = tj > t_cur + 1e-9
            if not grow.any():
                break
            t_cur = np.where(grow, tj, t_cur)
            best = np.where(grow, j, best)
        t = np.where(best >= 0, t_cur, np.inf)
        jb = np.maximum(best, 0)
        ax = axis[np.arange(N), jb]
        sgn = np.sign(dd[np.arange(N), jb, ax])
        n2 = np.where((ax == 0)[:, None], U[jb], V[jb]) * sgn[:, None]
        n = np.concatenate([n2, np.zeros((N, 1))], axis=1)
        return t, n

    def _floor_ceiling(self, o, d, max_range):
        """First hit of the floor z = f(x, y) (rays going down) or the ceiling
        z = f + HEIGHT (going up), by Newton's method on the height field, and the
        surface normal pointing into the rock."""
        N = len(d)
        down = d[:, 2] < 0.0
        offset = np.where(down, 0.0, self.height)
        f0 = self.floor(o[0], o[1])[0]
        with np.errstate(divide='ignore'):
            t = (f0 + offset - o[2]) / d[:, 2]
        t = np.where(np.isfinite(t) & (t > 0), np.minimum(t, 2.0 * max_range), 2.0 * max_range)
        for _ in range(6):
            p = o + t[:, None] * d
            z, fx, fy = self.floor(p[:, 0], p[:, 1])
            g = p[:, 2] - z - offset
            dg = d[:, 2] - fx * d[:, 0] - fy * d[:, 1]
            with np.errstate(divide='ignore', invalid='ignore'):
                step = np.where(np.abs(dg) > 1e-9, g / dg, 0.0)
            t = np.clip(t - step, 0.0, 2.0 * max_range)
        p = o + t[:, None] * d
        z, fx, fy = self.floor(p[:, 0], p[:, 1])
        good = (np.abs(p[:, 2] - z - offset) < 1e-3) & (t > 0) & (np.abs(d[:, 2]) > 1e-9)
        n = np.stack([fx, fy, -np.ones(N)], axis=1)
        n = np.where(down[:, None], n, -n)
        n /= portable.norm(n, axis=-1)[:, None]
        return np.where(good, t, np.inf), n

    def _timber_hits(self, o, d, max_range):
        if not hasattr(self, '_box_arrays'):
            self._box_arrays = (np.array([b.c for b in self.boxes]).reshape(-1, 3),
                                np.array([b.R for b in self.boxes]).reshape(-1, 3, 3),
                                np.array([b.h for b in self.boxes]).reshape(-1, 3),
                                np.array([b.radius for b in self.boxes]))
        C, R, Hh, rad = self._box_arrays
        near = portable.norm(C - o, axis=-1) <= max_range + rad
        N = len(d)
        if not near.any():
            return np.full(N, np.inf)
        C, R, Hh = C[near], R[near], Hh[near]
        rel = o - C
        p0 = R[:, 0, :] * rel[:, 0:1] + R[:, 1, :] * rel[:, 1:2] + R[:, 2, :] * rel[:, 2:3]  # box frame
        t_in = np.full((N, len(C)), -np.inf)
        t_out = np.full((N, len(C)), np.inf)
        with np.errstate(divide='ignore', invalid='ignore'):
            for i in range(3):
                inv = 1.0 / matmul(d, R[:, :, i].T)       # N x M; +-inf when parallel
                t1 = (-Hh[:, i] - p0[:, i]) * inv
                t2 = (Hh[:, i] - p0[:, i]) * inv
                # fmin/fmax skip the NaN of a ray parallel to a slab face it lies in
                np.fmax(t_in, np.fmin(t1, t2), out=t_in)
                np.fmin(t_out, np.fmax(t1, t2), out=t_out)
        hit = (t_in > 0.0) & (t_in <= t_out)
        return np.where(hit, t_in, np.inf).min(axis=1)


def sr_tunnel(seed=1):
    return Tunnel(course.SR_DRIFTS, floor=sr_floor, seed=seed)


def ex_tunnel(seed=1):
    """The EX course's drifts (course.EX_DRIFTS) on its floor (course.floor_height_ex)."""
    return Tunnel(course.EX_DRIFTS, floor=ex_floor, seed=seed)


TUNNELS = {'sr': sr_tunnel, 'ex': ex_tunnel}
