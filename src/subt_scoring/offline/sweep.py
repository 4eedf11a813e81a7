"""`subt_score sweep`: the paper's Table I as one command, runs x systems.

A played cell (a run played with a system) is one `roslaunch` of `score.launch ... record:=`
in its own ROS master: its own roscore on a free port, its own ROS_HOME and logs, so
cells never see each other's graph. `run_cell` does one cell from a plain, picklable
`CellSpec` and returns its files, so the same function runs in a local pool of threads
(`--jobs`) or as a Ray task (`--ray`), and the results are the same either way. A cell
that fails is tried once more, then shown as failed with its log; `--resume` skips the
cells whose results are in the output already.

Output in DIR: table.md, table.csv, table.tex (Table I), overview.png (every system on
every run), and per cell `cells/<run>/<system>/`: results.json, results.rmse.txt,
recording.bag (what the scoring depended on: rescore it offline with `subt_score score
--bag RUN --slam-bag recording.bag`), plot.png, cell.launch and launch.log.

A cell of a system already run (`system: recorded`: its SLAM bag or TUM file; with
`playback: false` the Odometry row too) is one `subt_score score` process instead, the
command a user would type (its cell.sh), writing results.json, results.rmse.txt,
plot.png and score.log: no ROS, no roscore, and the numbers of that command.
"""

import csv
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import xmlrpc.client
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from typing import Callable, Dict, List, Optional
import xml.etree.ElementTree as ElementTree
from xml.sax.saxutils import quoteattr

from ..atomic import write_text_atomic
from ..errors import ConfigError, SubtScoringError
from ..formats import read_coded_artifacts
from ..core.results import (format_table, read_results, results_problem, table_rows,
                            with_map_columns)
from .sweep_manifest import ESTIMATORS, OFFLINE_ARGS, Manifest, Run, System, is_bag

log = logging.getLogger(__name__)

RESULTS = 'results.json'
RECORDING = 'recording.bag'
LAUNCH_LOG = 'launch.log'
SCORE_LOG = 'score.log'
SCORE_COMMAND = 'cell.sh'
ATTEMPTS = 2  # a failed cell is tried once more


@dataclass
class CellSpec:
    """Everything a worker needs for one cell (paths absolute; JSON-able)."""
    run: str
    system: str
    directory: str            # cells/<run>/<system slug>, relative to the output
    launch_xml: str           # the cell's launch file, with {WORK} for its directory
    reports: int              # coded reports the results must hold when the cell is done
    timeout_s: float
    # an offline cell: `subt_score score`'s arguments, {WORK} for its directory (its
    # launch_xml is then '' and it has no timeout: it runs to its end)
    score_args: List[str] = field(default_factory=list)

    @property
    def log_name(self):
        return SCORE_LOG if self.score_args else LAUNCH_LOG


@dataclass
class CellOutcome:
    spec: CellSpec
    ok: bool
    attempts: int
    seconds: float
    files: Dict[str, bytes] = field(default_factory=dict)
    error: str = ''


# ---------------------------------------------------------------------- planning

def _arg(name, value):
    return '    <arg name=%s value=%s/>\n' % (quoteattr(name), quoteattr(str(value)))


def cell_launch(run: Run, system: System) -> str:
    """The cell's launch file: score.launch with the run's and system's arguments,
    recording into {WORK}; the adapter's parameters; the user's launch file beside."""
    args = {'bag': run.bag, 'rate': '%g' % run.rate, 'course': run.course,
            'config': run.config, 'artifacts': run.artifacts, 'ground_truth': run.ground_truth,
            'fiducials': run.fiducials, 'results': '{WORK}/' + RESULTS,
            'record': '{WORK}/' + RECORDING, 'algorithm': system.name}
    if system.system == 'odom_only':
        args['odom_only'] = 'true'
    elif system.system != 'launch':
        args['slam'] = system.system
    if system.record_topics:
        args['record_topics'] = ' '.join(system.record_topics)
    if system.wait_for:
        args['wait_for'] = ' '.join(system.wait_for)
    args.update(run.args)
    args.update(system.args)
    out = ['<launch>\n', '  <!-- sweep cell: run %s, system %s -->\n' % (
        run.name.replace('--', '- -'), system.name.replace('--', '- -'))]
    out.append('  <include file="$(find subt_scoring)/launch/score.launch">\n')
    out += [_arg(k, v) for k, v in args.items()]
    out.append('  </include>\n')
    for name, value in system.params.items():
        value = ('true' if value else 'false') if isinstance(value, bool) else value
        out.append('  <param name=%s value=%s/>\n' % (
            quoteattr('/%s_node/%s' % (system.system, name)), quoteattr(str(value))))
    if system.launch:
        out.append('  <include file=%s>\n' % quoteattr(system.launch))
        out += [_arg(k, v) for k, v in system.launch_args.items()]
        out.append('  </include>\n')
    out.append('</launch>\n')
    return ''.join(out)


def score_arguments(run: Run, system: System) -> List[str]:
    """`subt_score score`'s arguments for an offline cell: the run's bag with the
    system's SLAM bag (--slam-bag), its TUM file alone (--trajectory), or the bag with
    --odom-only; the run's and the system's `args:` as their options."""
    if system.system == 'odom_only':
        tf = ['--bag', run.bag, '--odom-only']
    elif is_bag(system.outputs[run.name]):
        tf = ['--bag', run.bag, '--slam-bag', system.outputs[run.name]]
    else:
        tf = ['--trajectory', system.outputs[run.name]]
    out = ['score'] + tf + ['--ground-truth', run.ground_truth, '--fiducials', run.fiducials,
                            '--artifacts', run.artifacts, '--run', run.name,
                            '--algorithm', system.name]
    args = dict(run.args)
    args.update(system.args)
    for name, value in args.items():
        option, flag = OFFLINE_ARGS[name]
        if not flag:
            out += [option] + value.split() if name == 'thresholds' else [option, value]
        elif value == 'true':
            out.append(option)
    return out + ['--json', '{WORK}/' + RESULTS]


def plan(manifest: Manifest) -> List[CellSpec]:
    specs = []
    for run, system in manifest.cells():
        reports = sum(1 for r in read_coded_artifacts(run.artifacts) if not r.is_fiducial)
        if not manifest.played(system):
            specs.append(CellSpec(run.name, system.name,
                                  os.path.join('cells', run.name, system.slug), '', reports,
                                  0.0, score_arguments(run, system)))
            continue
        specs.append(CellSpec(
            run.name, system.name, os.path.join('cells', run.name, system.slug),
            cell_launch(run, system), reports,
            # start-up and the end, then the playback (three times over on a loaded machine)
            120.0 + 3.0 * run.duration_s / run.rate))
    return specs


# ---------------------------------------------------------------------- one cell

def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _parent_pid(pid):
    try:
        with open('/proc/%d/stat' % pid) as f:
            return int(f.read().rsplit(')', 1)[1].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def _own_session():
    """In the child before exec: a session (process group) of its own, and SIGINT and
    SIGTERM delivered as by default. A Ray worker blocks SIGINT, and a blocked (or
    ignored) signal stays so across exec: roscore, roslaunch and every node it starts
    would not stop on it (roslaunch then waits 15 s per node before SIGTERM)."""
    os.setsid()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)


def _popen(cmd, **kwargs):
    return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            preexec_fn=_own_session, **kwargs)


def _stop(process, grace_s=20.0):
    """End a process group we started: SIGINT (roslaunch closes its nodes and bags),
    then SIGKILL after `grace_s`."""
    if process.poll() is not None:
        return
    try:
        os.killpg(process.pid, signal.SIGINT)
        process.wait(grace_s)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    except ProcessLookupError:
        pass


class Master:
    """A roscore of our own on a free port (checked to be ours: the master that
    answers is roscore's child), stopped on exit."""

    def __init__(self, env, log_file, tries=5):
        for _ in range(tries):
            self.port = _free_port()
            self.uri = 'http://127.0.0.1:%d' % self.port
            env['ROS_MASTER_URI'] = self.uri
            self.process = _popen(['roscore', '-p', str(self.port)], env=env, stdout=log_file)
            if self._ours(60.0):
                return
            _stop(self.process)
        raise SubtScoringError('could not start a roscore of its own (%d ports tried)' % tries)

    def _ours(self, timeout_s):
        deadline = time.time() + timeout_s
        proxy = xmlrpc.client.ServerProxy(self.uri)
        while time.time() < deadline and self.process.poll() is None:
            try:
                code, _, pid = proxy.getPid('/subt_sweep')
                if code == 1 and _parent_pid(pid) == self.process.pid:
                    return True
                if code == 1:
                    return False  # another master holds the port
            except (OSError, xmlrpc.client.Error):
                pass
            time.sleep(0.2)
        return False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        _stop(self.process)


def cell_problem(work, spec: CellSpec) -> str:
    """Why the cell's outputs are not those of a finished run ('' when they are)."""
    path = os.path.join(work, RESULTS)
    if not os.path.isfile(path):
        return 'no results file %s' % RESULTS
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        return '%s: %s' % (RESULTS, e)
    problem = results_problem(data)
    if problem:
        return '%s: %s' % (RESULTS, problem)
    if len(data['reports_detail']) != spec.reports:
        return '%s holds %d of the %d reports (the scoring node did not finish)' % (
            RESULTS, len(data['reports_detail']), spec.reports)
    if not spec.score_args and not os.path.isfile(os.path.join(work, RECORDING)):
        return 'the recording %s was not closed' % RECORDING
    return ''


def _attempt(spec: CellSpec, work):
    """One try of a cell in the directory `work`: ('' or what failed)."""
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(work, 'cell.launch'), 'w') as f:
        f.write(spec.launch_xml.replace('{WORK}', work))
    env = dict(os.environ, ROS_HOME=os.path.join(work, 'ros'),
               ROS_LOG_DIR=os.path.join(work, 'ros', 'log'), PWD=work)
    with open(os.path.join(work, LAUNCH_LOG), 'w') as log_file, \
            open(os.path.join(work, 'roscore.log'), 'w') as core_log:
        try:
            with Master(env, core_log):
                launch = _popen(['roslaunch', '--wait', os.path.join(work, 'cell.launch')],
                                env=env, cwd=work, stdout=log_file)
                try:
                    launch.wait(spec.timeout_s)
                except subprocess.TimeoutExpired:
                    _stop(launch)
                    return 'timed out after %.0f s' % spec.timeout_s
                finally:
                    _stop(launch)
        except (OSError, SubtScoringError) as e:
            return str(e)
    problem = cell_problem(work, spec)
    if not problem and launch.returncode not in (0, None):
        problem = 'roslaunch exited with %d' % launch.returncode
    return problem


def score_command(spec: CellSpec, work):
    """The offline cell's command: this Python's `-m subt_scoring score ...`."""
    return [sys.executable, '-m', 'subt_scoring'] + [a.replace('{WORK}', work)
                                                     for a in spec.score_args]


def _attempt_offline(spec: CellSpec, work):
    """An offline cell: `subt_score score` into `work` ('' or what failed)."""
    import shlex
    os.makedirs(work, exist_ok=True)
    argv = score_command(spec, work)
    with open(os.path.join(work, SCORE_COMMAND), 'w') as f:
        f.write('#!/bin/sh\n# sweep cell: run %s, system %s (rerun it alone: sh %s)\n'
                'subt_score %s\n' % (spec.run, spec.system, SCORE_COMMAND, ' '.join(
                    '"$(dirname "$0")"/' + shlex.quote(a[len('{WORK}/'):])
                    if a.startswith('{WORK}/') else shlex.quote(a) for a in spec.score_args)))
    with open(os.path.join(work, SCORE_LOG), 'w') as log_file:
        try:
            code = subprocess.call(argv, stdin=subprocess.DEVNULL, stdout=log_file,
                                   stderr=subprocess.STDOUT, cwd=work)
        except OSError as e:
            return str(e)
    if code != 0:
        with open(os.path.join(work, SCORE_LOG)) as f:
            last = (f.read().strip().splitlines() or [''])[-1]
        return 'subt_score score exited with %d: %s' % (code, last)
    return cell_problem(work, spec)


def _collect(work):
    """The cell's files (ROS logs included), relative path -> bytes."""
    files = {}
    for root, _, names in os.walk(work):
        for name in names:
            path = os.path.join(root, name)
            if os.path.isfile(path) and not os.path.islink(path):
                with open(path, 'rb') as f:
                    files[os.path.relpath(path, work)] = f.read()
    return files


def run_cell(spec) -> CellOutcome:
    """Run one cell (a CellSpec, or its dict from a Ray task), trying it once more if it
    fails; returns its files. Needs the subt_scoring workspace sourced (roscore,
    roslaunch, the package on ROS_PACKAGE_PATH) and the bags at the spec's paths."""
    spec = spec if isinstance(spec, CellSpec) else CellSpec(**spec)
    started = time.time()
    problem = ''
    attempts = 1 if spec.score_args else ATTEMPTS  # (an offline cell fails the same again)
    for attempt in range(1, attempts + 1):
        work = tempfile.mkdtemp(prefix='subt_sweep_')
        try:
            problem = (_attempt_offline if spec.score_args else _attempt)(spec, work)
            files = _collect(work)
        finally:
            shutil.rmtree(work, ignore_errors=True)
        if not problem:
            return CellOutcome(spec, True, attempt, time.time() - started, files)
        log.warning('cell %s x %s, try %d: %s', spec.run, spec.system, attempt, problem)
    return CellOutcome(spec, False, attempts, time.time() - started, files, problem)


# ---------------------------------------------------------------------- back ends

Report = Callable[[CellOutcome], None]


def run_local(specs: List[CellSpec], jobs: int, started: Callable[[CellSpec], None],
              report: Report):
    """Every cell in a pool of `jobs` threads (each cell is its own processes)."""
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        def one(spec):
            started(spec)
            return run_cell(spec)
        futures = [pool.submit(one, s) for s in specs]
        for future in as_completed(futures):
            report(future.result())


RAY_HELP = ('--ray needs the pip package ray on this machine and every worker (in the '
            'workspace\'s Python: .venv/bin/pip install -r requirements.txt)')


def run_ray(specs: List[CellSpec], address: str, jobs: int,
            started: Callable[[CellSpec], None], report: Report):
    """Every cell as a Ray task (one CPU each) on the cluster at `address`, or on a
    local Ray instance of `jobs` CPUs (`local`). Ray is imported here only."""
    try:
        import ray
    except ImportError as e:
        raise ConfigError('%s: %s' % (RAY_HELP, e)) from None
    options = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        if address == 'local':
            ray.init(num_cpus=max(1, jobs), **options)
        else:
            ray.init(address=address, **options)
    except Exception as e:  # ray raises ConnectionError, RuntimeError, ValueError...
        raise SubtScoringError('--ray %s: cannot connect (%s)' % (address, e)) from None
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_cell)
        pending = {}
        for spec in specs:
            pending[task.remote(asdict(spec))] = spec
            started(spec)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                spec = pending.pop(ref)
                try:
                    report(ray.get(ref))
                except Exception as e:  # the task itself failed (a worker died)
                    report(CellOutcome(spec, False, 1, 0.0, {}, 'Ray task failed: %s' % e))
    finally:
        ray.shutdown()


# ---------------------------------------------------------------------- progress

class Progress:
    """Cells done, running and failed: a bar rewritten in place on a terminal, else a
    line per finished cell."""

    def __init__(self, total, stream=None):
        self.total, self.stream = total, stream or sys.stderr
        self.done = self.running = self.failed = 0
        self.lock = threading.Lock()
        try:
            self.tty = self.stream.isatty()
        except (AttributeError, ValueError):
            self.tty = False

    def started(self, spec):
        with self.lock:
            self.running += 1
            self._draw()

    def finished(self, outcome: CellOutcome, summary):
        with self.lock:
            self.running = max(0, self.running - 1)
            self.done += 1
            self.failed += 0 if outcome.ok else 1
            if self.tty:
                self.stream.write('\r\033[K')
            self.stream.write('sweep: %s x %s: %s (%.0f s%s)\n' % (
                outcome.spec.run, outcome.spec.system, summary, outcome.seconds,
                ', %d tries' % outcome.attempts if outcome.attempts > 1 else ''))
            self._draw()

    def skipped(self, spec):
        with self.lock:
            self.done += 1
            self._draw()

    def _draw(self):
        if self.tty:
            width = 30
            filled = width * self.done // max(1, self.total)
            self.stream.write('\r\033[Ksweep [%s%s] %d/%d done, %d running, %d failed' % (
                '#' * filled, '.' * (width - filled), self.done, self.total, self.running,
                self.failed))
        self.stream.flush()

    def close(self):
        if self.tty:
            self.stream.write('\n')
            self.stream.flush()


# ---------------------------------------------------------------------- outputs

def _write_files(out_dir, outcome: CellOutcome):
    directory = os.path.join(out_dir, outcome.spec.directory)
    if os.path.isdir(directory):
        shutil.rmtree(directory)
    for rel, data in outcome.files.items():
        path = os.path.join(directory, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = path + '.tmp'
        with open(tmp, 'wb') as f:
            f.write(data)
        os.replace(tmp, path)
    return directory


def _summary(results):
    rmse = results['rmse']
    return '%d/%d scored, RMSE %s' % (results['score'], results['reports'],
                                      '-' if rmse is None else '%.2f m' % rmse)


def finished_results(out_dir, spec: CellSpec):
    """The results of a cell already in the output (for --resume), or None."""
    directory = os.path.join(out_dir, spec.directory)
    if cell_problem(directory, spec):
        return None
    return read_results(os.path.join(directory, RESULTS))


@dataclass
class SweepCell:
    """One cell of a sweep's output as `read_output` finds it: `system` is Table I's
    Algorithm (the cell.launch's `algorithm`), `directory` its folder's name under
    cells/<run>/; `results` None for a cell that failed, with the `problem`."""
    run: str
    system: str
    directory: str
    results: Optional[dict]
    problem: str = ''


def _cell_algorithm(directory):
    """Table I's Algorithm of a cell: its cell.launch's `algorithm`, or its cell.sh's
    `--algorithm` (an offline cell)."""
    try:
        root = ElementTree.parse(os.path.join(directory, 'cell.launch')).getroot()
    except (OSError, ElementTree.ParseError):
        import shlex
        try:
            with open(os.path.join(directory, SCORE_COMMAND)) as f:
                words = shlex.split(f.read(), comments=True)
        except (OSError, ValueError):
            return None
        return next((b for a, b in zip(words, words[1:]) if a == '--algorithm'), None)
    return next((a.get('value') for a in root.iter('arg') if a.get('name') == 'algorithm'), None)


def read_output(out_dir) -> List[SweepCell]:
    """The cells of a sweep's output folder (`cells/<run>/<system>/`), in Table I's order
    (table.csv's rows; cells it does not list after them, by name). SubtScoringError
    when `out_dir` has no cells: it is no sweep's output."""
    cells_dir = os.path.join(out_dir, 'cells')
    found = []
    for run in sorted(os.listdir(cells_dir)) if os.path.isdir(cells_dir) else []:
        run_dir = os.path.join(cells_dir, run)
        for name in sorted(os.listdir(run_dir)) if os.path.isdir(run_dir) else []:
            directory = os.path.join(run_dir, name)
            if not os.path.isdir(directory):
                continue
            results, problem = None, ''
            try:
                results = read_results(os.path.join(directory, RESULTS))
            except SubtScoringError as e:
                log_name = SCORE_LOG if os.path.isfile(os.path.join(directory, SCORE_LOG)) \
                    else LAUNCH_LOG
                problem = '%s (see %s)' % (e, os.path.join('cells', run, name, log_name))
            found.append(SweepCell(run, _cell_algorithm(directory) or name, name, results,
                                   problem))
    order = {}
    try:
        with open(os.path.join(out_dir, 'table.csv'), encoding='utf-8') as f:
            for row in csv.reader(f):
                if len(row) > 2 and row[0] != 'Run':
                    order.setdefault((row[0], row[2]), len(order))
    except OSError:
        pass
    if not found:
        raise SubtScoringError('%s: not a results file nor a sweep\'s output (no '
                               'cells/RUN/SYSTEM/results.json in it)' % out_dir)
    return sorted(found, key=lambda c: (order.get((c.run, c.system), len(order)), c.run,
                                        c.system))


def plot_cell(directory, run: Run):
    """The cell's top-down plot, with the robot's path from its recording (an offline
    cell has none: its reports only)."""
    from ..formats import read_fiducials, read_ground_truth
    from .plots import plot_results, recorded_path
    results = read_results(os.path.join(directory, RESULTS))
    recording = os.path.join(directory, RECORDING)
    path = recorded_path(recording) if os.path.isfile(recording) else None
    plot_results(results, read_ground_truth(run.ground_truth), os.path.join(directory, 'plot.png'),
                 read_fiducials(run.fiducials), path, course=run.course)


@dataclass
class SweepResult:
    rows: List[list]
    results: Dict[tuple, dict]          # (run, system) -> results
    failed: Dict[tuple, str]            # (run, system) -> log path and reason
    out_dir: str


def table_of(manifest: Manifest, results, failed, out_dir):
    """Table I rows in the manifest's order; a failed cell is a row saying so with its
    log's path."""
    per_file = []
    for run, system in manifest.cells():
        key = (run.name, system.name)
        if key in results:
            per_file.append((results[key], table_rows(results[key], system.name,
                                                      robot_column=False)))
        elif key in failed:
            per_file.append(({}, [[run.name, '-', system.name, 'failed: ' + failed[key], '-', '-',
                                   '-']]))
    return with_map_columns(per_file)


def write_tables(out_dir, rows):
    for name, fmt in (('table.md', 'markdown'), ('table.csv', 'csv'), ('table.tex', 'latex')):
        write_text_atomic(os.path.join(out_dir, name), format_table(rows, fmt) + '\n')


def sweep(manifest: Manifest, out_dir, jobs=None, ray_address=None, resume=False,
          stream=None) -> SweepResult:
    """Run every cell of the manifest (the ones not done yet with `resume`) and write
    the tables, the overview figure and every cell's files into `out_dir`."""
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ConfigError('--jobs: must be >= 1, got %d' % jobs)
    out_dir = os.path.abspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    runs = {r.name: r for r in manifest.runs}
    specs = plan(manifest)
    results, failed = {}, {}
    progress = Progress(len(specs), stream)
    todo = []
    for spec in specs:
        done = finished_results(out_dir, spec) if resume else None
        if done is not None:
            results[(spec.run, spec.system)] = done
            progress.skipped(spec)
        else:
            todo.append(spec)
    lock = threading.Lock()

    def report(outcome: CellOutcome):
        with lock:
            directory = _write_files(out_dir, outcome)
            key = (outcome.spec.run, outcome.spec.system)
            if outcome.ok:
                results[key] = read_results(os.path.join(directory, RESULTS))
                try:
                    plot_cell(directory, runs[outcome.spec.run])
                except SubtScoringError as e:
                    log.warning('%s: no plot: %s', directory, e)
                summary = _summary(results[key])
            else:
                logs = os.path.relpath(os.path.join(directory, outcome.spec.log_name), out_dir)
                failed[key] = '%s (%s)' % (logs, outcome.error)
                summary = 'FAILED: %s, see %s' % (outcome.error, logs)
            progress.finished(outcome, summary)
    try:
        if ray_address:
            run_ray(todo, ray_address, jobs, progress.started, report)
        else:
            run_local(todo, jobs, progress.started, report)
    finally:
        progress.close()
    rows = table_of(manifest, results, failed, out_dir)
    write_tables(out_dir, rows)
    if results:
        from .plots import plot_overview
        plot_overview([(r.name, s.name, results.get((r.name, s.name)))
                       for r, s in manifest.cells()], os.path.join(out_dir, 'overview.png'))
    return SweepResult(rows, results, failed, out_dir)
