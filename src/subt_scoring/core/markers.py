"""What the scoring node draws in rviz, as plain data (converted to ROS in ros_conversions).

Sizes are for a whole course on screen (a few pixels a metre): artifacts 2 m spheres,
reports 1.6 m, labels 2 m high.

Colours: surveyed artifacts blue with their label; scored reports green and missed
reports red, each with a line to its surveyed artifact and its error as text;
observed fiducials yellow; surveyed fiducials magenta. Everything in the darpa frame.
"""

from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .geometry import apply_transform
from .scoring import ReportResult

BLUE = (0.15, 0.35, 1.0, 1.0)
GREEN = (0.1, 0.9, 0.1, 1.0)
RED = (1.0, 0.1, 0.1, 1.0)
YELLOW = (1.0, 0.9, 0.0, 1.0)
MAGENTA = (1.0, 0.0, 1.0, 1.0)
WHITE = (1.0, 1.0, 1.0, 1.0)
GREY = (0.55, 0.55, 0.6, 0.8)


@dataclass
class MarkerSpec:
    """One rviz marker. kind: sphere | cube | text | lines (pairs of points)."""
    ns: str
    id: int
    kind: str
    position: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: Tuple[float, float, float] = (1.0, 1.0, 1.0)
    rgba: Tuple[float, float, float, float] = WHITE
    text: str = ''
    points: List[Tuple[float, float, float]] = field(default_factory=list)


def _lifted(p, dz):
    return (float(p[0]), float(p[1]), float(p[2]) + dz)


def scoring_markers(ground_truth, surveyed_fiducials, results: Sequence[ReportResult],
                    fiducials_map=None, T_darpa_map: Optional[np.ndarray] = None, robot='',
                    surveyed=True):
    """All markers for the current state. `fiducials_map`: label -> observed map point.

    With several robots, each robot's markers are drawn with `robot` (their namespaces
    `<robot>/reports`, ..., so rviz can show or hide each robot's, and the error text
    `<robot>: 1.23 m`), and the surveyed ones once (`surveyed=False` for the others).
    """
    out = []
    ns = (robot + '/') if robot else ''
    if surveyed:
        for i, p in enumerate(ground_truth.points):
            out.append(MarkerSpec('surveyed_artifacts', i, 'sphere', tuple(p.position),
                                  (2.0, 2.0, 2.0), BLUE))
            out.append(MarkerSpec('surveyed_labels', i, 'text', _lifted(p.position, 2.0),
                                  (2.0, 2.0, 2.0), BLUE, text=p.label))
        for i, p in enumerate(surveyed_fiducials):
            out.append(MarkerSpec('surveyed_fiducials', i, 'cube', tuple(p.position),
                                  (1.0, 1.0, 1.0), MAGENTA))
    if fiducials_map and T_darpa_map is not None:
        for i, label in enumerate(sorted(fiducials_map)):
            q = apply_transform(T_darpa_map, fiducials_map[label])
            out.append(MarkerSpec(ns + 'observed_fiducials', i, 'sphere', tuple(q),
                                  (1.0, 1.0, 1.0), YELLOW))
    placed = [r for r in results if r.position is not None]
    for i, r in enumerate(placed):
        colour = GREEN if r.scored else RED
        out.append(MarkerSpec(ns + 'reports', i, 'sphere', tuple(r.position), (1.6, 1.6, 1.6),
                              colour))
        gt = ground_truth.points[r.gt_index].position
        out.append(MarkerSpec(ns + 'report_lines', i, 'lines', scale=(0.4, 0.0, 0.0),
                              rgba=colour, points=[tuple(r.position), tuple(gt)]))
        out.append(MarkerSpec(ns + 'report_errors', i, 'text', _lifted(r.position, -2.0),
                              (2.0, 2.0, 2.0), colour,
                              text=('%s: ' % robot if robot else '') + '%.2f m' % r.error))
    return out


def course_outline(drifts, z=0.0):
    """The drifts' walls as one line list (grey), each drift `width` wide about its
    centre-line. `drifts`: objects with `.points` [(x, y), ...] and `.width` (metres)."""
    segments = []
    for d in drifts:
        p = np.asarray(d.points, dtype=float)
        for a, b in zip(p[:-1], p[1:]):
            v = b - a
            n = np.array([-v[1], v[0]]) / max(np.linalg.norm(v), 1e-9) * d.width / 2.0
            for side in (n, -n):
                segments += [(float(a[0] + side[0]), float(a[1] + side[1]), z),
                             (float(b[0] + side[0]), float(b[1] + side[1]), z)]
    return [MarkerSpec('course_outline', 0, 'lines', scale=(0.15, 0.0, 0.0), rgba=GREY,
                       points=segments)] if segments else []
