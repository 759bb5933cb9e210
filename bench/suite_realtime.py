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

Lockstep: ``--mode lockstep`` for ``--lockstep-duration`` seconds of sim time; throughput =
sim time / wall time between the plant's first and last sample (from its log stamps).

Usage: ``python bench/suite_realtime.py [--duration 60] [--lockstep-duration 20] [--out F]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from suite_run import (  # bench/, the script's directory, is first on sys.path
    CLK,
    LAUNCH,
    TS,
    cpu_ticks,
    launch_realtime,
    node_pids,
    probe_params,
    read_latency_log,
    stats_ms,
    wait_start,
)

TARGETS = {'latency_p99_ms': 1.0, 'missed_fraction': 0.002, 'suite_cpu_percent': 80.0,
           'lockstep_speedup': 3.0}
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


def realtime(duration: float, work: Path, launch_args: list[str]) -> dict[str, Any]:
    """Run the suite in real time and measure it."""
    bag = work / 'realtime'
    params, lat_file = probe_params(work)
    logs = Path(f'{bag}.logs')
    proc = launch_realtime(bag, duration, launch_args, params)
    wait_start(proc, logs / 'plant.log', 120)
    time.sleep(min(1.0, duration / 10))
    pids = node_pids(logs)
    t0 = time.monotonic()
    c0 = {n: cpu_ticks(p) for n, p in pids.items()}
    time.sleep(max(0.5, duration - min(1.0, duration / 10) - 1.0))
    c1 = {n: cpu_ticks(p) for n, p in pids.items()}
    elapsed = time.monotonic() - t0
    rc = proc.wait(timeout=duration + 120)
    cpu = {n: 100.0 * (c1[n] - c0[n]) / CLK / elapsed for n in c0}
    log = read_latency_log(lat_file)
    lat_ms = log.latency_ms
    sent = np.sort(log.lat[:, 1])
    period_ms = np.diff(log.tick_ns) * 1e-6
    dev = np.abs(period_ms - TS * 1e3)
    samples = log.samples
    late = log.missed_next_tick()
    return {
        'duration_s': duration, 'exit_status': rc, 'samples': samples,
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
    }


def lockstep(duration: float, work: Path, launch_args: list[str]) -> dict[str, Any]:
    """Run the suite in lockstep and measure its throughput."""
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


def main(argv: list[str] | None = None) -> int:
    """Run both parts and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--duration', type=float, default=60.0, help='real-time run [s]')
    parser.add_argument('--lockstep-duration', type=float, default=20.0,
                        help='lockstep run [s of sim time]')
    parser.add_argument('--rt-priority', type=int, default=0,
                        help='run the control path under SCHED_FIFO with this priority '
                             '(barrel_launch --rt-priority; 0 = normal scheduling)')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='barrel_bench_') as tmp:
        work = Path(tmp)
        launch_args = ['--rt-priority', str(args.rt_priority)]
        rt = realtime(args.duration, work, launch_args)
        ls = lockstep(args.lockstep_duration, work, launch_args)
    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
        'scheduling': (f'SCHED_FIFO {args.rt_priority} for plant, observer, controller'
                       if args.rt_priority else 'normal (SCHED_OTHER); recorder at nice 10'),
        'realtime': rt, 'lockstep': ls, 'targets': TARGETS,
        'meets': {
            'latency_p99_ms': rt['latency_ms']['p99'] <= TARGETS['latency_p99_ms'],
            'missed_fraction': rt['missed_next_tick']['fraction']
            <= TARGETS['missed_fraction'],
            'suite_cpu_percent': rt['cpu_percent_of_one_core']['suite']
            <= TARGETS['suite_cpu_percent'],
            'lockstep_speedup': ls['speedup_vs_realtime'] >= TARGETS['lockstep_speedup'],
        },
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0 if rt['exit_status'] == 0 and ls['exit_status'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
