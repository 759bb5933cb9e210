"""A second writer on the contract's control-path topics, for the review's fault tests.

Like ``stray_writer.py`` (a separate process, its own node ``stray_topics``, typed rclpy
messages), but it writes where ``stray_writer.py`` does not: the estimate (a second observer),
the reference (a second trajectory) and consecutive far-ahead sensor samples (a second rig
stream). It listens to the encoder and, when it sees sample ``AT`` of a fault
``KIND@AT[=VALUE]``, publishes:

* ``estimate@K=V``: one estimate for sample ``K + LEAD`` (ahead of the observer's) with
  ξ̂1 = V [rad], ξ̂2 = ξ̂3 = d̂ = 0 and the *plausible* measured sample (the latest encoder angle,
  port pressures of the rig at rest);
* ``refs@K=N``: N references (the latest angle, at rest) for the samples 1 000 000 … + N − 1;
* ``pair@K=N``: two complete, plausible sensor samples ``K + LEAD + N`` and ``K + LEAD + N + 1``
  (the latest angle, pressures at rest).

On SIGINT/SIGTERM (or a second after the last fault) it writes ``--out`` (JSON): every fault
with the sample index it targeted.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import FluidPressure, JointState

LEAD = 3
#: Plausible absolute port pressures (the rig holding near 20°) [Pa].
HOLD_PA, HOLD_PB = 1.3e6, 5.9e6
ATM = 101325.0
FAR = 1_000_000
EST_NAMES = ['xi1', 'xi2', 'xi3', 'd_hat', 'theta_measured', 'p1', 'p2']
REF_NAMES = ['xd', 'xd_dot', 'xd_ddot', 'xd_dddot']


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('faults', nargs='+', help='KIND@AT[=VALUE]')
    args = parser.parse_args()
    faults: list[tuple[str, int, str]] = []
    for spec in args.faults:
        kind, _, rest = spec.partition('@')
        at, _, value = rest.partition('=')
        faults.append((kind, int(at), value))
    faults.sort(key=lambda f: f[1])
    stop: list[int] = []
    signal.signal(signal.SIGINT, lambda s, f: stop.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: stop.append(s))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node('stray_topics')
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    listen = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
    # only the writers its faults need: a writer on a control-path topic stops the run at once
    kinds = {kind for kind, _, _ in faults}
    pub_est = node.create_publisher(JointState, '/barrel/estimate', qos) \
        if 'estimate' in kinds else None
    pub_ref = node.create_publisher(JointState, '/barrel/reference', qos) \
        if 'refs' in kinds else None
    pub_enc = node.create_publisher(JointState, '/barrel/encoder', qos)
    pub_pa = node.create_publisher(FluidPressure, '/barrel/pressure_a', qos)
    pub_pb = node.create_publisher(FluidPressure, '/barrel/pressure_b', qos)
    latest: dict[str, object] = {}
    done: list[dict[str, object]] = []
    ours: set[str] = set()

    def sample(frame: str, stamp: object, angle: float) -> None:
        m_enc = JointState(name=['barrel_elevation'], position=[angle])
        m_pa = FluidPressure(fluid_pressure=HOLD_PA)
        m_pb = FluidPressure(fluid_pressure=HOLD_PB)
        for msg in (m_enc, m_pa, m_pb):
            msg.header.stamp = stamp
            msg.header.frame_id = frame
        ours.add(frame)
        pub_enc.publish(m_enc)
        pub_pa.publish(m_pa)
        pub_pb.publish(m_pb)

    def inject(kind: str, k: int, value: str) -> None:
        enc = latest['enc']
        assert isinstance(enc, JointState)
        angle = float(enc.position[0])
        stamp = enc.header.stamp
        target = k + LEAD
        if kind == 'estimate':
            msg = JointState(name=EST_NAMES, position=[
                float(value), 0.0, 0.0, 0.0, angle, HOLD_PA - ATM, HOLD_PB - ATM])
            msg.header.stamp = stamp
            msg.header.frame_id = str(target)
            assert pub_est is not None
            pub_est.publish(msg)
        elif kind == 'refs':
            target = FAR
            assert pub_ref is not None
            for i in range(int(value)):
                msg = JointState(name=REF_NAMES, position=[angle, 0.0, 0.0, 0.0])
                msg.header.stamp = stamp
                msg.header.frame_id = str(FAR + i)
                pub_ref.publish(msg)
        elif kind == 'pair':
            target = k + LEAD + int(value)
            sample(str(target), stamp, angle)
            sample(str(target + 1), stamp, angle)
        else:
            raise SystemExit(f'unknown fault kind {kind!r}')
        done.append({'kind': kind, 'at': k, 'value': value, 'target': target})

    def on_encoder(msg: JointState) -> None:
        if msg.header.frame_id in ours:
            return
        latest['enc'] = msg
        k = int(msg.header.frame_id)
        # faults only once the suite's readers have matched our writers
        pubs = [p for p in (pub_est, pub_ref, pub_enc, pub_pa, pub_pb) if p is not None]
        matched = min(p.get_subscription_count() for p in pubs) >= 2
        while matched and faults and k >= faults[0][1]:
            kind, _, value = faults.pop(0)
            inject(kind, k, value)
            latest['last'] = time.monotonic()

    node.create_subscription(JointState, '/barrel/encoder', on_encoder, listen)
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
            last = latest.get('last')
            if not faults and isinstance(last, float) and time.monotonic() - last > 1.0:
                break
    finally:
        args.out.write_text(json.dumps(done), encoding='utf-8')
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
