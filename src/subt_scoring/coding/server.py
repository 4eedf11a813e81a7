"""The coding page's HTTP server (standard library `http.server`, one thread a request).

It serves only its own paths; everything else is 404, path traversal included (no
file is ever opened from a request path):

  GET  /?token=T (or /index.html?token=T)  the page (page.PAGE_HTML); sets the cookie
  GET  /image.jpg[?seq=N]    a held frame (default: the newest) as JPEG, tags outlined
  GET  /state                JSON: the session's state, playback, the frames held
  POST /select   {"label": "drill"}            select the class clicks code
  POST /click    {"u": 360, "v": 302, "seq": N} code the selected class at that pixel
                                                of frame N (default: the newest)
  POST /pause    {}                             pause the bag
  POST /resume   {}                             resume it
  POST /undo     {}                             remove the last artifact line

Only the page itself can drive the session (another page open in the same browser must
not: a cross-origin `text/plain` POST needs no CORS preflight, and DNS rebinding lets a
foreign page read a local server under its own host name):
- the Host header must name this server: 127.0.0.1, localhost or [::1] (or the bind
  address asked for; the machine's host names when bound to all interfaces) with its
  port, else 403;
- every request carries the token made at start (`secrets`, 256 bits), which the printed
  URL holds (`/?token=...`): opening that URL sets it as an HttpOnly, SameSite=Strict
  cookie named for the port, which the page's own requests then carry; scripts may send
  it as the `X-Coding-Token` header instead. Without it: 403;
- a POST needs `Content-Type: application/json` and, when the request has an Origin
  header, the server's own origin (`http://` + its Host), else 403.
A refused request changes nothing.

Bodies are JSON objects. A malformed body, an unknown class, a pixel outside the
image or an unknown field is HTTP 400 `{"error": ...}` and changes nothing; a
request the node refuses (no depth at the pixel, no class selected, the frame no
longer held, no TF at the frame's stamp) is 409 with the reason. Successful POSTs
answer 200 with JSON.

The server knows nothing of ROS: a *backend* object does the work (the node, or a
fake in the unit tests). It must have
  session                    a `CodingSession`
  frames                     a `FrameStore`
  click(frame, u, v)         -> CodedReport; raises CodingError to refuse
  set_paused(paused)         raises CodingError if the player cannot be reached
  status()                   -> dict merged into /state (e.g. {"paused": bool})
"""

import hmac
import json
import logging
import math
import secrets
import socket
import threading
from collections import OrderedDict
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

from ..formats import format_coded_report, format_stamp
from .page import PAGE_HTML
from .session import CodingError

log = logging.getLogger(__name__)

MAX_BODY = 64 * 1024
OUTLINE_BGR = (0, 255, 0)


class BadRequest(Exception):
    """An HTTP 400: the request itself is wrong."""


class Forbidden(Exception):
    """An HTTP 403: the request does not come from the page itself."""


TOKEN_HEADER = 'X-Coding-Token'
LOOPBACK_NAMES = ('127.0.0.1', 'localhost', '[::1]')
WILDCARD_BINDS = ('', '0.0.0.0', '::')


class Frame:
    """One camera frame as the page shows it.

    `image` is a BGR (or grey) uint8 array; `outlines` a list of (tag id, 4x2 corner
    pixels) drawn on the JPEG; `depth` the depth image matched to it, or None (the page
    shows which frames have one; it may be attached after the frame is held);
    `payload` whatever else the backend needs to code a click on this frame.
    """

    def __init__(self, stamp_ns, frame_id, image, outlines=(), depth=None, payload=None,
                 seq=None):
        self.stamp_ns = int(stamp_ns)
        self.frame_id = frame_id
        self.image = image
        self.height, self.width = image.shape[:2]
        self.outlines = list(outlines)
        self.depth = depth
        self.payload = payload
        self.seq = seq
        self._jpeg = None
        self._lock = threading.Lock()

    def jpeg(self, quality=85):
        """The frame as JPEG with its tags outlined (encoded once, on first request)."""
        with self._lock:
            if self._jpeg is None:
                import cv2
                import numpy as np
                img = self.image
                if img.ndim == 2:
                    img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
                else:
                    img = img.copy()
                for tag_id, corners in self.outlines:
                    pts = np.round(np.asarray(corners, dtype=float)).astype(np.int32)
                    cv2.polylines(img, [pts.reshape(-1, 1, 2)], True, OUTLINE_BGR, 2)
                    x, y = pts.min(axis=0)
                    cv2.putText(img, 'tag %d' % tag_id, (int(x), max(12, int(y) - 4)),
                                cv2.FONT_HERSHEY_SIMPLEX, 0.5, OUTLINE_BGR, 1, cv2.LINE_AA)
                ok, buf = cv2.imencode('.jpg', img, [cv2.IMWRITE_JPEG_QUALITY, quality])
                if not ok:
                    raise CodingError('cannot encode frame %s as JPEG' % self.seq)
                self._jpeg = buf.tobytes()
            return self._jpeg

    def describe(self):
        return {'seq': self.seq, 'time': format_stamp(self.stamp_ns), 'stamp_ns': self.stamp_ns,
                'width': self.width, 'height': self.height, 'frame_id': self.frame_id,
                'tags': [int(t) for t, _ in self.outlines], 'depth': self.depth is not None}


class FrameStore:
    """The newest `capacity` frames, by sequence number (thread-safe)."""

    def __init__(self, capacity=60):
        if capacity < 1:
            raise ValueError('a FrameStore holds at least one frame')
        self.capacity = capacity
        self._frames = OrderedDict()
        self._next = 1
        self._lock = threading.Lock()

    def add(self, frame: Frame):
        with self._lock:
            frame.seq = self._next
            self._next += 1
            self._frames[frame.seq] = frame
            while len(self._frames) > self.capacity:
                self._frames.popitem(last=False)
            return frame.seq

    def get(self, seq=None):
        """Frame `seq`, the newest if None; None if not held (or no frame yet)."""
        with self._lock:
            if seq is None:
                return next(reversed(self._frames.values()), None)
            return self._frames.get(seq)

    def held(self):
        with self._lock:
            return list(self._frames.values())


def _json_object(raw):
    if not raw.strip():
        return {}
    try:
        body = json.loads(raw.decode('utf-8'))
    except (UnicodeDecodeError, ValueError) as e:
        raise BadRequest('the body is not JSON: %s' % e) from None
    if not isinstance(body, dict):
        raise BadRequest('the body must be a JSON object')
    return body


def _fields(body, required=(), optional=()):
    unknown = sorted(set(body) - set(required) - set(optional))
    if unknown:
        raise BadRequest('unexpected field(s): %s' % ', '.join(unknown))
    missing = [k for k in required if k not in body]
    if missing:
        raise BadRequest('missing field(s): %s' % ', '.join(missing))


def _pixel(body, name):
    value = body[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadRequest('%s must be a number of pixels, got %r' % (name, value))
    return value


class CodingServer:
    """The page's HTTP server around a backend; `start()` serves on a daemon thread."""

    def __init__(self, backend, bind='127.0.0.1', port=8088, token=None):
        self.backend = backend
        self.lock = threading.Lock()  # one state-changing request at a time
        self.token = token or secrets.token_urlsafe(32)
        handler = type('CodingHandler', (_Handler,), {'coding': self})
        self.httpd = ThreadingHTTPServer((bind, port), handler)
        self.httpd.daemon_threads = True
        self.thread = None
        self.bind = bind
        self.hosts = self._host_names(bind, self.port)
        # cookies are not kept apart by port: one coding page per port, one cookie each
        self.cookie = 'subt_coding_%d' % self.port

    @staticmethod
    def _host_names(bind, port):
        """The Host header values that name this server (lower case)."""
        names = set(LOOPBACK_NAMES)
        if bind in WILDCARD_BINDS:
            names.update(n for n in (socket.gethostname(), socket.getfqdn()) if n)
        else:
            names.add('[%s]' % bind if ':' in bind else bind)
        hosts = {('%s:%d' % (n, port)).lower() for n in names}
        if port == 80:  # a browser leaves the default port out
            hosts.update(n.lower() for n in names)
        return hosts

    @property
    def port(self):
        return self.httpd.server_address[1]

    @property
    def url(self):
        """The page's address with its token: the one URL that opens a working page."""
        host = self.bind if self.bind not in WILDCARD_BINDS else '127.0.0.1'
        return 'http://%s:%d/?token=%s' % ('[%s]' % host if ':' in host else host,
                                            self.port, self.token)

    # -- who may ask -------------------------------------------------------------------
    def check_host(self, headers):
        host = (headers.get('Host') or '').strip().lower()
        if host not in self.hosts:
            raise Forbidden('Host %r is not this server (%s)'
                            % (headers.get('Host'), ', '.join(sorted(self.hosts))))
        return host

    def has_token(self, headers, query_token=None):
        """True if the request carries the token (cookie, header, or the page URL's query)."""
        offered = [headers.get(TOKEN_HEADER), query_token]
        try:
            jar = SimpleCookie(headers.get('Cookie') or '')
        except CookieError:
            jar = {}
        if self.cookie in jar:
            offered.append(jar[self.cookie].value)
        return any(t is not None and hmac.compare_digest(t.encode('utf-8'), self.token.encode('utf-8'))
                   for t in offered)

    def check_post(self, headers, host):
        ctype = (headers.get('Content-Type') or '').split(';')[0].strip().lower()
        if ctype != 'application/json':
            raise Forbidden('a POST must be Content-Type application/json, not %r'
                            % headers.get('Content-Type'))
        origin = headers.get('Origin')
        if origin is not None and origin.lower() != 'http://' + host:
            raise Forbidden('Origin %r is not this page (http://%s)' % (origin, host))

    def start(self):
        self.thread = threading.Thread(target=self.httpd.serve_forever, args=(0.05,),
                                       name='coding_http', daemon=True)
        self.thread.start()
        return self

    def stop(self):
        self.httpd.shutdown()
        self.httpd.server_close()

    # -- the endpoints -------------------------------------------------------------
    def state(self):
        b = self.backend
        out = b.session.state()
        out.update(b.status())
        newest = b.frames.get()
        out['frames'] = {'newest': None if newest is None else newest.describe(),
                         'held': [f.describe() for f in b.frames.held()]}
        return out

    def select(self, body):
        _fields(body, required=('label',))
        try:
            label = self.backend.session.select(body['label'])
        except CodingError as e:
            raise BadRequest(str(e)) from None
        return {'selected': label, 'message': 'class %s' % label}

    def click(self, body):
        _fields(body, required=('u', 'v'), optional=('seq',))
        u, v = _pixel(body, 'u'), _pixel(body, 'v')
        seq = body.get('seq')
        if seq is not None and (isinstance(seq, bool) or not isinstance(seq, int)):
            raise BadRequest('seq must be an integer frame number, got %r' % (seq,))
        frame = self.backend.frames.get(seq)
        if frame is None:
            raise CodingError('no camera frame yet' if seq is None
                              else 'frame %d is no longer held' % seq)
        if not (0 <= u < frame.width and 0 <= v < frame.height):
            raise BadRequest('pixel (%s, %s) is outside the %dx%d image'
                             % (u, v, frame.width, frame.height))
        self.backend.session.selected_label()  # refuse before any depth/TF work
        report = self.backend.click(frame, u, v)
        return {'report': {'label': report.label, 'time': format_stamp(report.stamp_ns),
                           'u': report.u, 'v': report.v,
                           'point_report': list(report.point_report),
                           'line': format_coded_report(report)},
                'message': 'coded %s' % report.label}

    def set_paused(self, body, paused):
        _fields(body)
        self.backend.set_paused(paused)
        return {'paused': paused, 'message': 'paused' if paused else 'playing'}

    def undo(self, body):
        _fields(body)
        removed = self.backend.session.undo()
        return {'removed': {'label': removed.label, 'line': format_coded_report(removed)},
                'message': 'removed the last %s' % removed.label}


class _Handler(BaseHTTPRequestHandler):
    coding: CodingServer = None
    server_version = 'subt_scoring_coding/1'
    protocol_version = 'HTTP/1.1'

    def log_message(self, fmt, *args):
        log.debug('%s %s', self.address_string(), fmt % args)

    def _send(self, code, body, content_type, headers=()):
        self.send_response(code)
        self.send_header('Content-Type', content_type)
        self.send_header('Content-Length', str(len(body)))
        self.send_header('Cache-Control', 'no-store')
        for name, value in headers:
            self.send_header(name, value)
        self.end_headers()
        if self.command != 'HEAD':
            self.wfile.write(body)

    def _json(self, code, obj):
        self._send(code, json.dumps(obj).encode('utf-8'), 'application/json')

    def _error(self, code, text):
        self._json(code, {'error': text})

    def _refuse(self, text, page=False):
        """403; the connection is closed (a refused request's body is never read)."""
        self.close_connection = True
        log.info('refused %s %s: %s', self.command, self.path.split('?')[0], text)
        if page:
            return self._send(403, (text + '\n').encode('utf-8'), 'text/plain; charset=utf-8')
        return self._error(403, text)

    def do_GET(self):
        parts = urlsplit(self.path)
        path = parts.path
        try:
            self.coding.check_host(self.headers)
        except Forbidden as e:
            return self._refuse(str(e), page=path in ('/', '/index.html'))
        if path in ('/', '/index.html'):
            query = parse_qs(parts.query, keep_blank_values=True)
            if set(query) - {'token'}:
                return self._error(400, 'the page takes only ?token=...')
            if not self.coding.has_token(self.headers, query.get('token', [None])[-1]):
                return self._refuse('This coding page needs the URL the coding node printed '
                                    '(http://...:%d/?token=...).' % self.coding.port, page=True)
            cookie = '%s=%s; Path=/; HttpOnly; SameSite=Strict' % (self.coding.cookie,
                                                                  self.coding.token)
            return self._send(200, PAGE_HTML.encode('utf-8'), 'text/html; charset=utf-8',
                              headers=[('Set-Cookie', cookie)])
        if not self.coding.has_token(self.headers):
            return self._refuse('no valid token: open the URL the coding node printed')
        if path == '/state':
            return self._json(200, self.coding.state())
        if path == '/image.jpg':
            query = parse_qs(parts.query, keep_blank_values=True, strict_parsing=False)
            seq = None
            if set(query) - {'seq'}:
                return self._error(400, 'image.jpg takes only ?seq=N')
            if 'seq' in query:
                try:
                    seq = int(query['seq'][-1])
                except ValueError:
                    return self._error(400, 'seq must be an integer frame number')
            frame = self.coding.backend.frames.get(seq)
            if frame is None:
                return self._error(404, 'no such frame' if seq is not None else 'no frame yet')
            try:
                return self._send(200, frame.jpeg(), 'image/jpeg')
            except CodingError as e:
                return self._error(500, str(e))
        if path in POST_ROUTES:
            return self._error(405, '%s takes POST' % path)
        return self._error(404, 'no such page: %s' % path)

    do_HEAD = do_GET

    def do_POST(self):
        path = urlsplit(self.path).path
        try:
            host = self.coding.check_host(self.headers)
            if not self.coding.has_token(self.headers):
                raise Forbidden('no valid token: open the URL the coding node printed')
            self.coding.check_post(self.headers, host)
        except Forbidden as e:
            return self._refuse(str(e))
        route = POST_ROUTES.get(path)
        if route is None:
            self.close_connection = True
            return self._error(404, 'no such endpoint: %s' % path)
        try:
            length = int(self.headers.get('Content-Length') or 0)
        except ValueError:
            return self._error(400, 'bad Content-Length')
        if length < 0 or length > MAX_BODY:
            self.close_connection = True
            return self._error(400, 'the body must be 0 to %d bytes' % MAX_BODY)
        raw = self.rfile.read(length) if length else b''
        try:
            body = _json_object(raw)
            with self.coding.lock:
                answer = route(self.coding, body)
        except BadRequest as e:
            return self._error(400, str(e))
        except CodingError as e:
            return self._error(409, str(e))
        except Exception as e:  # a bug must not kill the server thread silently
            log.exception('coding request %s failed', path)
            return self._error(500, '%s: %s' % (type(e).__name__, e))
        return self._json(200, answer)


POST_ROUTES = {
    '/select': CodingServer.select,
    '/click': CodingServer.click,
    '/pause': lambda s, body: s.set_paused(body, True),
    '/resume': lambda s, body: s.set_paused(body, False),
    '/undo': CodingServer.undo,
}
