#!/usr/bin/env python3
"""rostest checker: code an artifact of the sample run in the coding page, in Chromium,
and see the pages on camera streams the coding node must refuse.

coding_browser.test plays the sample run with its camera bag (JPEG colour, raw 32FC1
depth: the main page) and its encodings bag (one window in every encoding) to several
coding nodes, each serving its page on a free port with a token in its URL (latched on
/<node>/url); every encoding against the raw-image page within its quantisation is
test/unit/test_coding_run.py's, which drives the node's run on the same bag. This
checker starts headless Chromium (fresh profile, no network) and drives it over the
DevTools protocol on a pipe (--remote-debugging-pipe; no WebDriver needed): it opens
every page through its token URL, selects the class of a coded report of the generator
on each, presses Play on the main page, pauses once it shows a frame past the report's
stamp, steps every page back to the frame at that stamp, and clicks the report's pixel
(the generator's u v are where the artifact is in that frame).

Then it checks:
- the main file: fiducial lines first with the tags the camera windows show (found
  through JPEG), the artifact's report-frame point within ~tolerance of the true point
  (the truth file's point_report at that stamp), formats.read_coded_artifacts reads it;
- the pages on streams that cannot be decoded: one error line per stream in /rosout
  (not one per frame), the page naming the stream and the reason, the click refused and
  no file written;
- /clicked_point (as rviz's Publish Point sends it): a point in `map` at a past stamp and
  one in the camera frame each give a line with the point carried into chinook/base with
  TF at its stamp (from the truth's odometry), a point in an unknown frame none;
- the main page held every colour frame of the bag between its oldest and newest;
- requests another web page could send (text/plain cross-origin POSTs, a foreign Host,
  no token) are 403 and leave the main file byte for byte as it was.
Screenshots of the pages are kept (~screenshots).
"""

import http.client
import json
import os
import sys
import time
import unittest
import urllib.parse

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PointStamped
from rosgraph_msgs.msg import Log
from std_msgs.msg import String

from subt_scoring.formats import parse_stamp_ns, read_coded_artifacts

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
from cdp_browser import Browser, Page  # noqa: E402  (headless Chromium over DevTools)


class CodingPage(Page):
    """A tab of the coding page: its image's stamp besides a Page's calls."""

    def stamp(self):
        return self.js('document.getElementById("image").dataset.stamp || ""')


#: the shortest stretch without progress a wait gives up after: a page's answer to a
#: click on a machine that is slow or busy takes longer, never a different course
MIN_STALL_S = 30.0


def wait_for(predicate, stall_s, what, period=0.05, progress=None):
    """`predicate()`'s first true value, waiting while anything moves: the ROS clock, the
    page's logs, or `progress()` (e.g. the stamp a page shows); gives up only after
    max(`stall_s`, MIN_STALL_S) wall seconds in which none did, naming the last state."""
    stall_s = max(float(stall_s), MIN_STALL_S)

    def state():
        return (rospy.Time.now().to_nsec(), progress() if progress is not None else None)
    last, moved = state(), time.time()
    while not rospy.is_shutdown():
        value = predicate()
        if value:
            return value
        now = state()
        if now != last:
            last, moved = now, time.time()
        elif time.time() - moved > stall_s:
            break
        time.sleep(period)
    raise AssertionError('no progress for %.0f s waiting for %s (last state: ROS time %.3f, '
                         'progress %r)' % (stall_s, what, last[0] / 1e9, last[1]))


def url_of(node):
    """The page URL `node` publishes (latched), or None while it has not."""
    try:
        return rospy.wait_for_message('/%s/url' % node, String, timeout=1.0).data
    except rospy.ROSException:
        return None


def answered(message):
    """The page's message once it answers a click (coded, or the reason it was refused)."""
    return message if message.startswith(('coded', 'no ', 'frame', 'select', 'cannot')) else None


def http_request(url, method, path, body=None, headers=None):
    """(status, body bytes) of one raw request to the server of `url`."""
    parts = urllib.parse.urlsplit(url)
    conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=5)
    conn.request(method, path, body=body, headers=headers or {})
    r = conn.getresponse()
    out = r.status, r.read()
    conn.close()
    return out


class CodingBrowserCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_coding_browser', anonymous=True)
        cls.t0 = time.time()
        cls.out = rospy.get_param('~out')
        cls.tol = float(rospy.get_param('~tolerance', 0.2))
        cls.expected_tags = sorted(int(t) for t in rospy.get_param('~expected_tags'))
        cls.truth = json.load(open(rospy.get_param('~truth')))
        lines = cls.truth['reports'][os.path.basename(rospy.get_param('~artifacts'))]
        label = rospy.get_param('~label')
        cls.report = [e for e in lines if e['label'] == label][0]  # its first report
        cls.fiducial_line = [e for e in lines if e['kind'] == 'fiducial'][0]
        cls.pages = {p['name']: dict(p) for p in rospy.get_param('~pages')}
        cls.refusing = {node: [tuple(s) for s in streams]
                        for node, streams in rospy.get_param('~refusing').items()}
        cls.shots = rospy.get_param('~screenshots')
        os.makedirs(cls.shots, exist_ok=True)
        cls.logs = []
        cls.log_sub = rospy.Subscriber('/rosout', Log, cls.logs.append, queue_size=1000)
        cls.clicked_pub = rospy.Publisher('/clicked_point', PointStamped, queue_size=10)

        cls.urls = {}
        for node in [p['node'] for p in cls.pages.values()] + list(cls.refusing):
            cls.urls[node] = wait_for(lambda: url_of(node), 60.0, 'the page URL of %s' % node)
        cls.main_url = cls.urls['coding_node']
        cls.browser = Browser()
        cls.tabs = {}
        try:
            cls.code_in_browser()
            cls.publish_clicked_points()
            cls.security = cls.send_foreign_requests()
        finally:
            try:
                for node, tab in cls.tabs.items():
                    tab.screenshot(os.path.join(cls.shots, '%s.png' % node))
            finally:
                cls.browser.close()
        cls.wall = time.time() - cls.t0

    # -- driving the pages ---------------------------------------------------------------
    @classmethod
    def code_in_browser(cls):
        report = cls.report
        for node, url in cls.urls.items():
            cls.tabs[node] = cls.browser.open(url, CodingPage)
        good = [p['node'] for p in cls.pages.values()] + ['coding_bad_size']
        for node in good:
            tab = cls.tabs[node]
            wait_for(lambda: tab.js('!!document.getElementById("class-%s")' % report['label']),
                     20.0, 'the class buttons of %s' % node)
            tab.click_element('class-' + report['label'])
            wait_for(lambda: 'class ' + report['label'] in tab.text('message'), 5.0,
                     'the class to be selected on %s' % node)
        main = cls.tabs['coding_node']
        main.click_element('resume')
        target_ns = report['stamp_ns']
        # Pause once the main page shows a frame a little past the report's stamp.
        wait_for(lambda: parse_stamp_ns(main.stamp() or '0') > target_ns + 300000000, 60.0,
                 'a frame past %s' % report['time'], progress=main.stamp)
        main.click_element('pause')
        wait_for(lambda: main.text('playback') == 'paused', 5.0, 'the page to say paused')
        cls.shown, cls.messages = {}, {}
        for node in good:
            tab = cls.tabs[node]
            # the other streams carry frames at 1 Hz only: the report's may be the newest
            wait_for(lambda: parse_stamp_ns(tab.stamp() or '0') >= target_ns, 15.0,
                     'the frame at %s on %s' % (report['time'], node), progress=tab.stamp)
            for _ in range(60):  # step back to the frame at the report's stamp
                shown = tab.stamp()
                if parse_stamp_ns(shown) <= target_ns:
                    break
                tab.click_element('prev')
                wait_for(lambda: tab.stamp() != shown, 5.0, 'the previous frame on %s' % node)
            cls.shown[node] = tab.stamp()
            rect = tab.js('(function(){var i=document.getElementById("image");'
                          'var r=i.getBoundingClientRect();'
                          'return [r.left, r.top, r.width, r.height, Number(i.dataset.width),'
                          ' Number(i.dataset.height)];})()')
            left, top, w, h, iw, ih = rect
            before = tab.text('message')
            tab.click_at(left + (report['u'] + 0.5) * w / iw, top + (report['v'] + 0.5) * h / ih)
            cls.messages[node] = wait_for(
                lambda: tab.text('message') != before and answered(tab.text('message')),
                15.0, 'the answer to the click on %s' % node)
        cls.bad_lines = {}
        for node in cls.refusing:
            tab = cls.tabs[node]
            wait_for(lambda: tab.js('document.querySelectorAll("#streams .bad").length')
                     == len(cls.refusing[node]), 10.0, 'the refused streams on %s' % node)
            cls.bad_lines[node] = tab.js('Array.prototype.map.call(document.querySelectorAll('
                                         '"#streams .bad"), function (e) { return e.textContent; })')
        # every frame the main page held, oldest first, as its last /state listed them
        cls.main_held = json.loads(main.js(
            'JSON.stringify(state.frames.held.map(function (h) { return h.stamp_ns; }))'))
        time.sleep(0.5)  # let the pages redraw their tables for the screenshots

    @classmethod
    def publish_clicked_points(cls):
        """rviz's Publish Point: a point in map at a past stamp, one in the camera frame,
        one in a frame TF does not know; the main node codes the first two."""
        wait_for(lambda: cls.clicked_pub.get_num_connections() >= 1, 10.0,
                 'coding_node on /clicked_point')
        fid, cam = cls.fiducial_line, cls.truth['camera']
        T_odom_base = np.array(fid['T_odom_base'])        # odom_only: map = odom
        T_base_cam = np.array(cam['T_base_camera'])
        p_base = np.array([3.0, 0.2, 0.5])
        p_cam = np.array([0.1, -0.2, 4.0])
        cls.clicks = [
            ('map', fid['stamp_ns'], T_odom_base[:3, :3].dot(p_base) + T_odom_base[:3, 3], p_base),
            (cls.truth['frames']['camera'], cls.report['stamp_ns'], p_cam,
             T_base_cam[:3, :3].dot(p_cam) + T_base_cam[:3, 3]),
            ('nowhere', cls.report['stamp_ns'], p_cam, None)]
        for frame, stamp_ns, p, _ in cls.clicks:
            msg = PointStamped()
            msg.header.frame_id = frame
            msg.header.stamp = rospy.Time(stamp_ns // 10 ** 9, stamp_ns % 10 ** 9)
            msg.point.x, msg.point.y, msg.point.z = p
            cls.clicked_pub.publish(msg)
            time.sleep(0.3)  # in order
        output = cls.output('main')
        wait_for(lambda: len([r for r in read_coded_artifacts(output) if not r.is_fiducial]) >= 3,
                 10.0, 'the /clicked_point lines in %s' % output)
        wait_for(lambda: any('nowhere' in m.msg for m in cls.logs if m.name == '/coding_node'),
                 10.0, 'the refused /clicked_point in the log')

    @classmethod
    def send_foreign_requests(cls):
        """What another page in the browser (or a DNS-rebinding name) could send to the main
        node's server: (what, status, file bytes before, after)."""
        url = cls.main_url
        port = urllib.parse.urlsplit(url).port
        token = urllib.parse.parse_qs(urllib.parse.urlsplit(url).query)['token'][0]
        evil = {'Origin': 'http://evil.example', 'Content-Type': 'text/plain'}
        cases = [
            ('cross-origin text/plain /select', 'POST', '/select', b'{"label": "drill"}', evil),
            ('cross-origin text/plain /click', 'POST', '/click', b'{"u": 360, "v": 302}', evil),
            ('cross-origin text/plain /undo', 'POST', '/undo', b'{}', evil),
            ('text/plain /undo with the token', 'POST', '/undo', b'{}',
             {'Content-Type': 'text/plain', 'X-Coding-Token': token}),
            ('JSON /undo from another origin with the token', 'POST', '/undo', b'{}',
             {'Content-Type': 'application/json', 'Origin': 'http://evil.example',
              'X-Coding-Token': token}),
            ('JSON /undo without the token', 'POST', '/undo', b'{}',
             {'Content-Type': 'application/json', 'Origin': 'http://127.0.0.1:%d' % port}),
            ('GET /state as evil.example', 'GET', '/state', None,
             {'Host': 'evil.example:%d' % port, 'X-Coding-Token': token}),
            ('POST /undo as evil.example', 'POST', '/undo', b'{}',
             {'Host': 'evil.example:%d' % port, 'X-Coding-Token': token,
              'Content-Type': 'application/json'}),
            ('the page without the token', 'GET', '/', None, {}),
        ]
        out = []
        for what, method, path, body, headers in cases:
            with open(cls.output('main'), 'rb') as f:
                before = f.read()
            status, answer = http_request(url, method, path, body, headers)
            time.sleep(0.1)
            with open(cls.output('main'), 'rb') as f:
                out.append((what, status, answer, before, f.read()))
        return out

    @classmethod
    def output(cls, name):
        return os.path.join(cls.out, '%s.artifacts' % name)

    @classmethod
    def artifact_lines(cls, name):
        return [r for r in read_coded_artifacts(cls.output(name)) if not r.is_fiducial]

    # -- the main page -------------------------------------------------------------------
    def test_the_click_coded_the_artifact(self):
        for node in [p['node'] for p in self.pages.values()]:
            self.assertEqual(self.shown[node], self.report['time'], node)
            self.assertTrue(self.messages[node].startswith('coded ' + self.report['label']),
                            (node, self.messages[node]))

    def test_the_main_page_lost_no_frame_of_the_bag(self):
        """Between its oldest and newest held frame the main page holds every colour
        frame the camera bag has there, in stamp order: a busy machine delays frames but
        does not drop them (the page could not step back to a dropped one)."""
        import rosbag
        held = self.main_held
        self.assertGreater(len(held), 10, held)
        with rosbag.Bag(rospy.get_param('~camera_bag')) as bag:
            in_bag = [m.header.stamp.to_nsec() for _, m, _ in bag.read_messages(
                topics=[rospy.get_param('~image_topic')])]
        self.assertEqual(held, [s for s in in_bag if held[0] <= s <= held[-1]])

    def test_file_has_fiducials_first_then_the_artifact(self):
        reports = read_coded_artifacts(self.output('main'))  # parses, or raises naming the line
        fid = [r for r in reports if r.is_fiducial]
        art = [r for r in reports if not r.is_fiducial]
        self.assertEqual(reports[:len(fid)], fid, 'fiducial lines come first')
        self.assertEqual(sorted(int(r.label.split('_')[1]) for r in fid), self.expected_tags)
        a = art[0]  # then the /clicked_point lines
        self.assertEqual(a.label, self.report['label'])
        self.assertEqual(a.stamp_ns, self.report['stamp_ns'])
        self.assertEqual((a.u, a.v), (self.report['u'], self.report['v']))
        self.assertEqual(a.report_frame, 'chinook/base')
        error = np.linalg.norm(np.subtract(a.point_report, self.report['point_report']))
        self.assertLess(error, self.tol, 'coded %s, true %s' % (a.point_report,
                                                                 self.report['point_report']))
        print('coding_browser: %s coded %.3f m from the true point; %d fiducials; %.1f s'
              % (a.label, error, len(fid), self.wall))

    def test_fiducial_points_lie_on_their_pixels_rays(self):
        """Stereo or tag pose, a fiducial's optical-frame point projects onto its (u, v)."""
        cam = self.truth['camera']
        for r in read_coded_artifacts(self.output('main')):
            if not r.is_fiducial:
                continue
            x, y, z = r.point_image
            self.assertGreater(z, 0.5, r.label)
            u, v = cam['cx'] + cam['fx'] * x / z, cam['cy'] + cam['fy'] * y / z
            self.assertLess(np.hypot(u - r.u, v - r.v), 2.0, '%s: (%.1f, %.1f) vs (%.1f, %.1f)'
                            % (r.label, u, v, r.u, r.v))

    # -- streams that cannot be decoded --------------------------------------------------
    def test_undecodable_streams_are_said_once_and_shown_and_nothing_is_written(self):
        for node, streams in self.refusing.items():
            errors = [m.msg for m in self.logs if m.name == '/' + node and m.level >= Log.ERROR]
            for topic, reason in streams:
                said = [m for m in errors if topic in m]
                self.assertEqual(len(said), 1, '%s: %s was said %d times: %s'
                                 % (node, topic, len(said), said))
                self.assertIn(reason, said[0])
            self.assertEqual(len(errors), len(streams), errors)
            shown = self.bad_lines[node]
            for topic, reason in streams:
                self.assertTrue(any(topic in s and reason in s for s in shown), (node, shown))
            self.assertFalse(os.path.exists(self.output(node[len('coding_'):])), node)
        self.assertIn('has no depth image', self.messages['coding_bad_size'])
        self.assertIn('/encodings/bad_size/image', self.messages['coding_bad_size'])
        for page in self.pages.values():   # the good streams: nothing said
            said = [m.msg for m in self.logs if m.name == '/' + page['node'] and
                    'cannot use the' in m.msg]
            self.assertEqual(said, [], page['node'])

    # -- /clicked_point --------------------------------------------------------------------
    def test_clicked_points_are_carried_into_the_report_frame_at_their_stamp(self):
        lines = self.artifact_lines('main')[1:]
        self.assertEqual(len(lines), 2, [(r.label, r.stamp_ns) for r in lines])
        cam = self.truth['camera']
        T_base_cam = np.array(cam['T_base_camera'])
        for r, (frame, stamp_ns, _, p_base) in zip(lines, self.clicks):
            self.assertEqual((r.label, r.stamp_ns, r.report_frame),
                             (self.report['label'], stamp_ns, 'chinook/base'), frame)
            self.assertLess(np.linalg.norm(np.subtract(r.point_report, p_base)), 1e-4,
                            '%s: %s, expected %s' % (frame, r.point_report, p_base))
            # the image-frame point is the same point in the camera frame, projected to u v
            self.assertEqual(r.image_frame, self.truth['frames']['camera'])
            p_cam = T_base_cam[:3, :3].T.dot(np.subtract(p_base, T_base_cam[:3, 3]))
            self.assertLess(np.linalg.norm(np.subtract(r.point_image, p_cam)), 1e-4, frame)
            u = cam['cx'] + cam['fx'] * p_cam[0] / p_cam[2]
            v = cam['cy'] + cam['fy'] * p_cam[1] / p_cam[2]
            self.assertLess(np.hypot(r.u - u, r.v - v), 1e-2, frame)

    # -- only the page itself drives the session -----------------------------------------
    def test_foreign_requests_are_refused_and_leave_the_file_byte_for_byte(self):
        for what, status, answer, before, after in self.security:
            self.assertEqual(status, 403, '%s: %s %s' % (what, status, answer[:200]))
            self.assertEqual(after, before, what)
            self.assertNotIn(b'cell_phone', answer, what)  # nothing of the session leaks

    def test_the_printed_url_carries_a_token(self):
        for node, url in self.urls.items():
            parts = urllib.parse.urlsplit(url)
            self.assertEqual(parts.hostname, '127.0.0.1', node)
            self.assertGreaterEqual(len(urllib.parse.parse_qs(parts.query)['token'][0]), 43)
        self.assertEqual(len({urllib.parse.urlsplit(u).port for u in self.urls.values()}),
                         len(self.urls), 'every page on its own free port')

    def test_screenshots_kept(self):
        for node in self.tabs:
            self.assertGreater(os.path.getsize(os.path.join(self.shots, '%s.png' % node)), 10000)


if __name__ == '__main__':
    rostest.rosrun('subt_scoring', 'coding_browser_check', CodingBrowserCheck, sys.argv)
