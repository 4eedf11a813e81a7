"""What made a results file, a report or a verdict: the tool's version and the hashes of
the files the numbers depend on (the surveyed ground truth, the coded reports, the survey
cloud), so a CI artifact says which survey it was scored against.

The results' `provenance` block (doc/formats.md):
  {"tool": "subt_scoring", "version": "0.1.0",
   "files": [{"role": "ground_truth", "name": "gt_sr_B.txt", "sha256": ...}, ...],
   "algorithm": "SLAM"}
A file is named by its base name only: the same inputs give the same results wherever
they are installed, and the hash says which file it was. A file that cannot be read is
listed with `sha256` null (scoring itself has already refused a missing input).
"""

import hashlib
import os
from typing import Dict, List, Optional, Tuple

from .. import __version__

TOOL = 'subt_scoring'

# (path, size, mtime_ns) -> hex digest: the node rewrites its results after every report,
# and a survey cloud is megabytes
_digests: Dict[Tuple[str, int, int], str] = {}


def file_sha256(path) -> Optional[str]:
    """The SHA-256 of a file's bytes (hex), None when it cannot be read."""
    path = os.fspath(path)
    try:
        st = os.stat(path)
        key = (os.path.abspath(path), st.st_size, st.st_mtime_ns)
        if key not in _digests:
            h = hashlib.sha256()
            with open(path, 'rb') as f:
                for chunk in iter(lambda: f.read(1 << 20), b''):
                    h.update(chunk)
            _digests[key] = h.hexdigest()
        return _digests[key]
    except OSError:
        return None


def file_entry(role, path, **more):
    entry = {'role': role, 'name': os.path.basename(os.fspath(path)), 'sha256': file_sha256(path)}
    entry.update(more)
    return entry


def block(files: List[dict], **more) -> dict:
    """A provenance block over `files` (file_entry dicts), then `more` keys."""
    out = {'tool': TOOL, 'version': __version__, 'files': list(files)}
    out.update(more)
    return out


def of_run(cfg, results: dict) -> dict:
    """The results' provenance: the version, the `algorithm` scored (Table I's column),
    and the hashes of the ground truth and
    fiducials of `cfg` (a ScoringConfig), of the coded artifacts (each robot's for a
    team) and of the survey cloud of the results' map, when they scored one."""
    files = [file_entry('ground_truth', cfg.ground_truth)]
    if cfg.fiducials:   # (none for reports given in darpa: nothing is aligned)
        files.append(file_entry('fiducials', cfg.fiducials))
    if cfg.is_team:
        files += [file_entry('artifacts', path, robot=name) for name, path in cfg.robot_artifacts()]
    elif cfg.artifacts:
        files.append(file_entry('artifacts', cfg.artifacts))
    cloud = (results.get('map') or {}).get('ground_truth_cloud') if isinstance(
        results.get('map'), dict) else None
    if cloud:
        files.append(file_entry('ground_truth_cloud', cloud))
    return block(files, algorithm=cfg.algorithm)


def describe(prov: Optional[dict]) -> str:
    """One line: `subt_scoring 0.1.0; gt_sr_B.txt sha256 1a2b3c4d..., ...` ('' for none)."""
    if not isinstance(prov, dict):
        return ''
    parts = ['%s %s' % (prov.get('tool', TOOL), prov.get('version', '?'))]
    for f in prov.get('files') or []:
        if isinstance(f, dict):
            digest = f.get('sha256')
            parts.append('%s %s' % (f.get('name', ''),
                                    'sha256 ' + digest[:12] if digest else 'unreadable'))
    return '; '.join(parts)
