"""rostest's own `time-limit` is wall clock: a rostest that passes on an idle machine and
runs past it beside two CPU hogs fails for the machine's speed, not for what it checks
(coding_browser did at load 18-22, 2026-12-25). The checkers give up when the run stops
making progress (test/rostest/checking.py), so the limit is only a backstop for a hang
outside them, far above any run seen, and never left out: without it rostest gives 60 s.
"""

import glob
import os
import xml.etree.ElementTree as ET

import pytest

ROSTEST = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'rostest')
#: the backstop: the slowest rostest seen took 212 s, at load 20 (sample_run_kiss_icp)
BACKSTOP_S = 1800.0


def limits(root):
    """[(where, seconds or None)] of every time-limit the file sets: its <test>s' (an
    `$(arg NAME)` resolved to that arg's default in the file) and the `time_limit` args
    it passes to an included rostest."""
    args = {a.get('name'): a.get('default') for a in root.iter('arg') if a.get('default')}
    out = []
    for t in root.iter('test'):
        limit = t.get('time-limit')
        if limit and limit.startswith('$(arg '):
            limit = args.get(limit[len('$(arg '):-1].strip())
        out.append(('<test %s>' % t.get('test-name'), limit))
    for inc in root.iter('include'):
        for a in inc.iter('arg'):
            if a.get('name') == 'time_limit':
                out.append(('the time_limit passed to %s' % inc.get('file'), a.get('value')))
    return out


@pytest.mark.parametrize('path', sorted(glob.glob(os.path.join(ROSTEST, '*.test'))),
                         ids=os.path.basename)
def test_time_limit_is_only_a_backstop(path):
    root = ET.parse(path).getroot()
    found = limits(root)
    assert found or list(root.iter('include')), '%s has no <test> and includes none' % path
    for where, limit in found:
        assert limit is not None, '%s: %s has no time-limit (rostest gives 60 s)' % (path, where)
        assert float(limit) >= BACKSTOP_S, '%s: %s: time-limit %s < %s s' % (
            path, where, limit, BACKSTOP_S)
