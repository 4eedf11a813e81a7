"""The docs cannot fall out of date: README.md and doc/*.md against the code.

- every relative link and `#anchor` in README.md and doc/*.md resolves (GitHub's anchor
  rules: lowercase, punctuation dropped, spaces to `-`, repeats numbered);
- every argument of launch/score.launch (those a user can set: no fixed `value=`) is
  named in doc/scoring.md, every argument of launch/code.launch in doc/coding.md;
- every option `subt_score SUBCOMMAND --help` prints is in that subcommand's section of
  doc/offline.md;
- every private parameter a node reads (`rospy.get_param('~name'...)` in scripts/,
  frame_aligner's `readParam(pnh, "name"...)`) is in its node's section of doc/nodes.md;
- every key the results JSON can carry is in doc/formats.md: collected from real
  offline scorings (a single robot with a map, a team) and, for the keys only a live
  run writes, from a list whose every key is checked to be in the code that writes it.

Each check is a function of texts, so the tests at the end can show it bites: one
undocumented argument, option, parameter, key or a broken link added, and it fails.
"""

import progress  # (test/progress.py: no deadline, a stall)
import argparse
import ast
import importlib.machinery
import importlib.util
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOC = os.path.join(ROOT, 'doc')
ART = os.path.join(ROOT, 'artifacts')
GT = os.path.join(ROOT, 'ground_truth', 'gt_sr_B.txt')
FIDUCIALS = os.path.join(ROOT, 'ground_truth', 'fiducials_sr.txt')


def read(path):
    with open(path, encoding='utf-8') as f:
        return f.read()


def pages():
    """{path: text} of README.md and every doc/*.md."""
    paths = [os.path.join(ROOT, 'README.md')] + sorted(
        os.path.join(DOC, n) for n in os.listdir(DOC) if n.endswith('.md'))
    return {p: read(p) for p in paths}


# ---------------------------------------------------------------- links and anchors

FENCE = re.compile(r'^```.*?^```', re.S | re.M)
INLINE_CODE = re.compile(r'`[^`\n]*`')
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)(?:\s+"[^"]*")?\)')


def prose(text):
    """The text without code blocks and inline code (a `[x](y)` there is not a link)."""
    return INLINE_CODE.sub('', FENCE.sub('', text))


def slug(heading):
    """GitHub's anchor of a heading: lowercase, punctuation dropped (but - and _),
    spaces to -."""
    text = re.sub(r'!?\[([^\]]*)\]\([^)]*\)', r'\1', heading.strip())  # a link: its text
    text = text.lower()
    text = ''.join(c for c in text if c.isalnum() or c in ' -_')
    return text.replace(' ', '-')


def anchors(text):
    """Every heading's anchor in a markdown text, numbered as GitHub numbers repeats."""
    seen, out = {}, set()
    for line in FENCE.sub('', text).splitlines():
        m = re.match(r'^#{1,6}\s+(.*?)\s*#*\s*$', line)
        if not m:
            continue
        base = slug(m.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else '%s-%d' % (base, n))
    return out


def broken_links(docs):
    """'file: target (why)' for every relative link or anchor of `docs` ({path: text})
    that does not resolve."""
    out = []
    for path, text in docs.items():
        for target in LINK.findall(prose(text)):
            if re.match(r'^[a-z][a-z0-9+.-]*:', target):  # https:, mailto:
                continue
            file, _, anchor = target.partition('#')
            dest = os.path.normpath(os.path.join(os.path.dirname(path), file)) if file else path
            where = '%s: %s' % (os.path.relpath(path, ROOT), target)
            if not os.path.exists(dest):
                out.append('%s (no such file %s)' % (where, os.path.relpath(dest, ROOT)))
                continue
            if anchor:
                if not dest.endswith('.md'):
                    out.append('%s (an anchor in a file that is not markdown)' % where)
                    continue
                heads = anchors(docs[dest] if dest in docs else read(dest))
                if anchor not in heads:
                    out.append('%s (no heading with anchor #%s)' % (where, anchor))
    return out


def test_every_relative_link_and_anchor_resolves():
    broken = broken_links(pages())
    assert not broken, 'links that do not resolve:\n  ' + '\n  '.join(broken)


def test_anchor_rules_are_githubs():
    assert slug("Maps: coverage and deviation (the paper's Fig. 6)") == \
        'maps-coverage-and-deviation-the-papers-fig-6'
    assert slug('Table I of many runs: `subt_score sweep`') == \
        'table-i-of-many-runs-subt_score-sweep'
    assert anchors('# A\n## A\n```\n# not a heading\n```\n') == {'a', 'a-1'}


# ---------------------------------------------------------------- launch arguments

def launch_args(xml_text, settable_only=True):
    """The `<arg name=...>` of a launch file; with `settable_only`, those without a fixed
    `value=` (what a user can pass on the command line)."""
    root = ET.fromstring(xml_text)
    return [a.get('name') for a in root.iter('arg')
            if not (settable_only and a.get('value') is not None)]


def named(name, text):
    """True when `name` is in `text` as code (`name`, `name:=`, `~name`, `--name`...)."""
    return re.search(r'`[~-]*%s(?![\w-])' % re.escape(name), text) is not None


def undocumented_args(xml_text, doc_text):
    return [n for n in launch_args(xml_text) if not named(n, doc_text)]


@pytest.mark.parametrize('launch, page', [('score.launch', 'scoring.md'),
                                          ('code.launch', 'coding.md')])
def test_every_launch_argument_is_documented(launch, page):
    missing = undocumented_args(read(os.path.join(ROOT, 'launch', launch)),
                                read(os.path.join(DOC, page)))
    assert not missing, '%s arguments not in doc/%s: %s' % (launch, page, ', '.join(missing))


# ---------------------------------------------------------------- subt_score options

def cli_parser():
    """scripts/subt_score's own argparse parser (build_parser), imported from the file."""
    sys.path.insert(0, os.path.join(ROOT, 'src'))
    loader = importlib.machinery.SourceFileLoader('subt_score_cli_for_docs',
                                                  os.path.join(ROOT, 'scripts', 'subt_score'))
    spec = importlib.util.spec_from_loader(loader.name, loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module.build_parser()


def cli_options(parser):
    """{subcommand: [every option string its --help prints]}, '' for the top level."""
    def printed(p):
        return [o for a in p._actions if a.help != argparse.SUPPRESS
                and not isinstance(a, argparse._HelpAction) for o in a.option_strings]
    out = {'': printed(parser)}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, p in action.choices.items():
                out[name] = printed(p)
    return out


def section(text, heading_pattern):
    """The text of the section whose heading matches `heading_pattern` (a regex), up to
    the next heading of the same or a higher level; '' when there is none."""
    lines = text.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r'^(#{1,6})\s+(.*)$', line)
        if m and re.search(heading_pattern, m.group(2)):
            level = len(m.group(1))
            body = []
            for rest in lines[i + 1:]:
                h = re.match(r'^(#{1,6})\s', rest)
                if h and len(h.group(1)) <= level:
                    break
                body.append(rest)
            return '\n'.join(body)
    return ''


def undocumented_options(options, doc_text):
    """'subcommand: --option' for each option not in that subcommand's section of the
    page (`### subt_score NAME`; the top level's anywhere on it)."""
    out = []
    for command, opts in options.items():
        where = section(doc_text, r'`subt_score %s`' % re.escape(command)) if command \
            else doc_text
        for o in opts:
            if not named(o, where):
                out.append('%s: %s' % (command or 'subt_score', o))
    return out


def test_every_subt_score_option_is_documented():
    missing = undocumented_options(cli_options(cli_parser()), read(os.path.join(DOC, 'offline.md')))
    assert not missing, ('options not in their subcommand\'s section of doc/offline.md: '
                         + ', '.join(missing))


def test_help_opens_with_what_it_does_and_ends_with_an_example():
    parser = cli_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in [('', parser)] + list(subs.choices.items()):
        assert p.description and p.description.strip(), name
        if name:
            assert '\n' not in p.description.strip(), '%s: one line of what it does' % name
        assert p.epilog and p.epilog.startswith('example:\n  subt_score '), name


# ---------------------------------------------------------------- node parameters

PY_PARAM = re.compile(r'''get_param\(\s*['"]~(\w+)['"]''')
# a name the code builds (get_param('~' + name)): listed by the dynamic readers below
PY_DYNAMIC = re.compile(r'''get_param\(\s*['"]~['"]\s*\+''')
CPP_PARAM = re.compile(r'''(?:readParam\(\s*\w+\s*,\s*|\.(?:param|getParam|hasParam)\s*'''
                       r'''(?:<[^>]*>)?\s*\(\s*)"(\w+)"''')


def scoring_config_names():
    sys.path.insert(0, os.path.join(ROOT, 'src'))
    from subt_scoring.core.config import ScoringConfig
    return list(ScoringConfig.defaults())


def literal_dict_keys(source, name):
    """The keys of the module-level dict literal `name = {...}` in a script."""
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', None) == name
                                                for t in node.targets):
            return [k.value for k in node.value.keys]
    raise AssertionError('no %s = {...} in the script' % name)


def estimator_parameter_names():
    sys.path.insert(0, os.path.join(ROOT, 'src'))
    from subt_scoring.core.lidar_odometry import ESTIMATORS
    return sorted({p for cls in ESTIMATORS.values() for p in cls.PARAMETERS})


def literal_pairs_names(source, name):
    """The first items of the module-level tuple `name = (('a', default), ...)`."""
    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and any(getattr(t, 'id', None) == name
                                                for t in node.targets):
            return [pair.elts[0].value for pair in node.value.elts]
    raise AssertionError('no %s = (...) in the module' % name)


def package_source(relative):
    return read(os.path.join(ROOT, 'src', 'subt_scoring', relative))


# how each script builds the parameter names it reads with get_param('~' + name) (the
# node's core lists them: online.scoring_run.RUN_DEFAULTS, coding.run.DEFAULTS,
# maps.live_run.PARAMETERS)
DYNAMIC_READERS = {
    'scoring_node': lambda source: scoring_config_names() + literal_dict_keys(
        package_source('online/scoring_run.py'), 'RUN_DEFAULTS'),
    'coding_node': lambda source: literal_dict_keys(package_source('coding/run.py'),
                                                    'DEFAULTS'),
    'map_scoring': lambda source: literal_pairs_names(package_source('maps/live_run.py'),
                                                      'PARAMETERS'),
    'lidar_odometry.py': lambda source: estimator_parameter_names(),
}


def script_params(name, source):
    """Every private parameter a Python node script reads."""
    names = PY_PARAM.findall(source)
    if PY_DYNAMIC.search(source):
        assert name in DYNAMIC_READERS, (
            '%s reads parameters by a name it builds (get_param(\'~\' + ...)): tell '
            'test_docs.DYNAMIC_READERS how to list them' % name)
        names += DYNAMIC_READERS[name](source)
    return sorted(set(names))


def node_params():
    """{node file name: [private parameters]} for scripts/* and frame_aligner.cpp."""
    out = {}
    scripts = os.path.join(ROOT, 'scripts')
    for name in sorted(os.listdir(scripts)):
        path = os.path.join(scripts, name)
        if not os.path.isfile(path):
            continue
        try:
            source = read(path)
        except UnicodeDecodeError:
            continue
        params = script_params(name, source)
        if params:
            out[name] = params
    out['frame_aligner'] = sorted(set(CPP_PARAM.findall(
        read(os.path.join(ROOT, 'src', 'frame_aligner.cpp')))))
    return out


def undocumented_params(params, doc_text):
    """'node: ~param' for each parameter not in the node's section of the page (the
    section whose heading names the node's file, e.g. `scoring_node`, lidar_odometry.py)."""
    out = []
    for node, names in params.items():
        where = section(doc_text, re.escape(node))
        if not where:
            out.append('%s: no section whose heading names it' % node)
            continue
        out += ['%s: ~%s' % (node, n) for n in names if '`~%s`' % n not in where]
    return out


def test_every_node_parameter_is_documented():
    params = node_params()
    assert {'scoring_node', 'frame_aligner', 'map_scoring', 'coding_node', 'tf_filter',
            'lidar_odometry.py'} <= set(params), params
    assert 'min_fiducials' in params['frame_aligner'] and 'voxel_size' in \
        params['lidar_odometry.py'] and 'ground_truth' in params['scoring_node']
    missing = undocumented_params(params, read(os.path.join(DOC, 'nodes.md')))
    assert not missing, 'parameters not in their node\'s section of doc/nodes.md: ' + \
        ', '.join(missing)


# ---------------------------------------------------------------- results JSON keys

# dictionaries keyed by data (frame links, robot names, fiducials...), not by the
# contract's names: their keys are not documented one by one; where their values are
# objects of the contract (a robot's results, an alignment block) those are walked.
DATA_KEYED = {'tf_repeated', 'tf_invalid', 'missing', 'contributed', 'residuals',
              'leave_one_out', 'rejected', 'thresholds', 'robots'}

# keys only a live run writes, and the file that writes each (checked to hold it, so
# this list cannot outlive the code)
ONLINE_ONLY = {
    'src/subt_scoring/online/live.py': ['live_reports', 'live_summary', 'robot', 'frame', 'spent',
                                 'received', 'reports_left'],
    'src/subt_scoring/online/tf_delivery.py': ['rate', 'bag_samples', 'received', 'missing',
                                        'backlog_s', 'hint', 'of', 'first_missing',
                                        'last_received', 'last_in_bag'],
    'src/subt_scoring/online/scoring_run.py': ['tf_delivery', 'path_darpa', 'slam_input'],
    # a LiDAR SLAM's input and what it took (scoring_node, with slam:=)
    'src/subt_scoring/online/slam_input.py': ['topic', 'scans', 'processed', 'dropped'],
    # map_scoring's ~finish: the results' "map" block of a live run
    'src/subt_scoring/maps/live_run.py': ['comparisons', 'skipped_states', 'thinned', 'export'],
}


def walk_keys(value, out, parent=None):
    """Every key of the contract in a results value, recursively."""
    if isinstance(value, dict):
        for key, v in value.items():
            if parent in DATA_KEYED or (parent == 'alignment' and isinstance(v, dict)
                                        and 'T_darpa_map' in v):
                walk_keys(v, out, None if parent == 'alignment' else key)
                continue
            out.add(key)
            walk_keys(v, out, key)
    elif isinstance(value, list):
        for v in value:
            walk_keys(v, out, parent)
    return out


def bag(name):
    path = os.path.join(ART, name)
    if not os.path.exists(path):
        pytest.skip('%s is made by make bags' % name)
    return path


def offline_results(tmp_path, name, *args):
    out = tmp_path / (name + '.json')
    p = progress.run([sys.executable, os.path.join(ROOT, 'scripts', 'subt_score'), 'score',
                        '--ground-truth', GT, '--fiducials', FIDUCIALS, '--json', str(out)]
                       + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text())


@pytest.fixture(scope='module')
def results_keys(tmp_path_factory):
    """Every key real offline scorings write: the sample run with a scored map (its map
    bag against the course cloud), extra thresholds and a budget; and the two-robot run."""
    tmp = tmp_path_factory.mktemp('docs')
    single = offline_results(
        tmp, 'single', '--bag', bag('sample_sr.bag'), '--odom-only',
        '--artifacts', os.path.join(ART, 'sample_sr.bag.artifacts'), '--thresholds', '2.5',
        '--report-limit', '40', '--ground-truth-cloud', bag('sr_course_cloud.pcd'),
        '--cloud-bag', bag('sample_sr_map.bag'), '--cloud-topic', '/slam/map')
    team = offline_results(
        tmp, 'team', '--bag', bag('sr_team.bag'), '--odom-only',
        '--robot', 'chinook:' + os.path.join(ART, 'sr_team.chinook.artifacts'),
        '--robot', 'husky:' + os.path.join(ART, 'sr_team.husky.artifacts'))
    # SubT Challenge data: reports given in darpa with DARPA's verdicts, a map in darpa
    out = tmp / 'challenge.json'
    p = progress.run([sys.executable, os.path.join(ROOT, 'scripts', 'subt_score'), 'score',
                      '--reports-bag', bag('subt_challenge.bag'), '--ground-truth',
                      os.path.join(ART, 'subt_challenge_artifacts.csv'),
                      '--ground-truth-cloud', bag('subt_challenge_survey.pcd'), '--cloud-bag',
                      bag('subt_challenge.bag'), '--cloud-topic', '/cloud', '--json', str(out)],
                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    keys = walk_keys(team, walk_keys(single, walk_keys(json.loads(out.read_text()), set())))
    for path, online in ONLINE_ONLY.items():
        source = read(os.path.join(ROOT, path))
        for key in online:
            # a string literal, or a keyword argument (map_block(..., comparisons=...))
            assert re.search(r'''['"]%s['"]|\b%s=''' % (re.escape(key), re.escape(key)),
                             source), (
                'test_docs.ONLINE_ONLY: %s no longer writes %r' % (path, key))
            keys.add(key)
    return keys


def undocumented_keys(keys, doc_text):
    return sorted(k for k in keys if not re.search(r'`"?%s"?`|"%s"' % (re.escape(k), re.escape(k)),
                                                   doc_text))


def test_every_results_key_is_documented(results_keys):
    assert {'score', 'reports_detail', 'path_darpa', 'map', 'curve', 'team', 'final',
            'tf_repeated', 'thresholds', 'darpa_verdicts', 'points_scored',
            'alignment_given'} <= results_keys, sorted(results_keys)
    missing = undocumented_keys(results_keys, read(os.path.join(DOC, 'formats.md')))
    assert not missing, 'results keys not in doc/formats.md: ' + ', '.join(missing)


# ---------------------------------------------------------------- the checks bite

def test_an_undocumented_launch_argument_fails():
    xml = read(os.path.join(ROOT, 'launch', 'score.launch'))
    doc = read(os.path.join(DOC, 'scoring.md'))
    added = xml.replace('</launch>', '<arg name="brand_new_argument" default="1"/>\n'
                        '<arg name="fixed_one" value="2"/>\n</launch>')
    assert undocumented_args(added, doc) == ['brand_new_argument']


def test_an_undocumented_option_fails():
    parser = cli_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    subs.choices['score'].add_argument('--brand-new-option', help='not in the docs')
    subs.choices['plot'].add_argument('--hidden-one', help=argparse.SUPPRESS)
    missing = undocumented_options(cli_options(parser), read(os.path.join(DOC, 'offline.md')))
    assert missing == ['score: --brand-new-option']
    # an option documented under another subcommand is not documented for this one
    subs.choices['table'].add_argument('--odom-only', action='store_true', help='x')
    assert 'table: --odom-only' in undocumented_options(cli_options(parser),
                                                        read(os.path.join(DOC, 'offline.md')))


def test_an_undocumented_parameter_fails():
    source = read(os.path.join(ROOT, 'scripts', 'map_scoring'))
    params = {'map_scoring': script_params('map_scoring', source + "\nrospy.get_param("
                                           "'~brand_new_param', 1)\n")}
    cpp = read(os.path.join(ROOT, 'src', 'frame_aligner.cpp')) + \
        '\n  readParam(pnh, "new_cpp_param", &x, "a bool", &errors);\n'
    params['frame_aligner'] = sorted(set(CPP_PARAM.findall(cpp)))
    assert undocumented_params(params, read(os.path.join(DOC, 'nodes.md'))) == [
        'map_scoring: ~brand_new_param', 'frame_aligner: ~new_cpp_param']
    with pytest.raises(AssertionError, match='DYNAMIC_READERS'):
        script_params('tf_filter', "rospy.get_param('~' + name)")


def test_an_undocumented_results_key_fails(results_keys):
    doc = read(os.path.join(DOC, 'formats.md'))
    keys = walk_keys({'score': 1, 'map': {'brand_new_key': 1},
                      'tf_repeated': {'a -> b': 3}}, set(results_keys))
    assert undocumented_keys(keys, doc) == ['brand_new_key']


def test_a_broken_link_or_anchor_fails():
    docs = pages()
    readme = os.path.join(ROOT, 'README.md')
    docs[readme] += ('\n[gone](doc/no_such_page.md) [bad](doc/maps.md#no-such-heading) '
                     '`[in code](nowhere.md)` [web](https://example.org/x.md)\n')
    broken = broken_links(docs)
    assert broken == ['README.md: doc/no_such_page.md (no such file doc/no_such_page.md)',
                      'README.md: doc/maps.md#no-such-heading (no heading with anchor '
                      '#no-such-heading)']


def test_the_python_api_example_runs_as_written(tmp_path):
    """doc/offline.md's "From Python" block, run in a folder where `subt_score sample
    sample_sr --out samples` wrote the sample: it prints the score and RMSE the CLI's
    results file of the same run holds."""
    text = section(read(os.path.join(DOC, 'offline.md')), r'^From Python$')
    code = re.findall(r'```python\n(.*?)```', text, re.S)
    assert len(code) == 1, text
    cli = [sys.executable, os.path.join(ROOT, 'scripts', 'subt_score')]
    p = progress.run(cli + ['sample', 'sample_sr', '--out', 'samples'], cwd=str(tmp_path),
                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    p = progress.run([sys.executable, '-c', code[0]], cwd=str(tmp_path), stdout=subprocess.PIPE,
                     stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, p.stderr
    out = p.stdout.splitlines()
    expected = offline_results(tmp_path, 'cli', '--bag', str(tmp_path / 'samples' / 'sample_sr.bag'),
                               '--odom-only', '--artifacts',
                               str(tmp_path / 'samples' / 'sample_sr.bag.artifacts'))
    assert out[0] == 'score %d/%d, RMSE %.2f m' % (expected['score'], expected['reports'],
                                                   expected['rmse'])
    assert out[0] in text  # the page says what it prints
    assert len(out) == 1 + len(expected['reports_detail'])


def shell_commands(text):
    """The commands of a page's unlabelled code blocks, a command a line (a trailing
    backslash continues it), `#` comments dropped."""
    out = []
    for block in re.findall(r'^ *```\n(.*?)^ *```', text, re.S | re.M):
        for line in block.replace('\\\n', ' ').splitlines():
            line = line.split('#', 1)[0].strip()
            if line:
                out.append(line)
    return out


def test_the_ros2_page_runs_as_written(tmp_path):
    """doc/ros2.md's commands, as written, in an empty folder, but the `ros2` ones (no ROS 2
    here): `slam_run` there is what `ros2 bag record` would give, the map sample (the
    sample run's TF with the recording's map -> odom, and partial maps on /slam/map)
    converted to rosbag2; sr_course_cloud.pcd is make bags' copy."""
    commands = shell_commands(read(os.path.join(DOC, 'ros2.md')))
    assert sum(c.startswith('ros2 ') for c in commands) == 2, commands
    convert = os.path.join(os.path.dirname(sys.executable), 'rosbags-convert')
    if not os.path.exists(convert):
        pytest.skip('rosbags-convert is not installed (pip install rosbags, requirements.txt)')
    p = progress.run([convert, '--src', bag('sample_sr_map.bag'), '--dst', str(tmp_path / 'slam_run')],
                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.returncode == 0, p.stdout
    shutil.copyfile(bag('sr_course_cloud.pcd'), str(tmp_path / 'sr_course_cloud.pcd'))
    tools = {'subt_score': [sys.executable, os.path.join(ROOT, 'scripts', 'subt_score')],
             'rosbags-convert': [convert]}
    for command in commands:
        argv = shlex.split(command)
        if argv[0] == 'ros2':
            continue
        p = progress.run(tools[argv[0]] + argv[1:], cwd=str(tmp_path), stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
        assert p.returncode == 0, '%s:\n%s' % (command, p.stdout[-3000:])
    odometry = json.loads((tmp_path / 'odometry.json').read_text())
    slam = json.loads((tmp_path / 'slam.json').read_text())
    assert odometry['reports'] == slam['reports'] == 7
    assert json.loads((tmp_path / 'map.json').read_text())['map']['coverage'] is not None
