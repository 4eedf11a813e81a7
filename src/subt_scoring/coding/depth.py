"""The 3-D point of an image pixel from a depth image, ROS-free (numpy, cv2).

`point_from_depth` looks for the nearest valid depth pixel around (u, v) in a bounded
window, so it never loops without end and never reads outside the image (the original
coding tool's search could do both). Depth images are z along the optical axis (as
ROS depth images are): 32FC1 metres (scale 1) or 16UC1 millimetres (scale 0.001);
image_codecs turns the messages into these arrays.
"""

import numpy as np


def _pixel(depth, u, v):
    if not (np.isfinite(u) and np.isfinite(v)):
        raise ValueError('pixel (%r, %r) is not finite' % (u, v))
    col, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
    h, w = depth.shape[:2]
    if not (0 <= col < w and 0 <= row < h):
        raise ValueError('pixel (%g, %g) is outside the %dx%d image' % (u, v, w, h))
    return row, col


def nearest_valid_depth(depth, u, v, scale=1.0, max_radius=8):
    """(row, col, z metres) of the valid depth pixel nearest (u, v) (Euclidean; ties:
    first in row-major order) within Chebyshev radius max_radius of pixel
    (round(u), round(v)), or None. Valid: finite and > 0 after multiplying by scale.
    A pixel outside the image raises ValueError."""
    depth = np.asarray(depth)
    if depth.ndim == 3 and depth.shape[2] == 1:
        depth = depth[:, :, 0]
    if depth.ndim != 2:
        raise ValueError('depth must be a 2-D image, got shape %s' % (depth.shape,))
    if max_radius < 0:
        raise ValueError('max_radius must be >= 0')
    row, col = _pixel(depth, u, v)
    r = int(max_radius)
    r0, r1 = max(0, row - r), min(depth.shape[0], row + r + 1)
    c0, c1 = max(0, col - r), min(depth.shape[1], col + r + 1)
    win = depth[r0:r1, c0:c1].astype(np.float64) * float(scale)
    valid = np.isfinite(win) & (win > 0)
    if not valid.any():
        return None
    rr, cc = np.nonzero(valid)
    d2 = (rr + r0 - row) ** 2 + (cc + c0 - col) ** 2
    i = int(np.argmin(d2))                # argmin: the first of equals, row-major
    return int(rr[i] + r0), int(cc[i] + c0), float(win[rr[i], cc[i]])


def point_from_depth(depth, u, v, K, scale=1.0, max_radius=8):
    """The 3-D point (optical frame, m) seen at pixel (u, v): the ray through (u, v)
    taken to the depth (z) of the nearest valid depth pixel within Chebyshev radius
    max_radius, or None when the window holds no valid depth. K: 3x3 (or CameraInfo's
    9 K values or 12 P values). A pixel outside the image raises ValueError."""
    K = np.asarray(K, dtype=float)
    K = K.reshape(3, 3) if K.size == 9 else K.reshape(3, 4)[:, :3]
    found = nearest_valid_depth(depth, u, v, scale, max_radius)
    if found is None:
        return None
    z = found[2]
    fx, fy, cx, cy, s = K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1]
    y = (v - cy) / fy
    x = (u - cx - s * y) / fx
    return np.array([x * z, y * z, z])
