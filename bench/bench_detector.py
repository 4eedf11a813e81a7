#!/usr/bin/env python3
"""AprilTag (tag16h5) detection speed on rendered 1024x544 frames of the sample run.

    .venv/bin/python3 bench/bench_detector.py [--repeat 5]

Renders the four coded-fiducial frames and three artifact frames once (not timed), then
times subt_scoring.coding.detector.detect_tags (BGR -> gray included) over them and
prints one line.
"""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'src'))

from subt_scoring.coding import detector  # noqa: E402
from subt_scoring.sim import camera  # noqa: E402
from subt_scoring.sim import run as sim  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=5, help='passes over the frames')
    args = parser.parse_args(argv)
    sample = sim.SampleRun()
    ks = [e['k'] for e in sample.fiducials] + \
        [sample.reports[i]['k'] for i in camera.ARTIFACT_WINDOWS]
    frames = [camera.render_frame(camera.camera_pose(sample.poses[k]))[0] for k in ks]
    detector.detect_tags(frames[0])              # create the detector outside the timing
    n, tags = 0, 0
    start = time.perf_counter()
    for _ in range(args.repeat):
        for img in frames:
            tags += len(detector.detect_tags(img))
            n += 1
    dt = time.perf_counter() - start
    print('detect_tags tag16h5 1024x544: %.1f frames/s (%.2f ms/frame, %d frames, %d tags, '
          '1 thread, no decimation)' % (n / dt, 1e3 * dt / n, n, tags))
    return 0


if __name__ == '__main__':
    sys.exit(main())
