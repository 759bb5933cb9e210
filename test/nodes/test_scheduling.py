"""Real-time scheduling: SCHED_FIFO for the control path by default where permitted, and for the
trajectory below it (the references the controller waits for), said in one line; ``--no-rt``
turns it off; a recorder in a process of its own (the default) always runs normally."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from .conftest import Processes, launch, processes_mentioning, wait_for_the_run


def _policies(logs: Path) -> dict[str, tuple[int, int]]:
    """Scheduling policy and real-time priority of the process holding each node of the run.

    Every thread of the process is looked at: all but Fast DDS's flow-controller sender
    (``dds.asyn.*``) must share the process's scheduling, and the sender must run under
    SCHED_OTHER (at the publisher's SCHED_FIFO priority it can spin forever waiting for it:
    ``fastdds_suite.xml``); a process where that does not hold gets its threads' set instead.
    """
    out: dict[str, tuple[int, int]] = {}
    for pid in processes_mentioning(str(logs)):
        cmd = Path(f'/proc/{pid}/cmdline').read_bytes().decode(errors='replace').split('\0')
        head = cmd[:cmd.index('--ros-args')] if '--ros-args' in cmd else []
        exe = [i for i, c in enumerate(head) if '/lib/barrel_ros/' in c]
        if not exe:
            continue
        name = head[exe[0]].rsplit('/', 1)[1]
        members = [c for c in head[exe[0] + 1:] if not c.startswith('-')]
        main = os.sched_getscheduler(pid), os.sched_getparam(pid).sched_priority
        threads = _threads(pid)
        senders = {sched for comm, sched in threads if comm.startswith('dds.asyn.')}
        rest = {sched for comm, sched in threads if not comm.startswith('dds.asyn.')}
        ok = senders == {(os.SCHED_OTHER, 0)} and rest == {main}
        for node in members if name == 'group' else [name]:
            out[node] = main if ok else sorted(threads)  # type: ignore[assignment]
    return out


def _threads(pid: int) -> set[tuple[str, tuple[int, int]]]:
    """``(name, (policy, priority))`` of every thread of process ``pid``."""
    out = set()
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            tid = int(task.name)
            out.add(((task / 'comm').read_text().strip(),
                     (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)))
        except (OSError, ValueError):
            continue  # a thread that ended meanwhile
    return out


FIFO, OTHER = os.SCHED_FIFO, os.SCHED_OTHER


@pytest.mark.parametrize(('args', 'want', 'line'), [
    # the default: the control path at 20, the trajectory alone at 1, the recorder alone
    # runs normally
    ([], {'plant': (FIFO, 20), 'observer': (FIFO, 20), 'controller': (FIFO, 20),
          'trajectory': (FIFO, 1), 'recorder': (OTHER, 0)},
     'real-time scheduling: SCHED_FIFO priority 20 for the control path (plant, observer, '
     'controller), 1 for the trajectory once it started'),
    # priorities given; a recorder in the trajectory's process runs as the trajectory does
    (['--group', 'observer+controller,trajectory+recorder', '--rt-priority', '15',
      '--trajectory-priority', '7'],
     {'plant': (FIFO, 15), 'observer': (FIFO, 15), 'controller': (FIFO, 15),
      'trajectory': (FIFO, 7), 'recorder': (FIFO, 7)},
     'SCHED_FIFO priority 15 for the control path (plant, observer, controller), 7 for the '
     'trajectory once it started'),
    (['--no-rt'], dict.fromkeys(('plant', 'observer', 'controller', 'trajectory', 'recorder'),
                                (OTHER, 0)),
     'real-time scheduling off (--no-rt)'),
], ids=['default', 'trajectory+recorder', 'no-rt'])
def test_the_control_path_and_the_trajectory_run_under_sched_fifo_by_default_not_with_no_rt(
        procs: Processes, tmp_path: Path, args: list[str], want: dict[str, tuple[int, int]],
        line: str) -> None:
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    proc = launch(procs, '--duration', '30', '--bag', str(bag), '--no-summary', *args)
    wait_for_the_run(proc, logs)
    assert _policies(logs) == want
    out = procs.output('launch')
    assert line in out, out
    assert Processes.stop(proc) == 130


@pytest.mark.parametrize('value', ['20', '25', '-1', 'x'])
def test_a_trajectory_priority_not_below_the_control_paths_is_refused_before_anything_starts(
        procs: Processes, tmp_path: Path, value: str) -> None:
    bag = tmp_path / 'bag'
    proc = launch(procs, '--rt-priority', '20', '--trajectory-priority', value,
                  '--bag', str(bag))
    assert proc.wait(timeout=30) == 2
    out = procs.output('launch')
    assert (f"--trajectory-priority must be an integer 0–19 (below the control path's "
            f"SCHED_FIFO priority 20; 0: normal scheduling), got '{value}'") in out, out
    assert not Path(f'{bag}.logs').exists()
