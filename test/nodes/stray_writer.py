"""A second writer on the contract's sensor topics, for the fault-injection tests.

What a misconfigured rig driver or a stray test publisher does: a separate process, its own
node (``stray_writer``), typed rclpy messages (not the suite's codec). It listens to the
encoder (only: a writer that keeps up at 500 Hz) and, when it sees sample ``AT`` of a fault
``KIND@AT[=VALUE]`` (shifted, with every fault, if it joined the domain late:
``stray_harness.py``), publishes a *complete* sample (the latest encoder angle and plausible
port pressures, unless the fault replaces one) for sample ``AT + LEAD`` — ahead of the real
one, so the suite takes the stray sample and the real one arrives late. Kinds:

* ``angle@K=V``: encoder angle V [rad]; ``pa@K=V`` / ``pb@K=V``: port pressure V [Pa, absolute];
* ``index@K=TEXT``: frame_id TEXT (a malformed index) on all three;
* ``ahead@K=N``: a plausible sample N indices ahead of sample K;
* ``stamp@K=S``: a plausible sample stamped S seconds (e.g. negative).

On SIGINT/SIGTERM (or after the last fault plus a second) it writes ``--out`` (JSON): every
fault with the sample index it went out at and the one it targeted. When the faults go out and
how the writer joins the domain: ``stray_harness.py``.
"""

from __future__ import annotations

import sys

from rclpy.node import Node
from sensor_msgs.msg import JointState
from stray_harness import HOLD_PA, HOLD_PB, Fault, Schedule, SensorWriters, arguments, run

#: How far ahead of the sample it saw the stray sample is [samples]. It must reach the observer
#: before the real one, which the plant publishes LEAD periods later: with 3 (6 ms) the real
#: sample won 2 of 3 races beside a busy CPU (the stray writer is an ordinary process, the
#: control path runs SCHED_FIFO); 10 leaves it 20 ms, well inside safety.stale_periods (25).
LEAD = 10


def main() -> int:
    out, faults = arguments(__doc__)
    writers: list[SensorWriters] = []

    def make_writers(node: Node) -> None:
        writers.append(SensorWriters(node))

    def matched() -> bool:
        return writers[0].matched()  # (created once rclpy is up, in make_writers)

    def inject(fault: Fault, k: int, enc: JointState) -> tuple[dict[str, object], list[str]]:
        kind, value = fault.kind, fault.value
        target = k + LEAD + (int(value) if kind == 'ahead' else 0)
        frame = value if kind == 'index' else str(target)
        stamp = enc.header.stamp
        if kind == 'stamp':
            stamp.sec, stamp.nanosec = int(float(value)), 0
        writers[0].sample(frame, stamp, float(value) if kind == 'angle' else enc.position[0],
                          float(value) if kind == 'pa' else HOLD_PA,
                          float(value) if kind == 'pb' else HOLD_PB)
        return {'target': target, 'frame': frame}, [frame]

    return run('stray_writer', out, Schedule(faults), matched, inject, make_writers)


if __name__ == '__main__':
    sys.exit(main())
