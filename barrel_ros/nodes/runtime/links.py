"""Start-up links: a node is *ready* once the links the suite's wiring expects are matched.

With the ``suite_nodes`` parameter (the nodes of this run), a node is ready once each of its
publishers has matched every subscriber the suite's wiring (:data:`SUBSCRIBERS`) expects among
those nodes, and each of its subscriptions has matched the expected publisher; it reports
``ready: yes`` (or what is pending) on /diagnostics (steady clock) until its first sample. The
plant starts only when every node is ready (:class:`PeerWatch`), so sample 0 reaches every
node over links that are up in both directions. The status is checked every 0.1 s and
published on every change and every 0.5 s.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.node import Node

from barrel_ros.core import contract
from barrel_ros.nodes.conversions import qos_profile
from barrel_ros.nodes.runtime.diagnostics import HARDWARE_ID, Diagnostics

#: Which nodes subscribe to each per-sample topic (the suite's wiring), for the start-up check.
SUBSCRIBERS: dict[str, frozenset[str]] = {
    contract.ENCODER.name: frozenset({'trajectory', 'observer', 'recorder'}),
    contract.PRESSURE_A.name: frozenset({'observer', 'recorder'}),
    contract.PRESSURE_B.name: frozenset({'observer', 'recorder'}),
    contract.GROUND_TRUTH.name: frozenset({'recorder'}),
    # the observer reads it until the first reference came (runtime.run_end: the run's start)
    contract.REFERENCE.name: frozenset({'controller', 'observer', 'recorder'}),
    contract.ESTIMATE.name: frozenset({'controller', 'recorder'}),
    contract.VALVE_COMMAND.name: frozenset({'plant', 'recorder'}),
    contract.CONTROLLER_STATE.name: frozenset({'recorder'}),
    # the controller and the observer read the run's length from it (runtime.run_end)
    contract.RUN_CONFIG.name: frozenset({'plant', 'recorder', 'controller', 'observer'}),
    contract.CONTROLLER_TUNING.name: frozenset({'recorder'}),
    contract.OBSERVER_TUNING.name: frozenset({'recorder'}),
}
#: Which node publishes each topic in this suite (the run config comes from the trajectory).
PUBLISHER: dict[str, str] = {**{t.name: t.publisher for t in contract.TOPICS},
                             contract.RUN_CONFIG.name: 'trajectory'}
#: Period of the readiness check [s, steady clock].
CHECK_PERIOD = 0.1
#: Every this many checks the status is published even if unchanged.
REPUBLISH_EVERY = 5


class StartupLinks:
    """One node's links to the other nodes of the run, reported until the node runs.

    Args:
        node: The node.
        diag: Its diagnostics (the ``ready`` value is published there).
        suite_nodes: The nodes of this run (empty: no start-up check, always ready).
        pubs: The node's publishers of contract topics.
        subs: Its subscriptions to contract topics.
    """

    def __init__(self, node: Node, diag: Diagnostics, suite_nodes: frozenset[str],
                 pubs: Sequence[tuple[contract.Topic, Any]],
                 subs: Sequence[tuple[contract.Topic, Any]]) -> None:
        self.suite_nodes = suite_nodes
        self.pubs = list(pubs)
        self.subs = list(subs)
        self.ready = False
        #: Set once the node handles samples: the check stops.
        self.running = False
        self._diag = diag
        self._checks = 0
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._timer = node.create_timer(CHECK_PERIOD, self._report, clock=steady)

    def pending(self) -> str:
        """'' when every expected link is matched, else what is missing."""
        nodes = self.suite_nodes
        for topic, pub in self.pubs:
            want = len(SUBSCRIBERS.get(topic.name, frozenset()) & nodes)
            have = pub.get_subscription_count()
            if have < want:
                return f'{topic.name}: {have}/{want} subscribers matched'
        for topic, sub in self.subs:
            want = 1 if PUBLISHER.get(topic.name) in nodes else 0
            have = sub.get_publisher_count()
            if have < want:
                return f'{topic.name}: {have}/{want} publishers matched'
        return ''

    def _report(self) -> None:
        if self.running:
            self._timer.cancel()
            return
        pending = self.pending()
        self.ready = not pending
        state = 'yes' if self.ready else f'no: {pending}'
        self._checks += 1
        if state != self._diag.ready or self._checks % REPUBLISH_EVERY == 0:
            self._diag.ready = state
            self._diag.publish()


class PeerWatch:
    """The ``ready`` status other nodes report on /diagnostics (the plant's start-up wait).

    Args:
        node: The watching node.
        peers: The nodes waited for (the node's own name is ignored).
    """

    def __init__(self, node: Node, peers: Iterable[str]) -> None:
        self._node = node
        self.peers = frozenset(peers) - {node.get_name()}
        self.ready: dict[str, str] = {}
        self._sub: Any = node.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS.name, self._on_status,
            qos_profile(contract.DIAGNOSTICS.qos))

    def _on_status(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == 'ready':
                    self.ready[status.name.removeprefix(f'{HARDWARE_ID}/')] = kv.value

    def pending(self) -> str:
        """'' once every peer reported its links matched, else the first one waited for."""
        for name in sorted(self.peers):
            state = self.ready.get(name)
            if state != 'yes':
                return f'node {name!r} ({state or "not heard from"})'
        return ''

    def stop(self) -> None:
        """Drop the /diagnostics subscription: the run's status traffic need not reach us."""
        if self._sub is not None:
            self._node.destroy_subscription(self._sub)
            self._sub = None
