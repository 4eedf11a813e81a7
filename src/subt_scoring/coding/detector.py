"""AprilTag detection for coding fiducials, ROS-free (numpy, cv2, apriltag).

Pixel convention: OpenCV's and ROS's, pixel centres at integer coordinates (a point
projecting to u = cx + fx x / z lands on pixel round(u)). The apriltag library reports
coordinates with pixel centres at +0.5; `detect_tags` subtracts that half pixel.

Corner order: the apriltag library's `lb-rb-rt-lt` order (p[0..3], wrapping around
the tag), unchanged. `tag_pose` maps them onto OpenCV's SOLVEPNP_IPPE_SQUARE object
points in the same order; any consistent cyclic order gives the same centre.

The tag size is the edge of the black square (the outer edge of the black border),
0.2286 m for the Tunnel Circuit's tag16h5 fiducials.
"""

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

import numpy as np

#: Tunnel Circuit fiducials: tag16h5, black square 0.2286 m (9 in).
TAG_FAMILY = 'tag16h5'
TAG_SIZE = 0.2286
#: The tunnel circuit kept detections with a decision margin of at least this.
MIN_MARGIN = 45.0
#: apriltag's pixel centres are at +0.5 of OpenCV's.
APRILTAG_PIXEL_OFFSET = 0.5


@dataclass(frozen=True)
class TagDetection:
    """One AprilTag: id, centre (u, v), corners (4 x 2, apriltag's order), decision
    margin and the number of corrected bits."""
    tag_id: int
    center: Tuple[float, float]
    corners: np.ndarray
    margin: float
    hamming: int

    @property
    def u(self):
        return self.center[0]

    @property
    def v(self):
        return self.center[1]


_DETECTORS = {}


def _detector(family):
    if family not in _DETECTORS:
        from apriltag import apriltag
        # maxhamming 1 lets max_hamming = 1 work; 0 is filtered here.
        _DETECTORS[family] = apriltag(family, threads=1, maxhamming=1, decimate=1.0)
    return _DETECTORS[family]


def to_gray(image):
    """A uint8 2-D image from gray, BGR or BGRA (uint8 or uint16 scaled down)."""
    img = np.asarray(image)
    if img.ndim == 3:
        import cv2
        if img.shape[2] == 1:
            img = img[:, :, 0]
        elif img.shape[2] == 3:
            img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
        elif img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
        else:
            raise ValueError('an image with %d channels' % img.shape[2])
    if img.ndim != 2:
        raise ValueError('not an image: shape %s' % (img.shape,))
    if img.dtype == np.uint16:
        img = (img >> 8).astype(np.uint8)
    elif img.dtype != np.uint8:
        raise ValueError('image dtype %s (need uint8)' % img.dtype)
    return np.ascontiguousarray(img)


def detect_tags(gray, family=TAG_FAMILY, min_margin=MIN_MARGIN,
                max_hamming=0) -> List[TagDetection]:
    """AprilTags in an image (gray uint8, or BGR), kept when margin >= min_margin and
    hamming <= max_hamming; sorted by id, then by decreasing margin."""
    if max_hamming < 0 or max_hamming > 1:
        raise ValueError('max_hamming must be 0 or 1, got %r' % (max_hamming,))
    try:
        raw = _detector(family).detect(to_gray(gray))
    except RuntimeError as e:
        # Debian's binding raises "Unable to create N threads" when it found no tag while
        # errno happens to hold a stale EAGAIN (left by non-blocking sockets in the
        # calling thread, as rospy's): that is a frame without tags, not a failure.
        if 'Unable to create' not in str(e):
            raise
        raw = []
    out = []
    for d in raw:
        if d['hamming'] > max_hamming or d['margin'] < min_margin:
            continue
        c = np.asarray(d['center'], dtype=float) - APRILTAG_PIXEL_OFFSET
        corners = np.asarray(d['lb-rb-rt-lt'], dtype=float).reshape(4, 2) - APRILTAG_PIXEL_OFFSET
        out.append(TagDetection(int(d['id']), (float(c[0]), float(c[1])), corners,
                                float(d['margin']), int(d['hamming'])))
    out.sort(key=lambda t: (t.tag_id, -t.margin))
    return out


@dataclass(frozen=True)
class Sighting:
    """A detection with the stamp (integer ns) of its image and its frame id."""
    stamp_ns: int
    detection: TagDetection
    frame_id: str = ''

    @property
    def tag_id(self):
        return self.detection.tag_id

    @property
    def margin(self):
        return self.detection.margin

    @property
    def center(self):
        return self.detection.center


class BestSightings:
    """Per tag id, the sighting with the highest decision margin (the first one on ties),
    as the original coding tool writes the best sighting of each tag."""

    def __init__(self):
        self._best: Dict[int, Sighting] = {}

    def add(self, stamp_ns, detections, frame_id=''):
        """Offer an image's detections; returns the ids whose best sighting changed."""
        changed = []
        for d in detections:
            old = self._best.get(d.tag_id)
            if old is None or d.margin > old.margin:
                self._best[d.tag_id] = Sighting(int(stamp_ns), d, frame_id)
                changed.append(d.tag_id)
        return changed

    def get(self, tag_id) -> Optional[Sighting]:
        return self._best.get(tag_id)

    def ids(self):
        return sorted(self._best)

    def items(self):
        """(tag id, Sighting) sorted by id."""
        return [(i, self._best[i]) for i in self.ids()]

    def __len__(self):
        return len(self._best)

    def __contains__(self, tag_id):
        return tag_id in self._best


@dataclass(frozen=True)
class TagPose:
    """A tag in the camera optical frame: its centre (m), the rotation tag -> camera
    and the RMS reprojection error of its corners (px)."""
    position: np.ndarray
    rotation: np.ndarray
    reprojection_error: float


def _camera_matrix(K):
    K = np.asarray(K, dtype=float)
    if K.size == 9:
        return K.reshape(3, 3)
    if K.size == 12:                      # a 3x4 projection matrix P
        return K.reshape(3, 4)[:, :3]
    raise ValueError('K must be 3x3 (or P 3x4), got %d values' % K.size)


def tag_pose(corners, K, tag_size=TAG_SIZE, dist=None) -> TagPose:
    """The tag's pose in the optical frame from its four corners (apriltag's order, as
    `detect_tags` returns them; pixel centres at integers), by cv2.solvePnP with
    SOLVEPNP_IPPE_SQUARE. `position` is the tag centre; K is 3x3 (or 9 / 12 values:
    CameraInfo K or P); dist the distortion coefficients (default none)."""
    import cv2
    pts = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    if not np.all(np.isfinite(pts)):
        raise ValueError('corners are not finite')
    h = 0.5 * float(tag_size)
    obj = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
    Km = _camera_matrix(K)
    D = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64)
    ok, rvec, tvec = cv2.solvePnP(obj, pts, Km, D, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        raise ValueError('solvePnP failed on corners %s' % pts.tolist())
    R, _ = cv2.Rodrigues(rvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, Km, D)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - pts) ** 2, axis=1))))
    return TagPose(tvec.reshape(3).astype(float), R, err)
