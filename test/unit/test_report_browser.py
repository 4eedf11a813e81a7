"""The report page in headless Chromium (driven over DevTools, test/cdp_browser.py).

- opened as a file: no request leaves it (the browser's Network events name only the
  file), the numbers of the results file are in the rendered text, the plots are drawn
  (each SVG and each report's marker has a size on the page), and on a phone-sized
  screen nothing is wider than the screen;
- served on localhost with the Content-Security-Policy Jenkins puts on archived files
  (`sandbox; default-src 'none'; img-src 'self'; style-src 'self'`): the policy is in
  force (the page's <style> is refused: tables lose their collapsed borders), and still
  the numbers and the plots are there, and the server is asked for the page only.

Screenshots (desktop, phone, under the CSP) go to $SUBT_SCREENSHOTS (default
/tmp/subt_scoring_tests/report_pages).
"""

import progress  # (test/progress.py: no deadline, a stall)
import http.server
import json
import os
import subprocess
import sys
import threading

import pytest

from cdp_browser import CHROMIUM, Browser

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
ART = os.path.join(REPO, 'artifacts')
GT = os.path.join(REPO, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(REPO, 'ground_truth', 'fiducials_sr.txt')
INPUTS = [os.path.join(ART, n) for n in ('sample_sr.bag', 'sample_sr_map.bag',
                                         'sr_course_cloud.pcd')]
SHOTS = os.environ.get('SUBT_SCREENSHOTS') or '/tmp/subt_scoring_tests/report_pages'
CSP = "sandbox; default-src 'none'; img-src 'self'; style-src 'self'"
SCORED = '#17a317'

pytestmark = [pytest.mark.skipif(not os.path.exists(CHROMIUM), reason='needs chromium'),
              pytest.mark.skipif(not all(map(os.path.exists, INPUTS)),
                                 reason='the sample bags are made by make bags')]


@pytest.fixture(scope='module')
def report(tmp_path_factory):
    """The sample run scored offline with its map, and its page: (results, page path)."""
    tmp = tmp_path_factory.mktemp('report_browser')
    results = tmp / 'sample_sr.json'
    p = progress.run([sys.executable, SCRIPT, 'score', '--bag', INPUTS[0], '--odom-only',
                        '--ground-truth', GT, '--fiducials', FIDUCIALS, '--artifacts',
                        os.path.join(ART, 'sample_sr.bag.artifacts'), '--json', results,
                        '--ground-truth-cloud', INPUTS[2], '--cloud-bag', INPUTS[1],
                        '--cloud-topic', '/slam/map'], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    page = tmp / 'report.html'
    p = progress.run([sys.executable, SCRIPT, 'report', results, '--ground-truth', GT,
                        '--require', 'rmse <= 1.5', '-o', page], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    os.makedirs(SHOTS, exist_ok=True)
    return json.loads(results.read_text()), str(page)


@pytest.fixture
def browser():
    b = Browser()
    try:
        yield b
    finally:
        b.close()


def expected_texts(results):
    """Numbers the page must show, formatted here from the results file."""
    out = ['%d/%d' % (results['score'], results['reports']), '%.2f' % results['rmse'],
           '%.2f' % results['max_error'], '%.1f%%' % results['map']['coverage'],
           'rmse %.2f > 1.50' % results['rmse']]
    out += ['%.2f' % d['error'] for d in results['reports_detail'] if d['error'] is not None]
    return out


# what the page shows, measured in it: its text, each plot's box, each scored marker's box,
# how wide the page is, whether its <style> took effect
MEASURE = '''(function(){
  var box = function(e){var r = e.getBoundingClientRect(); return [r.width, r.height];};
  var plots = Array.prototype.map.call(document.querySelectorAll('svg[role="img"]'), box);
  var marks = Array.prototype.map.call(
      document.querySelectorAll('circle[fill="%s"][cx]'), box);
  var table = document.querySelector('table');
  return {text: document.body.innerText, plots: plots, marks: marks,
          width: document.documentElement.scrollWidth, viewport: window.innerWidth,
          collapse: getComputedStyle(table).borderCollapse};
})()''' % SCORED


def load(page):
    page.wait_event('Page.loadEventFired')
    return page.js(MEASURE)


def check_drawn(shown, results):
    for text in expected_texts(results):
        assert text in shown['text'], text
    assert len(shown['plots']) == 3 and all(w > 200 and h > 100 for w, h in shown['plots'])
    detail = results['reports_detail']
    scored = sum(d['scored'] and d['error'] is not None for d in detail) + \
        sum(d['scored'] and d['position'] is not None for d in detail)
    assert len(shown['marks']) == scored and all(w > 3 and h > 3 for w, h in shown['marks'])


def test_as_a_file_nothing_is_fetched(report, browser):
    results, path = report
    url = 'file://' + path
    page = browser.open(url, before_navigate=('Network',))
    shown = load(page)
    requested = [e['request']['url'] for e in page.events('Network.requestWillBeSent')]
    assert requested == [url]
    check_drawn(shown, results)
    assert shown['collapse'] == 'collapse'          # its own <style> applies here
    page.screenshot(os.path.join(SHOTS, 'report_desktop.png'), full_page=True)


def test_on_a_phone(report, browser):
    results, path = report
    page = browser.open('file://' + path, width=390, height=844, mobile=True, scale=2)
    shown = load(page)
    check_drawn(shown, results)
    assert shown['viewport'] == 390 and shown['width'] <= 390     # no sideways scrolling
    assert all(w <= 390 for w, _ in shown['plots'])
    page.screenshot(os.path.join(SHOTS, 'report_phone.png'), full_page=True)


class OnePage(http.server.BaseHTTPRequestHandler):
    """Serves the one page, with Jenkins's Content-Security-Policy, and notes each path
    asked for."""
    body = b''
    asked = []

    def do_GET(self):
        self.asked.append(self.path)
        if self.path != '/report.html':
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header('Content-Type', 'text/html; charset=utf-8')
        self.send_header('Content-Security-Policy', CSP)
        self.send_header('Content-Length', str(len(self.body)))
        self.end_headers()
        self.wfile.write(self.body)

    def log_message(self, *args):
        pass


def test_under_jenkins_content_security_policy(report, browser):
    results, path = report
    with open(path, 'rb') as f:
        handler = type('Handler', (OnePage,), {'body': f.read(), 'asked': []})
    server = http.server.ThreadingHTTPServer(('127.0.0.1', 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = 'http://127.0.0.1:%d/report.html' % server.server_address[1]
        page = browser.open(url, before_navigate=('Network',))
        shown = load(page)
        page.screenshot(os.path.join(SHOTS, 'report_csp.png'), full_page=True)
        headers = [e['response']['headers'] for e in page.events('Network.responseReceived')
                   if e['response']['url'] == url]
    finally:
        server.shutdown()
        server.server_close()
    assert headers and headers[0].get('Content-Security-Policy') == CSP
    assert shown['collapse'] == 'separate'          # the policy refused the page's <style>
    check_drawn(shown, results)
    # the page asks for nothing; the browser itself asks a web server for its favicon
    # (not the page's doing, nor the policy's business)
    requested = [e['request']['url'] for e in page.events('Network.requestWillBeSent')]
    favicon = url.replace('/report.html', '/favicon.ico')
    assert [u for u in requested if u != favicon] == [url]
    assert [p for p in handler.asked if p != '/favicon.ico'] == ['/report.html']
