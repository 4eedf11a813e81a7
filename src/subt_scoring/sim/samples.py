"""The sample runs as `subt_score sample NAME --out DIR` writes them, with or without ROS.

`write_sample(name, out_dir)` writes, for NAME in `SAMPLES`:

- DIR/NAME.bag: the same bytes as `make bags` writes (the one ROS 1 bag writer,
  bags.ros1_writer, in the catkin build and the pip install alike);
- DIR/NAME.bag.artifacts: the run's coded artifacts (the committed
  artifacts/NAME.bag.artifacts);
- the SR course's surveyed artifacts and fiducials (ground_truth/gt_sr_B.txt,
  fiducials_sr.txt), copied from the installed package data;
- for sr_lidar, the survey cloud its map is scored against (sr_course_cloud.pcd, the
  sim tunnel's surfaces, `make_course_cloud --course sr`).

It returns a `Sample`: the paths written and the `subt_score` commands that score it.
"""

import os

from ..errors import SubtScoringError
from ..package_data import GROUND_TRUTH, ground_truth_dir

SAMPLES = ('sample_sr', 'sr_B_loop', 'sr_lidar')
COURSE_CLOUD = 'sr_course_cloud.pcd'
LIDAR_TOPIC = '/chinook/ouster/points'

class Sample:
    """A sample written: its `name`, `paths` {key: path} and the `commands` that score
    it. (A plain class: the CLI's --help imports this module, and dataclasses and
    typing would cost it a tenth of its start-up.)"""

    def __init__(self, name):
        self.name, self.paths, self.commands = name, {}, []


def _write_course_cloud(path):
    from ..core.cloud import Cloud
    from ..maps.cloud_io import write_point_cloud
    from . import tunnel, tunnel_cloud
    points = tunnel_cloud.surface_points(tunnel.TUNNELS['sr'](1), tunnel_cloud.DEFAULT_SPACING)
    write_point_cloud(path, Cloud(points, 'darpa'), data='binary_compressed')


def _quote(path):
    import shlex
    return shlex.quote(path)


def write_sample(name, out_dir, workers=2):
    """Write the sample run `name` into `out_dir` (made if need be); see the module."""
    from ..atomic import write_text_atomic
    from . import bagwriting  # (here: the CLI's --help imports this module for SAMPLES)
    if name not in SAMPLES:
        raise SubtScoringError('%s: no such sample (expected one of %s)'
                               % (name, ', '.join(SAMPLES)))
    os.makedirs(out_dir, exist_ok=True)
    sample = Sample(name)
    if name == 'sample_sr':
        from . import run
        sim = run.SampleRun(name=name, seed=1)
    elif name == 'sr_B_loop':
        from . import runs
        sim = runs.CourseRun(name, seed=1)
    else:
        from . import lidar_run
        sim = lidar_run.LidarRun(seed=1, name=name)
    source = ground_truth_dir()  # (before the minutes a bag may take)
    options = {'workers': workers} if name == 'sr_lidar' else {}
    sample.paths['bag'] = bagwriting.write_run(sim, out_dir, bag_only=True, **options)['bag']
    for key, filename, text in sim.text_files():
        if key == 'artifacts':  # (not the truth, nor sample_sr's faults variant)
            sample.paths[key] = os.path.join(out_dir, filename)
            write_text_atomic(sample.paths[key], text)
    for key, filename in zip(('ground_truth', 'fiducials'), GROUND_TRUTH):
        sample.paths[key] = os.path.join(out_dir, filename)
        with open(os.path.join(source, filename)) as f:
            write_text_atomic(sample.paths[key], f.read())
    p = {k: _quote(v) for k, v in sample.paths.items()}
    tf = '--bag %s --odom-only --fiducials %s --artifacts %s' % (p['bag'], p['fiducials'],
                                                               p['artifacts'])
    sample.commands.append('subt_score score %s --ground-truth %s --json %s' % (
        tf, p['ground_truth'], _quote(os.path.join(out_dir, name + '.json'))))
    if name == 'sr_lidar':
        sample.paths['course_cloud'] = os.path.join(out_dir, COURSE_CLOUD)
        _write_course_cloud(sample.paths['course_cloud'])
        sample.commands.append('subt_score map --scans-bag %s --scan-topic %s %s '
                               '--ground-truth-cloud %s --json %s' % (
                                   p['bag'], LIDAR_TOPIC, tf,
                                   _quote(sample.paths['course_cloud']),
                                   _quote(os.path.join(out_dir, name + '_map.json'))))
    return sample
