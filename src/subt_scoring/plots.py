"""Pictures of a results file: a top-down darpa-frame map and the error over time.

matplotlib is imported here only (Agg backend, no display needed).
"""

import os
from typing import Optional, Sequence

import numpy as np

from .errors import SubtScoringError
from .formats import SurveyedPoint

SURVEYED = '#2659ff'
SCORED = '#19c819'
MISSED = '#e61919'
FIDUCIAL = '#e600e6'
PATH = '#808080'


def plot_results(results: dict, ground_truth: Sequence[SurveyedPoint], out_path,
                 fiducials: Sequence[SurveyedPoint] = (), trajectory: Optional[np.ndarray] = None,
                 title: Optional[str] = None):
    """Write a PNG: left, the map (darpa x/y, metres); right, each report's error over time.

    `trajectory`: (N, 3) darpa-frame positions of the robot, drawn as a grey line.
    Reports are green when scored and red when missed, with a line to the surveyed
    artifact they were matched with; the final timeline's errors, when the results
    carry one, are drawn hollow beside the causal ones.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(14, 6.5), gridspec_kw={'width_ratios': [1.3, 1]})
    gt = np.array([p.position for p in ground_truth]) if ground_truth else np.zeros((0, 3))
    if trajectory is not None and len(trajectory):
        ax.plot(trajectory[:, 0], trajectory[:, 1], color=PATH, lw=1.0, label='trajectory')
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
    directory = os.path.dirname(os.path.abspath(os.fspath(out_path)))
    try:
        os.makedirs(directory, exist_ok=True)  # as the results files: results/ may not exist yet
    except OSError as e:
        raise SubtScoringError('%s: cannot make its directory %s (%s)'
                               % (out_path, directory, e.strerror or e)) from None
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return out_path
