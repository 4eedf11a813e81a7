"""AprilTag detection and tag poses (subt_scoring.coding.detector) on rendered frames.

The frames are rendered at the sample run's true poses by subt_scoring.sim.camera; the
expectations come from projecting the surveyed tag centres with the camera model here.
"""

import numpy as np
import pytest

from subt_scoring.coding import detector
from subt_scoring.sim import camera
from subt_scoring.sim import run as sim


@pytest.fixture(scope='module')
def sample():
    return sim.SampleRun()


def in_view(T_darpa_camera, min_px=15.0):
    """Tag ids whose whole plate (quiet zone included) projects inside the image, in
    front of the camera, with a black square of at least min_px."""
    ids = []
    for tag in camera.default_scene().tags:
        uvz = camera.project(T_darpa_camera, tag.bound_points())
        if np.any(uvz[:, 2] <= 0.1):
            continue
        if uvz[:, 0].min() < 0 or uvz[:, 0].max() > camera.WIDTH - 1 or \
                uvz[:, 1].min() < 0 or uvz[:, 1].max() > camera.HEIGHT - 1:
            continue
        sq = camera.project(T_darpa_camera, tag.corners())
        if np.linalg.norm(sq[0, :2] - sq[1, :2]) >= min_px:
            ids.append(tag.tag_id)
    return sorted(ids)


def optical(T_darpa_camera, p):
    return sim.apply(sim.invert(T_darpa_camera), p)


def fiducial_frames(sample):
    """(tag id of the coded sighting, T_darpa_camera) for the four coded fiducials."""
    return [(e['fiducial_id'], camera.camera_pose(sample.poses[e['k']]))
            for e in sample.fiducials]


def test_coded_fiducial_frames_detect_expected_tags(sample):
    for coded_id, T in fiducial_frames(sample):
        img, _ = camera.render_frame(T)
        dets = detector.detect_tags(img)
        expected = in_view(T)
        assert coded_id in expected
        assert [d.tag_id for d in dets] == expected, (coded_id, dets)
        for d in dets:
            true_uv = camera.project(T, camera.default_scene().tag(d.tag_id).centre)[0, :2]
            assert np.hypot(*(np.asarray(d.center) - true_uv)) < 1.0, (d, true_uv)
            assert d.margin > 45.0
            assert d.hamming == 0
            assert d.corners.shape == (4, 2)


def test_corners_match_the_projected_black_square(sample):
    _, T = fiducial_frames(sample)[3]          # tag 7 at ~3.8 m
    img, _ = camera.render_frame(T)
    (d,) = detector.detect_tags(img)
    truth = camera.project(T, camera.default_scene().tag(7).corners())[:, :2]
    for c in d.corners:                        # each detected corner is a true corner
        assert np.min(np.linalg.norm(truth - c, axis=1)) < 1.0


def test_tag_pose_agrees_with_truth(sample):
    for _, T in fiducial_frames(sample):
        img, _ = camera.render_frame(T)
        for d in detector.detect_tags(img):
            truth = optical(T, camera.default_scene().tag(d.tag_id).centre)
            pose = detector.tag_pose(d.corners, camera.K)
            err = np.linalg.norm(pose.position - truth)
            assert err < 0.01 + 0.01 * truth[2], (d.tag_id, pose.position, truth)
            assert pose.reprojection_error < 0.5
            assert np.allclose(pose.rotation @ pose.rotation.T, np.eye(3), atol=1e-9)
            # K given as CameraInfo's P (12 values) gives the same answer
            p2 = detector.tag_pose(d.corners, camera.camera_info_fields()['P'])
            assert np.allclose(p2.position, pose.position)


def test_no_tags_facing_away_from_the_gate(sample):
    for i in camera.ARTIFACT_WINDOWS:
        T = camera.camera_pose(sample.poses[sample.reports[i]['k']])
        img, _ = camera.render_frame(T)
        assert in_view(T) == []
        assert detector.detect_tags(img, min_margin=0.0) == []


def test_thresholds_filter(sample):
    _, T = fiducial_frames(sample)[1]          # tag 5's sighting: tags 4, 5, 6
    img, _ = camera.render_frame(T)
    all_dets = detector.detect_tags(img, min_margin=0.0, max_hamming=1)
    assert {d.tag_id for d in all_dets} >= {4, 5, 6}
    best = max(d.margin for d in all_dets)
    assert detector.detect_tags(img, min_margin=best + 1.0) == []
    gray = detector.to_gray(img)
    assert [d.tag_id for d in detector.detect_tags(gray)] == \
        [d.tag_id for d in detector.detect_tags(img)]
    with pytest.raises(ValueError):
        detector.detect_tags(img, max_hamming=3)


def test_blank_image_has_no_tags():
    assert detector.detect_tags(np.full((100, 120), 128, np.uint8), min_margin=0.0) == []


def det(tag_id, margin, u=10.0):
    return detector.TagDetection(tag_id, (u, 5.0), np.zeros((4, 2)), margin, 0)


def test_best_sightings_keeps_highest_margin():
    best = detector.BestSightings()
    assert best.add(100, [det(5, 60.0), det(4, 80.0)], 'cam') == [5, 4]
    assert best.add(200, [det(5, 90.0, u=20.0), det(4, 70.0)]) == [5]
    assert best.add(300, [det(5, 90.0, u=30.0)]) == []      # a tie keeps the first
    assert best.ids() == [4, 5] and len(best) == 2 and 5 in best and 7 not in best
    s5 = best.get(5)
    assert (s5.stamp_ns, s5.margin, s5.center, s5.frame_id) == (200, 90.0, (20.0, 5.0), '')
    assert best.get(4).stamp_ns == 100 and best.get(4).frame_id == 'cam'
    assert best.get(7) is None
    assert [i for i, _ in best.items()] == [4, 5]


def test_best_sightings_over_the_gate_window(sample):
    win = camera.windows(sample)[0]
    best = detector.BestSightings()
    for k in win['frames'][::3]:
        img, _ = camera.render_frame(camera.camera_pose(sample.poses[k]))
        best.add(sim.T0_NS + k * sim.DT_NS, detector.detect_tags(img))
    assert best.ids() == [4, 5, 6]
    for i, s in best.items():
        assert s.margin >= 45.0
        assert (s.stamp_ns - sim.T0_NS) % sim.DT_NS == 0


def test_stale_eagain_on_a_tagless_frame_is_no_tags():
    """Debian's binding reports 'Unable to create threads' when it found nothing while
    errno holds a stale EAGAIN; detect_tags turns that into an empty answer."""
    import ctypes
    import errno
    import numpy as np
    from subt_scoring.coding.detector import detect_tags
    libc = ctypes.CDLL(None)
    libc.__errno_location.restype = ctypes.POINTER(ctypes.c_int)
    libc.__errno_location()[0] = errno.EAGAIN
    assert detect_tags(np.full((120, 160), 128, np.uint8)) == []
