"""The coding node's file survives kill -9 (unit level, no ROS).

A child process codes artifact lines through `coding.session.CodingSession` as fast
as it can, with a better fiducial sighting every few lines (an atomic rewrite of the
whole file), and says on stdout after each `code()` returned. It is SIGKILLed
mid-way; the file left must parse with `formats.read_coded_artifacts` and hold every
line the child had appended before the kill, in order, after the fiducial block.
"""

import os
import signal
import subprocess
import sys

import pytest

from subt_scoring.formats import read_coded_artifacts

CHILD = r'''
import sys
sys.path[:0] = %(path)r
from subt_scoring.coding.session import CodingSession
from subt_scoring.formats import CodedReport, ObjectClass
session = CodingSession([ObjectClass('drill', (255, 0, 0)), ObjectClass('cell_phone', (0, 0, 255))],
                        sys.argv[1])
def line(label, i):
    return CodedReport(label, 1566248000 * 10 ** 9 + i * 10 ** 7, 100 + i %% 500, 200,
                       'cam', (0.1 * i, 0.2, 3.0), 'chinook/base', (3.0, -0.1 * i, 0.3))
session.offer_fiducial(4, 50.0, line('fiducial_4', 0))
i = 0
while True:
    i += 1
    session.code(line('drill' if i %% 2 else 'cell_phone', i))
    print(i, flush=True)
    if i %% 7 == 0:  # a better sighting: the whole file is rewritten atomically
        session.offer_fiducial(4 + (i // 7) %% 3, 50.0 + i, line('fiducial_%%d' %% (4 + (i // 7) %% 3), i))
'''


@pytest.mark.parametrize('kill_after', [25, 200])
def test_sigkill_mid_way_leaves_every_appended_line(tmp_path, kill_after):
    out = tmp_path / 'coded.artifacts'
    path = [p for p in sys.path if p]
    child = subprocess.Popen([sys.executable, '-c', CHILD % {'path': path}, str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    coded = 0
    try:
        # no deadline: the child prints a count per report coded, or ends (EOF)
        while coded < kill_after:
            text = child.stdout.readline()
            if not text:
                break
            coded = int(text)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    assert child.returncode == -signal.SIGKILL, child.stderr.read()
    assert coded >= kill_after
    # the child codes on while this reads: what it said before the kill is in the pipe
    said = child.stdout.read().split()
    coded = int(said[-1]) if said else coded
    reports = read_coded_artifacts(str(out))
    fiducials = [r for r in reports if r.is_fiducial]
    artifacts = [r for r in reports if not r.is_fiducial]
    assert reports[:len(fiducials)] == fiducials, 'fiducial lines come first'
    assert fiducials and len(fiducials) == len({r.label for r in fiducials})
    # every line whose code() returned is there; at most the one being written after it
    assert coded <= len(artifacts) <= coded + 1
    for i, r in enumerate(artifacts, start=1):
        assert r.stamp_ns == 1566248000 * 10 ** 9 + i * 10 ** 7
        assert r.label == ('drill' if i % 2 else 'cell_phone')
    leftovers = [n for n in os.listdir(tmp_path) if n != out.name]
    assert all('.tmp' in n for n in leftovers)  # at most a temp file of a torn rewrite
