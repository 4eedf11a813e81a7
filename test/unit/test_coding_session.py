"""CodingSession: selection, best fiducial sightings, the coded-artifacts file on disk."""

import os

import pytest

from subt_scoring.coding import session as session_module
from subt_scoring.coding.session import CodingError, CodingSession, fiducial_label
from subt_scoring.formats import CodedReport, ObjectClass, read_coded_artifacts, read_object_classes

CLASSES = [ObjectClass('survivor', (230, 25, 75)), ObjectClass('drill', (0, 130, 200)),
           ObjectClass('cell_phone', (145, 30, 180))]
CAMERA = 'chinook/multisense/left_camera_optical_frame'
CONFIG = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'object_classes.txt')


def report(label, t, u=10, v=20, p=(1.0, 2.0, 3.0)):
    return CodedReport(label, int(t * 1e9), u, v, CAMERA, p, 'chinook/base',
                       (p[2], -p[0], -p[1]))


def fiducial(tag, t, margin_unused=None):
    return report(fiducial_label(tag), t)


@pytest.fixture
def out(tmp_path):
    return tmp_path / 'run.bag.artifacts'


def test_shipped_object_classes_are_the_five_artifact_types_in_distinct_colours():
    classes = read_object_classes(CONFIG)
    assert [c.label for c in classes] == ['survivor', 'backpack', 'drill', 'fire_extinguisher',
                                          'cell_phone']
    assert len({c.rgb for c in classes}) == 5


def test_select_known_class_and_refuse_unknown(out):
    s = CodingSession(CLASSES, out)
    with pytest.raises(CodingError, match='select a class first'):
        s.selected_label()
    assert s.select('drill') == 'drill'
    with pytest.raises(CodingError, match='unknown class'):
        s.select('toaster')
    assert s.selected_label() == 'drill'  # the refused request changed nothing


def test_no_file_until_an_artifact_is_coded_and_fiducials_come_first(out):
    s = CodingSession(CLASSES, out)
    assert s.offer_fiducial(6, 50.0, fiducial(6, 100.5))
    assert s.offer_fiducial(5, 60.0, fiducial(5, 100.2))
    assert not out.exists()
    s.code(report('drill', 120.25, 300, 200))
    got = read_coded_artifacts(out)
    assert [r.label for r in got] == ['fiducial_5', 'fiducial_6', 'drill']
    assert got[2].stamp_ns == 120250000000 and (got[2].u, got[2].v) == (300, 200)


def test_only_a_better_margin_replaces_a_fiducial_and_rewrites_the_started_file(out):
    s = CodingSession(CLASSES, out)
    s.offer_fiducial(5, 60.0, fiducial(5, 100.0))
    s.code(report('survivor', 110.0))
    writes = s.writes
    assert not s.offer_fiducial(5, 59.0, fiducial(5, 101.0))
    assert s.writes == writes  # nothing changed, nothing written
    assert s.offer_fiducial(5, 70.0, fiducial(5, 102.0))
    assert s.offer_fiducial(7, 48.0, fiducial(7, 103.0))
    got = read_coded_artifacts(out)
    assert [(r.label, r.stamp_ns) for r in got] == [
        ('fiducial_5', 102000000000), ('fiducial_7', 103000000000), ('survivor', 110000000000)]
    assert not [n for n in os.listdir(out.parent) if '.tmp.' in n]


def test_artifacts_in_coding_order_and_undo_removes_only_the_last_artifact(out):
    s = CodingSession(CLASSES, out)
    s.offer_fiducial(4, 55.0, fiducial(4, 90.0))
    s.code(report('drill', 130.0))
    s.code(report('survivor', 120.0))  # coded later, earlier stamp: stays second
    s.code(report('cell_phone', 140.0))
    assert [r.label for r in read_coded_artifacts(out)] == ['fiducial_4', 'drill', 'survivor',
                                                            'cell_phone']
    assert s.undo().label == 'cell_phone'
    assert s.undo().label == 'survivor'
    assert [r.label for r in read_coded_artifacts(out)] == ['fiducial_4', 'drill']
    s.undo()
    with pytest.raises(CodingError, match='nothing to undo'):
        s.undo()
    assert [r.label for r in read_coded_artifacts(out)] == ['fiducial_4']


def test_finish_writes_the_fiducials_when_nothing_was_coded(out):
    s = CodingSession(CLASSES, out)
    s.finish()
    assert not out.exists()  # nothing at all to write
    s.offer_fiducial(5, 60.0, fiducial(5, 1.0))
    s.finish()
    assert [r.label for r in read_coded_artifacts(out)] == ['fiducial_5']


def test_a_coded_line_is_fsynced_before_code_returns(out, monkeypatch):
    """Record the file's bytes at every fsync: each line is durable when code() returns."""
    synced = []
    real_fsync = os.fsync

    def recording_fsync(fd):
        real_fsync(fd)
        path = os.readlink('/proc/self/fd/%d' % fd)
        if os.path.isfile(path):
            with open(path) as f:
                synced.append((os.path.basename(path), f.read()))
        else:
            synced.append((os.path.basename(path), None))  # the directory, after a rename

    monkeypatch.setattr(session_module.os, 'fsync', recording_fsync)
    s = CodingSession(CLASSES, out)
    s.offer_fiducial(5, 60.0, fiducial(5, 1.0))
    s.code(report('drill', 2.0))
    # first write: temp file with both lines fsynced, then renamed, then the directory
    assert '.tmp.' in synced[0][0] and synced[0][1].rstrip().split('\n')[-1].startswith('drill ')
    assert synced[1][1] is None
    synced.clear()
    s.code(report('survivor', 3.0))
    # later writes: an append to the file itself, fsynced, holding the new line
    assert len(synced) == 1
    name, text = synced[0]
    assert name == out.name and text.rstrip().split('\n')[-1].startswith('survivor 3.000000 ')
    synced.clear()
    s.undo()
    assert '.tmp.' in synced[0][0] and 'survivor' not in synced[0][1]
    assert synced[-1][1] is None and 'survivor' not in out.read_text()


def test_a_failed_write_keeps_the_session_as_the_file(out, tmp_path):
    s = CodingSession(CLASSES, tmp_path / 'no_such_dir' / 'x.artifacts')
    s.code(report('drill', 1.0))  # the directory is made
    blocked = CodingSession(CLASSES, tmp_path / 'file_not_dir' / 'x.artifacts')
    (tmp_path / 'file_not_dir').write_text('a file where a directory should be')
    with pytest.raises(CodingError, match='cannot write'):
        blocked.code(report('drill', 1.0))
    assert blocked.artifacts == [] and not blocked.started


def test_state_lists_classes_fiducials_and_artifacts(out):
    s = CodingSession(CLASSES, out)
    s.select('survivor')
    s.offer_fiducial(5, 60.0, fiducial(5, 1.0))
    s.code(report('survivor', 2.0))
    st = s.state()
    assert st['selected'] == 'survivor' and st['written']
    assert [c['label'] for c in st['classes']] == ['survivor', 'drill', 'cell_phone']
    assert st['fiducials'][0]['tag_id'] == 5 and st['fiducials'][0]['margin'] == 60.0
    assert st['artifacts'][0]['line'].startswith('survivor 2.000000 10 20 ' + CAMERA)


def test_fiducial_reports_must_carry_their_label(out):
    s = CodingSession(CLASSES, out)
    with pytest.raises(CodingError):
        s.offer_fiducial(5, 60.0, fiducial(6, 1.0))
    with pytest.raises(CodingError, match='unknown class'):
        s.code(report('fiducial_5', 1.0))


def test_a_stream_says_each_cause_once_and_shows_the_latest():
    from subt_scoring.coding.streams import StreamHealth
    s = StreamHealth('depth', '/cam/depth/image/compressedDepth', 'sensor_msgs/CompressedImage')
    assert s.state()['error'] is None
    said = [s.failed('the compressedDepth PNG does not decode') for _ in range(50)]
    assert said == [True] + [False] * 49                    # once, not per frame
    assert s.failed('the depth image is 512x272 but its camera_info says 1024x544')  # a new cause
    assert not s.failed('the compressedDepth PNG does not decode')
    state = s.state()
    assert (state['refused'], state['decoded']) == (52, 0)
    assert state['error'] == 'the compressedDepth PNG does not decode'
    assert s.ok() and not s.ok()                            # recovered: said once
    assert s.state()['error'] is None and s.state()['decoded'] == 2
    assert s.describe() == 'depth stream /cam/depth/image/compressedDepth (sensor_msgs/CompressedImage)'


def test_a_busy_worker_delays_frames_and_drops_only_past_the_bound():
    """The coding node's backlog: what is put comes out in order, however long the worker
    takes; past its byte bound the oldest go (never the newest), and the stream counts
    them, saying it once."""
    import threading
    from subt_scoring.coding.streams import Backlog, StreamHealth
    b = Backlog(max_bytes=100)
    assert [b.put(i, 10) for i in range(10)] == [[]] * 10         # 100 bytes: all kept
    assert b.put(10, 10) == [0] and b.put(11, 35) == [1, 2, 3, 4]  # the oldest go first
    assert b.put('huge', 500) == [5, 6, 7, 8, 9, 10, 11]           # never the one just put
    assert len(b) == 1 and b.get(0.0) == 'huge' and b.get(0.01) is None
    assert not b.wait_empty(0.01)                                  # taken, not yet done
    b.done()
    assert b.wait_empty(0.0)
    got = []

    def worker():
        while len(got) < 5:
            item = b.get(1.0)
            if item is not None:
                threading.Event().wait(0.02)    # a slow decode
                got.append(item)
                b.done()
    t = threading.Thread(target=worker)
    t.start()
    for i in range(5):
        assert b.put(i, 1) == []
    assert b.wait_empty(10.0)
    t.join()
    assert got == [0, 1, 2, 3, 4]
    s = StreamHealth('colour', '/cam/image/compressed', 'sensor_msgs/CompressedImage')
    assert s.dropped(4) and not s.dropped()
    assert s.state()['dropped'] == 5 and s.state()['error'] is None
