"""Diagnostics: one node's ``DiagnosticStatus`` on ``/diagnostics``, faults seen at once."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.duration import Duration
from rclpy.node import Node

from barrel_ros.core import contract
from barrel_ros.nodes.conversions import qos_profile

#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus), as plain ints for the core-free helpers.
OK = 0
WARN = 1
ERROR = 2
STALE = 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}

#: The sample-triggered nodes and the plant's startup handshake depend on these names.
HARDWARE_ID = 'barrel_ros'
#: Shortest interval between two fault reports published at the same ERROR level [s].
FAULT_REPORT_PERIOD = 0.05


class Diagnostics:
    """One node's ``DiagnosticStatus`` on ``/diagnostics`` (about 1 Hz, and on every change).

    Args:
        node: The node (publishes with its clock: sim time in lockstep).
        name: Status name, ``barrel_ros/<node>``.
        period: Publication period [s] on the node's clock.
    """

    def __init__(self, node: Node, name: str, period: float = 1.0) -> None:
        self._node = node
        self.name = name
        self.level = OK
        self.message = 'starting'
        self.values: dict[str, str] = {}
        self._last_fault = -math.inf
        #: Start-up link status ('yes' or what is pending), published as the ``ready`` value.
        self.ready = ''
        #: Called before each publication to refresh :attr:`values` (counters).
        self.refresh: Callable[[], None] | None = None
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name,
                                          qos_profile(contract.DIAGNOSTICS.qos))
        self._timer = node.create_timer(period, self.publish)

    def set(self, level: int, message: str, *, publish_now: bool = False) -> None:
        """Set the level and message; publish at once if the level changed (or if asked)."""
        changed = level != self.level
        # (rclpy refuses one call site logging at different severities: one line per level)
        if changed and level >= ERROR:
            self._node.get_logger().error(f'ERROR: {message}')
        elif changed and level == WARN:
            self._node.get_logger().warning(f'WARN: {message}')
        elif changed and self.level >= WARN:
            self._node.get_logger().info(f'back to {LEVEL_NAMES.get(level, level)}: {message}')
        self.level = level
        self.message = message
        if changed or publish_now:
            self.publish()

    def fault(self, message: str) -> None:
        """A new fault (ERROR): seen at once even if the level is ERROR already.

        A fault that follows another while still at ERROR (a NaN sample during a recovery)
        would otherwise only change the message until the next periodic publication; its line
        is logged and published at once, at most every :data:`FAULT_REPORT_PERIOD` seconds
        (a sustained fault, every sample, must not flood /diagnostics and the log).
        """
        if self.level >= ERROR and message != self.message:
            now = time.monotonic()
            self.message = message
            if now - self._last_fault >= FAULT_REPORT_PERIOD:
                self._last_fault = now
                self._node.get_logger().error(f'ERROR: {message}')
                self.publish()
            return
        self._last_fault = time.monotonic()
        self.set(ERROR, message)

    def publish(self) -> None:
        """Publish the current status."""
        if self.refresh is not None:
            self.refresh()
        values = [KeyValue(key=k, value=v) for k, v in self.values.items()]
        if self.ready:
            values.append(KeyValue(key='ready', value=self.ready))
        status = DiagnosticStatus(level=bytes([self.level]), name=self.name,
                                  message=self.message, hardware_id=HARDWARE_ID,
                                  values=values)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)

    def publish_final(self, timeout: float) -> None:
        """Publish the final status and wait (up to ``timeout`` [s]) for its acknowledgement.

        A node goes away right after, and what its writer still held for a reader then is
        lost: a recorder catching up at the run's end (stalled on a loaded machine) missed the
        plant's final status, its counts of the run, though every sample before it was in the
        bag.
        """
        self.publish()
        if not self._pub.wait_for_all_acked(Duration(seconds=timeout)):
            self._node.get_logger().warning(
                f'{contract.DIAGNOSTICS.name}: the final status was not acknowledged within '
                f'{timeout:g} s by every subscriber')
