"""HIL swap: the launch script without the plant, against a separate stand-in rig process.

The stand-in (rig_standin.py) publishes only the rig's contract topics from its own clock and
takes the valve command; ``--hil`` must wait for it, close the loop, record and summarise.
Without the hardware, ``--hil`` must time out with a clear message and a non-zero status and
leave nothing running; and it refuses to start without an explicit ``--domain``.
"""

from __future__ import annotations

import json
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


def match_in_order(recorded: list[float], sent: list[float]) -> list[int]:
    """Where each of ``recorded`` is in ``sent``, matched in order: its positions there.

    ``sent`` is the valve command stream, ``recorded`` the commands of the controller's
    recorded states in sample order; the controller publishes each such command before its
    state, in that order, and other commands (0 V) in between.
    """
    positions: list[int] = []
    j = 0
    for i, u in enumerate(recorded):
        while j < len(sent) and sent[j] != u:
            j += 1
        assert j < len(sent), f'recorded command {i} ({u!r} V) is not in the stream, in order'
        positions.append(j)
        j += 1
    return positions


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
    # the trajectory publishes the reference of every sample of the run (ahead of it, from
    # the first rig sample it saw): 1000 consecutive rig samples
    k0 = int(ref.index[0])
    run = list(range(k0, k0 + 1000))
    assert ref.index.tolist() == run
    # the rig streams on after the run: the recorder's drain on stop ends once the run's own
    # nodes went quiet, not the rig (waiting for the rig, it ran its 10 s timeout and the bag
    # held 5000 samples from after the run); 5 s of stream at most, for a loaded machine
    after = int(np.count_nonzero(ros[contract.ENCODER.name].index > run[-1]))
    assert after < 2500, f'{after} rig samples recorded after the run'
    state = ros[contract.CONTROLLER_STATE.name]
    assert np.all(np.diff(state.index) > 0)
    state_k, state_u = state.index.tolist(), state.column('u').tolist()
    assert [k for k in run if k not in set(state_k)] == []  # a command for every run sample
    # the controller's output as the recorder received it (reliable, 5000 deep: all of it;
    # the launch script stops the controller first and the recorder last): the recorded
    # commands in sample order, and nothing else but 0 V (stale stream, run end, fail-safe)
    sent = ros[contract.VALVE_COMMAND.name].column('data').tolist()
    where = match_in_order(state_u, sent)
    bare = sorted(set(range(len(sent))) - set(where))
    assert [sent[j] for j in bare] == [0.0] * len(bare)
    # What the rig received, in order, is that same stream. Losses are counted, not assumed:
    # the rig's reader is reliable (the contract's QoS) and 1000 deep (rig_standin.py), so
    # the only way to lose a command would be the controller's writer dropping it unacked
    # from its 10-deep history, which takes an unresponsive rig; the bound is zero. (10 deep,
    # the stand-in lost one command in 13 runs alongside a busy loop on one core: a 17 ms
    # stall of the stand-in after its first command; none in 10 idle runs.)
    received = [(int(t), float(u)) for t, u in rig['commands']]  # type: ignore[union-attr]
    got = [u for _, u in received]
    lost = len(sent) - len(got)
    assert lost == 0, f'the rig lost {lost} of {len(sent)} valve commands'
    assert got == sent
    # per sample: the rig received the command recorded for sample k after it had published
    # k, and it drove the rig from the tick it arrived in on, in sample order (the control
    # law's commands; a 0 V may have been matched to an earlier, equal one)
    pos = dict(zip(state_k, where, strict=True))
    controlled = [k for k in run if sent[pos[k]] != 0.0]
    # the loop was closed; a stall of the machine (the realtime test saw the plant's ticks
    # 100 ms late once) trips the safety gate's 0 V, which test_safety.py checks
    assert len(controlled) > 900
    ticks = [received[pos[k]][0] for k in controlled]
    assert all(t > k for t, k in zip(ticks, controlled, strict=True))
    assert ticks == sorted(ticks)
    # the run's end and the fail-safe stop: after the run's last command only 0 V reached
    # the rig (0 V for the samples it streamed on, then the fail-safe's), so 0 V is held
    after = got[pos[controlled[-1]] + 1:]
    assert after
    assert after == [0.0] * len(after)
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
    proc = launch(procs, '--hil', '--bag', str(tmp_path / 'bag'), free_domain=True)
    assert proc.wait(timeout=60) == 2
    assert '--hil requires --domain' in procs.output('launch')
    assert not (tmp_path / 'bag').exists()
