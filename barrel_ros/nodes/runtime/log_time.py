"""The log time of a recorded message: one rule for the recorder's bag and the viewer's clients.

A per-sample message (and a diagnostics array) is logged at its header stamp, read from its CDR
bytes without decoding them, so a lockstep bag is identical from run to run, the reference
(published ahead, stamped with its planned time) lines up with the sample it is for, and a live
view in Foxglove plots exactly what the bag of the same run shows. Headerless messages (valve
command, run configuration, clock) get the time DDS received them (real time:
``received_timestamp`` of the message info, system clock = the node's ROS time), or in lockstep
the node's sim time when taken. A header stamp outside what a bag can hold (negative, or beyond
2⁶³ ns: a hostile or garbled clock) falls back to the same and is counted.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node

from barrel_ros.core import contract
from barrel_ros.nodes import conversions

#: Message types whose first field is a ``std_msgs/Header``.
STAMPED = frozenset({'sensor_msgs/msg/JointState', 'sensor_msgs/msg/FluidPressure',
                     'diagnostic_msgs/msg/DiagnosticArray'})
#: Log times a bag can hold: MCAP stores them as unsigned 64-bit, rosbags as signed [ns].
MAX_LOG_NS = 2**63 - 1


class LogTimes:
    """Log times of the messages one node takes, batch by batch (see the module docstring).

    Args:
        node: The node taking the messages (its clock is sim time in lockstep).
        lockstep: Whether the run is in lockstep (headerless messages: the node's sim time).

    Attributes:
        restamped: Messages whose header stamp was out of range, logged at their receive time.
    """

    def __init__(self, node: Node, lockstep: bool) -> None:
        self._node = node
        self.lockstep = lockstep
        self.restamped = 0
        self._now: int | None = None

    def new_batch(self) -> None:
        """Start a batch: headerless messages of one batch share the sim time they were taken."""
        self._now = None

    def of(self, topic: contract.Topic, data: bytes, info: Any) -> int:
        """The log time [ns] of message ``data`` of ``topic``, with its message info ``info``."""
        stamp = conversions.raw_stamp_ns(data) if topic.msgtype in STAMPED else None
        if stamp is not None:
            if 0 <= stamp <= MAX_LOG_NS:
                return stamp
            self.restamped += 1
        if not self.lockstep:
            return int(info['received_timestamp'])
        if self._now is None:
            self._now = self._node.get_clock().now().nanoseconds
        return self._now
