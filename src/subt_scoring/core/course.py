"""Approximate course geometry of the DARPA SubT Tunnel Circuit (NIOSH mine, Bruceton PA).

Drift centre-lines as polylines in each course's DARPA frame (metres, x into the course
from the entrance gate, y to the left, z up), for the sample runs of `sim.runs`.

APPROXIMATE. DARPA published no coordinates for the drifts; this geometry was derived by
hand from three public sources (copied from the reference data of DARPA's repository
subtchallenge/systems_tunnel_ground_truth and its "Tunnel Network Map 05/28/2020"):

1. the topology map picture (`tunnel_topology_map.png`): in a 1307 px wide rendering its
   25 m scale bar is about 50 px, so 2 px/m. The course x axis runs up the picture from
   each entrance (SR: the right one of the two vertical drifts at the bottom of the SR
   grid; EX: "Main 1"), y runs to the left. That puts the SR "A Butt" at x ~ 98,
   "B Butt" ~ 14 m beyond it, the second SR entry ~ 15 m to the left of the first, the
   EX "Main 2" ~ 14 m to the right of "Main 1", and EX cross-cuts at x ~ 73, 160, 252, 311;
2. the topology edge lengths (`sr_topology_edges.csv`, `ex_topology_edges.csv`), which
   bound the straight runs (e.g. EX 2-27 83.9 m from just inside the course to the first
   decision point, SR drifts of 75-100 m between grid nodes);
3. the configuration-B artifact positions (`ground_truth/gt_*_B.txt`), which DARPA placed
   in the drifts: each centre-line was moved (and SR "B Butt" given two bends) so that the
   artifacts the runs pass lie within about half a drift of it. The artifacts, being
   surveyed, win over the picture where the two disagree by a few metres.

Errors of a few metres against the real mine are expected; what the sample runs need is
that they are self-consistent (routes inside the drifts, artifacts beside them). Only the
drifts the sample runs use, and a few neighbours for context, are drawn. DRIFT_WIDTH is
the NIOSH mine's typical entry width (about 6 m; 20 ft).
"""

import math

import numpy as np

from . import portable

#: Typical drift (entry) width, m: a route stays within DRIFT_WIDTH / 2 of a centre-line.
DRIFT_WIDTH = 6.0


class Drift:
    """A drift: a name, a centre-line polyline [(x, y), ...] (course frame, m), a width."""

    def __init__(self, name, points, width=DRIFT_WIDTH):
        self.name = name
        self.points = tuple((float(x), float(y)) for x, y in points)
        self.width = float(width)

    def distance(self, xy):
        return distance_to_polyline(xy, self.points)

    def length(self):
        p = np.asarray(self.points)
        return float(np.sum(portable.norm(np.diff(p, axis=0), axis=-1)))

    def as_dict(self):
        return {'name': self.name, 'width_m': self.width, 'points': [list(p) for p in self.points]}


def distance_to_polyline(xy, points):
    """Euclidean distance of a point (x, y) to a polyline."""
    px, py = float(xy[0]), float(xy[1])
    best = math.inf
    for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
        dx, dy = bx - ax, by - ay
        L2 = dx * dx + dy * dy
        t = 0.0 if L2 == 0.0 else max(0.0, min(1.0, ((px - ax) * dx + (py - ay) * dy) / L2))
        best = min(best, portable.hypot(px - ax - t * dx, py - ay - t * dy))
    return best


def nearest_drift(xy, drifts):
    """(distance, drift) of the drift whose centre-line is closest to (x, y)."""
    return min(((d.distance(xy), d) for d in drifts), key=lambda e: e[0])


# --------------------------------------------------------------------------- SR course
# Safety Research: two entries from the portal up to a grid of butts (A, B, ...) and
# cross-cuts. Config-B artifacts used: the A Butt row (x ~ 90-95), the B Butt row
# (x ~ 114-129) and the fire extinguisher (105.8, -5.9) in the entry's continuation.

SR_DRIFTS = (
    # the entrance drift: portal, gate (tags 4, 5, 6 at x ~ 0.6), distal tag 7
    # (29.7, 1.1), on to A Butt and through it, bending right (fire extinguisher
    # (105.8, -5.9)), to B Butt
    Drift('Entry 1', [(-14.0, 0.0), (92.4, 0.0), (100.0, -4.0), (124.0, -5.0)]),
    # the second entry, ~15 m to the left (cell phone (55.6, 15.9))
    Drift('Entry 2', [(15.0, 15.5), (92.4, 15.5)]),
    # A Butt, across the entries (x = mean of its five config-B artifacts' x)
    Drift('A Butt', [(92.4, 35.0), (92.4, -132.0)]),
    # B Butt, bent to pass its config-B artifacts (survivor, cell phone, drill, drill,
    # backpack at x 114-129)
    Drift('B Butt', [(120.5, -165.0), (117.0, -97.0), (116.0, -71.0), (123.0, -9.0),
                     (128.0, 30.0)]),
    # cross-cuts between A Butt and B Butt (picture: at y ~ -31, -51, -96, -130)
    Drift('A-B cross-cut -31', [(92.4, -31.0), (122.0, -31.0)]),
    Drift('A-B cross-cut -51', [(92.4, -51.0), (118.0, -51.0)]),
    Drift('A-B cross-cut -96', [(92.4, -96.0), (117.0, -96.0)]),
    Drift('A-B cross-cut -130', [(92.4, -130.0), (119.0, -130.0)]),
)

# --------------------------------------------------------------------------- EX course
# Experimental: two long parallel drifts, Main 1 (the entrance drift) and Main 2 ~14 m to
# its right, joined by cross-cuts; the grid north-west of them (x 190-270, y 40-120)
# holds the rest of configuration B and is not drawn.

EX_DRIFTS = (
    # Main 1: portal, gate (tags 24, 25, 26 at x ~ 0.6), distal tag 27 (29.6, 0.9), and on
    # (fire extinguisher 102.5, drill 125.0, cell phone 186.7, survivor 245.2)
    Drift('Main 1', [(-14.0, 0.5), (350.0, 0.5)]),
    # Main 2 (cell phone (96.5, -13.4), fire extinguishers (153.8, -10.9), (313.3, -12.8))
    Drift('Main 2', [(60.0, -13.0), (350.0, -13.0)]),
    # cross-cuts (picture: x ~ 73, 160, 252, 311); the one at 155 holds the backpack
    # (155.0, -6.3)
    Drift('Cross-cut 73', [(73.0, 0.5), (73.0, -13.0)]),
    Drift('Cross-cut 155', [(155.0, 0.5), (155.0, -13.0)]),
    Drift('Cross-cut 252', [(252.0, 0.5), (252.0, -13.0)]),
    Drift('Cross-cut 311', [(311.0, 0.5), (311.0, -13.0)]),
)

DRIFTS = {'sr': SR_DRIFTS, 'ex': EX_DRIFTS}


def floor_height_ex(x, y):
    """The EX floor's z, m: a ~1 % grade up the drifts (config-B artifacts rise from
    z ~ 1.9 at x ~ 100 to ~ 3.5 at x ~ 340) with gentle undulations.
    Returns (z, dz/dx, dz/dy)."""
    z = 0.009 * x + 0.08 * portable.sin(x / 9.0) + 0.01 * y
    return z, 0.009 + 0.08 * portable.cos(x / 9.0) / 9.0, 0.01


# --------------------------------------------------------------------------- routes
# Waypoints along the centre-lines (course frame, m). A route follows them leg by leg;
# every waypoint is on a drift's centre-line and every leg along one drift.

#: sr_B_loop: in through the gate, right along A Butt past its five artifacts, across at
#: y = -130 to B Butt, up B Butt past three of its artifacts to the entry's continuation,
#: back along it past the fire extinguisher (105.8, -5.9) to the A Butt junction (loop
#: closed), down A Butt again past the cell phone and backpack, back, and out towards
#: the gate, parking past tag 7's drift section.
SR_B_LOOP = (
    (-8.0, 0.0),      # 0 start, outside the gate
    (92.4, 0.0),      # 1 A Butt junction
    (92.4, -130.0),   # 2 A Butt, south end (drill (91.5, -131.0))
    (119.0, -130.0),  # 3 across to B Butt
    (117.0, -97.0),   # 4 B Butt
    (116.0, -71.0),   # 5
    (123.4, -5.0),    # 6 B Butt meets the entry's continuation
    (100.0, -4.0),    # 7 along it (fire extinguisher (105.8, -5.9))
    (92.4, 0.0),      # 8 back at the A Butt junction: loop closure
    (92.4, -72.0),    # 9 A Butt again (cell phone, backpack)
    (92.4, 0.0),      # 10 back
    (40.0, 0.0),      # 11 out towards the gate; park
)

#: ex_B_drifts: in through the gate up Main 1 past four artifacts, across at x = 311 to
#: Main 2 (fire extinguisher), down Main 2 past the backpack, the fire extinguisher and
#: the cell phone, across at x = 73 back to Main 1 (loop closed), up Main 1 again past
#: the fire extinguisher and the drill, into the cross-cut at x = 155 (backpack) and park
#: short of Main 2 by the fire extinguisher.
EX_B_DRIFTS = (
    (-8.0, 0.5),      # 0 start, outside the gate
    (311.0, 0.5),     # 1 Main 1 to the cross-cut at 311
    (311.0, -13.0),   # 2 Main 2
    (73.0, -13.0),    # 3 down Main 2 to the cross-cut at 73
    (73.0, 0.5),      # 4 Main 1: loop closure
    (155.0, 0.5),     # 5 up Main 1 again
    (155.0, -11.5),   # 6 cross-cut 155; park short of Main 2
)
