"""A normal run starts and ends cleanly: no ERROR in any node's log or on /diagnostics for it.

Every ``scripts/barrel_launch`` run that completes — real time and lockstep in emulation, and
HIL against the stand-in rig — must leave no ERROR in any node's log (``<bag>.logs/``) nor on
the recorded /diagnostics for its start or its end: the plant stopping after the run's last
sample is the end of the run (the controller and the observer say ``run complete``), not a
stopped stream, and the first sample does not wait for numba (the controller's stale rule
does not trip after sample 0).

A loaded machine can stall a node or the stream for more than ``safety.stale_periods``
mid-run; the safety rules then report it, rightly, as an ERROR (test_safety.py and
test_fail_safe.py test those faults). So in real time an ERROR is allowed only if it is one of
those stall reports and comes before the end of the run (the controller's ``run complete``);
anything else (an exception, an ERROR at or after the end, the first sample's delay) fails.
Lockstep has no rule that watches the time: there, no ERROR at all.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from barrel_ros.bag.reader import read_statuses

from .conftest import Processes, run_launch
from .test_hil import hil_run

EMULATED = ('plant', 'trajectory', 'observer', 'controller', 'recorder')
#: What the safety rules report when a node or the stream stalls mid-run (a loaded machine).
STALL_FAULTS = ('no sensor sample for', 'no valid valve command for', 'sensor stream is stale',
                'the stream broke',
                # the controller's recovery from such a fault (ERROR until control resumes;
                # any other fault it would follow fails the test by itself)
                'not controlling: recovering')
_LINE = re.compile(r'^\[(\w+)\] \[(\d+\.\d+)\] \[(\w+)\]: (.*)$')


def log_errors(logs: Path, nodes: tuple[str, ...]) -> list[tuple[float, str, str]]:
    """Every ERROR in the nodes' logs: (time [s, system clock], node, line)."""
    out = []
    for name in nodes:
        for line in (logs / f'{name}.log').read_text().splitlines():
            m = _LINE.match(line)
            if m and m.group(1) in ('ERROR', 'FATAL'):
                out.append((float(m.group(2)), name, line))
            elif not m and (line.startswith('error:') or 'Traceback' in line):
                out.append((float('inf'), name, line))  # never allowed
    return out


def run_complete_at(logs: Path) -> float:
    """When the controller logged ``run complete`` [s, system clock]."""
    for line in (logs / 'controller.log').read_text().splitlines():
        m = _LINE.match(line)
        if m and 'run complete' in m.group(4):
            return float(m.group(2))
    pytest.fail('the controller never logged "run complete"')


def statuses(bag: Path) -> list[tuple[float, str, int, str]]:
    """Every status recorded on /diagnostics: (stamp [s], name, level, message)."""
    return [(s.stamp_ns * 1e-9, s.name, s.level, s.message) for s in read_statuses(bag)]


def assert_clean(bag: Path, nodes: tuple[str, ...], *, realtime: bool) -> None:
    logs = Path(f'{bag}.logs')
    status = statuses(bag)
    errors = log_errors(logs, nodes)
    bad_status = [(t, name, msg) for t, name, level, msg in status if level >= 2]
    if not realtime:
        assert errors == []
        assert bad_status == []
        return
    end = run_complete_at(logs)
    for t, node, line in errors:
        assert any(f in line for f in STALL_FAULTS), f'{node}: {line}'
        assert t < end, f'an ERROR at the end of the run: {node}: {line}'
        assert '(last: sample 0)' not in line, f'the first sample was late: {node}: {line}'
    for t, name, msg in bad_status:
        assert any(f in msg for f in STALL_FAULTS), (name, msg)
        assert t < end, f'an ERROR status at the end of the run: {name}: {msg}'
    for node in nodes:  # every node's last word is not an ERROR
        last = [(level, msg) for _, name, level, msg in status if name == f'barrel_ros/{node}']
        assert last, f'no status of {node}'
        assert last[-1][0] < 2, (node, last[-1])
    for node in ('controller', 'observer'):
        last_msg = [msg for _, name, _, msg in status if name == f'barrel_ros/{node}'][-1]
        assert 'run complete' in last_msg, (node, last_msg)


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
    # the observer's last word may be 'running': the rig streams on after the run, and the
    # controller gives it 0 V, outside the run
    logs = Path(f'{bag}.logs')
    end = run_complete_at(logs)
    for t, node, line in log_errors(logs, EMULATED[1:]):
        assert any(f in line for f in STALL_FAULTS), f'{node}: {line}'
        assert t < end, f'an ERROR at the end of the run: {node}: {line}'
    status = statuses(bag)
    for t, name, level, msg in status:
        assert level < 2 or (any(f in msg for f in STALL_FAULTS) and t < end), (name, msg)
    last = [msg for _, name, _, msg in status if name == 'barrel_ros/controller'][-1]
    assert 'run complete' in last, last
    commands = rig['commands']
    assert isinstance(commands, list)
    assert commands[-1][1] == 0.0
