"""Writing a file so that a reader, or a crash, sees the old content or the new, never half.

The text goes to a hidden temporary file in the same directory, is flushed and fsynced,
renamed over the target, and the directory is fsynced so the rename itself survives a
power cut.
"""

import os


def write_text_atomic(path, text):
    """Replace `path` by `text` (UTF-8) atomically; creates the directory if needed."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = os.path.join(directory, '.%s.tmp.%d' % (os.path.basename(path), os.getpid()))
    try:
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
