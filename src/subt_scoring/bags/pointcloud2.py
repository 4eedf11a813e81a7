"""sensor_msgs/PointCloud2's x, y, z from its layout, with no ROS import.

A PointCloud2 is `height` rows of `width` points, each `point_step` bytes (rows
`row_step` bytes apart), its fields (name, byte offset, datatype, count) anywhere in the
point. A ROS 1 message (rosbag's Python) and a ROS 2 one (rosbags' CDR) carry the same
layout, so both readers hand theirs to `xyz_points`. x, y and z may be any of
PointField's numeric datatypes (FLOAT32 in nearly every driver, FLOAT64 in some maps);
other fields (intensity, ring, rgb, normals) are ignored.
"""

from typing import Sequence, Tuple

import numpy as np

from ..errors import FormatError
from ..core.cloud import finite

#: PointField datatypes (sensor_msgs/PointField.msg) as numpy type codes
DATATYPES = {1: 'i1', 2: 'u1', 3: 'i2', 4: 'u2', 5: 'i4', 6: 'u4', 7: 'f4', 8: 'f8'}
EXPECTED = 'a sensor_msgs/PointCloud2 with numeric x, y and z fields'


def xyz_points(fields: Sequence[Tuple[str, int, int, int]], data, width, height, point_step,
               row_step, is_bigendian, where='PointCloud2') -> Tuple[np.ndarray, int]:
    """(the finite points, N x 3 float64, how many points had a NaN or infinite coordinate).

    `fields`: (name, offset, datatype, count) of each PointField; `data`: the message's
    bytes. FormatError (naming `where`, e.g. `bag.bag:/map at t=...`) for a layout that
    does not hold x, y and z or does not fit its data.
    """
    by_name = {}
    for name, offset, datatype, count in fields:
        by_name.setdefault(name, (int(offset), int(datatype), int(count)))
    missing = [a for a in 'xyz' if a not in by_name]
    if missing:
        raise FormatError(where, 0, EXPECTED, detail='it has no %s field (fields: %s)' % (
            ', '.join(missing), ', '.join(f[0] for f in fields) or 'none'))
    width, height, point_step, row_step = int(width), int(height), int(point_step), int(row_step)
    n = width * height
    if n == 0:
        return np.zeros((0, 3)), 0
    if point_step <= 0 or row_step < width * point_step:
        raise FormatError(where, 0, EXPECTED, detail='point_step %d and row_step %d do not hold '
                          '%d points a row' % (point_step, row_step, width))
    order = '>' if is_bigendian else '<'
    names, formats, offsets = [], [], []
    for axis in 'xyz':
        offset, datatype, _ = by_name[axis]
        if datatype not in DATATYPES:
            raise FormatError(where, 0, EXPECTED, detail='field %s has datatype %d' % (axis, datatype))
        code = DATATYPES[datatype]
        if offset < 0 or offset + int(code[1]) > point_step:
            raise FormatError(where, 0, EXPECTED, detail='field %s at byte %d does not fit a %d-byte '
                              'point' % (axis, offset, point_step))
        names.append(axis)
        formats.append(order + code)
        offsets.append(offset)
    buf = memoryview(data).cast('B') if not isinstance(data, np.ndarray) else data.view(np.uint8)
    if len(buf) < (height - 1) * row_step + width * point_step:
        raise FormatError(where, 0, EXPECTED, detail='%d bytes of data for %d x %d points of %d '
                          'bytes (row_step %d)' % (len(buf), height, width, point_step, row_step))
    point = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                      'itemsize': point_step})
    rows = []
    for r in range(height):
        rows.append(np.frombuffer(buf, dtype=point, count=width, offset=r * row_step))
    a = rows[0] if height == 1 else np.concatenate(rows)
    pts = np.empty((n, 3))
    pts[:, 0], pts[:, 1], pts[:, 2] = a['x'], a['y'], a['z']
    return finite(pts)
