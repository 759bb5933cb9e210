"""Per-hop loop latency of a recorded real-time run, from the recorder's receive times.

The recorder takes every stream raw, with the time DDS received each message (the bag's log
time, system clock), and every per-sample message carries its sample's stamp (the plant's
publication time, system clock): so for sample k the bag holds when the sample left the plant,
when its last sensor message (port B) reached a reader, when its estimate did, and when the
controller's state (the command's stamped copy) did. The differences split the loop into:

* ``plant_to_reader``: encoder stamp → recorder received the port-B pressure (the plant's
  publication of the three sensor messages and one DDS hop);
* ``observer``: port B received → estimate received (the observer's wake-up, the join of three
  messages, the ESO step, the publication and one hop);
* ``controller``: estimate received → controller state received (the controller's wake-up,
  gate, law, two publications and one hop).

Every hop includes one DDS delivery to the recorder (a polled reader at nice 10), which is
about the same for each; on a loaded machine the recorder's receive thread adds its own delay.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from barrel_ros.bag.reader import read_bag
from barrel_ros.core import contract


def _by_index(series: Any) -> dict[int, int]:
    out: dict[int, int] = {}
    for k, t in zip(series.index.tolist(), series.log_ns.tolist(), strict=True):
        if k >= 0 and k not in out:
            out[k] = int(t)
    return out


def _stats(ns: list[int]) -> dict[str, float]:
    if not ns:
        return {'p50': float('nan'), 'p90': float('nan'), 'p99': float('nan'), 'n': 0}
    ms = np.asarray(ns, dtype=np.float64) * 1e-6
    return {'p50': float(np.percentile(ms, 50)), 'p90': float(np.percentile(ms, 90)),
            'p99': float(np.percentile(ms, 99)), 'n': int(ms.size)}


def hop_latencies(bag: Path) -> dict[str, dict[str, float]]:
    """p50/p90/p99 [ms] of each hop of the loop (see the module docstring)."""
    ros = read_bag(bag)
    enc = ros[contract.ENCODER.name]
    stamp = {k: int(s) for k, s in zip(enc.index.tolist(), enc.stamp_ns.tolist(), strict=True)}
    pb = _by_index(ros[contract.PRESSURE_B.name])
    est = _by_index(ros[contract.ESTIMATE.name])
    state = _by_index(ros[contract.CONTROLLER_STATE.name])
    common = sorted(set(stamp) & set(pb) & set(est) & set(state))
    return {
        'plant_to_reader': _stats([pb[k] - stamp[k] for k in common]),
        'observer': _stats([est[k] - pb[k] for k in common]),
        'controller': _stats([state[k] - est[k] for k in common]),
        'sample_to_state': _stats([state[k] - stamp[k] for k in common]),
    }
