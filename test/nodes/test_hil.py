"""HIL swap: the launch script without the plant, against a separate stand-in rig process.

The stand-in (rig_standin.py) publishes only the rig's contract topics from its own clock and
takes the valve command; ``--hil`` must wait for it, close the loop, record and summarise.
Without the hardware, ``--hil`` must time out with a clear message and a non-zero status and
leave nothing running; and it refuses to start without an explicit ``--domain``.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import PYTHON, STANDIN, Processes, launch, processes_mentioning, wait_for


def start_rig(procs: Processes, out: Path, *extra: str) -> subprocess.Popen[str]:
    return procs.start([PYTHON, str(STANDIN), '--out', str(out), *extra], 'rig')


def hil_run(procs: Processes, ros_env: dict[str, str], bag: Path, duration: str,
            *rig_args: str) -> tuple[int, str, dict[str, object]]:
    proc = launch(procs, '--hil', '--domain', ros_env['ROS_DOMAIN_ID'], '--discovery',
                  'LOCALHOST', '--hil-timeout', '60', '--duration', duration, '--bag', str(bag))
    wait_for(lambda: 'waiting up to' in procs.output('launch') or proc.poll() is not None, 60,
             'the launch script to wait for the rig')
    rig_out = bag.parent / 'rig.json'
    rig = start_rig(procs, rig_out, *rig_args)
    rc = proc.wait(timeout=120)
    assert Processes.stop(rig) == 0
    return rc, procs.output('launch'), json.loads(rig_out.read_text())


def test_hil_launch_closes_the_loop_with_a_separate_rig_process(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    rc, out, rig = hil_run(procs, ros_env, bag, '2.0')
    assert rc == 0, out
    assert 'the rig is publishing' in out
    assert 'whole_run' in out  # the tracking summary (analyze) was printed
    ros = read_bag(bag)
    assert len(ros.get(contract.GROUND_TRUTH.name, ())) == 0  # nothing emulator-only (HIL)
    ref = ros[contract.REFERENCE.name]
    # real time: the run spans exactly 1000 rig samples; a sample the rig's stream lost on a
    # loaded machine is simply missing (it is not re-sent), so allow a few
    assert int(ref.index[-1] - ref.index[0]) == 999
    assert 950 <= len(ref) <= 1000
    assert np.all(np.diff(ref.index) > 0)
    state = ros[contract.CONTROLLER_STATE.name]
    assert len(state) > 900
    commands = rig['commands']
    assert isinstance(commands, list)
    assert len(commands) >= 0.95 * len(state)  # real time: the odd command may be lost
    assert all(math.isfinite(u) for _, u in commands)
    assert commands[-1][1] == 0.0  # the controller leaves the valve at 0 V when stopped
    enc = ros[contract.ENCODER.name]
    angle = dict(zip(enc.index.tolist(), enc.column('barrel_elevation').tolist(), strict=True))
    err = [abs(angle[k] - xd) for k, xd in zip(ref.index.tolist(), ref.column('xd').tolist(),
                                               strict=True) if k in angle]
    assert np.degrees(max(err)) < 1.0


def test_hil_without_the_rig_times_out_clearly_and_leaves_nothing_running(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    proc = launch(procs, '--hil', '--domain', ros_env['ROS_DOMAIN_ID'], '--discovery',
                  'LOCALHOST', '--hil-timeout', '2', '--bag', str(bag))
    rc = proc.wait(timeout=120)
    out = procs.output('launch')
    assert rc == 3, out
    assert 'no data from the rig' in out
    assert 'ROS_DOMAIN_ID' in out
    assert processes_mentioning(f'{bag}.logs') == []


def test_hil_requires_an_explicit_domain(procs: Processes, tmp_path: Path) -> None:
    proc = launch(procs, '--hil', '--bag', str(tmp_path / 'bag'))
    assert proc.wait(timeout=60) == 2
    assert '--hil requires --domain' in procs.output('launch')
    assert not (tmp_path / 'bag').exists()
