"""Fault injection with a second writer on the contract's sensor topics (the real suite).

A separate process (``stray_writer.py``: what a misconfigured rig driver or a stray test
publisher does) publishes complete samples ahead of the plant's, so the suite takes the stray
sample and the real one arrives late: impossible angles and pressures, malformed and far-ahead
sample indices, negative stamps. For each, what a user would notice: the command on the
affected samples (0 V, never full scale), that every node kept running and the run completed
its full length, that the bag is finalised, that the reason is on /diagnostics, and that
control (and every node's level) recovers.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

from .conftest import PYTHON, Processes, run_launch
from .test_safety import RECOVERY, diagnostics

STRAY = Path(__file__).with_name('stray_writer.py')
SAMPLES = 2000  # --duration 4


def faulty_run(procs: Processes, ros_env: dict[str, str], tmp_path: Path,
               *faults: str) -> tuple[int, str, Path, list[dict[str, object]]]:
    """A real-time PTP run of the emulated suite with a stray writer injecting ``faults``."""
    bag = tmp_path / 'bag'
    out = tmp_path / 'stray.json'
    stray = procs.start([PYTHON, str(STRAY), '--out', str(out), *faults], 'stray')
    rc, text = run_launch(procs, '--domain', ros_env['ROS_DOMAIN_ID'], '--mode', 'realtime',
                          '--trajectory', 'ptp', '--duration', str(SAMPLES * 0.002),
                          '--bag', str(bag), '--no-summary')
    Processes.stop(stray)
    return rc, text, bag, json.loads(out.read_text())


def by_index(series: object, field: str) -> dict[int, float]:
    s = series
    return dict(zip(s.index.tolist(), s.column(field).tolist(), strict=True))  # type: ignore[attr-defined]


def statuses(bag: Path, node: str) -> list[tuple[int, str, dict[str, str]]]:
    return [(lvl, msg, v) for name, lvl, msg, v in diagnostics(bag)
            if name == f'barrel_ros/{node}']


def test_impossible_angle_and_pressures_from_a_second_writer_get_zero_volts_and_recover(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    rc, text, bag, done = faulty_run(procs, ros_env, tmp_path, 'angle@500=1e30',
                                     'pa@900=1e12', 'pb@1300=-5e6')
    assert rc == 0, text
    assert (bag / 'metadata.yaml').is_file()
    assert len(done) == 3, done
    ros = read_bag(bag)
    u = by_index(ros[contract.CONTROLLER_STATE.name], 'u')
    xi1 = by_index(ros[contract.ESTIMATE.name], 'xi1')
    ctrl = statuses(bag, 'controller')
    no_reference = [int(m.group(1)) for _, msg, _ in ctrl
                    for m in [re.match(r'no reference since sample (\d+)', msg)] if m]
    taken = 0
    for fault in done:
        j = int(str(fault['target']))
        if not math.isnan(xi1.get(j, 0.0)):
            continue  # the real sample won the race on a loaded machine: nothing to check
        taken += 1
        window = [u[k] for k in range(j, j + RECOVERY) if k in u]
        assert window, fault
        assert all(v == 0.0 for v in window), (fault, window)
        # the next 40 samples there are (a late tick of the plant drops samples: index gaps)
        after = [u[k] for k in sorted(u) if k > j + RECOVERY][:40]
        # control resumes; if the references had stopped around then (a trajectory starved by
        # a loaded machine, as it was at normal priority; where SCHED_FIFO is not permitted it
        # still runs so), the controller holds 0 V for that reason, which it names, and
        # resumes once they are back
        starved = [s for s in no_reference if j - 100 <= s <= j + RECOVERY + 40]
        if starved:  # then control resumes once the references are back
            after = [u[k] for k in sorted(u) if k > j + RECOVERY][:500]
        assert any(v != 0.0 for v in after), (
            'control did not resume', fault, after[:40], [m for _, m, _ in ctrl])
        near = [abs(u[k]) for k in range(j - 5, j + 500) if k in u]
        assert max(near) < 10.0, ('one impossible sample drove the valve to full scale', fault)
    assert taken >= 2, f'the stray samples were not taken: {done}'
    errors = ' | '.join(m for lvl, m, _ in ctrl if lvl == 2)
    assert 'impossible angle' in errors or 'impossible pressure' in errors, errors
    assert ctrl[-1][0] == 0 or any(lvl == 0 and 'recovered' in m for lvl, m, _ in ctrl), ctrl
    obs = statuses(bag, 'observer')
    assert any(lvl == 2 and 'impossible' in m for lvl, m, _ in obs), obs
    assert max(int(v['invalid_samples']) for _, _, v in obs) >= 1
    enc = ros[contract.ENCODER.name]
    assert int(enc.index.max()) >= SAMPLES - 10, 'the run did not last its full length'


def test_malformed_far_ahead_indices_and_negative_stamps_crash_nothing_and_end_nothing(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    rc, text, bag, done = faulty_run(
        procs, ros_env, tmp_path, 'index@500=\u00b2', 'index@550=-7', 'index@600=x1',
        'index@650=9999999999999', 'ahead@900=1000000', 'stamp@1300=-5')
    assert rc == 0, text  # every node ran to the end and the plant completed the run
    assert 'run complete (plant finished)' in text, text
    assert (bag / 'metadata.yaml').is_file()
    assert len(done) == 6, done
    ros = read_bag(bag)
    enc = ros[contract.ENCODER.name]
    real = enc.index[(enc.index >= 0) & (enc.index < SAMPLES)]
    assert int(real.max()) >= SAMPLES - 10, 'an index ended the run early'
    u = by_index(ros[contract.CONTROLLER_STATE.name], 'u')
    ahead = next(int(str(f['at'])) for f in done if f['kind'] == 'ahead')
    resumed = [u[k] for k in range(ahead + 40, ahead + 200) if k in u]
    present = [k for k in enc.index.tolist() if ahead + 40 <= k < ahead + 200]  # not dropped
    assert len(resumed) > 0.6 * len(present), 'commands stopped after a sample index far ahead'
    assert any(v != 0.0 for v in resumed), \
        'a sample index far ahead stopped control for the rest of the run'
    obs = statuses(bag, 'observer')[-1]
    # the control path reads best effort in real time: a stray burst may lose a message
    assert int(obs[2]['malformed_messages']) >= 3, obs
    traj = statuses(bag, 'trajectory')
    assert any(int(v.get('out_of_sequence', '0')) >= 1 for _, _, v in traj), traj
    assert any(lvl == 1 for lvl, _, _ in traj), traj
    assert traj[-1][0] == 0, traj
    rec = statuses(bag, 'recorder')[-1]
    assert int(rec[2]['restamped']) >= 1, rec
    for node in ('observer', 'controller', 'trajectory'):
        log = (Path(f'{bag}.logs') / f'{node}.log').read_text()
        assert 'Traceback' not in log, log
