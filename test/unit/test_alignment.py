"""The Python side of the C++ Umeyama (pybind11): a random SE(3) is recovered."""

import numpy as np
import pytest

from subt_scoring.core.alignment import align_fiducials, umeyama
from subt_scoring.errors import AlignmentError


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_random_se3_recovered():
    rng = np.random.default_rng(7)
    for _ in range(50):
        R, t = random_rotation(rng), rng.uniform(-100, 100, 3)
        src = rng.uniform(-20, 20, (int(rng.integers(3, 12)), 3))
        dst = src.dot(R.T) + t
        T = umeyama(src, dst)
        assert np.allclose(T[:3, :3], R, atol=1e-9) and np.allclose(T[:3, 3], t, atol=1e-9)


def test_fiducials_alignment_and_residuals():
    surveyed = {'fiducial_4': (0.5821, 1.6848, 0.501), 'fiducial_5': (0.5746, 0.2644, 2.5562),
                'fiducial_6': (0.5829, -1.674, 0.9853), 'fiducial_7': (29.7281, 1.1241, 1.0932)}
    yaw = np.radians(25.0)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    t = np.array([-7.0, 1.0, 0.3])
    # map points: invert darpa = R map + t, and push fiducial_7 10 cm off
    observed = {k: R.T.dot(np.array(v) - t) for k, v in surveyed.items()}
    observed['fiducial_7'] = observed['fiducial_7'] + np.array([0.0, 0.1, 0.0])
    a = align_fiducials(observed, surveyed)
    assert a.fiducials == ['fiducial_4', 'fiducial_5', 'fiducial_6', 'fiducial_7']
    assert len(a.residuals) == 4 and max(a.residuals) < 0.1 and a.rms_residual > 0.01
    exact = dict(observed)
    exact['fiducial_7'] = R.T.dot(np.array(surveyed['fiducial_7']) - t)
    b = align_fiducials(exact, surveyed)
    assert np.allclose(b.T_darpa_map[:3, :3], R, atol=1e-9) and b.rms_residual < 1e-9


def test_degenerate_inputs_raise_package_error():
    with pytest.raises(AlignmentError, match='3'):
        align_fiducials({'fiducial_1': (0, 0, 0), 'fiducial_2': (1, 0, 0)},
                        {'fiducial_1': (0, 0, 0), 'fiducial_2': (1, 0, 0)})
    line = {'fiducial_%d' % i: (float(i), 0.0, 0.0) for i in range(1, 4)}
    with pytest.raises(AlignmentError):
        align_fiducials(line, line)
    with pytest.raises(AlignmentError, match='not in the survey'):
        align_fiducials({'fiducial_9': (0, 0, 0)}, {})


def _gate_and_distal(R, t):
    surveyed = {'fiducial_4': (0.5821, 1.6848, 0.501), 'fiducial_5': (0.5746, 0.2644, 2.5562),
                'fiducial_6': (0.5829, -1.674, 0.9853), 'fiducial_7': (29.7281, 1.1241, 1.0932),
                'fiducial_8': (15.0, -1.0, 0.2)}
    observed = {k: R.T.dot(np.array(v) - t) for k, v in surveyed.items()}
    return observed, surveyed


def test_outlier_fiducial_is_flagged_and_rejected():
    observed, surveyed = _gate_and_distal(np.eye(3), np.array([3.0, 0.0, 0.0]))
    observed['fiducial_7'] = observed['fiducial_7'] + np.array([0.0, 10.0, 0.0])
    a = align_fiducials(observed, surveyed)
    loo = dict(zip(a.fiducials, a.leave_one_out))
    assert max(loo, key=loo.get) == 'fiducial_7' and loo['fiducial_7'] == pytest.approx(10.0, abs=1e-6)
    b = align_fiducials(observed, surveyed, reject_outliers=1.0)
    assert b.rejected == ['fiducial_7'] and b.rejected_residuals[0] == pytest.approx(10.0, abs=1e-6)
    assert b.rms_residual < 1e-9 and np.allclose(b.T_darpa_map[:3, 3], [3.0, 0, 0], atol=1e-9)


def test_yaw_only_fit_has_no_roll_or_pitch_and_recovers_yaw_truth():
    yaw = np.radians(-40.0)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    observed, surveyed = _gate_and_distal(R, np.array([-7.0, 2.0, 0.4]))
    a = align_fiducials(observed, surveyed, yaw_only=True)
    assert a.model == 'yaw' and np.allclose(a.T_darpa_map[:3, :3], R, atol=1e-9)
    with pytest.raises(AlignmentError, match='exclude'):
        align_fiducials(observed, surveyed, yaw_only=True, initialize_flat=True)
