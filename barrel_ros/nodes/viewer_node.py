"""``viewer``: the contract's recorded topics, live, over the Foxglove WebSocket protocol.

A thin adapter between DDS and `foxglove-sdk <https://docs.foxglove.dev/docs/sdk>`_ (its
WebSocket server; no ``foxglove_bridge``, which is C++ and not on PyPI). Every recorded topic of
the contract is one Foxglove channel with message encoding ``cdr`` and its ``ros2msg`` schema:
the full message definition with its dependencies, as rosbags generates it for the MCAP bags
the recorder writes. The CDR bytes DDS delivered are passed through unchanged, never decoded or
re-encoded, and a message's log time is the one the recorder gives it in the bag
(:mod:`~barrel_ros.nodes.runtime.log_time`: its header stamp, read from the bytes; a headerless
one's receive time, or sim time in lockstep): so a live run and its recorded bag look alike in
Foxglove, with the same layout (``config/foxglove_layout.json``).

**The run is never affected.** The viewer only subscribes (and publishes its own
/diagnostics): its subscriptions are polled
(:meth:`~barrel_ros.nodes.runtime.SuiteNode.create_polled_subscription`, as the recorder's),
so no message wakes it, and every ``batch_period`` it takes what DDS has queued and hands it
to the server. A heavy stream is read from DDS only while a client is subscribed to its channel
(:meth:`ViewerNode.watch`): a viewer nobody watches costs the run nothing but its light topics.
The heavy streams (the per-sample topics and the valve command, 500 Hz) are
read best effort: a reliable writer neither resends to the viewer nor waits for its
acknowledgements (a node's flush at the end of a run waits for its reliable readers only).

**A live view, not a record.** The viewer shows what reaches it; the bag is the record. When
the machine is busy the viewer (at nice 10 under ``barrel_launch``) loses samples: best
effort, what its UDP socket could not hold while it waited for a core (seen: 11 of 1500 with
a second lockstep run on the 2 cores; 900–1380 of 1500 beside real-time runs under
SCHED_FIFO). ``reliable:=true`` reads them reliably, as the recorder does: lost packets are
resent, but only while the writer still holds them (its history: 500 samples, 1 s, in real
time; 5000 in lockstep; :mod:`~barrel_ros.nodes.runtime.qos`), so a viewer starved longer
than that still loses samples (seen, when real-time writers kept the contract's 10: 3600 of
10 000 in a lockstep run at load 5), and the writers then
resend to it and wait for its acknowledgements when a run ends. The few other topics are read
as the recorder reads them (the run configuration latched, so a viewer started late still
shows it).

**Clients are hostile until checked.** A client that reads slowly, or not at all, loses the
oldest messages the server buffers for it (``message_backlog_size`` per client, in the
server's own threads; ``Channel.log`` never waits for a client), not the run's, and the
viewer's memory stays flat (tested: a client that stopped reading for a whole run). A message
the server cannot use (not JSON, an unknown operation, a subscription to an unknown channel, a
binary frame of an unknown opcode) is answered with an error status to that client; the
viewer logs one line per event naming the client and sets its /diagnostics to WARN
(:mod:`~barrel_ros.nodes.viewer_clients`). On SIGINT/SIGTERM the server is stopped in a
thread bounded by :data:`STOP_TIMEOUT`: foxglove-sdk 0.30.3's ``stop()`` never returns while a
client that stopped reading is connected (measured), and the viewer must still exit.

**Parameters.** The controller's and observer's writable gains appear in Foxglove's Parameters
panel (``/controller.smc.k1``): read and set through the nodes' own parameter services, so a
change there is checked, applied at a sample and recorded as one with ``ros2 param set``; a
refused one is published as an error status with the node's reason
(:mod:`barrel_ros.nodes.viewer_params`).

**Throttle.** ``throttle_hz.<topic>`` (0: full rate) forwards at most that many messages a
second of that topic (by receive time, wall clock, also in lockstep); the rest are taken from
DDS and dropped.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
from typing import Any

import foxglove
from foxglove.websocket import (
    Capability,
    ChannelView,
    Client,
    ServerListener,
    StatusLevel,
    WebSocketServer,
)

from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.nodes import conversions
from barrel_ros.nodes.recorder_node import DEPTH, MSG_TYPES
from barrel_ros.nodes.runtime.diagnostics import OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import StartupError
from barrel_ros.nodes.runtime.log_time import LogTimes
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    declare_bool,
    declare_mode,
    declare_number,
    declare_section,
    declare_string,
)
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.suite_node import SuiteNode
from barrel_ros.nodes.viewer_clients import LINES_PER_TAKE, ClientEvents
from barrel_ros.nodes.viewer_params import ParameterBridge

USAGE = """usage: viewer [--ros-args -p port:=8765 -p host:=127.0.0.1 -p throttle_hz.<topic>:=HZ]

Serves every recorded topic of the contract over the Foxglove WebSocket protocol: open
Foxglove, "Open connection", Foxglove WebSocket, ws://127.0.0.1:8765. Stops on SIGINT/SIGTERM."""

#: Default WebSocket port (Foxglove's own default).
DEFAULT_PORT = 8765
#: Longest wait for the server to stop at shutdown [s] (see the module docstring).
STOP_TIMEOUT = 2.0
#: How long a client problem keeps /diagnostics at WARN after the last one [s].
WARN_HOLD = 10.0
#: Highest throttle rate: the sample rate of the suite [Hz].
MAX_RATE_HZ = 500.0
#: Topics read best effort: the heavy streams, where a reliable reader would load the writer.
HEAVY: tuple[contract.Topic, ...] = tuple(
    t for t in contract.RECORDED if t.per_sample or t is contract.VALVE_COMMAND)


def throttle_key(topic: contract.Topic) -> str:
    """The ``throttle_hz.<key>`` parameter key of a topic.

    ``/barrel/controller/state``: ``controller_state``; ``/diagnostics``: ``diagnostics``.
    """
    return topic.name.removeprefix('/barrel/').strip('/').replace('/', '_')


def ros2msg_schema(msgtype: str) -> foxglove.Schema:
    """The Foxglove schema of a ROS 2 message type.

    Its ``ros2msg`` definition, dependencies included, exactly as rosbags writes it into the
    MCAP bags the recorder makes (``generate_msgdef``).
    """
    text, _digest = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return foxglove.Schema(name=msgtype, encoding='ros2msg', data=text.encode())


@dataclasses.dataclass(frozen=True)
class ViewerSettings:
    """Numeric parameters of the viewer.

    Attributes:
        port: WebSocket port to listen on (0: one the system picks, logged).
        batch_period: Period of taking queued messages and forwarding them (wall clock) [s].
        message_backlog_size: Messages buffered per client; past it the oldest is dropped [1].
    """

    port: int = spec(DEFAULT_PORT, '1', (0, 65535), 'designed',
                     'WebSocket port to listen on (0: a free one, logged)', integer=True)
    batch_period: float = spec(0.05, 's', (0.001, 1.0), 'designed',
                               'Take and forward what DDS has queued this often (wall clock; '
                               '20 updates a second: 0.02 s cost 1-2 % of a core more)')
    message_backlog_size: int = spec(1024, '1', (16, 1_000_000), 'designed',
                                     'Messages buffered per client; a slow client loses the '
                                     'oldest past this', integer=True)
    parameter_timeout: float = spec(3.0, 's', (0.1, 30.0), 'designed',
                                    'Longest wait for a node to answer a parameter request '
                                    'from Foxglove (the SDK thread waits that long at most)')


class _Listener(ServerListener):
    """Client subscriptions, counted, and parameter requests (the SDK calls from its threads).

    Args:
        params: Answers the Parameters panel (set once the server runs).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.by_topic: dict[str, int] = {}
        self.params: ParameterBridge | None = None
        #: Bumped at every change of the subscriptions (read without the lock: an int).
        self.version = 0

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """A client subscribed to ``channel``."""
        with self._lock:
            self.by_topic[channel.topic] = self.by_topic.get(channel.topic, 0) + 1
            self.version += 1

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """A client unsubscribed from ``channel`` (or disconnected)."""
        with self._lock:
            self.by_topic[channel.topic] = max(0, self.by_topic.get(channel.topic, 0) - 1)
            self.version += 1

    def total(self) -> int:
        """Subscriptions of all clients to all channels."""
        with self._lock:
            return sum(self.by_topic.values())

    def watched(self) -> frozenset[str]:
        """The topics at least one client is subscribed to."""
        with self._lock:
            return frozenset(t for t, n in self.by_topic.items() if n > 0)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        """The writable gains ``param_names`` (all if empty), read from their nodes."""
        return self.params.get(param_names) if self.params else []

    def on_set_parameters(self, client: Client, parameters: list[foxglove.Parameter],
                          request_id: str | None = None) -> list[foxglove.Parameter]:
        """Set gains through their nodes; their values afterwards (a refused one unchanged)."""
        return self.params.set(parameters) if self.params else []


@dataclasses.dataclass
class _Stream:
    """One topic: its polled subscription (None: not read now), Foxglove channel, throttle."""

    topic: contract.Topic
    msg_type: Any
    qos: Any
    sub: Any
    channel: foxglove.Channel
    period_ns: int
    last_ns: int = -(2**63)
    forwarded: int = 0


class ViewerNode(SuiteNode):
    """The viewer node (see the module docstring)."""

    ROLE = 'viewer'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        settings = ViewerSettings(**declare_section(self, ViewerSettings))
        host = declare_string(self, 'host', '127.0.0.1',
                              'Address to listen on (0.0.0.0: every interface)')
        reliable = declare_bool(
            self, 'reliable', False,
            'Read the 500 Hz streams reliably: lost packets are resent while the writers still '
            'hold them (1 s in real time), but the writers resend to the viewer and wait for its '
            'acknowledgements at the end of a run (false: best effort, the run never waits '
            'for the viewer)')
        lockstep = declare_mode(self) == 'lockstep'
        self.log_times = LogTimes(self, lockstep)
        self.batch_period = settings.batch_period
        self.context_fg = foxglove.Context()
        self.subscriptions_fg = _Listener()
        self.streams: list[_Stream] = []
        for topic in contract.RECORDED:
            heavy = topic in HEAVY
            best_effort = heavy and not reliable
            rate = declare_number(
                self, f'throttle_hz.{throttle_key(topic)}', 0.0, 'Hz', (0.0, MAX_RATE_HZ),
                f'Forward at most this many {topic.name} messages a second (0: every one)')
            qos = conversions.qos_profile(topic.qos, depth=DEPTH if heavy else topic.qos.depth,
                                          best_effort=best_effort)
            msg_type = MSG_TYPES[topic.msgtype]
            # a heavy stream is read only while a client watches it (see watch())
            sub = None if heavy else self.create_polled_subscription(msg_type, topic.name, qos)
            channel = foxglove.Channel(topic.name, schema=ros2msg_schema(topic.msgtype),
                                       message_encoding='cdr', context=self.context_fg)
            self.streams.append(_Stream(topic, msg_type, qos, sub, channel,
                                        round(contract.NS / rate) if rate > 0 else 0))
        self.server: WebSocketServer | None = None
        self.subscriptions_fg.params = ParameterBridge(self, settings.parameter_timeout,
                                                       self._status)
        self._watched_version = 0
        self.client_events = ClientEvents()
        self.client_events.install()
        self._warn_until = 0.0
        try:
            self.server = foxglove.start_server(
                name='barrel_ros', host=host, port=settings.port,
                server_listener=self.subscriptions_fg, context=self.context_fg,
                capabilities=[Capability.Parameters],
                message_backlog_size=settings.message_backlog_size)
        except RuntimeError as err:
            if 'in use' in str(err):
                msg = (f'viewer: port {settings.port} on {host} is in use (another viewer or a '
                       'foxglove_bridge?): stop it, or choose another with -p port:=N')
            else:
                msg = f'viewer: cannot serve on {host}:{settings.port}: {err}'
            self.client_events.uninstall()
            raise StartupError(msg) from err
        self.url = f'ws://{host}:{self.server.port}'
        self.diag = Diagnostics(self, 'barrel_ros/viewer')
        self.setup_links(self.diag, [], [])
        self.diag.refresh = self._refresh
        self.deadline = 0.0
        self.diag.set(OK, f'serving on {self.url}', publish_now=True)
        self.get_logger().info(f'serving {len(self.streams)} topics on {self.url} '
                               '(Foxglove: Open connection, Foxglove WebSocket)')

    def on_deadline(self, now: float) -> None:
        """Forward what DDS queued, report the clients; the next batch is ``batch_period`` on."""
        self.deadline = now + self.batch_period
        self.watch()
        self.forward()
        self.report_clients(now)

    def watch(self) -> None:
        """Read a heavy stream from DDS while a client is subscribed to it, and only then.

        A heavy stream nobody watches costs neither the viewer (its DDS receive is about half
        of its CPU) nor the stream's writer (one datagram less per message); a client that
        subscribes sees it once the new reader has matched the writer (discovery, well
        under a second here).
        """
        version = self.subscriptions_fg.version
        if version == self._watched_version:
            return
        self._watched_version = version
        watched = self.subscriptions_fg.watched()
        for stream in self.streams:
            if stream.topic not in HEAVY:
                continue
            wanted = stream.topic.name in watched
            if wanted and stream.sub is None:
                stream.sub = self.create_polled_subscription(stream.msg_type, stream.topic.name,
                                                             stream.qos)
            elif not wanted and stream.sub is not None:
                self.destroy_polled_subscription(stream.sub)
                stream.sub = None

    def report_clients(self, now: float) -> None:
        """One line per client event since the last call (a burst: the first few, counted)."""
        events = self.client_events.take()
        problems = [e for e in events if e.kind not in ('connected', 'left')]
        # the last problem sets /diagnostics to WARN, which logs its line if the level changes
        said_by_diag = problems[-1] if problems and self.diag.level != WARN else None
        log = self.get_logger()
        for event in events[:LINES_PER_TAKE]:
            if event.kind in ('connected', 'left'):
                log.info(event.text)
            elif event is not said_by_diag:
                log.warning(event.text)
        if len(events) > LINES_PER_TAKE:
            log.warning(f'... and {len(events) - LINES_PER_TAKE} more client events')
        if problems:
            self._warn_until = now + WARN_HOLD
            self.diag.set(WARN, problems[-1].text)
        elif self.diag.level == WARN and now >= self._warn_until:
            self.diag.set(OK, f'serving on {self.url}')

    def forward(self) -> int:
        """Take every queued message and log the ones the throttles let through.

        Returns:
            Messages forwarded.
        """
        count = 0
        log_time = self.log_times.of
        self.log_times.new_batch()
        for stream in self.streams:
            if stream.sub is None:
                continue
            # the SDK's own log (foxglove.Channel.log checks the type and encoding per call;
            # these are CDR bytes of a cdr channel)
            log = stream.channel.base.log
            topic = stream.topic
            period = stream.period_ns
            for data, info in take_all(stream.sub):
                if period:
                    received = int(info['received_timestamp'])
                    if received - stream.last_ns < period:
                        continue
                    stream.last_ns = received
                log(data, log_time(topic, data, info), None)
                stream.forwarded += 1
                count += 1
        return count

    def _status(self, message: str, level: StatusLevel) -> None:
        """Publish a status message to every client (and log it)."""
        self.get_logger().warning(message.removeprefix('viewer: '))
        if self.server is not None:
            self.server.publish_status(message, level)

    def _refresh(self) -> None:
        counts = self.client_events.counts
        self.diag.values = {'url': self.url,
                            'clients': str(counts['connected'] - counts['left']),
                            'subscriptions': str(self.subscriptions_fg.total()),
                            'invalid_client_messages': str(counts['invalid']),
                            'slow_client_events': str(counts['slow']),
                            **{s.topic.name: str(s.forwarded) for s in self.streams}}

    def on_shutdown(self) -> None:
        """Stop the server (its clients see the connection close), bounded by STOP_TIMEOUT."""
        self.get_logger().info('forwarded: ' + ', '.join(
            f'{s.topic.name} {s.forwarded}' for s in self.streams))
        server, self.server = self.server, None
        if server is not None:
            stopping = threading.Thread(target=server.stop, name='foxglove-stop', daemon=True)
            stopping.start()
            stopping.join(STOP_TIMEOUT)
            if stopping.is_alive():
                self.get_logger().warning(
                    f'the Foxglove server did not stop within {STOP_TIMEOUT:g} s (a client '
                    'that stopped reading holds it): exiting without waiting for it')
        self.client_events.uninstall()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``viewer`` executable."""
    return run(ViewerNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
