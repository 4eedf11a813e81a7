"""Print one closing line for `make test`: every JUnit result file under a directory.

catkin_test_results already printed the per-file verdicts; this adds up gtest,
rostest and pytest cases into 'N passed, N failed' (', N skipped').
"""

import os
import sys
import xml.etree.ElementTree as ET


def count(directory):
    total = failed = skipped = 0
    for root, _, files in os.walk(directory):
        for name in files:
            if not name.endswith('.xml'):
                continue
            try:
                tree = ET.parse(os.path.join(root, name))
            except ET.ParseError:
                failed += 1
                continue
            suites = [tree.getroot()] if tree.getroot().tag == 'testsuite' else tree.getroot().iter('testsuite')
            for s in suites:
                total += int(s.get('tests', 0))
                failed += int(s.get('failures', 0)) + int(s.get('errors', 0))
                skipped += int(s.get('skipped', 0) or s.get('disabled', 0) or 0)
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
