"""Fiducial alignment of the SLAM map frame to the surveyed darpa frame.

The Umeyama fit itself is the C++/Eigen implementation in
cpp/include/subt_scoring/umeyama.h (the one the frame_aligner node runs), reached here
through the pybind11 module `subt_scoring._umeyama`.
"""

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import numpy as np

from ..errors import AlignmentError
from ..formats import fiducial_id


@dataclass
class Alignment:
    """darpa <- map: `T_darpa_map` (4x4) maps map-frame points into the darpa frame.

    `residuals` (metres) follow `fiducials` (the ones in the fit); `rms_residual` is
    their RMS. `leave_one_out[i]`: the distance of fiducial i under the fit of the
    others (None with fewer than 4). `rejected`: fiducials dropped as outliers, with
    `rejected_residuals`. `collinearity` (sigma2/sigma1) and `planarity`
    (sigma3/sigma1) of the fitted map points describe the geometry's condition.
    """
    fiducials: List[str]
    T_darpa_map: np.ndarray
    residuals: List[float]
    rms_residual: float
    leave_one_out: List[Optional[float]] = field(default_factory=list)
    rejected: List[str] = field(default_factory=list)
    rejected_residuals: List[float] = field(default_factory=list)
    collinearity: Optional[float] = None
    planarity: Optional[float] = None
    model: str = 'full'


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
        from .. import _umeyama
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


MODELS = ('full', 'flat', 'yaw')


def _finite_or_none(values):
    return [None if not np.isfinite(v) else float(v) for v in values]


def align_fiducials(observed_map: Dict[str, Sequence[float]],
                    surveyed: Dict[str, Sequence[float]],
                    initialize_flat=False, yaw_only=False, reject_outliers=0.0) -> Alignment:
    """Align observed fiducial positions (map frame) to their surveyed ones (darpa).

    `initialize_flat` keeps only the yaw of the full fit (zero roll and pitch), as the
    original tool's option of that name; `yaw_only` is the exact 4-DoF (x, y, z, yaw)
    least-squares fit instead. `reject_outliers` > 0 (metres) drops, one at a time while
    more than 3 remain, the fiducial whose leave-one-out residual is largest and above
    it. The fit and its diagnostics are the C++ `fitFiducials` the frame_aligner runs.
    """
    if initialize_flat and yaw_only:
        raise AlignmentError('initialize_flat and yaw_only exclude each other')
    unknown = sorted(set(observed_map) - set(surveyed))
    if unknown:
        raise AlignmentError('fiducials not in the survey: %s' % ', '.join(unknown))
    labels = sorted(observed_map, key=lambda l: (fiducial_id(l) is None, fiducial_id(l), l))
    if len(labels) < 3:
        raise AlignmentError('need 3 fiducials to align, have %d (%s)'
                             % (len(labels), ', '.join(labels) or 'none'))
    src = np.array([observed_map[l] for l in labels], dtype=float)
    dst = np.array([surveyed[l] for l in labels], dtype=float)
    model = 'yaw' if yaw_only else 'flat' if initialize_flat else 'full'
    mod = _umeyama()
    try:
        f = mod.fit_fiducials(src, dst, model=model, reject_threshold=float(reject_outliers))
    except mod.AlignmentError as e:
        raise AlignmentError(str(e)) from None
    used, rejected = list(f['used']), list(f['rejected'])
    residuals = np.asarray(f['residuals'])
    loo = np.asarray(f['leave_one_out'])
    r_used = residuals[used]
    return Alignment([labels[i] for i in used], np.asarray(f['T']), [float(r) for r in r_used],
                     float(np.sqrt(np.mean(r_used ** 2))), _finite_or_none(loo[used]),
                     [labels[i] for i in rejected], [float(residuals[i]) for i in rejected],
                     float(f['collinearity']), float(f['planarity']), model)
