"""Benchmark the node suite: real-time loop timing and CPU, and lockstep throughput (JSON).

Real time: ``scripts/barrel_launch --mode realtime`` (sine trajectory, the full suite as five
processes) for ``--duration`` seconds with the plant's latency probe on (``latency_log``: the
plant stamps each sample's publication and each valve command's arrival on its steady clock and
matches them through ``/barrel/controller/state``). Reported:

* sample period jitter (publication-to-publication interval minus Ts): p50/p99/max of |dev|;
* loop latency, sample k published → command k received by the plant: p50/p99/max;
* fraction of samples whose command missed the next tick (arrived later than one period after
  the sample, or never);
* CPU per node from /proc (utime+stime over the steady part of the run), % of one core;
* the reference lead at the controller (:mod:`latency_hops`) and the samples the controller
  commanded 0 V for lack of a reference (``no_reference``, from the bag's diagnostics);

Lockstep: ``--mode lockstep`` for ``--lockstep-duration`` seconds of sim time; throughput =
sim time / wall time between the plant's first and last sample (from its log stamps).

Each *configuration* is a set of ``barrel_launch`` options (the grouping of nodes into processes
and the scheduling): every configuration runs in the same invocation, interleaved
(``--repeats`` rounds), so they are compared under the same machine conditions. The per-hop
latency of each real-time run comes from its bag (:mod:`latency_hops`).

Usage: ``python bench/suite_realtime.py [--duration 60] [--lockstep-duration 20]
[--configs separate grouped ...] [--repeats 1] [--load N] [--recorder-stall S] [--out F]``
(``--load N``: N busy loops beside every real-time run; ``--recorder-stall S``: the recorder's
process stopped with SIGSTOP for S seconds, 1 s after the run's start, as a recorder starved on
a loaded machine is: the fields ``recorder_lost_encoder`` and ``recorder_lost_reported`` say
what the bag lacks and what the recorder reported lost)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from latency_hops import hop_latencies  # bench/, the script's directory, is first on sys.path
from suite_run import (
    CLK,
    LAUNCH,
    TS,
    BusyLoops,
    cpu_ticks,
    final_status,
    free_domain,
    launch_realtime,
    launch_tail,
    node_pids,
    probe_params,
    read_latency_log,
    stats_ms,
    suite_env,
    wait_start,
)

#: Issue 10's targets for the default launch (stretch: p99 1.0 ms, misses 0.2 %).
TARGETS = {'latency_p99_ms': 1.5, 'missed_fraction': 0.005, 'suite_cpu_percent': 65.0,
           'lockstep_speedup': 5.0}
#: Configurations: barrel_launch options. ``separate`` is the launch before issue 10 (one
#: process per node, normal scheduling); ``grouped-fifo`` is the real-time default where
#: SCHED_FIFO is permitted (the trajectory alone at SCHED_FIFO 1), ``grouped2-fifo-t0`` the
#: one before it, ``all`` the lockstep default.
CONFIGS: dict[str, list[str]] = {
    'separate': ['--group', 'none', '--no-rt'],
    'grouped': ['--group', 'observer+controller', '--no-rt'],
    'separate-fifo': ['--group', 'none', '--rt-priority', '20'],
    # the default: the trajectory alone (SCHED_FIFO 1), the recorder alone at nice 10
    'grouped-fifo': ['--group', 'observer+controller', '--rt-priority', '20'],
    # the trajectory with the recorder, both at SCHED_FIFO 1
    'grouped2-fifo': ['--group', 'observer+controller,trajectory+recorder', '--rt-priority',
                      '20'],
    # the default before: the trajectory with the recorder at normal priority
    'grouped2-fifo-t0': ['--group', 'observer+controller,trajectory+recorder', '--rt-priority',
                         '20', '--trajectory-priority', '0'],
    # the trajectory in the control path's executor, the recorder alone at nice 10
    'grouped3-fifo': ['--group', 'observer+controller+trajectory', '--rt-priority', '20'],
    # the same over the middleware's default transport (shared memory and UDP; before the
    # suite went UDP-only: README, DDS transport)
    'separate-fifo-shm': ['--group', 'none', '--rt-priority', '20', '--dds-transport', 'shm'],
    'grouped2-fifo-shm': ['--group', 'observer+controller,trajectory+recorder', '--rt-priority',
                          '20', '--dds-transport', 'shm'],
    'all-fifo': ['--group', 'all', '--rt-priority', '20'],  # lockstep only
    'all': ['--group', 'all', '--no-rt'],  # lockstep only: the lockstep default
}
#: Configurations that exist only in lockstep (the plant shares a process only there).
LOCKSTEP_ONLY = frozenset({'all-fifo', 'all'})
#: The domain of every real-time run (``--domain``; None: a free one in 150–230 each).
DOMAIN: int | None = None
#: The recorder is stopped for this long in every real-time run [s] (0: never; --recorder-stall).
RECORDER_STALL = 0.0
#: ... this long after the run's start [s].
RECORDER_STALL_AT = 1.0
_STAMP = re.compile(r'\[(\d+\.\d+)\] \[plant\]: (.*)')


def _plant_events(log: Path) -> dict[str, float]:
    events: dict[str, float] = {}
    for line in log.read_text().splitlines():
        m = _STAMP.search(line)
        if m and 'sample 0 at' in m.group(2):
            events['start'] = float(m.group(1))
        elif m and m.group(2).startswith('run complete'):
            events['end'] = float(m.group(1))
    return events


def no_reference(bag: Path) -> int | None:
    """The controller's last ``no_reference`` count in ``bag``; None if the bag has none."""
    try:
        value = final_status(bag, 'barrel_ros/controller').get('no_reference')
    except Exception as err:  # noqa: BLE001 (a failed run's bag: its figures are kept)
        print(f'{bag}: no controller status ({err})', file=sys.stderr)
        return None
    return None if value is None else int(value)


def recorded(bag: Path, topic: str) -> int:
    """How many messages of ``topic`` the bag holds (0 without a finalised bag)."""
    from rosbags.rosbag2 import Reader  # noqa: PLC0415

    try:
        with Reader(bag) as reader:
            return sum(c.msgcount for c in reader.connections if c.topic == topic)
    except Exception as err:  # noqa: BLE001 (a failed run's bag: its figures are kept)
        print(f'{bag}: unreadable ({err})', file=sys.stderr)
        return 0


def _stall(pid: int) -> None:
    """Stop the recorder's process for :data:`RECORDER_STALL` s, :data:`RECORDER_STALL_AT` s in."""
    time.sleep(RECORDER_STALL_AT)
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(RECORDER_STALL)
    finally:
        os.kill(pid, signal.SIGCONT)


def _reported_lost(log: Path) -> int:
    """Messages the recorder's final line says the bag lacks (0: no such line)."""
    found = re.search(r'the bag lacks (\d+) messages its writers published',
                      log.read_text(errors='replace') if log.is_file() else '')
    return int(found.group(1)) if found else 0


def realtime(duration: float, work: Path, launch_args: list[str]) -> dict[str, Any]:
    """Run the suite in real time and measure it (the hop listener on its domain)."""
    work.mkdir(parents=True, exist_ok=True)
    bag = work / 'realtime'
    params, lat_file = probe_params(work)
    logs = Path(f'{bag}.logs')
    domain = DOMAIN if DOMAIN is not None else free_domain(150, 230)
    launched = time.time()
    proc = launch_realtime(bag, duration, launch_args, params, domain=domain)
    hops_file = work / 'hops.json'
    # the listener's DDS threads stamp the arrivals: under SCHED_FIFO where permitted, so
    # its own scheduling does not show as the suite's latency
    # on the run's transport (the node suite's: ``--dds-transport``, else UDP only)
    listener_env = suite_env(domain)
    if '--dds-transport' in launch_args:
        listener_env['BARREL_DDS_TRANSPORT'] = launch_args[launch_args.index('--dds-transport') + 1]
    fifo = ['chrt', '-f', '20'] if subprocess.run(['chrt', '-f', '20', 'true'],
                                                  check=False).returncode == 0 else []
    listener = subprocess.Popen(
        [*fifo, sys.executable, str(Path(__file__).with_name('latency_hops.py')), '--out',
         str(hops_file), '--duration', str(duration + 5.0)], env=listener_env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    wait_start(proc, logs / 'plant.log', 120)
    pids = node_pids(logs)
    stall = threading.Thread(target=_stall, args=(pids['recorder'],), daemon=True)
    if RECORDER_STALL > 0.0:
        stall.start()
    time.sleep(min(1.0, duration / 10))
    t0 = time.monotonic()
    c0 = {n: cpu_ticks(p) for n, p in pids.items()}
    time.sleep(max(0.5, duration - min(1.0, duration / 10) - 1.0))
    c1 = {n: cpu_ticks(p) for n, p in pids.items()}
    elapsed = time.monotonic() - t0
    rc = proc.wait(timeout=duration + 120)
    exited = time.time()
    if stall.ident is not None:  # (started)
        stall.join()
    events = _plant_events(logs / 'plant.log')
    end = events.get('end', float('nan'))
    try:
        listener.wait(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(listener.pid, signal.SIGKILL)
        listener.wait()
    hops = hop_latencies(hops_file) if hops_file.is_file() else {}
    cpu = {n: 100.0 * (c1[n] - c0[n]) / CLK / elapsed for n in c0}
    log = read_latency_log(lat_file)
    lat_ms = log.latency_ms
    sent = np.sort(log.lat[:, 1])
    period_ms = np.diff(log.tick_ns) * 1e-6
    dev = np.abs(period_ms - TS * 1e3)
    samples = log.samples
    late = log.missed_next_tick()
    return {
        'duration_s': duration, 'exit_status': rc,
        # why it failed, in the launch's own words (nothing when it completed)
        **({'launch_tail': launch_tail(bag)} if rc != 0 else {}),
        'samples': samples,
        'commands_matched': int(log.lat.shape[0]),
        'period_ms': stats_ms(period_ms),
        'jitter_ms': {**stats_ms(dev),
                      'std_period': float(period_ms.std()) if period_ms.size else float('nan')},
        'latency_ms': stats_ms(lat_ms),
        'missed_next_tick': {'count': late, 'fraction': late / max(samples, 1),
                             'ticks_without_command': log.missed_ticks},
        'publication_span_s': float((sent[-1] - sent[0]) * 1e-9) if sent.size else 0.0,
        'cpu_percent_of_one_core': {**{n: round(v, 1) for n, v in cpu.items()},
                                    'suite': round(sum(cpu.values()), 1)},
        'hops_ms': hops,
        # samples the controller commanded 0 V for lack of a reference (the trajectory
        # starved longer than its preview and the controller's wait)
        'no_reference': no_reference(bag),
        # samples the plant published that the bag lacks (the recorder fell behind beyond
        # what the writers' history could repair)
        'recorder_lost_encoder': samples - recorded(bag, '/barrel/encoder'),
        # what the recorder reported lost (gaps in its writers' sequence numbers), all topics
        'recorder_lost_reported': _reported_lost(logs / 'recorder.log'),
        'recorder_stall_s': RECORDER_STALL,
        # the plant's last sample to the launch's exit (bag finalised, every node stopped)
        'end_to_exit_s': round(exited - end, 2),
        # the launch started (domain given) to the plant's sample 0 (every node ready)
        'launch_to_sample0_s': round(events.get('start', float('nan')) - launched, 2),
    }


def lockstep(duration: float, work: Path, launch_args: list[str]) -> dict[str, Any]:
    """Run the suite in lockstep and measure its throughput."""
    work.mkdir(parents=True, exist_ok=True)
    bag = work / 'lockstep'
    wall0 = time.monotonic()
    rc = subprocess.run(
        ['bash', str(LAUNCH), '--mode', 'lockstep', '--trajectory', 'sine', '--duration',
         str(duration), '--bag', str(bag), '--no-summary', *launch_args],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, check=False, timeout=duration * 20 + 120).returncode
    total = time.monotonic() - wall0
    ev = _plant_events(Path(f'{bag}.logs') / 'plant.log')
    loop = ev.get('end', float('nan')) - ev.get('start', float('nan'))
    return {'sim_duration_s': duration, 'exit_status': rc, 'loop_wall_s': loop,
            'speedup_vs_realtime': duration / loop if loop > 0 else float('nan'),
            'launch_total_wall_s': total}


def _meets(rt: dict[str, Any] | None, ls: dict[str, Any] | None) -> dict[str, bool]:
    out: dict[str, bool] = {}
    if rt is not None:
        out['latency_p99_ms'] = rt['latency_ms']['p99'] <= TARGETS['latency_p99_ms']
        out['missed_fraction'] = (rt['missed_next_tick']['fraction']
                                  <= TARGETS['missed_fraction'])
        out['suite_cpu_percent'] = (rt['cpu_percent_of_one_core']['suite']
                                    <= TARGETS['suite_cpu_percent'])
    if ls is not None:
        out['lockstep_speedup'] = ls['speedup_vs_realtime'] >= TARGETS['lockstep_speedup']
    return out


def main(argv: list[str] | None = None) -> int:
    """Run every configuration (real time, then lockstep) and print (or write) the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='real-time run [s]')
    parser.add_argument('--lockstep-duration', type=float, default=20.0,
                        help='lockstep run [s of sim time]')
    parser.add_argument('--configs', nargs='+', choices=sorted(CONFIGS), default=list(CONFIGS),
                        help='configurations to compare (default: all)')
    parser.add_argument('--repeats', type=int, default=1,
                        help='rounds of real-time runs, the configurations interleaved')
    parser.add_argument('--no-lockstep', action='store_true', help='real time only')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    parser.add_argument('--load', type=int, default=0,
                        help='busy-loop processes beside every real-time run (a loaded '
                        'machine: a CI worker running other tests); default 0')
    parser.add_argument('--recorder-stall', type=float, default=0.0,
                        help='stop the recorder for this long (SIGSTOP) 1 s into every '
                        'real-time run [s]; default 0 (never)')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID of every real-time run (default: a free one)')
    args = parser.parse_args(argv)
    global DOMAIN, RECORDER_STALL  # noqa: PLW0603 (one setting for every run of this invocation)
    DOMAIN = args.domain
    if not 0.0 <= args.recorder_stall < args.duration - RECORDER_STALL_AT:
        parser.error(f'--recorder-stall {args.recorder_stall:g}: from 0 to the run\'s duration '
                     f'less {RECORDER_STALL_AT:g} s')
    RECORDER_STALL = args.recorder_stall
    results: dict[str, dict[str, Any]] = {c: {'launch_args': CONFIGS[c], 'realtime': [],
                                              'lockstep': None} for c in args.configs}
    with tempfile.TemporaryDirectory(prefix='barrel_bench_') as tmp:
        work = Path(tmp)
        for r in range(args.repeats):
            for name in args.configs:
                if name in LOCKSTEP_ONLY:
                    continue
                print(f'real time, {name}, round {r + 1}', file=sys.stderr)
                with BusyLoops(args.load):
                    results[name]['realtime'].append(
                        realtime(args.duration, work / f'{name}-{r}', CONFIGS[name]))
        if not args.no_lockstep:
            for name in args.configs:
                print(f'lockstep, {name}', file=sys.stderr)
                results[name]['lockstep'] = lockstep(args.lockstep_duration,
                                                     work / f'{name}-ls', CONFIGS[name])
    for res in results.values():
        runs = res['realtime']
        res['meets'] = _meets(runs[-1] if runs else None, res['lockstep'])
    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0],
                    'busy_loops': args.load, 'recorder_stall_s': args.recorder_stall},
        'targets': TARGETS, 'configs': results,
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    ok = all(run['exit_status'] == 0 for res in results.values() for run in res['realtime'])
    ok = ok and all(res['lockstep'] is None or res['lockstep']['exit_status'] == 0
                    for res in results.values())
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
