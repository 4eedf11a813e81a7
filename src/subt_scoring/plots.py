"""Pictures of a results file: a top-down darpa-frame map and the error over time; and
a sweep's overview (every system on every run).

The map draws, bottom to top as rviz does: the course's drifts (grey, approximate:
`sim.course`), the robot's path in darpa (from a TUM file, or the path the scoring
node drew, recorded with record:=), the surveyed artifacts and fiducials, and the
reports with a line to their artifact. matplotlib is imported here only (Agg backend,
no display needed).
"""

import os
import re
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .errors import SubtScoringError
from .formats import SurveyedPoint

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


def course_of(ground_truth_path):
    """The course a ground-truth file is of, from its name (gt_<course>_<config>.txt),
    when the package draws that course ('' otherwise)."""
    from .sim.course import DRIFTS
    m = COURSE_FROM_GROUND_TRUTH.match(os.path.basename(os.fspath(ground_truth_path)))
    return m.group(1) if m and m.group(1) in DRIFTS else ''


def _draw_outline(ax, course):
    from .markers import course_outline
    from .sim.course import DRIFTS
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

    `trajectory`: (N, 3) darpa-frame positions of the robot, drawn as a line; `course`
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
    if trajectory is not None and len(trajectory):
        ax.plot(trajectory[:, 0], trajectory[:, 1], color=PATH, lw=1.4, label='robot path',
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
