"""The package's one exception tree. Every lower-level failure is wrapped in one of these."""


class SubtScoringError(Exception):
    """Base of every error this package raises on bad input or impossible requests."""


class FormatError(SubtScoringError):
    """A file line does not have the expected layout.

    The message names the file, the 1-based line number, what was expected and the line.
    """

    def __init__(self, path, line_number, expected, line=None, detail=None):
        self.path = str(path)
        self.line_number = line_number
        self.expected = expected
        self.line = line
        self.detail = detail
        where = '%s:%d' % (self.path, line_number) if line_number else self.path
        text = '%s: expected %s' % (where, expected)
        if detail:
            text += ', %s' % detail
        if line is not None:
            text += ': %r' % line
        super().__init__(text)


class AlignmentError(SubtScoringError):
    """The fiducials cannot define a frame (too few, collinear, non-finite...)."""


class ConfigError(SubtScoringError):
    """Parameters or arguments that contradict each other or name missing files."""
