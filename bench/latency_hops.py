"""Per-hop loop latency of a real-time run: a listener that stamps every message's arrival.

The bag cannot tell: the recorder logs a stamped message at its header stamp (so a bag is the
same wherever it was recorded). So this listener, a separate process on the run's domain,
takes the per-sample streams raw (polled, no executor wake-up per message: it adds one reader
per topic to the suite's writers, nothing else) and keeps, per sample k and topic, the time DDS
received the message (system clock, as the plant's stamps). The differences split the loop:

* ``plant_to_listener``: encoder stamp (the plant's publication) → port-B pressure received
  (the plant publishes encoder, A, B in that order, then one DDS hop);
* ``observer``: port B received → estimate received (the observer's wake-up, the join of three
  messages, the ESO step, the publication and one hop);
* ``controller``: estimate received → controller state received (the controller's wake-up,
  gate, law, two publications and one hop);
* ``sample_to_state``: all of the above;
* ``reference_lead``: reference k received → estimate k received, how long the reference was
  there before the controller needed it (the trajectory publishes ahead; negative: the
  controller waited for it). Its low end is what matters: ``min``, ``p01``, and ``late``, the
  samples whose reference came after their estimate.

Every difference holds one DDS delivery to the listener, about the same for each; the plant's
probe (``latency_log``) measures the real end, the command's arrival at the plant.

usage: python bench/latency_hops.py --out FILE --duration S   (ROS_DOMAIN_ID of the run)
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

TOPICS = {'encoder': '/barrel/encoder', 'pressure_b': '/barrel/pressure_b',
          'estimate': '/barrel/estimate', 'state': '/barrel/controller/state',
          'reference': '/barrel/reference'}


def listen(out: Path, duration: float) -> None:
    """Record (topic, sample index, stamp, receive time) for ``duration`` seconds to ``out``."""
    import rclpy  # noqa: PLC0415
    from rclpy.utilities import try_shutdown  # noqa: PLC0415
    from sensor_msgs.msg import FluidPressure, JointState  # noqa: PLC0415

    from barrel_ros.core import contract  # noqa: PLC0415
    from barrel_ros.nodes import conversions  # noqa: PLC0415
    from barrel_ros.nodes.runtime.polled import take_all  # noqa: PLC0415
    from barrel_ros.nodes.runtime.qos import reader_qos  # noqa: PLC0415
    from barrel_ros.nodes.runtime.suite_node import SuiteNode  # noqa: PLC0415
    from barrel_ros.nodes.runtime.transport import configure_transport  # noqa: PLC0415

    configure_transport()  # the suite's transport (BARREL_DDS_TRANSPORT)
    rclpy.init()
    node = SuiteNode('latency_listener')
    types = {'pressure_b': FluidPressure}
    subs = {name: node.create_polled_subscription(
        types.get(name, JointState), topic,
        reader_qos(contract.topic(topic), lockstep=True, depth=2000))
        for name, topic in TOPICS.items()}
    rows: dict[str, list[tuple[int, int, int]]] = {name: [] for name in TOPICS}
    end = time.monotonic() + duration
    try:
        while time.monotonic() < end:
            time.sleep(0.02)
            for name, sub in subs.items():
                for data, info in take_all(sub):
                    if name == 'pressure_b':
                        m = conversions.decode_fluid_pressure(data)
                        k, stamp = conversions.index_of_text(m.frame_id), m.stamp_ns
                    else:
                        j = conversions.decode_joint_positions(data)
                        k, stamp = conversions.index_of_text(j.frame_id), j.stamp_ns
                    rows[name].append((k, stamp, int(info['received_timestamp'])))
    finally:
        node.destroy_node()  # type: ignore[no-untyped-call]
        try_shutdown()
    out.write_text(json.dumps(rows), encoding='utf-8')


def _stats(ns: list[int]) -> dict[str, float]:
    if not ns:
        return {'p50': float('nan'), 'p90': float('nan'), 'p99': float('nan'), 'n': 0}
    ms = np.asarray(ns, dtype=np.float64) * 1e-6
    return {'p50': float(np.percentile(ms, 50)), 'p90': float(np.percentile(ms, 90)),
            'p99': float(np.percentile(ms, 99)), 'n': int(ms.size)}


def _lead_stats(ns: list[int]) -> dict[str, float]:
    if not ns:
        return {'min': float('nan'), 'p01': float('nan'), 'p50': float('nan'), 'late': 0, 'n': 0}
    ms = np.asarray(ns, dtype=np.float64) * 1e-6
    return {'min': float(ms.min()), 'p01': float(np.percentile(ms, 1)),
            'p50': float(np.percentile(ms, 50)), 'late': int(np.count_nonzero(ms < 0.0)),
            'n': int(ms.size)}


def hop_latencies(path: Path) -> dict[str, dict[str, float]]:
    """Each hop's p50/p90/p99 and the reference lead [ms] (module docstring) from a file."""
    rows = json.loads(path.read_text(encoding='utf-8'))

    def first(name: str, col: int) -> dict[int, int]:
        out: dict[int, int] = {}
        for row in rows[name]:
            out.setdefault(int(row[0]), int(row[col]))
        return out

    stamp = first('encoder', 1)
    pb, est, state = first('pressure_b', 2), first('estimate', 2), first('state', 2)
    common = sorted(set(stamp) & set(pb) & set(est) & set(state) - {-1})
    ref = first('reference', 2) if 'reference' in rows else {}
    referenced = sorted(set(ref) & set(est) - {-1})
    return {
        'reference_lead': _lead_stats([est[k] - ref[k] for k in referenced]),
        'plant_to_listener': _stats([pb[k] - stamp[k] for k in common]),
        'observer': _stats([est[k] - pb[k] for k in common]),
        'controller': _stats([state[k] - est[k] for k in common]),
        'sample_to_state': _stats([state[k] - stamp[k] for k in common]),
    }


def main(argv: list[str] | None = None) -> int:
    """Listen, then print the hop latencies."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', type=Path, required=True, help='receive-time log (JSON)')
    parser.add_argument('--duration', type=float, required=True, help='listen this long [s]')
    args = parser.parse_args(argv)
    listen(args.out, args.duration)
    print(json.dumps(hop_latencies(args.out), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
