"""The command line lives in the package: subt_scoring.cli.main, `python -m subt_scoring`
and scripts/subt_score are one program; --help loads none of the heavy modules."""

import os
import subprocess
import sys

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SRC = os.path.join(REPO, 'src')
SCRIPT = os.path.join(REPO, 'scripts', 'subt_score')
ENV = dict(os.environ, COLUMNS='100', PYTHONPATH=SRC + os.pathsep + os.environ.get('PYTHONPATH', ''))


def run(argv, **kwargs):
    return subprocess.run([sys.executable] + argv, env=ENV, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True, **kwargs)


@pytest.mark.parametrize('command', ['', 'table', 'score', 'map', 'export-tum', 'plot', 'sweep',
                                     'check', 'report'])
def test_python_m_is_the_script(command):
    argv = [command, '--help'] if command else ['--help']
    script = run([SCRIPT] + argv)
    module = run(['-m', 'subt_scoring'] + argv, cwd=REPO)
    assert script.returncode == module.returncode == 0, (script.stderr, module.stderr)
    assert module.stdout == script.stdout
    assert module.stdout.startswith('usage: subt_score')


def test_help_loads_no_heavy_module():
    code = ('import sys\n'
            'from subt_scoring.cli import main\n'
            'try:\n'
            '    main(["--help"])\n'
            'except SystemExit:\n'
            '    pass\n'
            'heavy = sorted({m.split(".")[0] for m in sys.modules} & {"numpy", "matplotlib", '
            '"cv2", "open3d", "scipy", "rospy", "rosbag", "yaml"})\n'
            'sys.stderr.write(" ".join(heavy) or "none")\n')
    p = run(['-c', code])
    assert p.returncode == 0 and p.stderr == 'none', p.stderr


def test_main_takes_argv_and_returns_the_exit_code(tmp_path, capsys):
    from subt_scoring.cli import main
    missing = str(tmp_path / 'missing.json')
    assert main(['table', missing]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('subt_score: ') and missing in err[0], err
    with pytest.raises(SystemExit) as e:  # a usage error: one line, exit 1, as the script's
        main(['table'])
    assert e.value.code == 1
    assert capsys.readouterr().err.startswith('subt_score: table: ')
