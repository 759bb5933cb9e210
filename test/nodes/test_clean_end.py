"""A normal run starts and ends cleanly: no ERROR in any node's log or on /diagnostics.

Every ``scripts/barrel_launch`` run that completes — real time and lockstep in emulation, and
HIL against the stand-in rig — must leave no ERROR line in any node's log (``<bag>.logs/``)
and no ERROR status in the recorded /diagnostics: the plant stopping after the run's last
sample is the end of the run (the controller and the observer say ``run complete``), not a
stopped stream, and the first sample does not wait for numba (the controller's stale rule
does not trip at the start). Faults mid-run stay ERRORs: test_safety.py, test_fail_safe.py.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from .conftest import Processes, run_launch
from .test_hil import hil_run
from .test_safety import diagnostics

EMULATED = ('plant', 'trajectory', 'observer', 'controller', 'recorder')


def error_lines(logs: Path, nodes: tuple[str, ...]) -> list[str]:
    """Every ERROR line in the nodes' logs."""
    out = []
    for name in nodes:
        for line in (logs / f'{name}.log').read_text().splitlines():
            if '[ERROR]' in line or line.startswith('error:') or 'Traceback' in line:
                out.append(f'{name}: {line}')
    return out


def assert_clean(bag: Path, nodes: tuple[str, ...], *, realtime: bool) -> None:
    logs = Path(f'{bag}.logs')
    assert error_lines(logs, nodes) == []
    status = diagnostics(bag)
    errors = [(name, msg) for name, level, msg, _ in status if level >= 2]
    assert errors == []
    if realtime:  # the end of the stream is the end of the run
        for node in ('controller', 'observer'):
            last = [msg for name, _, msg, _ in status if name == f'barrel_ros/{node}'][-1]
            assert 'run complete' in last, (node, last)


@pytest.mark.parametrize('mode', ['realtime', 'lockstep'])
def test_a_normal_emulated_run_leaves_no_error_in_any_log_or_status(
        procs: Processes, tmp_path: Path, mode: str) -> None:
    bag = tmp_path / 'bag'
    rc, out = run_launch(procs, '--mode', mode, '--duration', '2.0', '--bag', str(bag))
    assert rc == 0, out
    assert_clean(bag, EMULATED, realtime=mode == 'realtime')


def test_a_normal_hil_run_leaves_no_error_in_any_log_or_status(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    rc, out, rig = hil_run(procs, ros_env, bag, '2.0')
    assert rc == 0, out
    logs = Path(f'{bag}.logs')
    assert error_lines(logs, EMULATED[1:]) == []
    status = diagnostics(bag)
    assert [(n, m) for n, lvl, m, _ in status if lvl >= 2] == []
    # the rig streams on after the run: the controller gives it 0 V, as outside the run
    last = [m for n, _, m, _ in status if n == 'barrel_ros/controller'][-1]
    assert 'run complete' in last, last
    commands = rig['commands']
    assert isinstance(commands, list)
    assert commands[-1][1] == 0.0
