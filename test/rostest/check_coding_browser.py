#!/usr/bin/env python3
"""rostest checker: code an artifact of the sample run in the coding page, in Chromium.

code.launch plays the sample run with its camera bag (paused at start). This checker
starts headless Chromium (fresh profile, no network) and drives it over the DevTools
protocol on a pipe (--remote-debugging-pipe; no WebDriver needed): it opens the page,
selects the class of a coded report of the generator, presses Play, pauses once the
page shows a frame past the report's stamp, steps back to the frame at that stamp,
and clicks the report's pixel (the generator's u v are where the artifact is in that
frame). Then it checks the file coding_node wrote: fiducial lines first with the tags
the camera windows show, the artifact's report-frame point within ~tolerance of the
true point (the truth file's point_report at that stamp), and that
formats.read_coded_artifacts reads it. The page's screenshot is kept (~screenshot).
"""

import base64
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import unittest
import urllib.request

import numpy as np
import rospy
import rostest

from subt_scoring.formats import parse_stamp_ns, read_coded_artifacts

CHROMIUM_FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
                  '--disable-background-networking', '--disable-component-update',
                  '--disable-sync', '--disable-quic', '--window-size=1500,1000',
                  '--remote-debugging-pipe']


class DevTools:
    """A minimal Chrome DevTools protocol client over --remote-debugging-pipe (fds 3, 4)."""

    def __init__(self, binary='/usr/bin/chromium'):
        self.profile = tempfile.mkdtemp(prefix='coding_browser_profile_')
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def wire():
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.proc = subprocess.Popen([binary] + CHROMIUM_FLAGS +
                                     ['--user-data-dir=' + self.profile, 'about:blank'],
                                     preexec_fn=wire, pass_fds=(3, 4),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next_id = 0
        self._answers = {}
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.session = None

    def _read(self):
        buf = b''
        while True:
            chunk = os.read(self._from_chrome, 1 << 16)
            if not chunk:
                break
            buf += chunk
            while b'\0' in buf:
                raw, buf = buf.split(b'\0', 1)
                msg = json.loads(raw.decode('utf-8'))
                if 'id' in msg:
                    with self._cond:
                        self._answers[msg['id']] = msg
                        self._cond.notify_all()

    def call(self, method, timeout=20.0, **params):
        with self._cond:
            self._next_id += 1
            mid = self._next_id
        msg = {'id': mid, 'method': method, 'params': params}
        if self.session and not method.startswith('Target.'):
            msg['sessionId'] = self.session
        os.write(self._to_chrome, json.dumps(msg).encode('utf-8') + b'\0')
        deadline = time.time() + timeout
        with self._cond:
            while mid not in self._answers:
                left = deadline - time.time()
                if left <= 0:
                    raise TimeoutError('DevTools %s did not answer' % method)
                self._cond.wait(left)
            answer = self._answers.pop(mid)
        if 'error' in answer:
            raise RuntimeError('DevTools %s: %s' % (method, answer['error']))
        return answer.get('result', {})

    def open(self, url):
        target = self.call('Target.createTarget', url='about:blank')['targetId']
        self.session = self.call('Target.attachToTarget', targetId=target, flatten=True)['sessionId']
        self.call('Page.enable')
        self.call('Emulation.setDeviceMetricsOverride', width=1500, height=1000,
                  deviceScaleFactor=1, mobile=False)
        self.call('Page.navigate', url=url)

    def js(self, expression):
        r = self.call('Runtime.evaluate', expression=expression, returnByValue=True,
                      awaitPromise=True)
        if 'exceptionDetails' in r:
            raise RuntimeError('page script failed: %s' % r['exceptionDetails'])
        return r['result'].get('value')

    def click_at(self, x, y):
        for kind in ('mouseMoved', 'mousePressed', 'mouseReleased'):
            self.call('Input.dispatchMouseEvent', type=kind, x=x, y=y, button='left',
                      clickCount=1)

    def click_element(self, element_id):
        box = self.js('(function(){var r=document.getElementById(%s).getBoundingClientRect();'
                      'return [r.left + r.width / 2, r.top + r.height / 2];})()'
                      % json.dumps(element_id))
        self.click_at(box[0], box[1])

    def screenshot(self, path):
        data = self.call('Page.captureScreenshot', format='png')['data']
        with open(path, 'wb') as f:
            f.write(base64.b64decode(data))

    def close(self):
        try:
            self.call('Browser.close', timeout=5.0)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        shutil.rmtree(self.profile, ignore_errors=True)


def wait_for(predicate, timeout, what, period=0.05):
    deadline = time.time() + timeout
    while time.time() < deadline and not rospy.is_shutdown():
        value = predicate()
        if value:
            return value
        time.sleep(period)
    raise AssertionError('timed out after %.0f s waiting for %s' % (timeout, what))


class CodingBrowserCheck(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node('check_coding_browser', anonymous=True)
        cls.t0 = time.time()
        cls.url = rospy.get_param('~url')
        cls.output = rospy.get_param('~output')
        cls.tol = float(rospy.get_param('~tolerance', 0.2))
        cls.expected_tags = sorted(int(t) for t in rospy.get_param('~expected_tags'))
        truth = json.load(open(rospy.get_param('~truth')))
        lines = truth['reports'][os.path.basename(rospy.get_param('~artifacts'))]
        label = rospy.get_param('~label')
        cls.report = [e for e in lines if e['label'] == label][0]  # its first report
        cls.screenshot_path = rospy.get_param('~screenshot')
        os.makedirs(os.path.dirname(cls.screenshot_path), exist_ok=True)

        wait_for(cls.page_up, 30.0, 'the coding page at %s' % cls.url)
        cls.browser = DevTools()
        try:
            cls.code_in_browser()
        finally:
            try:
                cls.browser.screenshot(cls.screenshot_path)
            finally:
                cls.browser.close()
        cls.wall = time.time() - cls.t0

    @classmethod
    def page_up(cls):
        try:
            with urllib.request.urlopen(cls.url + 'state', timeout=1.0) as r:
                return r.status == 200
        except OSError:
            return False

    @classmethod
    def code_in_browser(cls):
        b, report = cls.browser, cls.report
        b.open(cls.url)
        wait_for(lambda: b.js('!!document.getElementById("class-%s")' % report['label']), 10.0,
                 'the class buttons')
        b.click_element('class-' + report['label'])
        wait_for(lambda: 'class ' + report['label'] in b.js('document.getElementById("message").textContent'),
                 5.0, 'the class to be selected')
        b.click_element('resume')
        target_ns = report['stamp_ns']
        # Pause once the page shows a frame a little past the report's stamp.
        wait_for(lambda: parse_stamp_ns(b.js('document.getElementById("image").dataset.stamp || "0"'))
                 > target_ns + 300000000, 50.0, 'a frame past %s' % report['time'])
        b.click_element('pause')
        wait_for(lambda: b.js('document.getElementById("playback").textContent') == 'paused',
                 5.0, 'the page to say paused')
        # Step back to the frame at the report's stamp.
        for _ in range(60):
            shown = b.js('document.getElementById("image").dataset.stamp')
            if parse_stamp_ns(shown) <= target_ns:
                break
            before = shown
            b.click_element('prev')
            wait_for(lambda: b.js('document.getElementById("image").dataset.stamp') != before,
                     5.0, 'the previous frame')
        cls.shown_stamp = b.js('document.getElementById("image").dataset.stamp')
        # Click the report's pixel, scaled to the image as laid out.
        rect = b.js('(function(){var i=document.getElementById("image");'
                    'var r=i.getBoundingClientRect();'
                    'return [r.left, r.top, r.width, r.height, Number(i.dataset.width),'
                    ' Number(i.dataset.height)];})()')
        left, top, w, h, iw, ih = rect
        x = left + (report['u'] + 0.5) * w / iw
        y = top + (report['v'] + 0.5) * h / ih
        b.click_at(x, y)
        cls.message = wait_for(
            lambda: (lambda m: m if m.startswith(('coded', 'no ', 'frame', 'select', 'cannot'))
                     else None)(b.js('document.getElementById("message").textContent')),
            10.0, 'the answer to the click')
        time.sleep(0.5)  # let the page redraw its table for the screenshot

    def test_the_click_coded_the_artifact(self):
        self.assertEqual(self.shown_stamp, self.report['time'])
        self.assertTrue(self.message.startswith('coded ' + self.report['label']), self.message)

    def test_file_has_fiducials_first_then_the_artifact(self):
        reports = read_coded_artifacts(self.output)  # parses, or raises naming the line
        fid = [r for r in reports if r.is_fiducial]
        art = [r for r in reports if not r.is_fiducial]
        self.assertEqual(reports[:len(fid)], fid, 'fiducial lines come first')
        self.assertEqual(sorted(int(r.label.split('_')[1]) for r in fid), self.expected_tags)
        self.assertEqual(len(art), 1)
        a = art[0]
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
        cam = json.load(open(rospy.get_param('~truth')))['camera']
        for r in read_coded_artifacts(self.output):
            if not r.is_fiducial:
                continue
            x, y, z = r.point_image
            self.assertGreater(z, 0.5, r.label)
            u, v = cam['cx'] + cam['fx'] * x / z, cam['cy'] + cam['fy'] * y / z
            self.assertLess(np.hypot(u - r.u, v - r.v), 2.0, '%s: (%.1f, %.1f) vs (%.1f, %.1f)'
                            % (r.label, u, v, r.u, r.v))

    def test_screenshot_kept(self):
        self.assertTrue(os.path.getsize(self.screenshot_path) > 10000)


if __name__ == '__main__':
    rostest.rosrun('subt_scoring', 'coding_browser_check', CodingBrowserCheck, sys.argv)
