"""Camera payload decoding and the compressedDepth encoder (subt_scoring.coding.image_codecs).

The compressedDepth expectations come from test/reference.py, written from
compressed_depth_image_transport's codec (12-byte header {int32 0, float32 A, float32 B},
then a 16-bit PNG; 32FC1 as v = trunc(A / z + B), read back as A / (v - B)),
independently of the module.
"""

import struct

import cv2
import numpy as np
import pytest

from reference import (compressed_depth_bound, plugin_compressed_depth,
                       plugin_decode_compressed_depth)
from subt_scoring.coding import image_codecs as ic
from subt_scoring.coding.session import CodingError

H, W = 48, 64


def depth_ramp(lo=0.4, hi=12.0):
    z = np.linspace(lo, hi, H * W, dtype=np.float32).reshape(H, W)
    z[5:9, 5:9] = np.nan
    return z


def test_32fc1_is_written_byte_for_byte_as_the_plugin_writes_it():
    z = depth_ramp()
    fmt, data = ic.encode_compressed_depth(z, '32FC1')
    assert fmt == '32FC1; compressedDepth png'
    assert data == plugin_compressed_depth(z, '32FC1')
    assert struct.unpack('<iff', data[:12]) == (0, 10100.0, np.float32(1.0 - 10100.0 / 10.0))


def test_32fc1_reads_back_within_the_stated_bound():
    z = depth_ramp()
    _, data = ic.encode_compressed_depth(z, '32FC1')
    out, scale = ic.decode_compressed_depth('32FC1; compressedDepth png', data)
    assert scale == 1.0 and out.dtype == np.float32 and out.shape == (H, W)
    ref = plugin_decode_compressed_depth(data, '32FC1')
    assert np.allclose(out, ref, rtol=1e-6, equal_nan=True)
    near = np.isfinite(z) & (z < 10.0)
    assert np.array_equal(np.isfinite(out), near)          # NaN and >= depth_max: none
    err = out[near].astype(np.float64) - z[near]
    bound = compressed_depth_bound(z[near].astype(np.float64))
    assert np.all(err >= -1e-6 * z[near]) and np.all(err <= bound + 1e-6 * z[near])
    assert err.max() > 0.5 * bound.max()                   # the bound is not loose


def test_16uc1_is_lossless_below_depth_max():
    mm = (np.arange(H * W) * 7 % 14000).astype(np.uint16).reshape(H, W)
    fmt, data = ic.encode_compressed_depth(mm, '16UC1')
    assert fmt == '16UC1; compressedDepth png'
    assert data[:12] == struct.pack('<iff', 0, 0.0, 0.0)
    assert data == plugin_compressed_depth(mm, '16UC1')
    png = plugin_decode_compressed_depth(data, '16UC1')
    assert np.array_equal(png, np.where(mm > 10000, 0, mm))
    out, scale = ic.decode_compressed_depth(fmt, data)
    assert scale == 0.001 and out.dtype == np.uint16 and np.array_equal(out, png)
    with pytest.raises(CodingError):
        ic.encode_compressed_depth(mm.astype(np.float32), '16UC1')


@pytest.mark.parametrize('fmt', ['32FC1; compressedDepth png', '32FC1; compressedDepth',
                                 '32FC1'])
def test_every_plugin_version_of_the_format_reads(fmt):
    _, data = ic.encode_compressed_depth(np.full((4, 4), 2.0, np.float32), '32FC1')
    out, _ = ic.decode_compressed_depth(fmt, data)
    assert np.allclose(out, 2.0, atol=1e-3)


@pytest.mark.parametrize('fmt,data,says', [
    ('32FC1; compressedDepth rvl', None, 'RVL'),
    ('32FC1; compressedDepth zstd', None, 'unknown compressedDepth format'),
    ('8UC1; compressedDepth png', None, "'8UC1'"),
    ('32FC1; compressedDepth png', b'\0' * 12, '12 bytes'),
    ('32FC1; compressedDepth png', b'\0' * 12 + b'not a png at all', 'does not decode'),
])
def test_undecodable_compressed_depth_says_why(fmt, data, says):
    if data is None:
        data = ic.encode_compressed_depth(np.ones((4, 4), np.float32), '32FC1')[1]
    with pytest.raises(CodingError, match=says):
        ic.decode_compressed_depth(fmt, data)


def test_an_8_bit_png_is_not_depth():
    data = b'\0' * 12 + cv2.imencode('.png', np.zeros((4, 4), np.uint8))[1].tobytes()
    with pytest.raises(CodingError, match='16-bit'):
        ic.decode_compressed_depth('16UC1; compressedDepth png', data)


@pytest.mark.parametrize('fmt,codec', [
    ('jpeg', 'jpeg'), ('png', 'png'), ('bgr8; jpeg compressed bgr8', 'jpeg'),
    ('rgb8; jpeg compressed bgr8', 'jpeg'), ('bgr8; png compressed bgr8', 'png'),
    ('mono8; jpeg compressed ', 'jpeg')])
def test_compressed_formats(fmt, codec):
    assert ic.compressed_codec(fmt) == codec


@pytest.mark.parametrize('fmt', ['', 'h264', 'bgr8; theora compressed bgr8', 'bgr8; tiff',
                                 '16UC1; compressedDepth png'])
def test_unknown_compressed_formats(fmt):
    with pytest.raises(CodingError, match='unknown compressed image format'):
        ic.compressed_codec(fmt)


def colour_image():
    img = np.zeros((H, W, 3), np.uint8)
    img[:, :, 0] = 200          # blue
    img[10:20, 10:20, 2] = 255  # a red square
    return img


def test_compressed_colour_decodes_to_bgr():
    img = colour_image()
    png = cv2.imencode('.png', img)[1].tobytes()
    assert np.array_equal(ic.decode_compressed_colour('bgr8; png compressed bgr8', png), img)
    jpeg = cv2.imencode('.jpg', img, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
    out = ic.decode_compressed_colour('bgr8; jpeg compressed bgr8', jpeg)
    assert out[15, 15, 2] > 200 and out[40, 40, 2] < 30          # red stays red: BGR
    assert abs(int(out[40, 40, 0]) - 200) < 10
    rgb_data = cv2.imencode('.png', img[:, :, ::-1])[1].tobytes()  # channels stored as RGB
    assert np.array_equal(ic.decode_compressed_colour('rgb8; png compressed rgb8', rgb_data), img)
    with pytest.raises(CodingError, match='png data does not decode'):
        ic.decode_compressed_colour('bgr8; png compressed bgr8', png[:40])


def test_raw_colour_encodings_and_row_padding():
    img = colour_image()
    assert np.array_equal(ic.decode_raw_colour('bgr8', H, W, W * 3, img.tobytes()), img)
    assert np.array_equal(ic.decode_raw_colour('rgb8', H, W, W * 3, img[:, :, ::-1].tobytes()), img)
    bgra = np.dstack([img, np.full((H, W), 7, np.uint8)])
    assert np.array_equal(ic.decode_raw_colour('bgra8', H, W, W * 4, bgra.tobytes()), img)
    padded = np.zeros((H, W * 3 + 8), np.uint8)
    padded[:, :W * 3] = img.reshape(H, -1)
    assert np.array_equal(ic.decode_raw_colour('bgr8', H, W, W * 3 + 8, padded.tobytes()), img)
    grey = np.arange(H * W, dtype=np.uint8).reshape(H, W)
    out = ic.decode_raw_colour('mono8', H, W, W, grey.tobytes())
    assert out.shape == (H, W, 3) and np.array_equal(out[:, :, 1], grey)


@pytest.mark.parametrize('args,says', [
    (('yuv422', H, W, W * 2, b'\0' * H * W * 2), 'not supported'),
    (('bgr8', H, W, W * 3, b'\0' * (H * W * 3 - 1)), 'data bytes'),
    (('bgr8', H, W, W * 2, b'\0' * H * W * 2), 'step'),
    (('bgr8', 0, W, W * 3, b''), 'pixels'),
])
def test_bad_raw_colour(args, says):
    with pytest.raises(CodingError, match=says):
        ic.decode_raw_colour(*args)


def test_raw_depth_both_units_and_byte_orders():
    z = depth_ramp()
    out, scale = ic.decode_raw_depth('32FC1', H, W, W * 4, False, z.astype('<f4').tobytes())
    assert scale == 1.0 and np.array_equal(out, z, equal_nan=True)
    out, _ = ic.decode_raw_depth('32FC1', H, W, W * 4, True, z.astype('>f4').tobytes())
    assert np.array_equal(out, z, equal_nan=True) and out.dtype == np.float32
    mm = (np.arange(H * W) % 9000).astype(np.uint16).reshape(H, W)
    padded = np.zeros((H, W + 2), '<u2')
    padded[:, :W] = mm
    out, scale = ic.decode_raw_depth('16UC1', H, W, (W + 2) * 2, False, padded.tobytes())
    assert scale == 0.001 and np.array_equal(out, mm)


@pytest.mark.parametrize('args,says', [
    (('32FC1', H, W, W * 4, False, b'\0' * (H * W * 2)), 'data bytes'),
    (('16UC1', H, W, W * 2 + 1, False, b'\0' * (H * (W * 2 + 1))), 'multiple of 2'),
    (('8UC1', H, W, W, False, b'\0' * H * W), 'not supported'),
])
def test_bad_raw_depth(args, says):
    with pytest.raises(CodingError, match=says):
        ic.decode_raw_depth(*args)
