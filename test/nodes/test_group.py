"""Several nodes in one process (``group``, ``barrel_launch --group``), as a component container.

Each node of a group keeps its name, parameters, diagnostics, topics and exit status: a node
that fails stops the run with that node's name, its group's other nodes stopped cleanly (the
bag finalised). The lockstep bags of every grouping equal the offline loop's
(``test_lockstep.py``); a bad grouping is refused before anything starts.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from .conftest import (
    PYTHON,
    Processes,
    assert_ended_at_startup,
    exe,
    processes_mentioning,
    run_launch,
)


@pytest.mark.parametrize(('args', 'message'), [
    ([], 'name at least one node'),
    (['plant', 'plant'], "node 'plant' named twice"),
    (['plant', 'valve'], "unknown node 'valve': a group can hold plant, trajectory"),
    (['observer', '--until', 'plant'], "--until 'plant': not a node of this group"),
])
def test_a_bad_group_command_line_exits_2_with_one_clear_line(
        ros_env: dict[str, str], args: list[str], message: str) -> None:
    proc = subprocess.run([str(exe('group')), *args], env=ros_env, capture_output=True,
                          text=True, timeout=60, check=False)
    assert proc.returncode == 2, proc
    assert proc.stderr.splitlines()[0].startswith(f'error: group: {message}'), proc.stderr


@pytest.mark.parametrize(('args', 'message'), [
    (['--group', 'plant+observer'], 'the plant shares a process only in lockstep'),
    (['--group', 'observer+valve'], "'valve' is not a node of this run"),
    (['--group', 'observer+controller,controller+recorder'], "'controller' is in two groups"),
    (['--group', 'all'], 'lockstep only'),
    (['--hil', '--domain', '7', '--group', 'trajectory+recorder'],
     'with --hil the trajectory runs alone'),
])
def test_launch_refuses_a_grouping_it_cannot_run(
        procs: Processes, tmp_path: Path, args: list[str], message: str) -> None:
    bag = tmp_path / 'bag'
    rc, out = run_launch(procs, *args, '--bag', str(bag))
    assert rc == 2, out
    assert message in out, out
    assert not bag.exists()


def test_a_configuration_error_in_a_group_names_the_node_and_exits_2(
        procs: Processes, tmp_path: Path) -> None:
    params = tmp_path / 'bad.yaml'
    params.write_text('controller:\n  ros__parameters:\n    safety:\n'
                      '      stale_periods: many\n', encoding='utf-8')
    bag = tmp_path / 'bag'
    rc, out = run_launch(procs, '--group', 'observer+controller', '--params-file', str(params),
                         '--bag', str(bag), '--duration', '2')
    assert_ended_at_startup(rc, out, "barrel_launch: controller: parameter "
                                     "'safety.stale_periods' must be")
    assert processes_mentioning(f'{bag}.logs') == []


def test_a_node_refusing_its_configuration_in_a_group_is_named(
        procs: Processes, tmp_path: Path) -> None:
    # a PTP the valve cannot follow: the trajectory refuses it (a core error, which does not
    # name the node); the launch names the node, not its process
    params = tmp_path / 'fast.yaml'
    params.write_text('trajectory:\n  ros__parameters:\n    ptp:\n      settle: 0.0\n'
                      '      move_time: 0.05\n', encoding='utf-8')
    bag = tmp_path / 'bag'
    rc, out = run_launch(procs, '--group', 'trajectory+recorder', '--params-file', str(params),
                         '--bag', str(bag), '--duration', '20')
    assert rc == 2, out
    assert 'barrel_launch: trajectory: configuration: ptp: reference speed' in out, out
    assert processes_mentioning(f'{bag}.logs') == []


def _probe(ros_env: dict[str, str], mode: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([PYTHON, str(Path(__file__).with_name('group_probe.py')), mode],
                          env=ros_env, capture_output=True, text=True, timeout=120,
                          check=False)


def test_a_failing_node_stops_its_group_failing_the_other_safe(ros_env: dict[str, str]) -> None:
    proc = _probe(ros_env, 'fail')
    assert proc.returncode == 1, proc
    assert 'error: a: a done' in proc.stderr, proc.stderr
    assert "b: fail_safe(the failure of 'a' (a done))" in proc.stdout, proc.stdout
    assert 'b: shutdown after' in proc.stdout
    assert 'a: shutdown after' in proc.stdout


def test_a_node_that_finished_leaves_the_group_and_the_other_goes_on(
        ros_env: dict[str, str]) -> None:
    proc = _probe(ros_env, 'leave')
    assert proc.returncode == 0, proc
    lines = proc.stdout.splitlines()
    a_done = next(i for i, ln in enumerate(lines) if ln.startswith('a: shutdown'))
    b_done = next(i for i, ln in enumerate(lines) if ln.startswith('b: shutdown'))
    assert a_done < b_done, lines
    assert int(lines[b_done].split()[3]) >= 60  # b ran its 0.6 s after a had left


def test_until_ends_the_group_when_that_node_finished(ros_env: dict[str, str]) -> None:
    proc = _probe(ros_env, 'until')
    assert proc.returncode == 0, proc
    assert "b: fail_safe(the end of 'a')" in proc.stdout, proc.stdout
    assert '[b]: stopping on the end of' in proc.stderr, proc.stderr


def test_an_exception_in_a_callback_fails_the_node_whose_callback_raised(
        ros_env: dict[str, str]) -> None:
    proc = _probe(ros_env, 'raise')
    assert proc.returncode == 1, proc
    assert 'error: b: unexpected ValueError in a callback: probe b broke' in proc.stderr, \
        proc.stderr
    assert "a: fail_safe(the failure of 'b'" in proc.stdout, proc.stdout
