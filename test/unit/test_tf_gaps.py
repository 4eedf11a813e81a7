"""TF gaps (subt_scoring.core.tf_gaps): lookups across a gap wider than max_tf_gap are refused."""

import numpy as np

from subt_scoring.core.tf_gaps import TfGaps, gap_checked

S = 1000000000
T0 = 1500000000 * S


def tree():
    """map -> odom every 1 s (slow SLAM), odom -> base at 10 Hz with a hole of 6 s
    between t=10 s and t=16 s, base -> camera static."""
    g = TfGaps()
    for k in range(0, 31):
        g.add('map', 'odom', T0 + k * S)
    for k in range(0, 301):
        if not 100 < k < 160:
            g.add('/odom', 'base', T0 + k * S // 10)  # a leading slash is tf2's business
    g.add('base', 'camera', 0, static=True)
    return g


def test_the_widest_gap_of_the_chain_is_found():
    g = tree()
    gap, parent, child, before, after = g.widest_gap('map', 'camera', T0 + 12 * S)
    assert (parent, child, before, after) == ('odom', 'base', T0 + 10 * S, T0 + 16 * S)
    assert gap == 6 * S
    # away from the hole the slow map -> odom is the widest: 1 s
    assert g.widest_gap('map', 'camera', T0 + 5 * S + S // 20)[:3] == (S, 'map', 'odom')


def test_a_stamp_on_a_sample_or_outside_them_has_no_gap():
    g = tree()
    assert g.widest_gap('odom', 'base', T0 + 10 * S) is None          # on a sample
    assert g.widest_gap('odom', 'base', T0 - S) is None               # before all: tf2 refuses
    assert g.widest_gap('odom', 'base', T0 + 31 * S) is None          # after all
    assert g.widest_gap('odom', 'nowhere', T0 + 12 * S) is None       # no common frame
    assert g.widest_gap('base', 'camera', T0 + 12 * S) is None        # static only


def test_check_names_the_transform_and_the_gap():
    g = tree()
    reason = g.check('map', 'camera', T0 + 12 * S, 2 * S)
    assert reason.startswith('TF gap: base in odom has no transform between t=1500000010')
    assert '6.00 s apart, more than max_tf_gap 2.00 s' in reason
    assert g.check('map', 'camera', T0 + 12 * S, 6 * S) == ''        # exactly the limit passes
    assert g.check('map', 'camera', T0 + 20 * S + S // 20, 2 * S) == ''


def test_the_target_side_of_the_chain_counts_too():
    g = tree()
    g.add('odom', 'other', T0)
    g.add('odom', 'other', T0 + 20 * S)
    assert g.widest_gap('other', 'camera', T0 + 5 * S + S // 20)[:3] == (20 * S, 'odom', 'other')


def test_out_of_order_and_repeated_stamps():
    g = TfGaps()
    for k in (5, 1, 3, 3, 9, 7, 1):
        g.add('a', 'b', T0 + k * S)
    assert g.widest_gap('a', 'b', T0 + 4 * S)[3:] == (T0 + 3 * S, T0 + 5 * S)
    h = TfGaps()
    h.add_many('a', 'b', [T0 + k * S for k in (9, 1, 7, 3, 5, 5)])
    assert h.widest_gap('a', 'b', T0 + 8 * S)[3:] == (T0 + 7 * S, T0 + 9 * S)


def test_a_loop_in_the_tree_ends_the_walk():
    g = TfGaps()
    g.add('a', 'b', T0)
    g.add('b', 'a', T0)
    assert g.widest_gap('a', 'c', T0) is None


def test_gap_checked_lookup():
    g = tree()
    calls = []

    def lookup(frame, stamp_ns):
        calls.append((frame, stamp_ns))
        if stamp_ns > T0 + 30 * S:
            return None, 'extrapolation'
        return np.eye(4), ''
    checked = gap_checked(lookup, g, 'map', 2.0)
    T, reason = checked('camera', T0 + 12 * S)
    assert T is None and reason.startswith('TF gap: base in odom')
    T, reason = checked('camera', T0 + 5 * S)
    assert T is not None and reason == ''
    assert checked('camera', T0 + 40 * S) == (None, 'extrapolation')  # tf2's reason first
    assert gap_checked(lookup, g, 'map', 0.0) is lookup               # 0: no check
