"""Fault campaign of the review of issue 9: failing tests of what still goes wrong.

Each test is one confirmed problem (see the review report). The second writer is
``stray_topics.py``: a separate process, its own node name, typed rclpy messages.
"""

from __future__ import annotations

import json
import math
import os
import random
import signal
from pathlib import Path

import pytest

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import PYTHON, Processes, launch, processes_mentioning, run_launch, wait_for
from .test_faults import by_index

STRAY = Path(__file__).with_name('stray_topics.py')
SAMPLES = 2000  # --duration 4


@pytest.fixture
def ros_env() -> dict[str, str]:
    """The review's own domains (150–230), away from the suite's tests (10–100)."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.randint(150, 230))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    return env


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


def test_a_stray_estimate_with_a_huge_finite_value_never_reaches_the_valve(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """A second writer on /barrel/estimate (a second observer): ξ̂1 = 1e307 rad, finite.

    The gate checks the measured sample in the estimate (plausible here) and only the
    finiteness of ξ̂: the SMC computes NaN (inf − inf) and stores an integral of 2e304 rad·s,
    so the controller publishes NaN (the plant holds its last command) and then −10 V for the
    rest of the run, with no fault and exit 0.
    """
    rc, text, bag, done = stray_run(procs, ros_env, tmp_path, 'estimate@500=1e307')
    assert len(done) == 1, done
    j = int(str(done[0]['target']))
    u = by_index(read_bag(bag)[contract.CONTROLLER_STATE.name], 'u')
    after = [u[k] for k in range(j, j + 1000) if k in u]
    assert after, 'no command after the stray estimate'
    assert all(math.isfinite(v) for v in after), \
        f'non-finite valve command(s) published: {[v for v in after if not math.isfinite(v)][:3]}'
    full = sum(1 for v in after if abs(v) >= 10.0)
    assert full < 10, f'{full} of {len(after)} samples at full scale after one stray estimate'


def test_a_burst_of_far_ahead_references_does_not_stop_control(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """64 references for samples 1 000 000… from a second writer on /barrel/reference.

    They never complete, and the controller's join table (SampleSlots, 64 entries) evicts the
    *lowest* index when full: from then on every real reference is evicted before its sample
    arrives, so every sample gets 0 V ("no reference") for the rest of the run, which still
    ends "run complete" with exit 0.
    """
    rc, text, bag, done = stray_run(procs, ros_env, tmp_path, 'refs@500=64')
    assert len(done) == 1, done
    at = int(str(done[0]['at']))
    u = by_index(read_bag(bag)[contract.CONTROLLER_STATE.name], 'u')
    later = [u[k] for k in range(at + 200, SAMPLES - 50) if k in u]
    assert later, 'no command after the burst'
    zeros = sum(1 for v in later if v == 0.0)
    assert zeros < len(later) // 2, \
        (f'{zeros} of {len(later)} samples got 0 V after a burst of stray references '
         f'(launch exit {rc}: {text.splitlines()[-2:]})')


def test_two_consecutive_far_ahead_samples_neither_end_the_run_nor_stop_control(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """A second writer publishes two consecutive, plausible samples 1 000 000 ahead.

    The trajectory takes a far-ahead index once the next sample follows it: the pair moves its
    timeline past the run's end, it exits 0 "trajectory complete", every later sample gets 0 V
    ("no reference"), and the launch still reports "run complete" with exit 0 (in HIL the
    trajectory is the master: the run would end at once as complete).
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


def test_a_signal_to_the_trajectory_is_not_reported_as_a_complete_run(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """SIGINT to the trajectory node mid-run (a stray Ctrl-C, a supervisor's stop).

    The node exits 0 (stopped by a signal counts as clean), the launch takes the trajectory's
    exit 0 as "references complete"; the controller commands 0 V for the rest of the run, and
    the launch reports "run complete (plant finished)", exit 0 (in HIL the trajectory is the
    master: exit 0, "run complete (trajectory finished)").
    """
    bag = tmp_path / 'bag'
    proc = launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--trajectory', 'ptp',
                  '--duration', '8', '--bag', str(bag), '--no-summary')
    plant_log = Path(f'{bag}.logs') / 'plant.log'
    wait_for(lambda: proc.poll() is not None or (
        plant_log.is_file() and 'sample 0' in plant_log.read_text()), 90, 'sample 0')
    wait_for(lambda: True, 1, '')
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

    The script traps INT and TERM only: bash dies of the hangup, and the nodes, each in a
    session of its own (setsid), never get it. They run on unsupervised (in HIL the controller
    keeps commanding the real rig until the trajectory ends), the domain lock is released, and
    the controller, observer and recorder never exit: the bag stays unfinalised.
    """
    import time  # noqa: PLC0415

    bag = tmp_path / 'bag'
    proc = launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--trajectory', 'ptp',
                  '--duration', '4', '--bag', str(bag), '--no-summary')
    plant_log = Path(f'{bag}.logs') / 'plant.log'
    wait_for(lambda: proc.poll() is not None or (
        plant_log.is_file() and 'sample 0' in plant_log.read_text()), 90, 'sample 0')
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
