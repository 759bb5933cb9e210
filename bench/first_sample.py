"""Benchmark the start of a real-time run: how long the first samples take (JSON).

Each run is ``scripts/barrel_launch --mode realtime`` (PTP, ``--duration`` seconds) with the
plant's latency probe on. Reported per run, from the bag and the logs:

* ``first_period_ms``: encoder stamp of the first sample after sample 0 minus sample 0's, and
  ``first_gap`` (samples the stream lost in between: index of that sample − 1);
* ``first_latency_ms``: loop latency (sample k published → command k received by the plant) of
  samples 0…9, and the median latency of the run, for comparison;
* ``stale_at_start``: the controller's stale-stream ERROR within the first 100 samples;
* ``setup_to_sample0_s``: the plant's "started" line → its "sample 0" line.

``--cold`` deletes numba's cache of the plant kernel in the installed package before each run
(what the first run after ``scripts/setup.sh`` finds); otherwise the cache is warm.

Usage: ``python bench/first_sample.py [--runs 3] [--cold] [--duration 2] [--out F]``
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from suite_run import (  # bench/, the script's directory, is first on sys.path
    LAUNCH,
    installed_prefix,
    probe_params,
    read_latency_log,
)

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract

_LINE = re.compile(r'\[(\d+\.\d+)\] \[(\w+)\]: (.*)')
_STALE = re.compile(r'no sensor sample for \d+ periods \(last: sample (\d+)\)')


def kernel_cache_dir() -> Path:
    """The directory of numba's cache of the installed plant kernel."""
    py = f'python{sys.version_info.major}.{sys.version_info.minor}'
    return (installed_prefix() / 'lib' / py / 'site-packages' / 'barrel_ros' / 'core' / 'rig'
            / '__pycache__')


def clear_kernel_cache() -> int:
    """Delete the kernel's numba cache files (``kernel.*.nbi``/``.nbc``); how many."""
    files = [*kernel_cache_dir().glob('kernel.*.nbi'), *kernel_cache_dir().glob('kernel.*.nbc')]
    for f in files:
        f.unlink()
    return len(files)


def _events(log: Path) -> list[tuple[float, str]]:
    out = []
    for line in log.read_text().splitlines():
        m = _LINE.search(line)
        if m:
            out.append((float(m.group(1)), m.group(3)))
    return out


def one_run(work: Path, duration: float, cold: bool, domain: int | None) -> dict[str, Any]:
    """One launch (on ``domain``, or one barrel_launch picks); its start-up figures."""
    removed = clear_kernel_cache() if cold else 0
    bag = work / 'run'
    params, lat_file = probe_params(work)
    rc = subprocess.run(
        ['bash', str(LAUNCH), '--mode', 'realtime', '--trajectory', 'ptp', '--duration',
         str(duration), '--bag', str(bag), '--params-file', str(params), '--no-summary',
         *(['--domain', str(domain)] if domain is not None else [])],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        check=False, timeout=duration * 10 + 180).returncode
    logs = Path(f'{bag}.logs')
    enc = read_bag(bag)[contract.ENCODER.name]
    index = enc.index.astype(np.int64)
    stamp = enc.stamp_ns.astype(np.int64)
    first = int(index[0])
    log = read_latency_log(lat_file)
    lat = {int(k): (t_cmd - sent) * 1e-6 for k, sent, t_cmd in log.lat.tolist()}
    plant = _events(logs / 'plant.log')
    started = next((t for t, msg in plant if msg == 'started'), float('nan'))
    sample0 = next((t for t, msg in plant if msg.split(':', 1)[-1].strip().startswith(
        'sample 0')), float('nan'))
    stale = [int(m.group(1)) for _, msg in _events(logs / 'controller.log')
             if (m := _STALE.search(msg))]
    shutil.rmtree(bag, ignore_errors=True)
    shutil.rmtree(logs, ignore_errors=True)
    return {
        'exit_status': rc, 'numba_cache_files_removed': removed,
        'first_sample': first,
        'first_period_ms': float((stamp[1] - stamp[0]) * 1e-6),
        'first_gap': int(index[1] - index[0] - 1),
        'first_latency_ms': [round(lat[k], 3) if k in lat else None
                             for k in range(first, first + 10)],
        'median_latency_ms': float(np.median(list(lat.values()))) if lat else float('nan'),
        'stale_at_start': any(k < first + 100 for k in stale),
        'setup_to_sample0_s': sample0 - started,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the launches and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--runs', type=int, default=3, help='launches')
    parser.add_argument('--duration', type=float, default=2.0, help='run length [s]')
    parser.add_argument('--cold', action='store_true',
                        help="delete numba's kernel cache before each run")
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID (default: barrel_launch picks a free one)')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    args = parser.parse_args(argv)
    runs = []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory(prefix='barrel_first_') as tmp:
            runs.append(one_run(Path(tmp), args.duration, args.cold, args.domain))
    report = {
        'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
        'cache': 'cold (numba cache deleted before each run)' if args.cold else 'warm',
        'runs': runs,
        'first_period_ms_max': max(r['first_period_ms'] for r in runs),
        'stale_at_start_runs': sum(r['stale_at_start'] for r in runs),
    }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0 if all(r['exit_status'] == 0 for r in runs) else 1


if __name__ == '__main__':
    sys.exit(main())
