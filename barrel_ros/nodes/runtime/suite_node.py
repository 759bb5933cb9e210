"""The base of every node of the suite: finishing, deadlines, hooks, links, the graph check."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.subscription import Subscription

from barrel_ros.core import contract
from barrel_ros.nodes.runtime.diagnostics import ERROR, Diagnostics
from barrel_ros.nodes.runtime.exits import EXIT_FAILURE
from barrel_ros.nodes.runtime.graph import GRAPH_LINGER, graph_conflict
from barrel_ros.nodes.runtime.links import PeerWatch, StartupLinks
from barrel_ros.nodes.runtime.params import declare_string_list
from barrel_ros.nodes.runtime.polled import no_callback

if TYPE_CHECKING:
    from barrel_ros.nodes.runtime.loop import SpinLoop


class SuiteNode(Node):
    """Base of every node: start-up links, finish flag, deadline, fail-safe and shutdown hooks.

    **Finishing.** A callback that ends the run sets :meth:`finish` (exit status and reason);
    the spin loop then stops, calls :meth:`on_shutdown` and exits with that status.

    **Deadlines.** Periodic work that must be on time (the plant's 2 ms tick, the controller's
    staleness check) is a :attr:`deadline` the spin loop keeps (:meth:`on_deadline`) rather
    than an rclpy timer, whose extra timer thread costs a thread wake-up per period.

    Args:
        name: Node name (the suite's name for the role: ``plant``, ``observer``, ...).
        **kwargs: Passed to :class:`rclpy.node.Node` (``context`` in tests).
    """

    #: The node's role in the suite, and its default name (``plant``, ``observer``, ...).
    ROLE = ''

    def __init__(self, name: str, **kwargs: Any) -> None:
        # before Node.__init__, which may already list the subscriptions
        self._polled: tuple[Subscription, ...] = ()
        super().__init__(name, **kwargs)
        #: Exit status asked by :meth:`finish` (``None``: still running).
        self.exit_code: int | None = None
        #: Why the node finished (one line).
        self.exit_reason = ''
        #: Steady-clock time [s, ``time.monotonic``] at which the spin loop calls
        #: :meth:`on_deadline` (``None``: no deadline).
        self.deadline: float | None = None
        #: The spin loop running this node (set by it).
        self.loop: SpinLoop | None = None
        #: The nodes of this run (``suite_nodes``; declared by :meth:`setup_links`).
        self.suite_nodes: frozenset[str] = frozenset()
        #: The start-up links (:meth:`setup_links`), the peers waited for (:meth:`watch_peers`).
        self.links: StartupLinks | None = None
        self.peer_watch: PeerWatch | None = None
        #: Longest wait for the acknowledgement of the last messages at shutdown [s].
        self.flush_timeout = 3.0
        self._flush_deadline: float | None = None  # (monotonic [s], set by flush_publishers)
        #: How long the node stays on the graph, publishing nothing, before it is destroyed [s].
        self.linger = 0.0
        self._diag: Diagnostics | None = None
        self._running = False

    # ------------------------------------------------------------------ state
    @property
    def running(self) -> bool:
        """The node handles samples (the start-up link report stops)."""
        return self._running

    @running.setter
    def running(self, value: bool) -> None:
        self._running = value
        if self.links is not None:
            self.links.running = value

    @property
    def ready(self) -> bool:
        """Every start-up link expected among ``suite_nodes`` is matched."""
        return self.links is not None and self.links.ready

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The subscriptions the executor dispatches: every one but the polled ones."""
        polled = self._polled
        for sub in super().subscriptions:
            if not any(sub is p for p in polled):
                yield sub

    def create_polled_subscription(self, msg_type: type, topic: str,
                                   qos: Any) -> Subscription:
        """A raw subscription that no executor dispatches: read it with ``polled.take_all``.

        DDS still receives and queues its messages (up to the QoS depth), but no message wakes
        the node: a node that samples a stream at its own pace (the plant's tick, the recorder's
        batches) saves a thread wake-up per message.
        """
        sub = self.create_subscription(msg_type, topic, no_callback, qos, raw=True)
        self._polled = (*self._polled, sub)
        return sub

    def destroy_polled_subscription(self, sub: Subscription) -> None:
        """Destroy a polled subscription that is no longer read (DDS stops delivering it)."""
        self._polled = tuple(p for p in self._polled if p is not sub)
        self.destroy_subscription(sub)

    # ------------------------------------------------------------------ start-up links
    def setup_links(self, diag: Diagnostics, pubs: Sequence[tuple[contract.Topic, Any]],
                    subs: Sequence[tuple[contract.Topic, Any]]) -> None:
        """Declare ``suite_nodes`` and start reporting readiness of ``pubs``/``subs``."""
        self.suite_nodes = frozenset(declare_string_list(
            self, 'suite_nodes', [],
            'Nodes of this run; start-up waits until the links among them are matched '
            '(empty: no start-up check)'))
        self._diag = diag
        self.links = StartupLinks(self, diag, self.suite_nodes, pubs, subs)
        self.links.running = self._running

    def links_pending(self) -> str:
        """'' when every expected link is matched, else what is missing."""
        return self.links.pending() if self.links is not None else ''

    def watch_peers(self, peers: Iterable[str]) -> None:
        """Follow the ``ready`` status that ``peers`` report on /diagnostics (start-up only)."""
        self.peer_watch = PeerWatch(self, peers)

    def peers_pending(self) -> str:
        """'' once every watched peer reported its links matched, else the first waited for."""
        return self.peer_watch.pending() if self.peer_watch is not None else ''

    def stop_watching_peers(self) -> None:
        """Drop the /diagnostics subscription: the run's status traffic need not reach us."""
        if self.peer_watch is not None:
            self.peer_watch.stop()

    # ------------------------------------------------------------------ the graph
    def domain_id(self) -> int:
        """The ROS domain this node is on."""
        return int(self.context.get_domain_id())

    def check_graph(self) -> None:
        """Stop the run (failing safe first) if another run or a stray writer is on the domain."""
        if self._diag is None or self.exit_code is not None:
            return
        reason = graph_conflict(self, self.suite_nodes)
        if reason:
            self.fail_safe(reason)
            self._diag.set(ERROR, reason)
            # stay on the graph (silent: the loop has ended) long enough for the other run's
            # nodes to see this one too: a node that saw the conflict first and left at once
            # let the other run go on, mixed with what this one had published
            self.linger = GRAPH_LINGER
            self.finish(EXIT_FAILURE, reason)

    # ------------------------------------------------------------------ the loop
    def finish(self, code: int, reason: str) -> None:
        """Ask the spin loop to stop after this callback with exit status ``code``."""
        if self.exit_code is None:
            self.exit_code = code
            self.exit_reason = reason
        self.wake_loop()

    def wake_loop(self) -> None:
        """End the current spin slice early (a new :attr:`deadline`, or finishing).

        From a callback the slice ends when the callback returns; from another thread at once.
        Outside a slice there is nothing to end: the loop looks at the deadlines and the exit
        statuses before it spins again.
        """
        if self.loop is not None:
            self.loop.wake()

    def on_deadline(self, now: float) -> None:
        """Called by the spin loop once ``time.monotonic()`` reached :attr:`deadline`.

        Set the next :attr:`deadline` (or ``None``) here.

        Args:
            now: The steady-clock time of the call [s].
        """
        self.deadline = None

    # ------------------------------------------------------------------ hooks of the end
    def on_stop_signal(self, name: str) -> None:
        """Called from the signal thread the moment SIGINT/SIGTERM arrives (keep it short).

        The controller publishes 0 V here. The spin loop ends its slice right after.

        Args:
            name: The signal's name.
        """

    def fail_safe(self, reason: str) -> None:
        """The first act of every way the run ends, before anything is drained (idempotent).

        Args:
            reason: Why the run ends (one line).
        """

    def drain(self, executor: Any) -> None:
        """Called after a stop request, before :meth:`on_shutdown`.

        The recorder empties its queues here.
        """

    def flush_publishers(self) -> None:
        """Wait (up to :attr:`flush_timeout`) until every reliable reader acknowledged all.

        So the last samples of a run reach the recorder before the node goes away.
        """
        deadline = self._flush_deadline = time.monotonic() + self.flush_timeout
        for _, pub in self.links.pubs if self.links is not None else []:
            left = deadline - time.monotonic()
            if left <= 0.0 or not pub.wait_for_all_acked(Duration(seconds=left)):
                self.get_logger().warning(f'{pub.topic_name}: not every subscriber '
                                          'acknowledged the last messages')

    def flush_time_left(self) -> float:
        """What is left of :attr:`flush_timeout` after :meth:`flush_publishers` [s].

        The final status's acknowledgement waits this long (at least 0.1 s): one bound for all
        of a node's waits at shutdown, however many readers do not answer.
        """
        deadline = self._flush_deadline
        left = self.flush_timeout if deadline is None else deadline - time.monotonic()
        return max(0.1, left)

    def on_shutdown(self) -> None:
        """Called once, with the context still valid, before the node is destroyed."""
