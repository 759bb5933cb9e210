"""Benchmark: cost of one 2 ms plant sample at the default fidelity, as JSON.

Runs the emulator through a closed-loop-like workload (hold, then a 1.5 V sine on the valve
around the hold voltage, which moves the barrel over ~12°) and times each ``step`` with
``perf_counter_ns``. Reports median and p99 per sample, offline speed as a multiple of real time,
and the same for twice the sub-steps, so the fidelity/cost trade-off is visible.

Usage: python bench/plant_cost.py [--samples N] [--repeats R]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import time

import numpy as np

from barrel_ros.core.rig.params import Integration, RigParameters
from barrel_ros.core.rig.plant import RigEmulator


def measure(params: RigParameters, samples: int, repeats: int) -> dict[str, float]:
    """Time ``samples`` plant steps ``repeats`` times; return per-sample statistics [ms]."""
    rig = RigEmulator(params, seed=0)
    ts = params.sensors.sample_period
    per_sample: list[float] = []
    wall = []
    for _ in range(repeats):
        rig.reset(math.radians(36.0))
        u0 = rig.hold_point.command
        commands = [u0 + 1.5 * math.sin(math.pi * k * ts) for k in range(samples)]
        start = time.perf_counter_ns()
        for u in commands:
            t0 = time.perf_counter_ns()
            rig.step(u)
            per_sample.append((time.perf_counter_ns() - t0) * 1e-6)
        wall.append((time.perf_counter_ns() - start) * 1e-9)
    arr = np.asarray(per_sample)
    best_wall = min(wall)
    return {
        'substeps': params.integration.substeps,
        'median_ms': float(np.median(arr)),
        'p99_ms': float(np.percentile(arr, 99)),
        'max_ms': float(arr.max()),
        'realtime_factor': samples * ts / best_wall,
    }


def main() -> None:
    """Print the benchmark result as one JSON object."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--samples', type=int, default=5000, help='samples per repeat (10 s)')
    parser.add_argument('--repeats', type=int, default=3)
    args = parser.parse_args()
    params = RigParameters()
    RigEmulator(params).step(0.0)  # compile (or load the cache) before timing
    default = measure(params, args.samples, args.repeats)
    fine = dataclasses.replace(params, integration=Integration(
        substeps=2 * params.integration.substeps))
    high = measure(fine, args.samples, args.repeats)
    print(json.dumps({
        'benchmark': 'plant_cost_per_sample',
        'machine': {'python': platform.python_version(), 'cpu': platform.processor() or
                    platform.machine()},
        'target': {'median_ms': 0.2, 'realtime_factor': 10.0},
        'default': default,
        'double_substeps': high,
        'meets_target': default['median_ms'] <= 0.2 and default['realtime_factor'] >= 10.0,
    }, indent=2))


if __name__ == '__main__':
    main()
