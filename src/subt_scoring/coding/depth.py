"""The 3-D point of an image pixel from a depth image, ROS-free (numpy, cv2).

`point_from_depth` looks for the nearest valid depth pixel around (u, v) in a bounded
window, so it never loops without end and never reads outside the image (the original
coding tool's search could do both). Depth images are z along the optical axis (as
ROS depth images are): 32FC1 metres (scale 1) or 16UC1 millimetres (scale 0.001).
"""

import struct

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


#: compressed_depth_image_transport's header: int32 format, float32 depthParam[2].
_HEADER = struct.Struct('<iff')


def decode_compressed_depth(msg_format, data):
    """Decode a `compressedDepth` image (image_transport's compressed_depth_image_transport,
    PNG variant) to float32 metres (NaN: no depth) for 32FC1, or uint16 (0: no depth) for
    16UC1 (millimetres, as sent). `msg_format` is the message's format string, e.g.
    '32FC1; compressedDepth png' or '16UC1; compressedDepth'. The data is a 12-byte
    header (format, depthQuantA, depthQuantB) then a 16-bit PNG; 32FC1 PNGs hold
    quantised inverse depth: z = depthQuantA / (value - depthQuantB), value 0 = none.
    The RVL variant is not supported (ValueError)."""
    import cv2
    fmt = msg_format.replace(' ', '').lower()
    encoding = msg_format.split(';')[0].strip()
    if 'compresseddepth' not in fmt:
        raise ValueError('not a compressedDepth format: %r' % msg_format)
    if 'rvl' in fmt:
        raise ValueError('compressedDepth rvl is not supported: %r' % msg_format)
    if encoding not in ('32FC1', '16UC1'):
        raise ValueError('compressedDepth of %r (need 32FC1 or 16UC1)' % encoding)
    buf = bytes(data)
    if len(buf) < _HEADER.size:
        raise ValueError('compressedDepth data of %d bytes has no header' % len(buf))
    _, quant_a, quant_b = _HEADER.unpack_from(buf)
    png = np.frombuffer(buf, dtype=np.uint8, offset=_HEADER.size)
    img = cv2.imdecode(png, cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16 or img.ndim != 2:
        raise ValueError('compressedDepth data is not a 16-bit single-channel PNG')
    if encoding == '16UC1':
        return img
    inv = img.astype(np.float32)
    with np.errstate(divide='ignore', invalid='ignore'):
        z = np.float32(quant_a) / (inv - np.float32(quant_b))
    z[img == 0] = np.nan
    return z.astype(np.float32)
