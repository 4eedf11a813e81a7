"""The Python API: `subt_scoring.score(...)`, a recorded run scored as `subt_score score`
scores it, returning the results (the JSON contract of doc/formats.md, as a dict).

    import subt_scoring
    results = subt_scoring.score(bags=['samples/sample_sr.bag'], odom_only=True,
                                 ground_truth='samples/gt_sr_B.txt',
                                 fiducials='samples/fiducials_sr.txt',
                                 artifacts='samples/sample_sr.bag.artifacts')
    print(results['score'], results['reports'], results['rmse'])

Bad input raises the package's errors (subt_scoring.errors.SubtScoringError and its
subclasses), with the one-line text the CLI prints.
"""

from typing import Optional, Sequence

from ..core.config import ScoringConfig
from . import offline, provenance


def score(bags: Sequence[str] = (), *, ground_truth: str, fiducials: str, artifacts: str,
          slam_bags: Sequence[str] = (), trajectory: Optional[str] = None,
          odom_only: bool = False, robot: str = 'chinook', odom_frame: Optional[str] = None,
          base_frame: Optional[str] = None, map_frame: str = 'map', mode: str = 'paper',
          threshold: float = 5.0, max_tf_gap: float = 2.0, posterior_topic: Optional[str] = None,
          json: Optional[str] = None, algorithm: Optional[str] = None) -> dict:
    """Score one robot's recorded run: `bags` (ROS 1 .bag, rosbag2 directories, .mcap,
    .db3; their map frames stripped, as `--bag`), `slam_bags` (TF as it is, as
    `--slam-bag`) or a TUM `trajectory`; the surveyed `ground_truth` and `fiducials`
    (darpa frame, m) and the run's coded `artifacts`. The other arguments are
    `subt_score score`'s options of the same names (doc/offline.md). With `json` a path,
    the results file and its time series are written there too, as the CLI writes them.
    Returns the results dict."""
    tf = offline.TfOptions(bags=list(bags), slam_bags=list(slam_bags), trajectory=trajectory,
                           robot=robot, odom_only=odom_only, posterior_topic=posterior_topic)
    cfg = ScoringConfig(
        ground_truth=ground_truth, fiducials=fiducials, artifacts=artifacts,
        # (a results path is part of a configuration; it is written only with `json`)
        results=json or offline.default_results_path(tf), algorithm=algorithm or ('Odometry' if odom_only else 'SLAM'),
        map_frame=map_frame, odom_frame=odom_frame or robot + '/odom',
        base_frame=base_frame or robot + '/base', threshold=threshold, mode=mode,
        max_tf_gap=max_tf_gap)
    run = offline.score(cfg, tf)
    if json:
        offline.write_outputs(run)  # (the provenance block with it)
    else:
        run.results['provenance'] = provenance.of_run(run.cfg, run.results)
    return run.results
