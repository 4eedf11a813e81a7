"""Writing the simulated runs' bags and text files: one implementation for every run.

The sample run (`sim.run`), the course runs (`sim.runs`), the LiDAR run
(`sim.lidar_run`), the camera bag (`sim.camera`) and the two-robot run (`sim.team_run`)
all write their bags the same way, with the package's own ROS 1 bag writer
(bags.ros1_writer: no rosbag, no genpy, rosbag's bytes), so the catkin build and the
pip install write the same bytes:

- stamps are integer nanoseconds;
- a transform is `(tx, ty, tz, qx, qy, qz, qw)` (`tstamped`, `tf_message`);
- `/tf_static` is written with a latched connection header, as `rosbag record` stores
  a latched topic, so `rosbag play` re-latches it (`write_tf_static`);
- the bag is written to `<name>.tmp.bag` and renamed over `<name>.bag` only once it is
  closed, so a reader (the build, a test) never sees a half-written bag (`writing_bag`).
"""

import contextlib
import os

from ..atomic import write_text_atomic
from ..bags import ros1_messages
from ..bags.ros1_writer import Ros1BagWriter


def tstamped(stamp_ns, parent, child, tq):
    """geometry_msgs/TransformStamped parent -> child at `stamp_ns`; tq = (t, q xyzw)."""
    return ros1_messages.transform_stamped(stamp_ns, parent, child, tq)


def tf_message(stamp_ns, parent, child, tq):
    """A tf2_msgs/TFMessage holding one transform (see `tstamped`)."""
    return ros1_messages.tf_message([(stamp_ns, parent, child, tq)])


def tf_static_header():
    """The connection header of a latched /tf_static publisher."""
    md5sum, definition = ros1_messages.TYPES['tf2_msgs/TFMessage']
    return {'callerid': '/sim', 'topic': '/tf_static', 'latching': '1',
            'type': 'tf2_msgs/TFMessage', 'md5sum': md5sum, 'message_definition': definition}


def write_tf_static(bag, stamp_ns, transforms):
    """One latched /tf_static message at `stamp_ns` with every static transform:
    `transforms` = [(parent, child, tq)]."""
    bag.write('/tf_static', ros1_messages.tf_message([(stamp_ns, p, c, tq) for p, c, tq in transforms]),
              stamp_ns, connection_header=tf_static_header())


def temporary_bag_path(path):
    """`x.tmp.bag` for `x.bag` (so tools that look for `*.bag` see no half bag as `x.bag`)."""
    return path[:-len('.bag')] + '.tmp.bag' if path.endswith('.bag') else path + '.tmp.bag'


@contextlib.contextmanager
def writing_bag(path, **options):
    """`with writing_bag(path) as bag:` writes a temporary bag, renamed over `path` once
    closed; on an error the temporary bag is removed and `path` is left as it was.
    `options` go to `Ros1BagWriter` (e.g. compression='bz2')."""
    tmp = temporary_bag_path(path)
    try:
        with Ros1BagWriter(tmp, **options) as bag:
            yield bag
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    os.replace(tmp, path)


def write_run(run, out_dir, bag_only=False, **bag_options):
    """Write a simulated run: `run.write_bag(<out_dir>/<run.name>.bag, **bag_options)`
    and, unless `bag_only`, every text file of `run.text_files()`, a list of
    (key, file name, text), each written atomically. Returns {key: path}, 'bag' included.
    """
    os.makedirs(out_dir, exist_ok=True)
    paths = {'bag': os.path.join(out_dir, run.name + '.bag')}
    run.write_bag(paths['bag'], **bag_options)
    if bag_only:
        return paths
    for key, filename, text in run.text_files():
        paths[key] = os.path.join(out_dir, filename)
        write_text_atomic(paths[key], text)
    return paths
