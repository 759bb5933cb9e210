"""The fail-safe stop, timed at the rig: from the cause to the 0 V command the rig receives.

A HIL run against the stand-in rig (a separate process that logs every command with its
arrival on the system-wide monotonic clock). The causes: SIGINT and SIGTERM to the controller
(what Ctrl-C or a supervisor sends), and the observer killed outright (a lost peer: the
controller's stale rule). The bounds are safety bounds, far above the expected figures (about
a sample period for a signal, ``safety.stale_periods`` = 50 ms for a lost observer; before this
work 224-695 ms and 497 ms) and far below what a real valve holding its last command may be
allowed; the measured figures are in the closing note of issue 9.

The lost peer: a process killed while it held the lock of a Fast DDS shared-memory port (it
sends to its peers' ports hundreds of times a second) leaves the lock held, and every later
send to that port waits 1 s inside the sender's publish: the controller's 0 V reached the rig
1.3-7 s late (``bench/fail_safe_stall.py`` kills the observer holding the recorder's port lock
on purpose). So the suite's processes send over UDP only, which the test checks first: no
process of the run maps a Fast DDS shared-memory segment.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from .conftest import Processes, launch, processes_mentioning, wait_for
from .test_hil import start_rig

#: Signal → first 0 V at the rig [s] (expected: about one sample period plus DDS latency).
SIGNAL_BOUND = 0.1
#: Observer killed → first 0 V at the rig [s] (expected: 25 periods = 50 ms, plus scheduling).
LOST_PEER_BOUND = 0.3


def node_pid(logs: Path, name: str) -> int:
    """The process holding node ``name``: its own, or the ``group`` process it shares."""
    def holds(pid: int) -> bool:
        cmd = Path(f'/proc/{pid}/cmdline').read_bytes().decode(errors='replace').split('\0')
        if any(c.endswith(f'lib/barrel_ros/{name}') for c in cmd):
            return True
        group = [i for i, c in enumerate(cmd) if c.endswith('lib/barrel_ros/group')]
        return bool(group) and name in cmd[group[0] + 1:cmd.index('--ros-args')]

    pids = [p for p in processes_mentioning(str(logs)) if holds(p)]
    assert len(pids) == 1, (name, pids)
    return pids[0]


def shared_memory_segments(pid: int) -> set[str]:
    """The Fast DDS shared-memory segments (``/dev/shm/fastrtps_*``) process ``pid`` maps."""
    maps = Path(f'/proc/{pid}/maps').read_text().splitlines()
    return {line.split()[-1] for line in maps if '/dev/shm/fastrtps_' in line}


def first_zero_after(rig: dict[str, object], t_ns: int) -> float:
    """Seconds from ``t_ns`` to the first 0 V command the rig received at or after it."""
    commands = rig['commands']
    times = rig['command_times_ns']
    assert isinstance(commands, list)
    assert isinstance(times, list)
    for (_, u), t in zip(commands, times, strict=True):
        if t >= t_ns and u == 0.0:
            return (t - t_ns) / 1e9
    pytest.fail('the rig never received 0 V after the cause')


def controlled_run(procs: Processes, ros_env: dict[str, str], tmp_path: Path, *extra: str,
                   duration: str = '90'
                   ) -> tuple[Path, Path, subprocess.Popen[str], subprocess.Popen[str]]:
    """A HIL run against the stand-in rig, returned once the rig got 300 non-zero commands:
    (bag, the rig's record file, the launch, the rig)."""
    bag = tmp_path / 'bag'
    proc = launch(procs, '--hil', '--domain', ros_env['ROS_DOMAIN_ID'], '--discovery',
                  'LOCALHOST', '--hil-timeout', '60', '--duration', duration, '--bag', str(bag),
                  '--no-summary', *extra)
    wait_for(lambda: 'waiting up to' in procs.output('launch') or proc.poll() is not None, 60,
             'the launch script to wait for the rig')
    rig_out = tmp_path / 'rig.json'
    progress = tmp_path / 'rig.progress'
    rig = start_rig(procs, rig_out, '--progress', str(progress))

    def controlling() -> bool:  # the rig has received a good number of non-zero commands
        text = progress.read_text() if progress.is_file() else ''
        return proc.poll() is not None or (text.isdigit() and int(text) >= 300)

    wait_for(controlling, 120, 'the controller to command the rig')
    assert proc.poll() is None, procs.output('launch')
    return bag, rig_out, proc, rig


@pytest.mark.parametrize(('sig', 'group'), [(signal.SIGINT, 'default'),
                                            (signal.SIGTERM, 'none')])
def test_a_signal_to_the_controller_puts_the_valve_at_zero_within_a_sample_or_so(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path, sig: signal.Signals,
        group: str) -> None:
    # the controller in the observer's process (the default), and alone
    bag, rig_out, proc, rig = controlled_run(procs, ros_env, tmp_path, '--group', group)
    logs = Path(f'{bag}.logs')
    pid = node_pid(logs, 'controller')
    t_cause = time.monotonic_ns()
    os.kill(pid, sig)
    proc.wait(timeout=90)
    Processes.stop(rig)
    data = json.loads(rig_out.read_text())
    commands = data['commands']
    before = [u for (_, u), t in zip(commands, data['command_times_ns'], strict=True)
              if t < t_cause]
    assert any(u != 0.0 for u in before[-50:]), 'the controller was not controlling'
    delay = first_zero_after(data, t_cause)
    print(f'fail-safe: {sig.name} to the controller -> 0 V at the rig after {delay * 1e3:.2f} ms')
    assert delay < SIGNAL_BOUND, f'0 V only {delay * 1e3:.1f} ms after {sig.name}'
    after = [u for (_, u), t in zip(commands, data['command_times_ns'], strict=True)
             if t >= t_cause + delay * 1e9]
    assert all(u == 0.0 for u in after), 'a command other than 0 V followed the fail-safe'
    log = (logs / 'controller.log').read_text()
    assert 'fail-safe: valve commanded to 0 V' in log, log
    assert (bag / 'metadata.yaml').is_file()


def test_a_killed_observer_puts_the_valve_at_zero_by_the_stale_rule(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    # a lost peer process: the observer in a process of its own
    bag, rig_out, proc, rig = controlled_run(procs, ros_env, tmp_path, '--group', 'none')
    logs = Path(f'{bag}.logs')
    pid = node_pid(logs, 'observer')
    # no lock a dead process could hold between the observer, the controller and the recorder
    for name in ('observer', 'controller', 'recorder'):
        assert not shared_memory_segments(node_pid(logs, name)), (
            f'{name} sends through Fast DDS shared memory')
    t_cause = time.monotonic_ns()
    os.kill(pid, signal.SIGKILL)
    rc = proc.wait(timeout=90)
    Processes.stop(rig)
    assert rc == 1, procs.output('launch')
    assert "node 'observer' exited" in procs.output('launch')
    delay = first_zero_after(json.loads(rig_out.read_text()), t_cause)
    print(f'fail-safe: observer killed -> 0 V at the rig after {delay * 1e3:.2f} ms')
    assert delay < LOST_PEER_BOUND, f'0 V only {delay * 1e3:.1f} ms after the observer died'
    assert (bag / 'metadata.yaml').is_file()
