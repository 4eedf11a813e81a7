"""Writing a file so that a reader, or a crash, sees the old content or the new, never half.

The content goes to a hidden temporary file in the same directory, is flushed and fsynced,
renamed over the target, and the directory is fsynced so the rename itself survives a
power cut.
"""

import os


def write_text_atomic(path, text):
    """Replace `path` by `text` (UTF-8) atomically; creates the directory if needed."""
    write_bytes_atomic(path, [text.encode('utf-8')])


def write_bytes_atomic(path, chunks):
    """Replace `path` by the bytes-like objects of `chunks`, one after the other,
    atomically; creates the directory if needed. Chunks (a header, then a numpy array's
    buffer) are written as they are, so a large array is not copied into one bytes."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = os.path.join(directory, '.%s.tmp.%d' % (os.path.basename(path), os.getpid()))
    try:
        with open(tmp, 'wb') as f:
            for chunk in chunks:
                f.write(chunk)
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
