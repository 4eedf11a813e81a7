"""Camera message payloads -> arrays, and compressedDepth written as image_transport writes it.

ROS-free: the coding node hands in a message's fields, never the message. Every failure
is a `CodingError` whose text says what the stream carries and what was expected, so the
node can log it once per stream and the page can show it as it is.

What is read (the streams a SubT-Tunnel bag or a live robot carries):

colour, to BGR uint8
  sensor_msgs/Image            bgr8, rgb8, bgra8, rgba8, mono8
  sensor_msgs/CompressedImage  image_transport `compressed`: format '<encoding>; jpeg
                               compressed <target>' or '...; png compressed ...', or the
                               old plain 'jpeg' / 'png'. The data's channels are BGR unless
                               the format says 'compressed rgb...' (as the plugin's
                               subscriber reads it).
depth, to (array, scale to metres)
  sensor_msgs/Image            32FC1 (m, scale 1), 16UC1 or mono16 (mm, scale 0.001)
  sensor_msgs/CompressedImage  image_transport `compressedDepth`, PNG: format
                               '32FC1; compressedDepth png' or '16UC1; compressedDepth png'
                               (older plugins: '...; compressedDepth'); RVL is refused.

The compressedDepth layout (compressed_depth_image_transport's codec.cpp and
compression_common.h): a 12-byte ConfigHeader, little-endian {int32 format (0 =
INV_DEPTH), float32 depthParam[2]}, then a 16-bit single-channel PNG.
- 16UC1: the PNG holds the millimetres as they were, except that values above
  depth_max * 1000 are written as 0 (no depth); depthParam is unused (written as 0).
- 32FC1: the PNG holds quantised inverse depth. With z0 = depth_quantization and
  A = z0 (z0 + 1), B = 1 - A / depth_max (float32, stored as depthParam = (A, B)), a depth
  z < depth_max is written as v = trunc(A / z + B) (float32 arithmetic, C++'s float to
  unsigned short conversion) and anything else (NaN, >= depth_max) as 0; it reads back as
  z' = A / (v - B), v = 0 meaning no depth. Hence 0 <= z' - z < z^2 / (A - z): with the
  plugin's defaults (depth_max 10 m, depth_quantization 100, A = 10100) 0.89 mm at 3 m,
  3.6 mm at 6 m, 9.9 mm at 10 m. Depths with A / z + B >= 65536 (z < ~0.152 m with the
  defaults) or z <= 0 overflow the plugin's conversion (undefined behaviour in C++);
  `encode_compressed_depth` writes them as 0.
"""

import struct

import numpy as np

from .session import CodingError

#: compression_common.h's ConfigHeader: int32 format, float32 depthParam[2] (x86: little-endian)
CONFIG_HEADER = struct.Struct('<iff')
INV_DEPTH = 0
#: The plugin's dynamic-reconfigure defaults (CompressedDepthPublisher.cfg).
DEPTH_MAX = 10.0
DEPTH_QUANTIZATION = 100.0

# colour encoding -> channels
_COLOUR = {'bgr8': 3, 'rgb8': 3, 'bgra8': 4, 'rgba8': 4, 'mono8': 1}
# depth encoding -> (numpy dtype, scale to metres)
_DEPTH = {'32FC1': ('f4', 1.0), '16UC1': ('u2', 0.001), 'mono16': ('u2', 0.001)}


def _to_bgr(img, encoding):
    import cv2
    conv = {'rgb8': cv2.COLOR_RGB2BGR, 'bgra8': cv2.COLOR_BGRA2BGR, 'rgba8': cv2.COLOR_RGBA2BGR,
            'mono8': cv2.COLOR_GRAY2BGR}.get(encoding)
    return cv2.cvtColor(img, conv) if conv is not None else np.ascontiguousarray(img)


def _raw_array(encoding, height, width, step, is_bigendian, data, dtype, channels):
    """The (height, width[, channels]) view of a sensor_msgs/Image's data, size-checked."""
    dt = np.dtype(dtype).newbyteorder('>' if is_bigendian else '<')
    row = width * channels * dt.itemsize
    if height <= 0 or width <= 0:
        raise CodingError('%s image of %dx%d pixels' % (encoding, width, height))
    if step < row or step % dt.itemsize:
        raise CodingError('%s image %dx%d: step %d, need at least %d (a multiple of %d)'
                          % (encoding, width, height, step, row, dt.itemsize))
    if len(data) != height * step:
        raise CodingError('%s image %dx%d: %d data bytes, its height x step says %d'
                          % (encoding, width, height, len(data), height * step))
    a = np.frombuffer(data, np.uint8).reshape(height, step)[:, :row]
    a = a.view(dt) if dt.itemsize > 1 else a
    a = a.reshape((height, width, channels) if channels > 1 else (height, width))
    return a.astype(dt.newbyteorder('='))


def decode_raw_colour(encoding, height, width, step, data):
    """A sensor_msgs/Image (8-bit colour or mono) -> BGR uint8 (height, width, 3)."""
    channels = _COLOUR.get(encoding.lower())
    if channels is None:
        raise CodingError('colour image encoding %r is not supported (%s)'
                          % (encoding, ', '.join(_COLOUR)))
    return _to_bgr(_raw_array(encoding, height, width, step, False, bytes(data), 'u1', channels),
                   encoding.lower())


def compressed_codec(fmt):
    """'jpeg' or 'png': the codec an image_transport `compressed` format string names."""
    head, sep, rest = fmt.partition(';')
    words = rest.lower().split()
    if not sep and head.strip().lower() in ('jpeg', 'jpg', 'png'):
        return 'png' if head.strip().lower() == 'png' else 'jpeg'
    if sep and len(words) >= 2 and words[0] in ('jpeg', 'png') and words[1] == 'compressed':
        return words[0]
    raise CodingError("unknown compressed image format %r (image_transport 'compressed': "
                      "'<encoding>; jpeg compressed bgr8', '...; png compressed ...', "
                      "'jpeg' or 'png')" % fmt)


def decode_compressed_colour(fmt, data):
    """An image_transport `compressed` image (JPEG or PNG) -> BGR uint8 (height, width, 3)."""
    import cv2
    codec = compressed_codec(fmt)
    img = cv2.imdecode(np.frombuffer(bytes(data), np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise CodingError('the %s data does not decode (format %r)' % (codec, fmt))
    if 'compressed rgb' in fmt.lower():
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    return img


def decode_raw_depth(encoding, height, width, step, is_bigendian, data):
    """A sensor_msgs/Image depth -> (array in its own unit, scale to metres): 32FC1 float32
    metres (NaN or 0: none), 16UC1/mono16 uint16 millimetres (0: none)."""
    if encoding not in _DEPTH:
        raise CodingError('depth encoding %r is not supported (32FC1 m, 16UC1 mm)' % encoding)
    dtype, scale = _DEPTH[encoding]
    return _raw_array(encoding, height, width, step, is_bigendian, bytes(data), dtype, 1), scale


def compressed_depth_parts(fmt):
    """(encoding, 'png') of a compressedDepth format string, as the plugin's decoder parses it."""
    encoding, sep, rest = fmt.partition(';')
    encoding = encoding.strip()
    if not sep:
        codec = 'png'                     # the oldest plugins wrote the encoding alone
    elif 'compressedDepth png' in rest:
        codec = 'png'
    elif 'compressedDepth rvl' in rest:
        raise CodingError("compressedDepth RVL (%r) is not supported: record with the "
                          "plugin's format png" % fmt)
    elif 'compressedDepth' in rest and 'compressedDepth ' not in rest:
        codec = 'png'
    else:
        raise CodingError("unknown compressedDepth format %r (expected '32FC1; compressedDepth "
                          "png' or '16UC1; compressedDepth png')" % fmt)
    if encoding not in _DEPTH:
        raise CodingError('compressedDepth of %r (format %r): need 32FC1 (m) or 16UC1 (mm)'
                          % (encoding, fmt))
    return encoding, codec


def decode_compressed_depth(fmt, data):
    """An image_transport `compressedDepth` (PNG) image -> (array, scale to metres):
    32FC1 float32 metres (NaN: none), 16UC1 uint16 millimetres (0: none)."""
    import cv2
    encoding, _ = compressed_depth_parts(fmt)
    buf = bytes(data)
    if len(buf) <= CONFIG_HEADER.size:
        raise CodingError('compressedDepth data of %d bytes: need the %d-byte header and a PNG'
                          % (len(buf), CONFIG_HEADER.size))
    _, quant_a, quant_b = CONFIG_HEADER.unpack_from(buf)
    img = cv2.imdecode(np.frombuffer(buf, np.uint8, offset=CONFIG_HEADER.size),
                       cv2.IMREAD_UNCHANGED)
    if img is None:
        raise CodingError('the compressedDepth PNG does not decode (format %r)' % fmt)
    if img.dtype != np.uint16 or img.ndim != 2:
        raise CodingError('the compressedDepth PNG is %s with %d channel(s): need 16-bit, one '
                          'channel' % (img.dtype, 1 if img.ndim == 2 else img.shape[2]))
    if _DEPTH[encoding][0] == 'u2':
        return img, _DEPTH[encoding][1]
    with np.errstate(divide='ignore', invalid='ignore'):
        z = np.float32(quant_a) / (img.astype(np.float32) - np.float32(quant_b))
    z[img == 0] = np.nan
    return z.astype(np.float32), 1.0


def inverse_depth_params(depth_max=DEPTH_MAX, depth_quantization=DEPTH_QUANTIZATION):
    """(A, B) as float32, computed in float32 as the plugin does."""
    z0, zmax = np.float32(depth_quantization), np.float32(depth_max)
    quant_a = np.float32(z0 * (z0 + np.float32(1.0)))
    return quant_a, np.float32(np.float32(1.0) - quant_a / zmax)


def encode_compressed_depth(depth, encoding, depth_max=DEPTH_MAX,
                            depth_quantization=DEPTH_QUANTIZATION, png_level=9):
    """(format, data) of a compressedDepth message, as compressed_depth_image_transport's
    publisher writes it (format png) with these parameters: `depth` is float32 metres for
    32FC1 (NaN: none) or uint16 millimetres for 16UC1. PNG through OpenCV's imencode with
    IMWRITE_PNG_COMPRESSION = png_level, like the plugin (same OpenCV, same bytes)."""
    import cv2
    depth = np.asarray(depth)
    if encoding == '32FC1':
        z = depth.astype(np.float32)
        quant_a, quant_b = inverse_depth_params(depth_max, depth_quantization)
        inv = np.zeros(z.shape, np.uint16)
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            q = quant_a / z + quant_b                   # float32 throughout
        ok = (z < np.float32(depth_max)) & (z > 0) & (q < 65536.0)
        inv[ok] = np.trunc(q[ok]).astype(np.uint16)
        header = CONFIG_HEADER.pack(INV_DEPTH, float(quant_a), float(quant_b))
    elif encoding in ('16UC1', 'mono16'):
        if depth.dtype != np.uint16:
            raise CodingError('16UC1 compressedDepth takes uint16 millimetres, got %s' % depth.dtype)
        inv = depth.copy()
        inv[inv > int(depth_max * 1000.0)] = 0
        header = CONFIG_HEADER.pack(INV_DEPTH, 0.0, 0.0)
    else:
        raise CodingError('compressedDepth encodes 32FC1 or 16UC1, not %r' % encoding)
    ok, png = cv2.imencode('.png', inv, [cv2.IMWRITE_PNG_COMPRESSION, int(png_level)])
    if not ok:
        raise CodingError('cannot PNG-encode the depth image')
    return '%s; compressedDepth png' % encoding, header + png.tobytes()
