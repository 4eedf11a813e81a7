import os
import sys

# the tests' own helpers (test/progress.py: waiting without a deadline)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
