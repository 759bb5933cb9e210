"""What the fault tests' second writers share: DDS set-up, the fault schedule, the main loop.

``stray_writer.py`` and ``stray_topics.py`` are separate processes started before the launch;
each injects its faults when it sees the suite's encoder reach a sample index. Two things made
their tests flaky on a loaded machine, and both are settled here:

* **Discovery.** A plain rclpy process announces its participant every 3 s (the middleware's
  default); the suite's announce every 0.5 s and its reliable writers heartbeat every 50 ms
  (``barrel_ros/nodes/runtime/transport.py``). A stray writer that missed the nodes' first
  announcements matched the trajectory-and-recorder process only 2.3 s into a 4 s run (seen in
  1 of 6 runs here): every fault then went out in one burst at one sample. A stray writer here
  configures its participant exactly as a suite process does.
* **Matching is one-sided.** A publisher's subscription count says that *its* side knows the
  reader; a best-effort reader drops what comes from a writer it has not matched yet. So the
  first fault waits :data:`SETTLE` samples after the counts were reached, and if that is later
  than its index the whole schedule shifts by the delay, keeping the faults' spacing (a burst
  of faults at one sample is a different test). Each fault records the index it went out at.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import signal
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import FluidPressure, JointState

from barrel_ros.nodes.conversions import index_of_text
from barrel_ros.nodes.runtime.transport import configure_transport

#: Samples between the writer seeing the suite's readers and its first fault (0.2 s).
SETTLE = 100
#: How the writers publish (reliable, as a rig driver does) and how they listen to the encoder.
WRITE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LISTEN = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
#: Plausible absolute port pressures (the rig holding near 20°) [Pa].
HOLD_PA, HOLD_PB = 1.3e6, 5.9e6


class SensorWriters:
    """A second writer's publishers on the rig's three sensor topics."""

    def __init__(self, node: Node) -> None:
        self.enc = node.create_publisher(JointState, '/barrel/encoder', WRITE)
        self.pa = node.create_publisher(FluidPressure, '/barrel/pressure_a', WRITE)
        self.pb = node.create_publisher(FluidPressure, '/barrel/pressure_b', WRITE)

    def matched(self) -> bool:
        """Whether the suite's readers of all three are there: the encoder's are the observer,
        the trajectory, the recorder and this node's own subscription (a publisher counts its
        own participant's), the pressures' the observer and the recorder."""
        return (self.enc.get_subscription_count() >= 4
                and min(p.get_subscription_count() for p in (self.pa, self.pb)) >= 2)

    def sample(self, frame: str, stamp: Time, angle: float, pa: float = HOLD_PA,
               pb: float = HOLD_PB) -> None:
        """Publish one complete sample: encoder angle [rad], absolute pressures [Pa]."""
        msgs = (JointState(name=['barrel_elevation'], position=[angle]),
                FluidPressure(fluid_pressure=pa), FluidPressure(fluid_pressure=pb))
        for msg, pub in zip(msgs, (self.enc, self.pa, self.pb), strict=True):
            msg.header.stamp = stamp
            msg.header.frame_id = frame
            pub.publish(msg)


@dataclasses.dataclass
class Fault:
    """One ``KIND@AT[=VALUE]`` fault: its kind, the encoder sample it is due at, its value."""

    kind: str
    at: int
    value: str


def arguments(doc: str | None) -> tuple[Path, list[Fault]]:
    """``--out FILE`` and the faults (sorted by their sample index) from the command line."""
    parser = argparse.ArgumentParser(description=doc)
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('faults', nargs='+', help='KIND@AT[=VALUE]')
    args = parser.parse_args()
    faults = []
    for spec in args.faults:
        kind, _, rest = spec.partition('@')
        at, _, value = rest.partition('=')
        faults.append(Fault(kind, int(at), value))
    return args.out, sorted(faults, key=lambda f: f.at)


class Schedule:
    """When each fault goes out: at its index, or shifted as a whole if matching came late."""

    def __init__(self, faults: list[Fault]) -> None:
        self.pending = list(faults)
        self.shift: int | None = None  # set when the readers were first seen
        self.matched_at: int | None = None

    def due(self, k: int, matched: bool) -> list[Fault]:
        """The faults to inject at encoder sample ``k`` (``matched``: the readers are there)."""
        if not matched or not self.pending:
            return []
        if self.shift is None:
            self.matched_at = k
            self.shift = max(0, k + SETTLE - self.pending[0].at)
        out = []
        while self.pending and k >= self.pending[0].at + self.shift:
            out.append(self.pending.pop(0))
        return out


def run(name: str, out: Path, schedule: Schedule, matched: Callable[[], bool],
        inject: Callable[[Fault, int, JointState], tuple[dict[str, object], list[str]]],
        make_writers: Callable[[Node], None]) -> int:
    """Run a stray writer: listen to the encoder, inject what is due, write ``out`` at the end.

    Args:
        name: The node's name.
        out: Where the JSON list of injected faults goes (on SIGINT/SIGTERM, or a second after
            the last fault).
        schedule: The faults.
        matched: Whether the suite's readers of every writer are there.
        inject: Publishes one fault at encoder sample ``k`` (the real encoder message of it
            given); returns what it did (``target`` at least, for the JSON) and the frame_ids
            it published (its own messages come back to its encoder subscription).
        make_writers: Creates the node's publishers (called once, before listening).
    """
    stop: list[int] = []
    signal.signal(signal.SIGINT, lambda s, f: stop.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: stop.append(s))
    configure_transport()  # the suite's discovery timing and transport (module docstring)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node(name)
    make_writers(node)
    done: list[dict[str, object]] = []
    last: list[float] = []
    ours: set[str] = set()  # frame_ids we published: they come back to our own subscription

    def on_encoder(msg: JointState) -> None:
        k = index_of_text(msg.header.frame_id)
        if msg.header.frame_id in ours or k < 0:  # ours, or not a sample index
            return
        for fault in schedule.due(k, matched()):
            record, frames = inject(fault, k, msg)
            ours.update(frames)
            done.append({'kind': fault.kind, 'at': k, 'value': fault.value,
                         'matched_at': schedule.matched_at, **record})
            last[:] = [time.monotonic()]

    node.create_subscription(JointState, '/barrel/encoder', on_encoder, LISTEN)
    try:
        while not stop:
            rclpy.spin_once(node, timeout_sec=0.05)
            if not schedule.pending and last and time.monotonic() - last[0] > 1.0:
                break
    finally:
        out.write_text(json.dumps(done), encoding='utf-8')
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
