"""Waiting in tests without a wall-clock deadline: as long as the thing waited for moves.

A test that gives a subprocess 60 s fails on a machine four times slower than the one it
was written on, although the subprocess would have printed the same thing a minute later
(`make_sample_run` beside two rostests and two CPU hogs took longer than the 60 s
test_sample_runs gave it). What these helpers wait for instead is progress, and they give
up only after `stall_s` wall seconds without any:

- `run(cmd, ...)`: `subprocess.run` for tests: the process (and every process it started)
  is making progress while it uses CPU time, prints, or writes files under `watch`
  directories; it is stopped after `stall_s` with none, and the test fails with a line
  saying so. A process blocked for ever (a deadlock, a lost message it waits for) is
  stopped; a slow one is waited for.
- `wait_until(predicate, what, progress=...)`: a condition, waiting while `progress()`
  (a value the caller watches, e.g. a subscriber count, a file size) changes.

Each process's CPU time comes from /proc (Linux): utime + stime of the process and of its
descendants, alive or reaped.
"""

import os
import subprocess
import threading
import time

#: wall seconds without any progress before a wait gives up
STALL_S = 120.0
_TICKS = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100


def _children():
    """{pid: parent pid} of every process (from /proc)."""
    out = {}
    for name in os.listdir('/proc'):
        if name.isdigit():
            try:
                with open('/proc/%s/stat' % name) as f:
                    fields = f.read().rsplit(')', 1)[1].split()
                out[int(name)] = int(fields[1])
            except (OSError, IndexError, ValueError):
                pass
    return out


def cpu_seconds(pid):
    """CPU seconds used by `pid` and its descendants: their own (utime, stime) and their
    reaped children's (cutime, cstime); 0 once it is gone."""
    parents = _children()
    tree, todo = set(), [pid]
    while todo:
        p = todo.pop()
        if p in tree:
            continue
        tree.add(p)
        todo.extend(c for c, parent in parents.items() if parent == p)
    total = 0
    for p in tree:
        try:
            with open('/proc/%d/stat' % p) as f:
                fields = f.read().rsplit(')', 1)[1].split()
            total += sum(int(v) for v in fields[11:15])   # utime stime cutime cstime
        except (OSError, IndexError, ValueError):
            pass
    return total / float(_TICKS)


def tree_size(path):
    """Bytes of the files under `path` (0 when it does not exist)."""
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass
    return total


def run(cmd, stall_s=STALL_S, watch=(), check=False, capture_output=False, stdout=None,
        stderr=None, text=False, input=None, **popen_kw):
    """`subprocess.run(cmd, ...)` with no deadline: the process runs as long as it (or a
    process it started) uses CPU, prints or writes under `watch`, and is killed after
    `stall_s` wall seconds with none: then AssertionError, naming the command and what it
    had printed. `check` raises CalledProcessError on a non-zero exit, as run's does."""
    if capture_output:
        stdout = stderr = subprocess.PIPE
    if input is not None:
        popen_kw['stdin'] = subprocess.PIPE
    proc = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, text=text, **popen_kw)
    chunks = {'out': [], 'err': []}

    def drain(stream, key):
        for piece in iter(lambda: stream.read(4096), '' if text else b''):
            chunks[key].append(piece)
    readers = []
    for stream, key in ((proc.stdout, 'out'), (proc.stderr, 'err')):
        if stream is not None:
            readers.append(threading.Thread(target=drain, args=(stream, key), daemon=True))
            readers[-1].start()
    if input is not None:
        proc.stdin.write(input)
        proc.stdin.close()
    watch = [watch] if isinstance(watch, (str, os.PathLike)) else list(watch)
    state, moved, stalled = None, time.time(), False
    while proc.poll() is None:
        time.sleep(0.5)
        now = (round(cpu_seconds(proc.pid), 2), len(chunks['out']), len(chunks['err']),
               tuple(tree_size(w) for w in watch))
        if now != state:
            state, moved = now, time.time()
        elif time.time() - moved > stall_s:
            stalled = True
            proc.kill()
            break
    proc.wait()
    for r in readers:
        r.join()
    join = ''.join if text else b''.join
    out = join(chunks['out']) if proc.stdout is not None else None
    err = join(chunks['err']) if proc.stderr is not None else None
    if stalled:
        tail = (err or out or '')[-2000:]
        raise AssertionError('%s: stopped after %.0f s without progress (no CPU time used, '
                             'nothing printed or written): %s'
                             % (' '.join(str(c) for c in cmd), stall_s, tail))
    done = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    if check and proc.returncode:
        raise subprocess.CalledProcessError(proc.returncode, proc.args, out, err)
    return done


def wait_until(predicate, what, progress=None, stall_s=STALL_S, period=0.1):
    """Return once `predicate()` holds, waiting while `progress()` changes (without it,
    only `stall_s` from the start); AssertionError after `stall_s` without a change."""
    last, moved = (progress() if progress else None), time.time()
    while True:
        if predicate():
            return
        now = progress() if progress else None
        if now != last:
            last, moved = now, time.time()
        elif time.time() - moved > stall_s:
            raise AssertionError('%s: no progress for %.0f s (last: %r)' % (what, stall_s, last))
        time.sleep(period)
