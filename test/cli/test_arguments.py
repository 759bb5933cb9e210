"""Every executable refuses a bad numeric option with exit 2 and one line naming it and its range.

The installed executables are run as a user runs them (resolved through the ament index, as
``ros2 run`` does), with NaN, infinite, huge, negative-huge and malformed values for every
numeric option, and with a legal extreme of each. A refusal is exit status 2 and one line on
stderr that names the option and its valid range; a legal value runs (exit 0; ``wait_for_rig``
with no rig about: 3, its timeout). Never a traceback.
"""

from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix

from barrel_ros.core.run_config import RunConfig
from test.bag.synthetic import sine_run, write_bag

#: Values no numeric option takes: NaN, infinite, huge, negative and huge, malformed.
BAD = ('nan', 'inf', '1e300', '-1e300', 'abc')


def exe(name: str) -> Path:
    """``<prefix>/lib/barrel_ros/<name>``, resolved through the ament index as ros2 run does."""
    return Path(get_package_prefix('barrel_ros')) / 'lib' / 'barrel_ros' / name


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cfg = RunConfig(trajectory='sine', controller='smc', preset='tuned', seed=1)
    return write_bag(tmp_path_factory.mktemp('args') / 'sine', sine_run(duration=5.0),
                     config=cfg)


def command(name: str, bag: Path, out: Path) -> list[str]:
    """The executable with the arguments that make one run of it legal and quick."""
    return {
        'simulate': [str(exe(name)), '--duration=0.05', '--bag', str(out / 'bag')],
        'analyze': [str(exe(name)), str(bag), '--no-figures', '--out', str(out)],
        'compare': [str(exe(name)), str(bag), str(bag), '--out', str(out)],
        'replay_offline': [str(exe(name)), str(bag)],
        'rig_report': [str(exe(name)), '--out', str(out)],
        'wait_for_rig': [str(exe(name))],
        'free_domain': [str(exe(name)), '--candidates', '231-232'],
    }[name]


#: (executable, option, the range its message must show, a legal extreme, its exit status).
OPTIONS = (
    ('simulate', '--seed', '[0, 2147483647]', '2147483647', 0),
    ('simulate', '--duration', '[0, 86400] s', '0.004', 0),
    ('analyze', '--blend', '[0, 600] s', '600', 0),
    ('analyze', '--settle', '[0, 86400] s', '0', 0),
    ('compare', '--blend', '[0, 600] s', '0', 0),
    ('replay_offline', '--omega0', '[0.1, 5000] rad/s', '0.1,5000', 0),
    ('replay_offline', '--levant-gain', '[0, 10000] rad/s^3', '0', 0),
    ('replay_offline', '--pressure-cutoff', '[0, 10000] rad/s', '10000', 0),
    ('replay_offline', '--settle', '[0, 86400] s', '4.9', 0),
    ('rig_report', '--step', '[-100, 100] V', '-10', 0),
    ('rig_report', '--seed', '[0, 2147483647]', '0', 0),
    ('wait_for_rig', '--timeout', '[0, 3600] s', '0', 3),
    ('free_domain', '--listen', '[0.05, 10] s', '0.05', 0),
    ('free_domain', '--tries', '[1, 233]', '1', 0),
)


def run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, 'MPLBACKEND': 'Agg'}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False,
                          timeout=120)


def refusal_problems(name: str, option: str, shown: str, value: str,
                     proc: subprocess.CompletedProcess[str]) -> list[str]:
    """What is wrong with how ``name`` refused ``option=value`` (empty: refused right)."""
    problems = []
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    if 'Traceback' in proc.stdout + proc.stderr:
        problems.append('a traceback')
    if proc.returncode != 2:
        problems.append(f'exit status {proc.returncode}, not 2')
    if len(lines) != 1:
        problems.append(f'{len(lines)} lines on stderr, not 1')
    elif not lines[0].startswith(f'{name}: argument {option}: ') or shown not in lines[0]:
        problems.append(f'the line does not name {option} and {shown}: {lines[0]!r}')
    return [f'{option}={value!r}: {p}' for p in problems]


@pytest.mark.parametrize(('name', 'option', 'shown', 'legal', 'code'), OPTIONS,
                         ids=[f'{o[0]} {o[1]}' for o in OPTIONS])
def test_every_numeric_option_is_checked_against_its_declared_range(
        name: str, option: str, shown: str, legal: str, code: int, bag: Path,
        tmp_path: Path) -> None:
    del legal, code  # (test_the_legal_extremes_of_every_numeric_option_run)
    def refuse(i: int) -> subprocess.CompletedProcess[str]:
        return run([*command(name, bag, tmp_path / f'bad{i}'), f'{option}={BAD[i]}'], tmp_path)

    with ThreadPoolExecutor(max_workers=len(BAD)) as pool:
        procs = list(pool.map(refuse, range(len(BAD))))
    problems = [p for v, proc in zip(BAD, procs, strict=True)
                for p in refusal_problems(name, option, shown, v, proc)]
    assert not problems, '\n'.join(problems)


@pytest.mark.parametrize('name', sorted({o[0] for o in OPTIONS}))
def test_the_legal_extremes_of_every_numeric_option_run(name: str, bag: Path,
                                                        tmp_path: Path) -> None:
    # every option of the executable at its legal extreme, in one run (one run per option
    # cost the test command 10 runs more, 25 s; a refusal names its option, so a combined
    # run still says which one; wait_for_rig: times out, there is no rig)
    options = [(option, legal, code) for n, option, _, legal, code in OPTIONS if n == name]
    proc = run([*command(name, bag, tmp_path / 'legal'),
                *(f'{option}={legal}' for option, legal, _ in options)], tmp_path)
    assert 'Traceback' not in proc.stdout + proc.stderr, proc.stderr
    assert proc.returncode == options[0][2], proc.stdout + proc.stderr
    for option, _, _ in options:
        assert f'argument {option}' not in proc.stderr, proc.stderr


#: Values that parse but cannot run, and what the one line must say.
REFUSED_RUNS = (
    pytest.param('simulate', ['--duration=0.001'], 'a run needs at least 2', id='0 samples'),
    pytest.param('simulate', ['--preset', 'nosuch', '--duration=0.05'],
                 "unknown preset 'nosuch': the presets available are paper, tuned; looked for "
                 'control_nosuch.yaml in', id='unknown preset'),
    pytest.param('rig_report', ['--step=50'], "outside the valve's input range [-10, 10] V",
                 id='step beyond the valve'),
    pytest.param('replay_offline', ['--preset', 'nosuch'], "unknown preset 'nosuch'",
                 id='replay unknown preset'),
    pytest.param('compare', ['--labels', 'a,b,c'], '--labels gives 3 labels for 2 bags',
                 id='labels'),
)


@pytest.mark.parametrize(('name', 'extra', 'message'), REFUSED_RUNS)
def test_a_run_that_cannot_be_done_is_refused_in_one_line(
        name: str, extra: list[str], message: str, bag: Path, tmp_path: Path) -> None:
    proc = run([*command(name, bag, tmp_path), *extra], tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, proc.stderr
    assert message in lines[0], lines[0]
    assert 'Traceback' not in proc.stderr
    if name == 'simulate':
        assert not (tmp_path / 'bag').exists()  # refused before anything was written
