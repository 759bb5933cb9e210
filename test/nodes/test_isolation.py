"""Runs never mix, and configuration errors found by a node end the launch with status 2.

* A second plant on a running run's domain (what a second run on the same domain brings): the
  run's nodes fail safe and stop with an error naming the domain; the launch exits 1, the bag
  is finalised.
* ``free_domain`` never returns a domain on which a node is seen; ``barrel_launch`` refuses a
  ``--domain`` another launch on this machine holds.
* A wrong-typed value or an unknown key in a parameter file: the node's one line, exit 2.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from .conftest import Processes, assert_ended_at_startup, exe, launch, run_launch, wait_for


def _started(logs: Path) -> bool:
    plant_log = logs / 'plant.log'
    return plant_log.is_file() and 'sample 0' in plant_log.read_text()


def test_a_second_plant_on_the_domain_stops_the_run_with_an_error_naming_the_domain(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    domain = ros_env['ROS_DOMAIN_ID']
    bag = tmp_path / 'bag'
    logs = Path(f'{bag}.logs')
    proc = launch(procs, '--domain', domain, '--duration', '60', '--bag', str(bag),
                  '--no-summary')
    wait_for(lambda: proc.poll() is not None or _started(logs), 90, 'the run to start')
    assert proc.poll() is None, procs.output('launch')
    other = procs.node('plant', 'initial_angle_from_run_config:=false', log='other_plant')
    rc = proc.wait(timeout=90)
    out = procs.output('launch')
    assert rc == 1, out
    # the first node of the run to see it stops the run (the others are then stopped by the
    # launch script; the newcomer may find itself alone by then, and go on)
    message = f"a second 'plant' node is on ROS_DOMAIN_ID {domain}"
    saw = [n for n in ('plant', 'trajectory', 'observer', 'controller', 'recorder')
           if message in (logs / f'{n}.log').read_text()]
    assert saw, out
    assert f"node '{saw[0]}' exited with status 1" in out or len(saw) > 1, out
    assert 'fail-safe: valve commanded to 0 V' in (logs / 'controller.log').read_text()
    assert (bag / 'metadata.yaml').is_file(), 'the bag was not finalised'
    Processes.stop(other)


def test_free_domain_skips_a_domain_in_use(procs: Processes, ros_env: dict[str, str]) -> None:
    domain = ros_env['ROS_DOMAIN_ID']
    idle = procs.node('plant', 'initial_angle_from_run_config:=false', 'start_timeout:=60.0',
                      log='busy')
    wait_for(lambda: 'started' in procs.output('busy') or idle.poll() is not None, 60,
             'a node on the domain')
    probe = subprocess.run([str(exe('free_domain')), '--candidates', f'{domain}-{domain}',
                            '--tries', '1', '--listen', '3'], env=procs.env,
                           capture_output=True, text=True, timeout=60, check=False)
    assert probe.returncode == 1, probe
    assert f'in use: {domain} (' in probe.stderr, probe.stderr
    assert probe.stdout == ''


def test_launch_refuses_a_domain_another_launch_holds(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    domain = ros_env['ROS_DOMAIN_ID']
    first = launch(procs, '--domain', domain, '--duration', '60', '--bag',
                   str(tmp_path / 'first'), '--no-summary', log='first')
    wait_for(lambda: first.poll() is not None or _started(Path(f'{tmp_path / "first"}.logs')),
             90, 'the first run to start')
    rc, out = run_launch(procs, '--domain', domain, '--bag', str(tmp_path / 'second'))
    assert rc == 2, out
    assert f'ROS_DOMAIN_ID {domain} is in use by another barrel_launch' in out
    assert not (tmp_path / 'second').exists()
    assert Processes.stop(first) == 130


def test_a_wrong_typed_or_unknown_parameter_in_a_file_ends_the_launch_with_status_2(
        procs: Processes, tmp_path: Path) -> None:
    typed = tmp_path / 'typed.yaml'
    typed.write_text('/**:\n  ros__parameters:\n    safety:\n      max_rate: "fast"\n')
    rc, out = run_launch(procs, '--params-file', str(typed), '--bag', str(tmp_path / 'a'))
    assert_ended_at_startup(rc, out, "parameter 'safety.max_rate' must be a floating-point "
                                     'number in rad/s, got string')
    typo = tmp_path / 'typo.yaml'
    typo.write_text('controller:\n  ros__parameters:\n    safety:\n      stale_period: 10\n')
    rc, out = run_launch(procs, '--params-file', str(typo), '--bag', str(tmp_path / 'b'))
    assert_ended_at_startup(rc, out, "unknown parameter 'safety.stale_period' (did you mean "
                                     "'safety.stale_periods'?)")
