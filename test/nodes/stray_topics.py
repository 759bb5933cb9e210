"""A second writer on the contract's control-path topics, for the review's fault tests.

Like ``stray_writer.py`` (a separate process, its own node ``stray_topics``, typed rclpy
messages), but it writes where ``stray_writer.py`` does not: the estimate (a second observer),
the reference (a second trajectory) and consecutive far-ahead sensor samples (a second rig
stream). It listens to the encoder and, when it sees sample ``AT`` of a fault
``KIND@AT[=VALUE]`` (shifted, with every fault, if it joined the domain late:
``stray_harness.py``), publishes:

* ``estimate@K=V``: one estimate for sample ``K + LEAD`` (ahead of the observer's) with
  ξ̂1 = V [rad], ξ̂2 = ξ̂3 = d̂ = 0 and the *plausible* measured sample (the latest encoder angle,
  port pressures of the rig at rest);
* ``refs@K=N``: N references (the latest angle, at rest) for the samples 1 000 000 … + N − 1;
* ``pair@K=N``: two complete, plausible sensor samples ``K + LEAD + N`` and ``K + LEAD + N + 1``
  (the latest angle, pressures at rest).

On SIGINT/SIGTERM (or a second after the last fault) it writes ``--out`` (JSON): every fault
with the sample index it went out at and the one it targeted. When the faults go out and how
the writer joins the domain: ``stray_harness.py``.
"""

from __future__ import annotations

import sys

from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState
from stray_harness import HOLD_PA, HOLD_PB, WRITE, Fault, Schedule, SensorWriters, arguments, run

#: How far ahead of the sample it saw a stray estimate or sample pair goes [samples] (these
#: faults are found by the second writer itself or by the index jump, not by winning a race
#: with the real sample, which ``stray_writer.py`` needs its 10 for).
LEAD = 3
ATM = 101325.0
FAR = 1_000_000
EST_NAMES = ['xi1', 'xi2', 'xi3', 'd_hat', 'theta_measured', 'p1', 'p2']
REF_NAMES = ['xd', 'xd_dot', 'xd_ddot', 'xd_dddot']


def main() -> int:
    out, faults = arguments(__doc__)
    # only the writers its faults need: a writer on a control-path topic stops the run at once
    kinds = {f.kind for f in faults}
    sensors: list[SensorWriters] = []
    others: dict[str, Publisher] = {}

    def make_writers(node: Node) -> None:
        if 'estimate' in kinds:
            others['est'] = node.create_publisher(JointState, '/barrel/estimate', WRITE)
        if 'refs' in kinds:
            others['ref'] = node.create_publisher(JointState, '/barrel/reference', WRITE)
        sensors.append(SensorWriters(node))

    def matched() -> bool:
        # the estimate's and the reference's readers: the controller and the recorder at least
        return sensors[0].matched() and all(
            p.get_subscription_count() >= 2 for p in others.values())

    def publish(name: str, msg: JointState, stamp: Time, frame: str) -> None:
        msg.header.stamp = stamp
        msg.header.frame_id = frame
        others[name].publish(msg)

    def inject(fault: Fault, k: int, enc: JointState) -> tuple[dict[str, object], list[str]]:
        angle = float(enc.position[0])
        stamp = enc.header.stamp
        target = k + LEAD
        if fault.kind == 'estimate':
            publish('est', JointState(name=EST_NAMES, position=[
                float(fault.value), 0.0, 0.0, 0.0, angle, HOLD_PA - ATM, HOLD_PB - ATM]),
                stamp, str(target))
            return {'target': target}, [str(target)]
        if fault.kind == 'refs':
            frames = [str(FAR + i) for i in range(int(fault.value))]
            for frame in frames:
                publish('ref', JointState(name=REF_NAMES, position=[angle, 0.0, 0.0, 0.0]),
                        stamp, frame)
            return {'target': FAR}, frames
        if fault.kind == 'pair':
            target = k + LEAD + int(fault.value)
            sensors[0].sample(str(target), stamp, angle)
            sensors[0].sample(str(target + 1), stamp, angle)
            return {'target': target}, [str(target), str(target + 1)]
        raise SystemExit(f'unknown fault kind {fault.kind!r}')

    return run('stray_topics', out, Schedule(faults), matched, inject, make_writers)


if __name__ == '__main__':
    sys.exit(main())
