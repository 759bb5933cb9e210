"""Second writers and stray signals against the real suite (from a fault campaign, issue 9).

The second writer is ``stray_topics.py``: a separate process, its own node name, typed rclpy
messages. A second writer on a topic of the control path that one suite node writes (the
estimate, the reference) stops the run, failing safe; on the sensor topics the guards handle
it. A node stopped by a signal, or a hang-up of the launch script, never passes for a
completed run, and never leaves nodes running unsupervised.
"""

from __future__ import annotations

import json
import math
import os
import signal
from pathlib import Path

import pytest

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import (
    PYTHON,
    Processes,
    launch,
    processes_mentioning,
    run_launch,
    wait_for_the_run,
)
from .test_faults import by_index

STRAY = Path(__file__).with_name('stray_topics.py')
SAMPLES = 2000  # --duration 4


def stray_run(procs: Processes, ros_env: dict[str, str], tmp_path: Path, *faults: str
              ) -> tuple[int, str, Path, list[dict[str, object]]]:
    """A real-time PTP run of the emulated suite with ``stray_topics.py`` injecting ``faults``."""
    bag = tmp_path / 'bag'
    out = tmp_path / 'stray.json'
    stray = procs.start([PYTHON, str(STRAY), '--out', str(out), *faults], 'stray')
    rc, text = run_launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--mode', 'realtime',
                          '--trajectory', 'ptp', '--duration', str(SAMPLES * 0.002),
                          '--bag', str(bag), '--no-summary')
    Processes.stop(stray)
    return rc, text, bag, json.loads(out.read_text())


def _commands(bag: Path) -> list[float]:
    series = read_bag(bag).get(contract.CONTROLLER_STATE.name)
    return [] if series is None else list(by_index(series, 'u').values())


@pytest.mark.parametrize(('fault', 'topic'), [('estimate@500=1e307', contract.ESTIMATE.name),
                                              ('refs@500=64', contract.REFERENCE.name)])
def test_a_second_writer_on_the_estimate_or_reference_stops_the_run_failing_safe(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path, fault: str,
        topic: str) -> None:
    """A second observer (ξ̂1 = 1e307 rad, finite) or a second trajectory (64 references far
    ahead): the run stops with an error naming the topic, never a full-scale or non-finite
    command, the bag finalised. (The gate refuses an impossible estimate and the join table
    keeps the live stream in any case: test_join_and_gate.py.)"""
    rc, text, bag, _ = stray_run(procs, ros_env, tmp_path, fault)
    assert rc == 1, text
    logs = ' '.join((Path(f'{bag}.logs') / f'{n}.log').read_text()
                    for n in ('plant', 'trajectory', 'observer', 'controller', 'recorder'))
    assert f'2 writers on {topic}' in logs, text
    u = _commands(bag)
    assert all(math.isfinite(v) for v in u), 'a non-finite valve command was published'
    assert sum(1 for v in u if abs(v) >= 10.0) < 10, 'commands at full scale'
    assert (bag / 'metadata.yaml').is_file()


def test_two_consecutive_far_ahead_samples_neither_end_the_run_nor_stop_control(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """A second writer publishes two consecutive, plausible samples 1 000 000 ahead.

    The trajectory takes a far-ahead index only once ``safety.recovery_samples`` samples have
    followed it, and never past the run's end as a completed run: the pair is held back,
    control goes on, the run completes its length.
    """
    rc, text, bag, done = stray_run(procs, ros_env, tmp_path, 'pair@500=1000000')
    assert len(done) == 1, done
    at = int(str(done[0]['at']))
    traj = (Path(f'{bag}.logs') / 'trajectory.log').read_text()
    u = by_index(read_bag(bag)[contract.CONTROLLER_STATE.name], 'u')
    later = [u[k] for k in range(at + 200, SAMPLES - 50) if k in u]
    zeros = sum(1 for v in later if v == 0.0)
    assert zeros < len(later) // 2, \
        (f'{zeros} of {len(later)} samples got 0 V after two stray samples; trajectory log: '
         f'{[ln for ln in traj.splitlines() if "complete" in ln]}; launch exit {rc}')
    assert rc == 0, text
    assert 'run complete (plant finished)' in text


def test_a_signal_to_the_trajectory_is_not_reported_as_a_complete_run(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """SIGINT to the trajectory node mid-run (a stray Ctrl-C, a supervisor's stop).

    A node stopped from outside exits 128 + the signal, so the launch reports the run as
    failed, not as complete (in HIL the trajectory is the master).
    """
    bag = tmp_path / 'bag'
    # the trajectory in a process of its own (by default it shares the recorder's)
    proc = launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--trajectory', 'ptp',
                  '--duration', '8', '--bag', str(bag), '--no-summary', '--group', 'none')
    wait_for_the_run(proc, Path(f'{bag}.logs'))
    import time  # noqa: PLC0415
    time.sleep(1.0)
    pids = [p for p in processes_mentioning(str(bag))
            if 'lib/barrel_ros/trajectory' in Path(f'/proc/{p}/cmdline').read_bytes()
            .replace(b'\0', b' ').decode(errors='replace')]
    assert len(pids) == 1, pids
    os.kill(pids[0], signal.SIGINT)
    rc = proc.wait(timeout=90)
    text = procs.output('launch')
    u = by_index(read_bag(bag)[contract.CONTROLLER_STATE.name], 'u')
    zeros = sum(1 for v in u.values() if v == 0.0)
    assert rc != 0 or 'run complete' not in text, \
        (f'a run whose trajectory was stopped by SIGINT was reported complete (exit {rc}); '
         f'{zeros} of {len(u)} samples got 0 V')


def test_a_hangup_of_the_launch_script_stops_every_node_and_finalises_the_bag(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """SIGHUP to barrel_launch (the terminal or the SSH session to the rig PC closes).

    The script stops every node as on Ctrl-C (the nodes, each in a session of its own, would
    not get the hang-up; they also stop by themselves, failing safe, if their parent dies):
    nothing keeps running unsupervised and the bag is finalised.
    """
    import time  # noqa: PLC0415

    bag = tmp_path / 'bag'
    proc = launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--trajectory', 'ptp',
                  '--duration', '4', '--bag', str(bag), '--no-summary')
    wait_for_the_run(proc, Path(f'{bag}.logs'))
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGHUP)
    proc.wait(timeout=30)
    deadline = time.monotonic() + 30.0  # 3 s of run left, then 20 s for every stop
    try:
        while time.monotonic() < deadline and processes_mentioning(str(bag)):
            time.sleep(0.2)
        left = processes_mentioning(str(bag))
        names = sorted(Path(f'/proc/{p}/cmdline').read_bytes().split(b'\0')[1]
                       .decode(errors='replace').rsplit('/', 1)[-1] for p in left)
        assert not left, f'nodes still running 30 s after the launch script hung up: {names}'
        assert (bag / 'metadata.yaml').is_file(), 'the bag was not finalised'
    finally:
        for p in processes_mentioning(str(bag)):  # the orphans this test started
            os.kill(p, signal.SIGINT)
        time.sleep(3.0)
        for p in processes_mentioning(str(bag)):
            os.kill(p, signal.SIGKILL)
