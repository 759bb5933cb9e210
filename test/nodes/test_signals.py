"""SIGINT and SIGTERM to the launch script stop every node and leave a finalised bag.

SIGINT goes to the script's process group (what Ctrl-C in a terminal does), SIGTERM to the
script alone (what ``kill PID`` or a supervisor does); either way the script must stop every
node through its process group, exit 130/143, leave no process of the run behind, and leave a
bag that rosbags reads.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import Processes, launch, processes_mentioning, wait_for_the_run


@pytest.mark.parametrize(('sig', 'status', 'to_group'), [
    (signal.SIGINT, 130, True),
    (signal.SIGTERM, 143, False),
])
def test_signal_to_launch_script_stops_every_node_and_finalises_the_bag(
        procs: Processes, tmp_path: Path, sig: signal.Signals, status: int,
        to_group: bool) -> None:
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    proc = launch(procs, '--mode', 'realtime', '--duration', '120', '--bag', str(bag))
    wait_for_the_run(proc, logs)
    assert proc.poll() is None, procs.output('launch')
    nodes = processes_mentioning(str(logs))
    # the five nodes in four processes (by default the observer shares one with the
    # controller), and nothing else mentions this run's logs
    assert len(nodes) >= 3
    if to_group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    rc = proc.wait(timeout=90)
    out = procs.output('launch')
    assert rc == status, out
    assert 'interrupted' in out
    assert processes_mentioning(str(logs)) == []
    assert (bag / 'metadata.yaml').is_file()
    ros = read_bag(bag)
    assert len(ros[contract.ENCODER.name]) > 0
    assert len(ros[contract.RUN_CONFIG.name]) == 1
