"""The coding page's HTTP server, with a fake frame source (no roscore, no camera)."""

import http.client
import http.cookies
import json
import os
import socket
import urllib.parse

import numpy as np
import pytest

from subt_scoring.coding.server import CodingServer, Frame, FrameStore
from subt_scoring.coding.session import CodingError, CodingSession
from subt_scoring.formats import CodedReport, ObjectClass, read_coded_artifacts

CLASSES = [ObjectClass('survivor', (230, 25, 75)), ObjectClass('drill', (0, 130, 200))]
CAMERA = 'cam_optical'


class FakeCamera:
    """A backend like the node's: frames with a depth image, pause flag, click coding."""

    def __init__(self, output, width=64, height=48):
        self.session = CodingSession(CLASSES, output)
        self.frames = FrameStore(capacity=3)
        self.paused = True
        self.pause_calls = []
        self.size = (width, height)

    def add_frame(self, stamp_s, depth_value=2.0):
        w, h = self.size
        image = np.zeros((h, w, 3), np.uint8)
        depth = np.full((h, w), depth_value, np.float32)
        depth[:, :8] = np.nan  # a strip with no depth
        corners = [(10, 10), (20, 10), (20, 20), (10, 20)]
        return self.frames.add(Frame(int(stamp_s * 1e9), CAMERA, image, [(5, corners)], depth=depth))

    def click(self, frame, u, v):
        z = float(frame.depth[int(v), int(u)])
        if not np.isfinite(z):
            raise CodingError('no depth at (%d, %d)' % (u, v))
        p = (0.01 * u, 0.01 * v, z)
        return self.session.code(CodedReport(self.session.selected_label(), frame.stamp_ns,
                                             u, v, CAMERA, p, 'base', (z, -p[0], -p[1])))

    def set_paused(self, paused):
        self.pause_calls.append(paused)
        self.paused = paused

    def status(self):
        return {'paused': self.paused}


@pytest.fixture
def served(tmp_path):
    cam = FakeCamera(tmp_path / 'out.artifacts')
    server = CodingServer(cam, bind='127.0.0.1', port=0).start()
    yield cam, server
    server.stop()


def request(server, method, path, body=None, raw=None, headers=None, token=True):
    """A request as a script sends it: the token as a header, JSON bodies as JSON."""
    conn = http.client.HTTPConnection('127.0.0.1', server.port, timeout=5)
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    sent = {'X-Coding-Token': server.token} if token else {}
    if method == 'POST':
        sent['Content-Type'] = 'application/json'
    sent.update(headers or {})
    conn.request(method, path, body=data, headers={k: v for k, v in sent.items() if v is not None})
    r = conn.getresponse()
    payload = r.read()
    conn.close()
    ctype = r.getheader('Content-Type', '')
    return r.status, (json.loads(payload) if ctype.startswith('application/json') else payload)


def test_page_state_and_image(served):
    cam, server = served
    status, page = request(server, 'GET', '/')
    assert status == 200 and b'<html' in page
    assert b'http://' not in page and b'https://' not in page  # no external assets
    status, _ = request(server, 'GET', '/image.jpg')
    assert status == 404  # no frame yet
    seq = cam.add_frame(10.5)
    status, jpeg = request(server, 'GET', '/image.jpg?seq=%d' % seq)
    assert status == 200 and jpeg[:2] == b'\xff\xd8'
    status, state = request(server, 'GET', '/state')
    assert status == 200 and state['paused'] is True
    assert state['frames']['newest']['time'] == '10.500000'
    assert state['frames']['newest']['tags'] == [5] and state['frames']['newest']['depth']
    assert [c['label'] for c in state['classes']] == ['survivor', 'drill']


def test_the_jpeg_outlines_the_tags(served):
    cam, server = served
    cam.add_frame(1.0)
    import cv2
    _, jpeg = request(server, 'GET', '/image.jpg')
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert img[10, 15, 1] > 150 and img[10, 15, 2] < 100  # green on the tag's edge
    assert img[40, 40].max() < 40                          # black elsewhere


def test_select_click_and_undo_write_the_file(served):
    cam, server = served
    seq = cam.add_frame(12.25)
    assert request(server, 'POST', '/select', {'label': 'drill'})[0] == 200
    status, answer = request(server, 'POST', '/click', {'u': 30, 'v': 20, 'seq': seq})
    assert status == 200, answer
    assert answer['report']['line'].startswith('drill 12.250000 30 20 cam_optical')
    request(server, 'POST', '/select', {'label': 'survivor'})
    assert request(server, 'POST', '/click', {'u': 40.5, 'v': 10})[0] == 200  # newest frame
    got = read_coded_artifacts(cam.session.output)
    assert [(r.label, r.u, r.v) for r in got] == [('drill', 30, 20), ('survivor', 40.5, 10)]
    status, answer = request(server, 'POST', '/undo', {})
    assert status == 200 and answer['removed']['label'] == 'survivor'
    assert [r.label for r in read_coded_artifacts(cam.session.output)] == ['drill']
    status, state = request(server, 'GET', '/state')
    assert [a['label'] for a in state['artifacts']] == ['drill']


def test_pause_and_resume_reach_the_backend(served):
    cam, server = served
    assert request(server, 'POST', '/resume', {})[0] == 200
    assert request(server, 'POST', '/pause', raw=b'')[0] == 200  # an empty body is {}
    assert cam.pause_calls == [False, True]


@pytest.mark.parametrize('path,body', [
    ('/select', {'label': 'toaster'}),                 # unknown class
    ('/select', {'label': 3}),
    ('/select', {}),                                   # missing field
    ('/select', {'label': 'drill', 'extra': 1}),       # unknown field
    ('/click', {'u': 64, 'v': 10}),                    # outside a 64x48 image
    ('/click', {'u': 10, 'v': 48}),
    ('/click', {'u': -1, 'v': 10}),
    ('/click', {'u': 'ten', 'v': 10}),
    ('/click', {'u': True, 'v': 10}),
    ('/click', {'u': 10}),
    ('/click', {'u': 10, 'v': 10, 'seq': 'x'}),
    ('/pause', {'paused': True}),
    ('/undo', {'all': True}),
])
def test_bad_requests_are_400_and_change_nothing(served, path, body):
    cam, server = served
    cam.add_frame(1.0)
    cam.session.select('survivor')
    request(server, 'POST', '/click', {'u': 30, 'v': 30})
    before = (open(cam.session.output).read(), cam.session.selected, list(cam.pause_calls))
    status, answer = request(server, 'POST', path, body)
    assert status == 400 and answer['error']
    assert (open(cam.session.output).read(), cam.session.selected, cam.pause_calls) == before


@pytest.mark.parametrize('raw', [b'{not json', b'[1, 2]', b'"label"', b'\xff\xfe', b'null'])
def test_malformed_bodies_are_400(served, raw):
    cam, server = served
    for path in ('/select', '/click', '/pause', '/undo'):
        status, answer = request(server, 'POST', path, raw=raw)
        assert status == 400, (path, raw)
        assert 'error' in answer
    assert cam.pause_calls == [] and cam.session.selected is None


def test_oversized_body_is_400(served):
    _, server = served
    status, _ = request(server, 'POST', '/select', raw=b'{"label": "' + b'x' * 70000 + b'"}')
    assert status == 400


def test_refusals_are_409_with_the_reason(served):
    cam, server = served
    status, answer = request(server, 'POST', '/click', {'u': 1, 'v': 1})
    assert status == 409 and 'no camera frame' in answer['error']
    cam.add_frame(1.0)
    status, answer = request(server, 'POST', '/click', {'u': 30, 'v': 10})
    assert status == 409 and 'select a class' in answer['error']
    cam.session.select('drill')
    status, answer = request(server, 'POST', '/click', {'u': 3, 'v': 10})  # the NaN strip
    assert status == 409 and 'no depth' in answer['error']
    status, answer = request(server, 'POST', '/undo', {})
    assert status == 409 and 'nothing to undo' in answer['error']
    for t in (2.0, 3.0, 4.0):
        cam.add_frame(t)  # the store holds 3: frame 1 is gone
    status, answer = request(server, 'POST', '/click', {'u': 30, 'v': 10, 'seq': 1})
    assert status == 409 and 'no longer held' in answer['error']
    assert not os.path.exists(cam.session.output)


@pytest.mark.parametrize('path', [
    '/index.htm', '/state/', '/image.png', '/favicon.ico', '/../../etc/passwd',
    '/%2e%2e/%2e%2e/etc/passwd', '/..%2f..%2fetc%2fpasswd', '//etc/passwd',
    '/static/../state', '/src/subt_scoring/coding/page.py', '/config/object_classes.txt'])
def test_other_paths_are_404(served, path):
    _, server = served
    status, body = request(server, 'GET', path)
    assert status == 404, path
    assert b'root:' not in json.dumps(body).encode()
    assert request(server, 'POST', path, {})[0] == 404


def test_get_on_a_post_endpoint_is_405(served):
    _, server = served
    assert request(server, 'GET', '/undo')[0] == 405
    assert request(server, 'GET', '/image.jpg?seq=abc')[0] == 400


# -- only the page itself can drive the session ----------------------------------------

def coded_file(served):
    """A session with one coded line on disk; returns the file's bytes."""
    cam, server = served
    cam.add_frame(1.0)
    assert request(server, 'POST', '/select', {'label': 'survivor'})[0] == 200
    assert request(server, 'POST', '/click', {'u': 30, 'v': 30})[0] == 200
    with open(cam.session.output, 'rb') as f:
        return f.read()


def test_the_printed_url_opens_the_page_and_its_cookie_drives_it(served):
    cam, server = served
    url = urllib.parse.urlsplit(server.url)
    assert url.hostname == '127.0.0.1' and url.port == server.port
    assert urllib.parse.parse_qs(url.query) == {'token': [server.token]}
    conn = http.client.HTTPConnection('127.0.0.1', server.port, timeout=5)
    conn.request('GET', url.path + '?' + url.query)
    r = conn.getresponse()
    assert r.status == 200 and b'<html' in r.read()
    cookie = http.cookies.SimpleCookie(r.getheader('Set-Cookie'))
    morsel = cookie['subt_coding_%d' % server.port]
    assert morsel.value == server.token and morsel['httponly'] and morsel['samesite'] == 'Strict'
    conn.close()
    jar = {'Cookie': 'other=1; subt_coding_%d=%s' % (server.port, server.token),
           'Origin': 'http://127.0.0.1:%d' % server.port}
    cam.add_frame(2.0)
    assert request(server, 'GET', '/state', headers=jar, token=False)[0] == 200
    assert request(server, 'POST', '/select', {'label': 'drill'}, headers=jar, token=False)[0] == 200
    assert request(server, 'POST', '/click', {'u': 30, 'v': 30}, headers=jar, token=False)[0] == 200
    assert [r.label for r in read_coded_artifacts(cam.session.output)] == ['drill']


@pytest.mark.parametrize('path', ['/', '/?token=', '/?token=not-it', '/index.html'])
def test_the_page_without_the_token_is_403(served, path):
    _, server = served
    status, body = request(server, 'GET', path, token=False)
    assert status == 403 and b'printed' in body


def test_tokens_are_random():
    a, b = CodingServer(None, port=0), CodingServer(None, port=0)
    try:
        assert a.token != b.token and len(a.token) >= 43
    finally:
        a.httpd.server_close()
        b.httpd.server_close()


EVIL = 'http://evil.example'


def refusals(port):
    """(method, path, body, headers, token) a page of another origin (or a rebinding DNS
    name) can send; every one must be 403 and change nothing."""
    own = 'http://127.0.0.1:%d' % port
    label = {'label': 'drill'}
    return [
        # no CORS preflight needed: a text/plain POST from any page (measured: was 200)
        ('POST', '/select', label, {'Content-Type': 'text/plain', 'Origin': EVIL}, True),
        ('POST', '/click', {'u': 40, 'v': 30}, {'Content-Type': 'text/plain', 'Origin': EVIL}, True),
        ('POST', '/undo', {}, {'Content-Type': 'text/plain', 'Origin': EVIL}, True),
        ('POST', '/undo', {}, {'Content-Type': 'text/plain'}, True),
        ('POST', '/undo', {}, {'Content-Type': None}, True),
        ('POST', '/undo', {}, {'Content-Type': 'application/x-www-form-urlencoded'}, True),
        ('POST', '/undo', {}, {'Content-Type': 'multipart/form-data; boundary=x'}, True),
        ('POST', '/undo', {}, {'Content-Type': 'application/jsonp'}, True),
        # JSON, but from another origin
        ('POST', '/undo', {}, {'Origin': EVIL}, True),
        ('POST', '/undo', {}, {'Origin': 'null'}, True),
        ('POST', '/pause', {}, {'Origin': 'http://localhost:%d' % port}, True),  # Host 127.0.0.1
        ('POST', '/undo', {}, {'Origin': own + '.evil.example'}, True),
        # without the token (a browser page of another origin does not have it)
        ('POST', '/undo', {}, {'Origin': own}, False),
        ('POST', '/undo', {}, {'X-Coding-Token': 'not-it'}, False),
        ('POST', '/undo?token=%s', {}, {}, False),           # the query opens the page only
        ('POST', '/select', label, {'Cookie': 'subt_coding_%d=not-it' % port}, False),
        ('POST', '/select', label, {'Cookie': 'subt_coding_%d=%%s' % (port + 1)}, False),
        # DNS rebinding: the right address under a foreign name
        ('POST', '/undo', {}, {'Host': 'evil.example:%d' % port}, True),
        ('POST', '/undo', {}, {'Host': '127.0.0.1:%d' % (port + 1)}, True),
        ('GET', '/state', None, {'Host': 'evil.example:%d' % port}, True),
        ('GET', '/state', None, {'Host': 'evil.example'}, True),
        ('GET', '/', None, {'Host': 'evil.example:%d' % port}, True),
        ('GET', '/state', None, {}, False),
        ('GET', '/image.jpg', None, {}, False),
    ]


@pytest.mark.parametrize('case', range(len(refusals(0))))
def test_refused_requests_are_403_and_leave_the_file_byte_for_byte(served, case):
    cam, server = served
    before = coded_file(served)
    method, path, body, headers, token = refusals(server.port)[case]
    headers = {k: (v % server.token if isinstance(v, str) and '%s' in v else v)
               for k, v in headers.items()}
    if '%s' in path:
        path = path % server.token
    status, answer = request(server, method, path, body, headers=headers, token=token)
    assert status == 403, (method, path, headers, answer)
    assert b'survivor' not in json.dumps(answer if isinstance(answer, dict) else
                                         answer.decode('utf-8', 'replace')).encode()
    with open(cam.session.output, 'rb') as f:
        assert f.read() == before
    assert cam.session.selected == 'survivor' and cam.pause_calls == []


@pytest.mark.parametrize('host', ['127.0.0.1:%d', 'localhost:%d', '[::1]:%d', 'LocalHost:%d'])
def test_the_server_answers_to_its_own_names(served, host):
    cam, server = served
    name = host % server.port
    status, _ = request(server, 'GET', '/state', headers={'Host': name})
    assert status == 200
    status, _ = request(server, 'POST', '/select', {'label': 'drill'},
                        headers={'Host': name, 'Origin': 'http://' + name.lower(),
                                 'Content-Type': 'application/json; charset=utf-8'})
    assert status == 200 and cam.session.selected == 'drill'


def test_host_names_follow_the_bind_address():
    hosts = CodingServer._host_names('192.0.2.7', 8088)
    assert '192.0.2.7:8088' in hosts and '127.0.0.1:8088' in hosts
    assert socket.gethostname().lower() + ':8088' not in hosts
    anywhere = CodingServer._host_names('0.0.0.0', 8088)
    assert socket.gethostname().lower() + ':8088' in anywhere and '0.0.0.0:8088' not in anywhere
    assert 'localhost' in CodingServer._host_names('127.0.0.1', 80)  # port 80 is left out
