"""Pictures of a results file: a top-down darpa-frame map and the error over time; and
a sweep's overview (every system on every run).

The map draws, bottom to top as rviz does: the course's drifts (grey, approximate:
`core.course`), the robot's path in darpa (the one the results carry, `path_darpa`; or
from a TUM file, or the path the scoring node drew, recorded with record:=), the
surveyed artifacts and fiducials, and the reports with a line to their artifact.
matplotlib is imported here only (Agg backend, no display needed).
"""

import os
import re
from typing import List, Optional, Sequence, Tuple

import numpy as np

from ..errors import SubtScoringError
from ..formats import SurveyedPoint
from ..core.results import is_team

SURVEYED = '#2659ff'
SCORED = '#19c819'
MISSED = '#e61919'
FIDUCIAL = '#e600e6'
PATH = '#404040'


OUTLINE = '#b4b4bc'
COURSE_FROM_GROUND_TRUTH = re.compile(r'^gt_([a-z]+)_[A-Za-z0-9]+\.txt$')


def recorded_path(recording, topic='/scoring_node/path'):
    """(N, 3) darpa positions of the robot: the last path the scoring node published
    in a recording (score.launch record:=), the one rviz showed at the end."""
    from .tf_source import read_path
    return read_path([recording], topic, 'path').positions


def result_paths(results: dict) -> List[np.ndarray]:
    """The robot paths a results file carries (`path_darpa`; a team's in each robot's
    block), each (N, 3) darpa positions; [] for files written before the key."""
    blocks = list(results['robots'].values()) if is_team(results) else [results]
    out = []
    for block in blocks:
        rows = (block.get('path_darpa') if isinstance(block, dict) else None) or []
        if rows:
            out.append(np.array([row[1:4] for row in rows], dtype=float))
    return out


def course_of(ground_truth_path):
    """The course a ground-truth file is of, from its name (gt_<course>_<config>.txt),
    when the package draws that course ('' otherwise)."""
    from ..core.course import DRIFTS
    m = COURSE_FROM_GROUND_TRUTH.match(os.path.basename(os.fspath(ground_truth_path)))
    return m.group(1) if m and m.group(1) in DRIFTS else ''


def _draw_outline(ax, course):
    from ..core.markers import course_outline
    from ..core.course import DRIFTS
    if course not in DRIFTS:
        raise SubtScoringError('course %r has no outline (known: %s)'
                               % (course, ', '.join(sorted(DRIFTS))))
    from matplotlib.collections import LineCollection
    for spec in course_outline(DRIFTS[course]):
        p = np.asarray(spec.points)[:, :2]
        ax.add_collection(LineCollection(p.reshape(-1, 2, 2), colors=OUTLINE, linewidths=0.8,
                                         zorder=0))
    ax.plot([], [], color=OUTLINE, lw=0.8, label='course (approximate)')


def plot_results(results: dict, ground_truth: Sequence[SurveyedPoint], out_path,
                 fiducials: Sequence[SurveyedPoint] = (), trajectory: Optional[np.ndarray] = None,
                 title: Optional[str] = None, course: str = ''):
    """Write a PNG: left, the map (darpa x/y, metres); right, each report's error over time.

    `trajectory`: (N, 3) darpa-frame positions of the robot, drawn as a line (default:
    the path the results carry, `path_darpa`, every robot's for a team); `course`
    (sr, ex): its drifts' outline, under everything. Reports are green when scored and
    red when missed, with a line to the surveyed artifact they were matched with; the
    final timeline's errors, when the results carry one, are drawn hollow beside the
    causal ones.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(14, 6.5), gridspec_kw={'width_ratios': [1.3, 1]})
    gt = np.array([p.position for p in ground_truth]) if ground_truth else np.zeros((0, 3))
    if course:
        _draw_outline(ax, course)
    paths = [trajectory] if trajectory is not None else result_paths(results)
    for i, path in enumerate(p for p in paths if len(p)):
        ax.plot(path[:, 0], path[:, 1], color=PATH, lw=1.4, label=None if i else 'robot path',
                zorder=1)
    if len(gt):
        ax.scatter(gt[:, 0], gt[:, 1], s=50, color=SURVEYED, label='surveyed artifact', zorder=3)
        for p in ground_truth:
            ax.annotate(p.label, p.position[:2], fontsize=7, color=SURVEYED,
                        xytext=(4, 4), textcoords='offset points')
    if fiducials:
        f = np.array([p.position for p in fiducials])
        ax.scatter(f[:, 0], f[:, 1], marker='s', s=30, color=FIDUCIAL, label='surveyed fiducial',
                   zorder=3)
    placed = [d for d in results['reports_detail'] if d['position'] is not None]
    for d in placed:
        colour = SCORED if d['scored'] else MISSED
        p = d['position']
        if d['gt_index'] is not None and d['gt_index'] < len(gt):
            q = gt[d['gt_index']]
            ax.plot([p[0], q[0]], [p[1], q[1]], color=colour, lw=1.0, zorder=2)
        ax.scatter([p[0]], [p[1]], s=36, color=colour, edgecolor='k', lw=0.5, zorder=4)
    ax.scatter([], [], color=SCORED, label='scored report')
    ax.scatter([], [], color=MISSED, label='missed report')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel('x (darpa, m)')
    ax.set_ylabel('y (darpa, m)')
    ax.grid(True, alpha=0.3)
    ax.legend(loc='best', fontsize=8)

    t0 = min((d['time'] for d in results['reports_detail']), default=0.0)
    threshold = results.get('threshold', 5.0)
    for detail, hollow, name in ((results['reports_detail'], False, 'causal'),
                                 ((results.get('final') or {}).get('reports_detail', []), True,
                                  'final alignment')):
        matched = [d for d in detail if d['error'] is not None]
        if not matched:
            continue
        t = [d['time'] - t0 for d in matched]
        e = [d['error'] for d in matched]
        colours = [SCORED if d['scored'] else MISSED for d in matched]
        if hollow:
            ax_t.scatter(t, e, facecolors='none', edgecolors=colours, s=50, label=name)
        else:
            ax_t.scatter(t, e, c=colours, s=36, edgecolor='k', lw=0.5, label=name, zorder=3)
    ax_t.axhline(threshold, color='k', ls='--', lw=1.0, label='%g m threshold' % threshold)
    ax_t.set_xlabel('time since the first report (s)')
    ax_t.set_ylabel('error to the surveyed artifact (m)')
    ax_t.set_ylim(bottom=0)
    ax_t.grid(True, alpha=0.3)
    ax_t.legend(loc='upper left', fontsize=8)

    rmse = results.get('rmse')
    fig.suptitle(title or '%s: %d/%d scored, RMSE %s' % (
        results['run'], results['score'], results['reports'],
        '-' if rmse is None else '%.2f m' % rmse))
    fig.tight_layout()
    _save(fig, out_path)
    return out_path


def _save(fig, out_path):
    import matplotlib.pyplot as plt
    directory = os.path.dirname(os.path.abspath(os.fspath(out_path)))
    try:
        os.makedirs(directory, exist_ok=True)  # as the results files: results/ may not exist yet
    except OSError as e:
        raise SubtScoringError('%s: cannot make its directory %s (%s)'
                               % (out_path, directory, e.strerror or e)) from None
    fig.savefig(out_path, dpi=110)
    plt.close(fig)


def plot_overview(cells: Sequence[Tuple[str, str, Optional[dict]]], out_path):
    """A sweep at a glance: per run, every system's share of reports scored and its
    RMSE (bars; a cell without results is left empty). `cells`: (run, system, results
    or None) in Table I's order."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    runs: List[str] = []
    systems: List[str] = []
    for run, system, _ in cells:
        runs += [run] if run not in runs else []
        systems += [system] if system not in systems else []
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8))
    width = 0.8 / max(1, len(systems))
    colours = plt.get_cmap('tab10')
    for k, system in enumerate(systems):
        for ax, value in ((axes[0], lambda r: r['score'] / r['reports'] if r['reports'] else 0.0),
                          (axes[1], lambda r: r['rmse'])):
            xs, ys = [], []
            for i, run in enumerate(runs):
                r = next((c[2] for c in cells if c[0] == run and c[1] == system), None)
                if r is not None and value(r) is not None:
                    xs.append(i + (k - (len(systems) - 1) / 2.0) * width)
                    ys.append(value(r))
            ax.bar(xs, ys, width, color=colours(k % 10), label=system if ax is axes[0] else None)
    for ax, label in ((axes[0], 'reports scored (share)'), (axes[1], 'RMSE (m)')):
        ax.set_xticks(range(len(runs)))
        ax.set_xticklabels(runs, rotation=15)
        ax.set_ylabel(label)
        ax.grid(True, axis='y', alpha=0.3)
    axes[0].set_ylim(0, 1.05)
    # one legend for both panels, in a row under the title: inside a panel it hid bars
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='upper center', ncol=max(1, len(systems)), fontsize=9,
               bbox_to_anchor=(0.5, 0.94), frameon=False)
    fig.suptitle('Table I at a glance: every system on every run')
    fig.tight_layout(rect=(0, 0, 1, 0.9))
    _save(fig, out_path)
    return out_path


MAP_TRUTH = (0.30, 0.30, 0.30)     # the surveyed cloud, where the map has no point
MAP_INLIER = (0.10, 0.35, 0.95)    # map points within the tolerance of the survey
MAP_OUTLIER = (0.90, 0.10, 0.10)   # map points farther than the tolerance
MAP_PIXELS = 1400                  # raster cells along the longer side of the top view
MAP_MIN_CELL = 0.2                 # m: coarser than a survey's point spacing (no hatching)


def _map_raster(layers, extent, cell):
    """An RGB image (rows: second axis, upwards) of `layers` [(points N x 2, colour)],
    later layers over earlier ones; white where no layer has a point."""
    (x0, x1), (y0, y1) = extent
    nx, ny = max(1, int(np.ceil((x1 - x0) / cell))), max(1, int(np.ceil((y1 - y0) / cell)))
    image = np.ones((ny, nx, 3))
    for points, colour in layers:
        if not len(points):
            continue
        i = np.clip(((points[:, 0] - x0) / cell).astype(int), 0, nx - 1)
        j = np.clip(((points[:, 1] - y0) / cell).astype(int), 0, ny - 1)
        image[j, i] = colour
    return image, (x0, x0 + nx * cell, y0, y0 + ny * cell)


def plot_map(map_points, map_distances, gt_points, tolerance, out_path, path=None,
             artifacts: Sequence[SurveyedPoint] = (), title=None, metrics=None):
    """The paper's Fig. 6 as a PNG: the SLAM's map on the surveyed cloud, top down (x-y)
    and from the side (x-z), all in darpa (metres).

    The clouds are drawn as rasters (a cell is coloured by the points in it), so a cloud
    of millions of points is one image, not millions of markers: dark grey where only the
    survey has points (what the map missed), blue where the map has points within
    `tolerance` of the survey, red where it has points farther (deviation), red over blue
    over grey. `path`: the robot's darpa positions (N x 3), a line; `artifacts`: the
    surveyed artifacts, labelled; `metrics`: a `maps.metrics.MapMetrics` for the title.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    m = np.asarray(map_points, dtype=float).reshape(-1, 3)
    d = np.asarray(map_distances, dtype=float).reshape(-1)
    g = np.asarray(gt_points, dtype=float).reshape(-1, 3)
    inlier, outlier = m[d <= tolerance], m[d > tolerance]
    both = np.vstack([g, m]) if len(g) + len(m) else np.zeros((1, 3))
    lo, hi = both.min(axis=0) - 2.0, both.max(axis=0) + 2.0
    cell = max(MAP_MIN_CELL, float(max(hi[0] - lo[0], hi[1] - lo[1])) / MAP_PIXELS)

    span_x, span_y = hi[0] - lo[0], hi[1] - lo[1]
    width = 12.0
    top_h = min(10.0, max(3.0, width * span_y / max(span_x, 1e-9)))
    fig, (ax, ax_side) = plt.subplots(2, 1, figsize=(width, top_h + 3.2),
                                      gridspec_kw={'height_ratios': [top_h, 2.2]})
    for axis, (a, b), label in ((ax, (0, 1), 'y (darpa, m)'), (ax_side, (0, 2), 'z (darpa, m)')):
        image, box = _map_raster([(g[:, [a, b]], MAP_TRUTH), (inlier[:, [a, b]], MAP_INLIER),
                                  (outlier[:, [a, b]], MAP_OUTLIER)],
                                 ((lo[a], hi[a]), (lo[b], hi[b])), cell)
        axis.imshow(image, origin='lower', extent=box, interpolation='nearest',
                    aspect='equal' if b == 1 else 'auto', zorder=0)
        if path is not None and len(path):
            p = np.asarray(path)
            axis.plot(p[:, a], p[:, b], color='k', lw=1.0, label='robot path', zorder=2)
        if artifacts:
            q = np.array([s.position for s in artifacts])
            axis.scatter(q[:, a], q[:, b], marker='*', s=70, color='#ffb000', edgecolor='k',
                         lw=0.5, label='surveyed artifact', zorder=3)
            if b == 1:
                for s in artifacts:
                    axis.annotate(s.label, (s.position[a], s.position[b]), fontsize=6,
                                  xytext=(4, 3), textcoords='offset points')
        axis.set_xlabel('x (darpa, m)')
        axis.set_ylabel(label)
        axis.set_xlim(box[0], box[1])
        axis.set_ylim(box[2], box[3])
        axis.grid(True, alpha=0.25)
    ax_side.set_title('side view (x-z, z stretched)', fontsize=9)
    handles = [Patch(color=MAP_TRUTH, label='surveyed cloud (not mapped)'),
               Patch(color=MAP_INLIER, label='map within %g m' % tolerance),
               Patch(color=MAP_OUTLIER, label='map farther than %g m' % tolerance)]
    extra, labels = ax.get_legend_handles_labels()
    ax.legend(handles + extra, [h.get_label() for h in handles] + labels, loc='best', fontsize=8)
    if title is None:
        title = 'map on the surveyed cloud'
        if metrics is not None:
            cov = '-' if metrics.coverage is None else '%.1f %%' % metrics.coverage
            dev = '-' if metrics.deviation is None else '%.1f %%' % metrics.deviation
            title = '%s: coverage %s, deviation %s at %g m' % (metrics.source or 'map', cov, dev,
                                                               metrics.tolerance_m)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    _save(fig, out_path)
    return out_path
