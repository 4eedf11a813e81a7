"""The state of a coding session and the coded-artifacts file it writes. No ROS here.

A `CodingSession` holds the object classes a coder can pick (`label r g b` file),
the class selected now, the best sighting of each fiducial (highest decision
margin), and the artifact lines in the order they were coded. It owns the output
file, in the layout the original coding tool writes and `formats.read_coded_artifacts`
reads: fiducial lines first (the best sighting of each tag, by tag id), then
artifact lines in coding order.

Durability, so a crash of the node (or of the machine) never loses a coded line:
- each new artifact line is appended, flushed and fsynced before `code()` returns;
- when the fiducial block changes after the file was started, or on `undo()`, the
  whole file is rewritten atomically: a temp file in the same directory, flushed and
  fsynced, renamed over the file, then the directory fsynced.
The file is started by the first coded artifact; `finish()` writes the fiducial
lines alone if no artifact was ever coded.

Every method takes the session's lock: the HTTP server's threads and the node's
callbacks call in concurrently.
"""

import os
import threading
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

from ..atomic import write_text_atomic
from ..errors import SubtScoringError
from ..formats import (CODED_COLUMNS, CodedReport, ObjectClass, format_coded_report,
                       format_stamp, is_fiducial_label)


class CodingError(SubtScoringError):
    """A coding request that cannot be honoured (unknown class, nothing to undo, no depth...).

    The message is meant for the coder: the page shows it as it is.
    """


@dataclass(frozen=True)
class FiducialSighting:
    """The best sighting of one tag so far: its AprilTag decision margin and its line."""
    tag_id: int
    margin: float
    report: CodedReport


def fiducial_label(tag_id):
    return 'fiducial_%d' % int(tag_id)


class CodingSession:
    """Classes, selection, best fiducial sightings and coded artifacts; writes `output`."""

    def __init__(self, classes: Sequence[ObjectClass], output, header: Sequence[str] = ()):
        if not classes:
            raise CodingError('no object classes to code')
        self.classes: Dict[str, ObjectClass] = {}
        for c in classes:
            if is_fiducial_label(c.label):
                raise CodingError('object class %r is a fiducial label' % c.label)
            self.classes[c.label] = c
        self.output = os.fspath(output)
        self.header = list(header) or [
            'Coded artifacts, written by subt_scoring coding_node',
            'Columns: ' + CODED_COLUMNS,
            'Fiducial lines first (best sighting of each tag), then artifacts in coding order']
        self.selected: Optional[str] = None
        self.fiducials: Dict[int, FiducialSighting] = {}
        self.artifacts: List[CodedReport] = []
        self.started = False  # the file exists and holds what this session has
        self.writes = 0       # atomic rewrites and appends, for the state endpoint
        self._lock = threading.RLock()

    # -- selection ------------------------------------------------------------------
    def select(self, label):
        """Select the class the next click codes; CodingError for an unknown one."""
        with self._lock:
            if not isinstance(label, str) or label not in self.classes:
                raise CodingError('unknown class %r (classes: %s)'
                                  % (label, ', '.join(self.classes)))
            self.selected = label
            return label

    def selected_label(self):
        """The selected class, or CodingError if none is selected yet."""
        with self._lock:
            if self.selected is None:
                raise CodingError('select a class first')
            return self.selected

    # -- fiducials ------------------------------------------------------------------
    def improves(self, tag_id, margin):
        """True if a sighting of `tag_id` with this margin beats the best one held."""
        with self._lock:
            best = self.fiducials.get(int(tag_id))
            return best is None or margin > best.margin

    def offer_fiducial(self, tag_id, margin, report: CodedReport):
        """Keep this sighting if it is the best of its tag; True if the block changed.

        Once the file is started, a changed fiducial block rewrites it atomically.
        """
        tag_id = int(tag_id)
        if report.label != fiducial_label(tag_id):
            raise CodingError('fiducial report %r is not labelled %s'
                              % (report.label, fiducial_label(tag_id)))
        with self._lock:
            if not self.improves(tag_id, margin):
                return False
            self.fiducials[tag_id] = FiducialSighting(tag_id, float(margin), report)
            if self.started:
                self._rewrite()
            return True

    # -- artifacts ------------------------------------------------------------------
    def code(self, report: CodedReport):
        """Append an artifact line; it is on disk (fsynced) when this returns."""
        if report.label not in self.classes:
            raise CodingError('unknown class %r' % report.label)
        with self._lock:
            self.artifacts.append(report)
            try:
                if self.started:
                    self._append(format_coded_report(report))
                else:
                    self._rewrite()
                    self.started = True
            except OSError as e:
                self.artifacts.pop()
                raise CodingError('cannot write %s: %s' % (self.output, e.strerror)) from None
            return report

    def undo(self):
        """Remove the last artifact line (never a fiducial line); returns it."""
        with self._lock:
            if not self.artifacts:
                raise CodingError('nothing to undo')
            removed = self.artifacts.pop()
            try:
                self._rewrite()
            except OSError as e:
                self.artifacts.append(removed)
                raise CodingError('cannot write %s: %s' % (self.output, e.strerror)) from None
            return removed

    def finish(self):
        """At shutdown: write the fiducial lines if no artifact ever started the file."""
        with self._lock:
            if not self.started and self.fiducials:
                self._rewrite()
                self.started = True

    # -- the file -------------------------------------------------------------------
    def reports(self) -> List[CodedReport]:
        """Every line of the file, in file order: fiducials by tag id, then artifacts."""
        with self._lock:
            return ([self.fiducials[k].report for k in sorted(self.fiducials)]
                    + list(self.artifacts))

    def lines(self) -> List[str]:
        return [format_coded_report(r) for r in self.reports()]

    def _append(self, line):
        with open(self.output, 'a', encoding='utf-8') as f:
            f.write(line + '\n')
            f.flush()
            os.fsync(f.fileno())
        self.writes += 1

    def _rewrite(self):
        write_text_atomic(self.output, ''.join('# %s\n' % h for h in self.header) +
                          ''.join(line + '\n' for line in self.lines()))
        self.writes += 1

    # -- what the page shows --------------------------------------------------------
    def state(self):
        """JSON-ready summary: classes (with colours), selection, fiducials, artifacts."""
        with self._lock:
            return {
                'classes': [{'label': c.label, 'rgb': list(c.rgb)} for c in self.classes.values()],
                'selected': self.selected,
                'output': self.output,
                'written': self.started,
                'fiducials': [{'tag_id': s.tag_id, 'label': s.report.label,
                               'margin': round(s.margin, 3),
                               'time': format_stamp(s.report.stamp_ns),
                               'u': s.report.u, 'v': s.report.v}
                              for s in (self.fiducials[k] for k in sorted(self.fiducials))],
                'artifacts': [{'label': r.label, 'time': format_stamp(r.stamp_ns),
                               'u': r.u, 'v': r.v,
                               'point_report': [round(c, 4) for c in r.point_report],
                               'report_frame': r.report_frame,
                               'line': format_coded_report(r)}
                              for r in self.artifacts],
            }
