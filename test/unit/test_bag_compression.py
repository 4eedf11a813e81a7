"""ROS 1 bag chunks: none, bz2 (libbz2) and lz4 (liblz4's frame API) are read, the same
transforms from each; any other compression, and an lz4 frame liblz4 cannot decode,
end `subt_score` with one line that says what was found."""

import os
import subprocess
import sys

import pytest
import rosbag

from subt_scoring.offline.tf_source import read_bags

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BAG = os.path.join(REPO, 'artifacts', 'sample_sr.bag')
LZ4_MAGIC = bytes([0x04, 0x22, 0x4d, 0x18])  # an LZ4 frame's first bytes (little endian 0x184D2204)

pytestmark = pytest.mark.skipif(not os.path.exists(BAG), reason='the sample bag is made by make bags')


@pytest.fixture(scope='module')
def tf_bags(tmp_path_factory):
    """The sample run's TF, rewritten by rosbag with each compression: {name: path}."""
    out = {}
    work = tmp_path_factory.mktemp('compression')
    with rosbag.Bag(BAG) as src:
        messages = list(src.read_messages(topics=['/tf', '/tf_static']))
    for compression in ('none', 'bz2', 'lz4'):
        path = str(work / ('tf_%s.bag' % compression))
        with rosbag.Bag(path, 'w', compression=compression, chunk_threshold=64 * 1024) as dst:
            for topic, msg, t in messages:
                dst.write(topic, msg, t)
        out[compression] = path
    return out


def score(bag):
    return subprocess.run(
        [sys.executable, os.path.join(REPO, 'scripts', 'subt_score'), 'score', '--bag', bag,
         '--ground-truth', os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt'),
         '--fiducials', os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt'),
         '--artifacts', BAG + '.artifacts'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=300)


def one_line(p):
    assert p.returncode == 1 and 'Traceback' not in p.stderr, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    return lines[0]


def test_every_compression_gives_the_same_transforms(tf_bags):
    plain = read_bags([tf_bags['none']])
    for compression in ('bz2', 'lz4'):
        with open(tf_bags[compression], 'rb') as f:
            assert (f.read().count(LZ4_MAGIC) > 1) == (compression == 'lz4')
        packed = read_bags([tf_bags[compression]])
        assert packed.transforms == plain.transforms > 10000
        a, b = plain.lookup('chinook/odom'), packed.lookup('chinook/odom')
        for stamp in range(plain.first_ns, plain.last_ns, (plain.last_ns - plain.first_ns) // 97):
            Ta, ea = a('chinook/base', stamp)
            Tb, eb = b('chinook/base', stamp)
            assert ea == eb and (Ta is None) == (Tb is None)
            assert Ta is None or (Ta == Tb).all()


def test_another_compression_is_one_line_naming_it(tf_bags, tmp_path):
    with open(tf_bags['none'], 'rb') as f:
        data = f.read()
    assert data.count(b'compression=none') > 2
    zstd = tmp_path / 'zstd.bag'
    zstd.write_bytes(data.replace(b'compression=none', b'compression=zstd'))
    line = one_line(score(str(zstd)))
    assert line.startswith('subt_score: %s: ' % zstd), line
    assert 'chunks compressed none, bz2 or lz4' in line and "compressed 'zstd' at byte " in line


def test_an_lz4_frame_liblz4_cannot_read_is_one_line_with_its_error(tf_bags, tmp_path):
    data = bytearray(open(tf_bags['lz4'], 'rb').read())
    at = data.find(LZ4_MAGIC)
    data[at + 1] ^= 0xff  # no longer an LZ4 frame's magic number
    bad = tmp_path / 'bad_lz4.bag'
    bad.write_bytes(bytes(data))
    line = one_line(score(str(bad)))
    assert line.startswith('subt_score: %s: ' % bad), line
    assert 'a lz4 chunk that does not decompress' in line and '(lz4: ERROR_frameType_unknown)' in line
