"""Fiducial alignment of the SLAM map frame to the surveyed darpa frame.

The Umeyama fit itself is the C++/Eigen implementation in
include/subt_scoring/umeyama.h (the one the frame_aligner node runs), reached here
through the pybind11 module `subt_scoring._umeyama`.
"""

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy as np

from .errors import AlignmentError
from .formats import fiducial_id


@dataclass
class Alignment:
    """darpa <- map: `T_darpa_map` (4x4) maps map-frame points into the darpa frame.

    `residuals` (metres) follow `fiducials`; `rms_residual` is their RMS.
    """
    fiducials: List[str]
    T_darpa_map: np.ndarray
    residuals: List[float]
    rms_residual: float


@dataclass
class AlignmentStep:
    """The aligner's state after its `step`-th fiducial observation (1-based).

    In force for reports stamped at or after `stamp_ns`; `alignment` is None
    while not valid, with `reason` saying why.
    """
    step: int
    stamp_ns: int
    observation: str
    observation_used: bool
    observation_reason: str
    alignment: Optional[Alignment]
    reason: str


def _umeyama():
    try:
        from . import _umeyama
    except ImportError as e:  # not built: the C++ module comes from catkin_make
        raise AlignmentError('the C++ Umeyama module is not built (%s); run catkin_make' % e)
    return _umeyama


def umeyama(src, dst, with_scale=False, flat=False):
    """4x4 transform mapping the (N, 3) points `src` onto `dst` (least squares).

    Raises AlignmentError for fewer than 3 points or degenerate geometry.
    """
    mod = _umeyama()
    try:
        return np.asarray(mod.align(np.asarray(src, dtype=float), np.asarray(dst, dtype=float),
                                    with_scale=with_scale, flat=flat))
    except mod.AlignmentError as e:
        raise AlignmentError(str(e)) from None


def align_fiducials(observed_map: Dict[str, Sequence[float]],
                    surveyed: Dict[str, Sequence[float]],
                    initialize_flat=False) -> Alignment:
    """Align observed fiducial positions (map frame) to their surveyed ones (darpa).

    `initialize_flat` keeps only the yaw of the fit (zero roll and pitch), as the
    original tool's option of that name.
    """
    unknown = sorted(set(observed_map) - set(surveyed))
    if unknown:
        raise AlignmentError('fiducials not in the survey: %s' % ', '.join(unknown))
    labels = sorted(observed_map, key=lambda l: (fiducial_id(l) is None, fiducial_id(l), l))
    if len(labels) < 3:
        raise AlignmentError('need 3 fiducials to align, have %d (%s)'
                             % (len(labels), ', '.join(labels) or 'none'))
    src = np.array([observed_map[l] for l in labels], dtype=float)
    dst = np.array([surveyed[l] for l in labels], dtype=float)
    T = umeyama(src, dst, flat=initialize_flat)
    residuals = np.linalg.norm(src.dot(T[:3, :3].T) + T[:3, 3] - dst, axis=1)
    return Alignment(labels, T, [float(r) for r in residuals],
                     float(np.sqrt(np.mean(residuals ** 2))))
