"""Real-time scheduling: SCHED_FIFO for the control path by default where permitted, said in one
line; ``--no-rt`` turns it off; the recorder and the trajectory always run normally."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from .conftest import Processes, launch, processes_mentioning, wait_for


def _policies(logs: Path) -> dict[str, int]:
    """Scheduling policy of the process holding each node of the run."""
    out: dict[str, int] = {}
    for pid in processes_mentioning(str(logs)):
        cmd = Path(f'/proc/{pid}/cmdline').read_bytes().decode(errors='replace').split('\0')
        head = cmd[:cmd.index('--ros-args')] if '--ros-args' in cmd else []
        exe = [i for i, c in enumerate(head) if '/lib/barrel_ros/' in c]
        if not exe:
            continue
        name = head[exe[0]].rsplit('/', 1)[1]
        members = [c for c in head[exe[0] + 1:] if not c.startswith('-')]
        for node in members if name == 'group' else [name]:
            out[node] = os.sched_getscheduler(pid)
    return out


@pytest.mark.parametrize('args', [[], ['--no-rt']])
def test_the_control_path_runs_under_sched_fifo_by_default_and_normally_with_no_rt(
        procs: Processes, tmp_path: Path, args: list[str]) -> None:
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    proc = launch(procs, '--duration', '30', '--bag', str(bag), '--no-summary', *args)

    def running() -> bool:
        plant = logs / 'plant.log'
        return proc.poll() is not None or (plant.is_file() and 'sample 0' in plant.read_text())

    wait_for(running, 90, 'the run to start')
    policies = _policies(logs)
    assert set(policies) >= {'plant', 'observer', 'controller', 'trajectory', 'recorder'}, \
        policies
    out = procs.output('launch')
    fifo = not args
    want = os.SCHED_FIFO if fifo else os.SCHED_OTHER
    assert all(policies[n] == want for n in ('plant', 'observer', 'controller')), policies
    assert policies['trajectory'] == os.SCHED_OTHER
    assert policies['recorder'] == os.SCHED_OTHER
    line = ('real-time scheduling: SCHED_FIFO priority 20 for the control path' if fifo
            else 'real-time scheduling off (--no-rt)')
    assert line in out, out
    assert Processes.stop(proc) == 130
