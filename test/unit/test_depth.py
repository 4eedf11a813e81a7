"""The 3-D point of a pixel from a depth image (subt_scoring.coding.depth)."""

import numpy as np
import pytest

from subt_scoring.coding import depth as dp

K = np.array([[600.0, 0.0, 512.0], [0.0, 600.0, 272.0], [0.0, 0.0, 1.0]])
W, H = 64, 48


def ray(u, v, z):
    return np.array([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z])


def image(fill=np.nan, dtype=np.float32):
    return np.full((H, W), fill, dtype=dtype)


def test_exact_point_where_depth_is_valid():
    d = image()
    d[20, 30] = 4.25
    p = dp.point_from_depth(d, 30.0, 20.0, K)
    assert np.allclose(p, ray(30.0, 20.0, 4.25))
    # a sub-pixel click uses its own ray and the pixel it rounds to
    p = dp.point_from_depth(d, 30.3, 19.6, K)
    assert np.allclose(p, ray(30.3, 19.6, 4.25))
    assert dp.nearest_valid_depth(d, 30.0, 20.0) == (20, 30, 4.25)


def test_nearest_valid_neighbour_inside_the_window():
    d = image()
    d[20, 34] = 7.0          # 4 px right
    d[23, 30] = 5.0          # 3 px down: nearer
    d[20, 30] = 0.0          # zero: no depth
    d[21, 31] = -1.0         # negative: no depth
    d[19, 29] = np.inf       # not finite
    assert dp.nearest_valid_depth(d, 30, 20) == (23, 30, 5.0)
    assert np.allclose(dp.point_from_depth(d, 30, 20, K), ray(30, 20, 5.0))
    # equal distances: the first in row-major order
    e = image()
    e[18, 30], e[22, 30], e[20, 28] = 1.0, 2.0, 3.0
    assert dp.nearest_valid_depth(e, 30, 20) == (18, 30, 1.0)


def test_window_is_chebyshev_bounded():
    d = image()
    d[20, 38] = 6.0          # Chebyshev distance 8
    assert dp.nearest_valid_depth(d, 30, 20, max_radius=8) == (20, 38, 6.0)
    assert dp.point_from_depth(d, 30, 20, K, max_radius=7) is None
    d[28, 38] = 1.0          # corner of the radius-8 square: inside
    assert dp.nearest_valid_depth(d, 30, 20, max_radius=8) == (20, 38, 6.0)
    assert dp.nearest_valid_depth(d, 30, 28, max_radius=8)[:2] == (28, 38)
    assert dp.point_from_depth(d, 30, 20, K, max_radius=0) is None


def test_none_when_the_window_is_all_invalid():
    d = image()
    d[::7, ::7] = 0.0
    d[0, 0] = 3.0            # valid, but outside the window
    assert dp.point_from_depth(d, 40, 30, K) is None
    assert dp.point_from_depth(image(0.0), 10, 10, K) is None


def test_16uc1_millimetres_with_scale():
    d = np.zeros((H, W), np.uint16)
    d[10, 12] = 2500
    p = dp.point_from_depth(d, 12, 10, K, scale=0.001)
    assert np.allclose(p, ray(12, 10, 2.5))
    assert dp.point_from_depth(d, 15, 13, K, scale=0.001) is not None
    assert dp.point_from_depth(d, 30, 30, K, scale=0.001) is None
    # an (H, W, 1) image works too
    assert np.allclose(dp.point_from_depth(d[:, :, None], 12, 10, K, scale=0.001), p)


def test_pixel_outside_the_image_is_rejected():
    d = image(1.0)
    for u, v in ((-1, 5), (5, -1), (W, 5), (5, H), (-0.6, 3), (3, H - 0.4), (np.nan, 2),
                 (np.inf, 2)):
        with pytest.raises(ValueError):
            dp.point_from_depth(d, u, v, K)
    # the image's own edge pixels, and rounding onto them, are fine
    for u, v in ((0, 0), (W - 1, H - 1), (-0.4, 2), (W - 0.6, H - 0.6)):
        assert dp.point_from_depth(d, u, v, K) is not None


def test_windows_at_the_image_border():
    d = image()
    d[0, W - 1] = 2.0
    assert dp.nearest_valid_depth(d, W - 1, 0) == (0, W - 1, 2.0)
    assert dp.nearest_valid_depth(d, W - 5, 4) == (0, W - 1, 2.0)
    assert dp.nearest_valid_depth(d, 0, H - 1) is None
    d[H - 1, 0] = 3.0
    assert dp.nearest_valid_depth(d, 2, H - 3, max_radius=100) == (H - 1, 0, 3.0)
    # a radius far larger than the image is bounded by it
    assert dp.nearest_valid_depth(image(), W // 2, H // 2, max_radius=10 ** 6) is None


def test_bad_arguments():
    with pytest.raises(ValueError):
        dp.point_from_depth(np.zeros((2, 3, 4)), 0, 0, K)
    with pytest.raises(ValueError):
        dp.nearest_valid_depth(image(1.0), 0, 0, max_radius=-1)


def test_camera_info_k_and_p():
    d = image(2.0)
    p = dp.point_from_depth(d, 40, 10, K)
    assert np.allclose(dp.point_from_depth(d, 40, 10, K.reshape(-1).tolist()), p)
    P = np.hstack([K, np.zeros((3, 1))]).reshape(-1)
    assert np.allclose(dp.point_from_depth(d, 40, 10, P), p)
