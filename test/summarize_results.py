"""Close `make test` with what failed and one line: every JUnit result file under a directory.

catkin_test_results --verbose dumps whole result files (pytest's is one line of
several hundred kB); this prints each failing or erroring case instead, its result
file and the first lines of its message, then adds up gtest, rostest and pytest cases
into 'make test: N passed, N failed' (', N skipped').
"""

import os
import sys
import xml.etree.ElementTree as ET

MESSAGE_LINES = 6


def failures(tree):
    """(case name, kind, message lines) for each failed or erroring test case."""
    for case in tree.getroot().iter('testcase'):
        for kind in ('failure', 'error'):
            for e in case.findall(kind):
                text = (e.get('message') or '') + '\n' + (e.text or '')
                lines = [l for l in text.splitlines() if l.strip()]
                if len(lines) > MESSAGE_LINES:   # the head says what, the tail (a traceback's end) why
                    lines = lines[:2] + ['...'] + lines[2 - MESSAGE_LINES:]
                name = '%s.%s' % (case.get('classname', ''), case.get('name', ''))
                yield name.strip('.'), kind, lines


def count(directory, out=sys.stdout):
    total = failed = skipped = 0
    for root, _, files in os.walk(directory):
        for name in sorted(files):
            if not name.endswith('.xml'):
                continue
            path = os.path.join(root, name)
            try:
                tree = ET.parse(path)
            except ET.ParseError as e:
                failed += 1
                print('FAILED %s: not a readable result file (%s)' % (path, e), file=out)
                continue
            suites = [tree.getroot()] if tree.getroot().tag == 'testsuite' else tree.getroot().iter('testsuite')
            for s in suites:
                total += int(s.get('tests', 0))
                failed += int(s.get('failures', 0)) + int(s.get('errors', 0))
                skipped += int(s.get('skipped', 0) or s.get('disabled', 0) or 0)
            for case, kind, lines in failures(tree):
                print('FAILED %s (%s, %s)' % (case, kind, os.path.relpath(path, directory)), file=out)
                for line in lines:
                    print('    ' + line[:300], file=out)
    return total, failed, skipped


def main():
    total, failed, skipped = count(sys.argv[1])
    line = 'make test: %d passed, %d failed' % (total - failed - skipped, failed)
    if skipped:
        line += ', %d skipped' % skipped
    print(line)
    return 1 if failed or total == 0 else 0


if __name__ == '__main__':
    sys.exit(main())
