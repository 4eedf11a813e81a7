"""Headless Chromium for the tests, driven over the DevTools protocol on a pipe.

No WebDriver: Chromium is started with --remote-debugging-pipe (fds 3 and 4 carry
NUL-separated JSON), a fresh profile and no network services of its own; `Browser.call`
sends a command and waits for its answer, and every event the browser sends (with
Network.enable: each request a page makes) is kept in `Browser.events`. Used by the
coding page's rostest (test/rostest/check_coding_browser.py) and the report's tests
(test/unit/test_report_browser.py). No ROS here.
"""

import base64
import json
import os
import shutil
import subprocess
import tempfile
import threading
import time

import progress  # (test/progress.py: CPU time of a process tree)

CHROMIUM = '/usr/bin/chromium'
CHROMIUM_FLAGS = ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
                  '--disable-background-networking', '--disable-component-update',
                  '--disable-sync', '--disable-quic', '--window-size=1500,1000',
                  # several pages are driven at once: none may be throttled as a background tab
                  '--disable-background-timer-throttling', '--disable-renderer-backgrounding',
                  '--disable-backgrounding-occluded-windows', '--remote-debugging-pipe']


class Browser:
    """A minimal Chrome DevTools protocol client over --remote-debugging-pipe (fds 3, 4)."""

    def __init__(self, binary=CHROMIUM, flags=()):
        self.profile = tempfile.mkdtemp(prefix='cdp_browser_profile_')
        to_chrome_r, self._to_chrome = os.pipe()
        self._from_chrome, from_chrome_w = os.pipe()

        def wire():
            os.dup2(to_chrome_r, 3)
            os.dup2(from_chrome_w, 4)

        self.proc = subprocess.Popen([binary] + CHROMIUM_FLAGS + list(flags) +
                                     ['--user-data-dir=' + self.profile, 'about:blank'],
                                     preexec_fn=wire, pass_fds=(3, 4),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_chrome_r)
        os.close(from_chrome_w)
        self._next_id = 0
        self._answers = {}
        self.events = []            # (sessionId or None, method, params), as they came
        self._cond = threading.Condition()
        self._write = threading.Lock()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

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
                with self._cond:
                    if 'id' in msg:
                        self._answers[msg['id']] = msg
                    else:
                        self.events.append((msg.get('sessionId'), msg.get('method'),
                                            msg.get('params', {})))
                    self._cond.notify_all()

    def call(self, method, session=None, timeout=60.0, **params):
        # timeout: wall seconds without Chromium using CPU time (Browser._wait)
        with self._cond:
            self._next_id += 1
            mid = self._next_id
        msg = {'id': mid, 'method': method, 'params': params}
        if session:
            msg['sessionId'] = session
        with self._write:
            os.write(self._to_chrome, json.dumps(msg).encode('utf-8') + b'\0')
        with self._cond:
            self._wait(lambda: mid in self._answers, 'DevTools %s did not answer' % method,
                       timeout)
            answer = self._answers.pop(mid)
        if 'error' in answer:
            raise RuntimeError('DevTools %s: %s' % (method, answer['error']))
        return answer.get('result', {})

    def _wait(self, done, what, stall_s):
        """Wait (holding `_cond`) until `done()`, for as long as Chromium's processes use CPU
        time: TimeoutError only after `stall_s` wall seconds in which they used none (a
        loaded machine makes the browser slow, not wrong)."""
        last, moved = None, time.time()
        while not done():
            now = round(progress.cpu_seconds(self.proc.pid), 2)
            if now != last:
                last, moved = now, time.time()
            elif time.time() - moved > stall_s:
                raise TimeoutError('%s (Chromium used no CPU time for %.0f s)' % (what, stall_s))
            self._cond.wait(0.5)

    def open(self, url, page_class=None, width=1500, height=1000, mobile=False,
             scale=1, before_navigate=()):
        """A new tab at `url` (its Page); `before_navigate`: DevTools domains to enable
        first (e.g. 'Network', so the page's first request is seen)."""
        target = self.call('Target.createTarget', url='about:blank')['targetId']
        session = self.call('Target.attachToTarget', targetId=target, flatten=True)['sessionId']
        page = (page_class or Page)(self, session)
        page.call('Page.enable')
        for domain in before_navigate:
            page.call(domain + '.enable')
        page.call('Emulation.setDeviceMetricsOverride', width=width, height=height,
                  deviceScaleFactor=scale, mobile=mobile)
        page.call('Page.navigate', url=url)
        return page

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


class Page:
    """One tab of the browser, driven through its own DevTools session."""

    def __init__(self, browser, session):
        self.browser, self.session = browser, session

    def call(self, method, **params):
        return self.browser.call(method, session=self.session, **params)

    def events(self, method):
        """The params of every `method` event of this tab so far."""
        with self.browser._cond:
            return [p for s, m, p in self.browser.events if s == self.session and m == method]

    def wait_event(self, method, timeout=60.0):
        """Wait for this tab's first `method` event (e.g. Page.loadEventFired)."""
        with self.browser._cond:
            self.browser._wait(lambda: any(s == self.session and m == method
                                           for s, m, _ in self.browser.events),
                               'no %s from the page' % method, timeout)

    def js(self, expression):
        r = self.call('Runtime.evaluate', expression=expression, returnByValue=True,
                      awaitPromise=True)
        if 'exceptionDetails' in r:
            raise RuntimeError('page script failed: %s' % r['exceptionDetails'])
        return r['result'].get('value')

    def text(self, element_id):
        return self.js('(document.getElementById(%s) || {}).textContent || ""'
                       % json.dumps(element_id))

    def click_at(self, x, y):
        self.call('Page.bringToFront')
        for kind in ('mouseMoved', 'mousePressed', 'mouseReleased'):
            self.call('Input.dispatchMouseEvent', type=kind, x=x, y=y, button='left',
                      clickCount=1)

    def click_element(self, element_id):
        box = self.js('(function(){var r=document.getElementById(%s).getBoundingClientRect();'
                      'return [r.left + r.width / 2, r.top + r.height / 2];})()'
                      % json.dumps(element_id))
        self.click_at(box[0], box[1])

    def screenshot(self, path, full_page=False):
        """A PNG of the tab (the whole page, not only the viewport, with `full_page`)."""
        self.call('Page.bringToFront')
        params = {'format': 'png'}
        if full_page:
            params['captureBeyondViewport'] = True
            size = self.call('Page.getLayoutMetrics')['cssContentSize']
            params['clip'] = {'x': 0, 'y': 0, 'width': size['width'],
                              'height': min(size['height'], 16000), 'scale': 1}
        data = self.call('Page.captureScreenshot', **params)['data']
        with open(path, 'wb') as f:
            f.write(base64.b64decode(data))
