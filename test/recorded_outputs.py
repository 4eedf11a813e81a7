"""Recorded SLAM outputs for the sweep's recorded cells (test_sweep_recorded in the unit
tier, test_pip against the pip install): a SLAM's /tf bag and TUM files, made here."""

import math

#: a sweep manifest of recorded cells (str.format: the bags and the outputs' paths)
MANIFEST = '''\
playback: false
runs:
  - bag: {sample}
  - bag: {loop}
    name: loop
systems:
  - name: Odometry
    system: odom_only
  - name: SLAM bag
    system: recorded
    outputs: {{sample_sr: {slam_bag}}}
  - name: TUM
    system: recorded
    outputs:
      loop: {tum_shifted}
      sample_sr: {tum_sample_sr}
    args: {{yaw_only: true, threshold: 2.5}}
'''


def write_slam_bag(path, start_ns, end_ns):
    """A SLAM's recorded /tf (written with the package's ROS-free bag writer):
    map -> chinook/odom every second from `start_ns` past `end_ns`, a yaw that grows to
    0.02 rad and a shift to (0.8, -0.5, 0.1) m."""
    from subt_scoring.sim import bagwriting
    n = int((end_ns - start_ns) // 10 ** 9) + 2
    with bagwriting.writing_bag(str(path)) as bag:
        for k in range(n):
            stamp = start_ns + k * 10 ** 9
            f = k / (n - 1)
            yaw = 0.02 * f
            tq = (0.8 * f, -0.5 * f, 0.1 * f, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
            bag.write('/tf', bagwriting.tf_message(stamp, 'map', 'chinook/odom', tq), stamp)


def shifted_tum(src, dst, dx):
    """A TUM file with every x moved by `dx` m (comments kept)."""
    with open(src) as f, open(dst, 'w') as g:
        for line in f:
            words = line.split()
            if words and not line.startswith('#'):
                words[1] = repr(float(words[1]) + dx)
                line = ' '.join(words) + '\n'
            g.write(line)


def make_outputs(out, sample_bag, loop_bag, export_tum):
    """The outputs MANIFEST names, in folder `out`: {key: path}. `export_tum(bag, tum)`
    exports a bag's odometry (subt_score export-tum --odom-only)."""
    from subt_scoring.bags import open_bag
    info = open_bag(sample_bag)
    made = {'slam_bag': out / 'slam_sample_sr.bag'}
    write_slam_bag(made['slam_bag'], info.start_ns, info.end_ns)
    for name, bag in (('sample_sr', sample_bag), ('sr_B_loop', loop_bag)):
        made['tum_' + name] = out / ('odom_%s.tum' % name)
        export_tum(bag, made['tum_' + name])
    made['tum_shifted'] = out / 'shifted_sr_B_loop.tum'
    shifted_tum(made['tum_sr_B_loop'], made['tum_shifted'], 1.5)
    return made
