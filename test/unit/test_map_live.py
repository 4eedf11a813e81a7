"""The live map scorer's state (maps.live.LiveMap) against the offline path
(maps.sources.accumulate + GroundTruthIndex) on constructed clouds with known answers."""

import threading

import numpy as np
import pytest

from subt_scoring.core.cloud import Cloud
from subt_scoring.maps.live import LiveMap
from subt_scoring.maps.metrics import GroundTruthIndex
from subt_scoring.maps.sources import Placement, accumulate


def grid(nx, ny, step=0.5, z=0.0):
    x, y = np.meshgrid(np.arange(nx) * step, np.arange(ny) * step, indexing='ij')
    return np.stack([x.ravel(), y.ravel(), np.full(x.size, z)], axis=1)


GT = grid(40, 10)                                 # 400 surveyed points, 0.5 m apart
T_DARPA_MAP = np.eye(4)
T_DARPA_MAP[:3, 3] = (10.0, -4.0, 2.0)            # map = darpa shifted


def to_map(points_darpa):
    return points_darpa - T_DARPA_MAP[:3, 3]


def index():
    return GroundTruthIndex(GT, voxel=0.05)


def test_nothing_before_an_alignment_and_a_message():
    live = LiveMap(index(), 1.0, 0.05)
    assert live.compare() is None and not live.due
    live.add(to_map(GT[:100]), 5)
    assert live.compare() is None and not live.due     # no alignment yet
    live.set_alignment(T_DARPA_MAP)
    assert live.due
    c = live.compare()
    # the first 100 points are x 0..4.5 m (rows of 10): every surveyed point within 1 m of
    # them is in the first 12 columns of the grid
    assert c.metrics.coverage == pytest.approx(100.0 * 120 / 400)
    assert c.metrics.deviation == 0.0
    assert not live.due


@pytest.mark.parametrize('final_first', [True, False])
def test_skipped_states_are_counted_and_the_final_is_every_message(final_first):
    live = LiveMap(index(), 1.0, 0.05, source='/map (accumulated)')
    live.set_alignment(T_DARPA_MAP, final=final_first)
    chunks = [to_map(GT[i:i + 40]) for i in range(0, 400, 40)]
    live.add(chunks[0], 1)
    live.compare()
    for k, chunk in enumerate(chunks[1:], start=2):
        live.add(chunk, k)                               # 9 states, compared once at the end
    ghosts = to_map(GT[:5] + (0.0, 0.0, 3.0))            # 3 m above the survey
    live.add(ghosts, 20)
    live.set_alignment(T_DARPA_MAP, final=True)          # (no change of T: nothing due)
    final = live.compare()
    assert live.counts() == (11, 2, 9)                   # taken, compared, skipped
    assert final.metrics.coverage == 100.0
    assert final.metrics.deviation == pytest.approx(100.0 * 5 / 405)
    assert live.newest_ns == 20
    # the same messages offline give the same numbers
    clouds = [Cloud(c, 'map', k) for k, c in enumerate(chunks + [ghosts])]
    built = accumulate(clouds, Placement(T_DARPA_MAP), 0.05, 'test')
    offline = index().compare(built.cloud.points, 1.0)
    assert offline.metrics.to_json()['coverage'] == final.metrics.to_json()['coverage']
    assert offline.metrics.to_json()['deviation'] == final.metrics.to_json()['deviation']
    assert offline.metrics.points == final.metrics.points
    np.testing.assert_array_equal(offline.map_points, final.map_points)
    assert not live.thinned


def test_kept_points_are_thinned_past_the_limit_and_said():
    live = LiveMap(index(), 1.0, 0.05, keep_limit=50)
    live.set_alignment(T_DARPA_MAP)
    for i in range(0, 400, 40):
        live.add(to_map(GT[i:i + 40]), i)
    assert live.thinned
    live.set_alignment(T_DARPA_MAP, final=True)
    c = live.compare()
    assert c.metrics.points == 400 and c.metrics.coverage == 100.0
    live.set_alignment(T_DARPA_MAP @ np.diag([1.0, 1.0, 1.0, 1.0]) + 0.0, final=True)
    assert live.final


def test_last_mode_keeps_only_the_newest_message():
    live = LiveMap(index(), 1.0, 0.05, last=True)
    live.set_alignment(T_DARPA_MAP)
    live.add(to_map(GT), 1)
    live.add(to_map(GT[:40]), 2)                        # the whole map is now the first 4 columns
    c = live.compare()
    assert c.metrics.points == 40
    assert c.metrics.coverage == pytest.approx(100.0 * 60 / 400)


def test_a_refined_alignment_rescores_the_same_map():
    live = LiveMap(index(), 1.0, 0.05)
    shifted = T_DARPA_MAP.copy()
    shifted[2, 3] += 5.0                                 # 5 m too high: everything deviates
    live.set_alignment(shifted)
    live.add(to_map(GT), 1)
    assert live.compare().metrics.deviation == 100.0
    live.set_alignment(shifted)                          # the same again: nothing due
    assert not live.due
    live.set_alignment(T_DARPA_MAP, final=True)
    assert live.due
    assert live.compare().metrics.deviation == 0.0
    live.set_alignment(shifted)                          # final: no later change is taken
    assert not live.due
    assert live.counts() == (1, 2, 0)


def test_messages_while_comparing_are_never_lost():
    live = LiveMap(index(), 1.0, 0.05)
    live.set_alignment(T_DARPA_MAP)
    stop = threading.Event()

    def compare_all_the_time():
        while not stop.is_set():
            live.compare()
    worker = threading.Thread(target=compare_all_the_time)
    worker.start()
    import time
    for i in range(400):
        live.add(to_map(GT[i:i + 1]), i)
        if i % 100 == 99:  # let a comparison happen in the middle of the messages
            scored, deadline = live.counts()[1], time.time() + 10.0
            while live.counts()[1] == scored and time.time() < deadline:
                time.sleep(0.001)
    stop.set()
    worker.join()
    final = live.compare()
    assert final.metrics.points == 400 and final.metrics.coverage == 100.0
    updates, scored, skipped = live.counts()
    assert updates == 400 and scored >= 2


def test_placement_rules():
    p = Placement(None, 'map', None, 'holding 2 of the 3 fiducials needed')
    np.testing.assert_array_equal(p.to_darpa('darpa', 0)[0], np.eye(4))
    T, why = p.to_darpa('map', 0)
    assert T is None and 'holding 2 of the 3' in why
    p = Placement(T_DARPA_MAP, 'map')
    np.testing.assert_array_equal(p.to_darpa('/darpa', 0)[0], np.eye(4))
    np.testing.assert_array_equal(p.to_darpa('map', 0)[0], T_DARPA_MAP)
    T, why = p.to_darpa('chinook/base', 0)
    assert T is None and 'no TF was given' in why
    T, why = p.to_darpa('', 0)
    assert T is None and 'no frame' in why
    T_map_lidar = np.eye(4)
    T_map_lidar[0, 3] = 2.0
    looked = Placement(T_DARPA_MAP, 'map', lambda frame, stamp: (
        (T_map_lidar, '') if stamp == 1 else (None, 'extrapolation\nmore')))
    np.testing.assert_array_equal(looked.to_darpa('lidar', 1)[0], T_DARPA_MAP @ T_map_lidar)
    T, why = looked.to_darpa('lidar', 7)
    assert T is None and why.endswith('extrapolation')


def test_clouds_that_cannot_be_placed_are_counted_per_cause():
    clouds = [Cloud(GT[:10], 'map', 1), Cloud(GT[:10], 'lidar', 2), Cloud(GT[:10], 'lidar', 3),
              Cloud(GT[10:20], 'map', 4)]
    built = accumulate(clouds, Placement(T_DARPA_MAP, 'map'), 0.05, 'test')
    assert built.messages == 4 and built.used == 2
    assert len(built.skipped) == 1 and list(built.skipped.values()) == [2]
    line, = built.skipped_lines()
    assert line.startswith('2 of 4 clouds left out (first at t=0.000000002)')
    np.testing.assert_allclose(np.sort(built.cloud.points, axis=0),
                               np.sort(GT[:20] + T_DARPA_MAP[:3, 3], axis=0))


# ---------------------------------------------------------------- messages already in darpa

def test_placement_of_a_frame():
    from subt_scoring.maps.live import AS_IT_IS, BY_TF, LEFT_OUT, placement
    assert placement('darpa', 'map') == (AS_IT_IS, '')
    assert placement('/darpa', 'map') == (AS_IT_IS, '')
    assert placement('map', 'map') == (BY_TF, '')
    assert placement('chinook/base', 'map')[0] == BY_TF
    how, why = placement('map', 'map', aligner=False)
    assert how == LEFT_OUT and 'it is in map, not in darpa' in why and '~alignment_topic' in why
    assert placement('darpa', 'map', aligner=False) == (AS_IT_IS, '')
    assert placement('', 'map')[0] == LEFT_OUT


def test_darpa_messages_need_no_alignment_and_no_aligner():
    """SubT Challenge data: every message in darpa. With no aligner (`given`) the map is
    final from the start; with one that never aligns, darpa messages are compared all the
    same. Both give the numbers counted by hand on the grid."""
    for given in (True, False):
        live = LiveMap(index(), 1.0, 0.05, given=given)
        assert live.final == given
        live.add(GT[:100], 1, in_darpa=True)
        assert live.due
        c = live.compare()
        assert c.metrics.coverage == pytest.approx(100.0 * 120 / 400)
        live.add(GT[100:] + (0.0, 0.0, 3.0), 2, in_darpa=True)   # 3 m above: all deviation
        live.finish()
        c = live.compare()
        assert c.metrics.coverage == pytest.approx(100.0 * 120 / 400)
        assert c.metrics.deviation == pytest.approx(100.0 * 300 / 400)
        assert live.alignment_given and live.final and live.in_darpa == 2
    with pytest.raises(ValueError, match='darpa only'):
        LiveMap(index(), 1.0, 0.05, given=True).add(GT[:3], 1)


def test_darpa_and_map_frame_messages_together():
    """A darpa message is taken as it is, a map-frame one needs the alignment: nothing is
    compared before it, and the final map is both, once."""
    live = LiveMap(index(), 1.0, 0.05)
    live.add(GT[:200], 1, in_darpa=True)
    live.add(to_map(GT[200:]), 2)
    assert not live.due and live.compare() is None        # the map-frame half waits
    live.set_alignment(T_DARPA_MAP)
    assert live.compare().metrics.coverage == pytest.approx(100.0)
    live.finish()
    final = live.compare()
    assert final.metrics.coverage == pytest.approx(100.0) and final.metrics.points == 400
    assert not live.alignment_given


def test_without_an_alignment_a_map_frame_message_leaves_no_numbers():
    live = LiveMap(index(), 1.0, 0.05)
    live.add(GT[:200], 1, in_darpa=True)
    live.add(to_map(GT[200:]), 2)
    live.finish()
    assert live.compare() is None and not live.final
