"""The viewer node: a lockstep run, live, to real Foxglove WebSocket clients.

The clients here speak the Foxglove WebSocket protocol v1 themselves (foxglove/ws-protocol
docs/spec.md), over the ``websockets`` package: they read the server's ``serverInfo`` and
``advertise``, send ``subscribe`` and unpack the binary Message Data frames (opcode 0x01, uint32
subscription id, uint64 receive time, payload). foxglove-sdk 0.30's handshake requires the
subprotocol name ``foxglove.sdk.v1`` (it answers ``foxglove.websocket.v1`` with a 400 "Missing
expected sec-websocket-protocol header"); the messages are the spec's. Every payload is
decoded with rosbags' CDR decoder and compared with what the recorder wrote into the run's bag
for the same sample.
"""

from __future__ import annotations

import json
import math
import re
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from websockets.exceptions import ConnectionClosedOK
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

from barrel_ros.bag.dataset import load_run
from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.bag.reader import read_statuses
from barrel_ros.core import contract
from barrel_ros.nodes.runtime.exits import EXIT_CONFIG

from .conftest import Processes, exe, launch, processes_mentioning, wait_for

DURATION = 12.0
SAMPLES = 6000
WATCHED = (contract.ENCODER, contract.CONTROLLER_STATE)
#: A heavy stream the viewer throttles (``throttle_hz.ground_truth``) [Hz].
THROTTLED = contract.GROUND_TRUTH
THROTTLE_HZ = 50.0
SUBPROTOCOL = Subprotocol('foxglove.sdk.v1')
_SERVING = re.compile(r'serving \d+ topics on (ws://[\d.]+:\d+)')
#: The viewers :func:`start_viewer` started, by name (the last test's).
started: dict[str, Any] = {}


@dataclass
class Received:
    """What one client received on one topic, in order.

    Attributes:
        frames: (log time [ns], CDR payload) of each message.
        arrivals: When the client read each one (its monotonic clock) [ns].
    """

    frames: list[tuple[int, bytes]] = field(default_factory=list)
    arrivals: list[int] = field(default_factory=list)


class FoxgloveClient:
    """A Foxglove WebSocket client in a thread: subscribes to ``topics``, keeps every frame."""

    def __init__(self, url: str, topics: tuple[contract.Topic, ...]) -> None:
        self.url = url
        self.topics = topics
        self.advertised: dict[str, dict[str, Any]] = {}
        self.received: dict[str, Received] = {t.name: Received() for t in topics}
        self.subscribed = threading.Event()
        self.stop = threading.Event()
        self.errors: list[str] = []
        self.closed_by_server = False
        self.started = time.monotonic_ns()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FoxgloveClient:
        self._thread.start()
        return self

    def close(self) -> None:
        self.stop.set()
        self._thread.join(timeout=10)

    def count(self, topic: contract.Topic) -> int:
        return len(self.received[topic.name].frames)

    def quiet_for(self) -> float:
        """Seconds since the client last read a message (since it started, if none)."""
        last = max((r.arrivals[-1] for r in self.received.values() if r.arrivals),
                   default=self.started)
        return (time.monotonic_ns() - last) / contract.NS

    def _run(self) -> None:
        try:
            with connect(self.url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
                assert ws.subprotocol == SUBPROTOCOL
                self._subscribe(ws)
                self._read(ws)
        except ConnectionClosedOK:
            self.closed_by_server = True  # the viewer stopped (it closes every connection)
        except Exception as err:  # noqa: BLE001 (reported by the test, not lost in the thread)
            self.errors.append(f'{type(err).__name__}: {err}')

    def _subscribe(self, ws: ClientConnection) -> None:
        info = json.loads(ws.recv(timeout=10))
        assert info['op'] == 'serverInfo', info
        wanted = {t.name for t in self.topics}
        while not wanted <= set(self.advertised):
            msg = json.loads(ws.recv(timeout=10))
            if msg['op'] == 'advertise':
                self.advertised.update({c['topic']: c for c in msg['channels']})
        self.sub_topic = {i: t.name for i, t in enumerate(self.topics)}
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': i, 'channelId': self.advertised[t.name]['id']}
            for i, t in enumerate(self.topics)]}))
        self.subscribed.set()

    def _read(self, ws: ClientConnection) -> None:
        while not self.stop.is_set():
            try:
                frame = ws.recv(timeout=0.1)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                continue  # status, advertise of others: not what this test looks at
            opcode, sub_id, log_time = struct.unpack_from('<BIQ', frame)
            assert opcode == 0x01, f'binary opcode {opcode}'
            received = self.received[self.sub_topic[sub_id]]
            received.frames.append((log_time, bytes(frame[13:])))
            received.arrivals.append(time.monotonic_ns())


def bag_messages(bag: Path, topic: contract.Topic) -> dict[int, bytes]:
    """The CDR bytes the recorder wrote for ``topic``, by sample index."""
    return {k: raw for k, (_, raw) in bag_records(bag, topic).items()}


def bag_records(bag: Path, topic: contract.Topic) -> dict[int, tuple[int, bytes]]:
    """``(log time [ns], CDR bytes)`` the recorder wrote for ``topic``, by sample index."""
    out: dict[int, tuple[int, bytes]] = {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == topic.name]
        for conn, log_time, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            out[contract.parse_index(msg.header.frame_id)] = (log_time, bytes(raw))
    return out


def bag_schemas(bag: Path) -> dict[str, tuple[str, str, str]]:
    """``topic: (schema name, schema encoding, schema text)`` of the bag's MCAP file."""
    (path,) = bag.glob('*.mcap')
    with path.open('rb') as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {ch.topic: (summary.schemas[ch.schema_id].name,
                       summary.schemas[ch.schema_id].encoding,
                       summary.schemas[ch.schema_id].data.decode())
            for ch in summary.channels.values()}


def start_viewer(procs: Processes, name: str, *params: str) -> str:
    """Start a viewer node ``name`` on a free port; its ``ws://`` address once it serves.

    Its process is ``procs.started[name]``.
    """
    argv = [str(exe('viewer')), '--ros-args', '-r', f'__node:={name}', '-p', 'port:=0']
    for p in params:
        argv += ['-p', p]
    started[name] = procs.start(argv, name)
    found: list[str] = []

    def serving() -> bool:
        found[:] = _SERVING.findall(procs.output(name))
        return bool(found)

    wait_for(serving, 30, f'{name} to serve')
    return found[0]


def decoded_index(frames: list[tuple[int, bytes]], topic: contract.Topic) -> list[int]:
    """The sample index (``header.frame_id``) of every frame, decoded with rosbags."""
    return [contract.parse_index(TYPESTORE.deserialize_cdr(p, topic.msgtype).header.frame_id)
            for _, p in frames]


def test_viewer_streams_a_lockstep_run_to_clients_that_come_and_go_byte_for_byte(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    # two viewers on the run's domain: one as it starts by default (the 500 Hz streams best
    # effort, ground truth throttled), one reading reliably
    lockstep = ('mode:=lockstep', 'use_sim_time:=true')  # as barrel_launch sets them
    url = start_viewer(procs, 'viewer', f'throttle_hz.ground_truth:={THROTTLE_HZ}', *lockstep)
    url_reliable = start_viewer(procs, 'viewer_reliable', 'reliable:=true', *lockstep)
    watcher = FoxgloveClient(url, (*WATCHED, THROTTLED)).start()
    wait_for(watcher.subscribed.is_set, 10, 'the client of the default viewer to subscribe')
    bag = tmp_path / 'bag'
    run = launch(procs, '--mode', 'lockstep', '--trajectory', 'sine', '--controller', 'smc',
                 '--seed', '4', '--duration', str(DURATION), '--bag', str(bag),
                 '--domain', ros_env['ROS_DOMAIN_ID'], '--no-summary')
    # on the reliable viewer, the first client watches the encoder from the start; the second
    # connects mid-run, to both topics; the first leaves mid-run
    early = FoxgloveClient(url_reliable, (contract.ENCODER,)).start()
    wait_for(lambda: early.count(contract.ENCODER) >= SAMPLES // 5 or run.poll() is not None,
             60, 'the run to stream through the viewer')
    late = FoxgloveClient(url_reliable, WATCHED).start()
    wait_for(lambda: late.subscribed.is_set() or run.poll() is not None, 10,
             'the second client to subscribe')
    # the viewer reads a stream from DDS once a client watches it: the state from now on
    wait_for(lambda: late.count(contract.CONTROLLER_STATE) > 0 or run.poll() is not None, 30,
             'the second client to get the state its viewer now reads')
    wait_for(lambda: early.count(contract.ENCODER) >= SAMPLES // 2 or run.poll() is not None,
             60, 'the run to go on')
    early.close()
    assert run.wait(timeout=60) == 0, procs.output('launch')
    for client in (late, watcher):  # what DDS still delivers to the viewers
        wait_for(lambda c=client: decoded_index(
            c.received[contract.ENCODER.name].frames[-1:], contract.ENCODER) == [SAMPLES - 1]
            or c.quiet_for() > 2.0, 30, 'the viewers to go quiet')
    late.close()
    watcher.close()
    # a client that reads gets every message its viewer took from DDS
    procs.stop(started['viewer'])
    forwarded = re.search(r'forwarded: .*', procs.output('viewer'))
    assert forwarded, procs.output('viewer')
    assert f'{contract.ENCODER.name} {watcher.count(contract.ENCODER)},' in forwarded[0], \
        (watcher.count(contract.ENCODER), forwarded[0])
    assert not early.errors, early.errors
    assert not late.errors, late.errors
    assert not watcher.errors, watcher.errors

    schemas = bag_schemas(bag)
    for client, topics in ((early, (contract.ENCODER,)), (late, WATCHED)):
        for t in topics:
            channel = client.advertised[t.name]
            # the schema Foxglove gets live is the one it reads in the recorded bag
            assert (channel['schemaName'], channel['schemaEncoding'], channel['schema']) == \
                schemas[t.name], t.name
            assert channel['encoding'] == 'cdr'
            recorded = bag_records(bag, t)
            frames = client.received[t.name].frames
            msgs = [TYPESTORE.deserialize_cdr(payload, t.msgtype) for _, payload in frames]
            index = [contract.parse_index(m.header.frame_id) for m in msgs]
            # in order, never twice; a gap only where the viewer lost a sample to DDS (under
            # load, also reading reliably: see the viewer's module docstring)
            assert np.all(np.diff(index) > 0), f'{t.name}: a repeat or out of order'
            for k, (log_time, payload), msg in zip(index, frames, msgs, strict=True):
                assert payload == recorded[k][1], f'{t.name} sample {k}: not the bag\'s bytes'
                assert (msg.header.stamp.sec * contract.NS + msg.header.stamp.nanosec
                        == contract.stamp_ns(k, 0.002))
                # logged live at the time the bag logs it: the layout plots both alike
                assert log_time == recorded[k][0] == contract.stamp_ns(k, 0.002), \
                    f'{t.name} sample {k}: logged at {log_time}, in the bag {recorded[k][0]}'
                assert list(msg.name) == t.field_names
    assert 0 < len(early.received[contract.ENCODER.name].frames) < SAMPLES
    for t in WATCHED:
        assert late.received[t.name].frames, f'{t.name}: the second client got nothing'
        first = contract.parse_index(TYPESTORE.deserialize_cdr(
            late.received[t.name].frames[0][1], t.msgtype).header.frame_id)
        assert first > 0, f'{t.name}: the second client did not join mid-run'

    # the default viewer: the run's own bytes, in order; best effort loses samples when the
    # machine is busy (its UDP socket overflows while the viewer waits for a core; seen: 11 of
    # 1500 with a second lockstep run on the 2 cores, 900-1380 of 1500 with real-time runs
    # under SCHED_FIFO beside it, this lockstep run going at several times real time)
    for t in WATCHED:
        recorded = bag_messages(bag, t)
        frames = watcher.received[t.name].frames
        index = decoded_index(frames, t)
        assert all(p == recorded[k] for k, (_, p) in zip(index, frames, strict=True)), t.name
        assert np.all(np.diff(index) > 0), f'{t.name}: a repeat or out of order'
        assert len(index) >= SAMPLES // 20, f'{t.name}: {len(index)} of {SAMPLES} samples'
    # the throttled stream: the run's own messages, at most THROTTLE_HZ by receive time (wall
    # clock: the client's arrival span, plus a batch and its delivery either side)
    throttled = watcher.received[THROTTLED.name]
    frames = throttled.frames
    recorded = bag_messages(bag, THROTTLED)
    index = decoded_index(frames, THROTTLED)
    assert len(frames) >= 5, f'{THROTTLED.name}: {len(frames)} messages'
    assert all(p == recorded[k] for k, (_, p) in zip(index, frames, strict=True))
    assert np.all(np.diff(index) > 0)
    span = (throttled.arrivals[-1] - throttled.arrivals[0]) / contract.NS + 0.2
    assert len(frames) <= span * THROTTLE_HZ + 1, \
        f'{THROTTLED.name}: {len(frames)} messages in {span:.2f} s at {THROTTLE_HZ} Hz'
    assert len(frames) < len(watcher.received[contract.ENCODER.name].frames) / 2


def test_viewer_on_a_port_in_use_exits_2_with_one_line_naming_the_port(
        procs: Processes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        proc = procs.node('viewer', f'port:={port}')
        assert proc.wait(timeout=30) == EXIT_CONFIG
    lines = procs.output('viewer').strip().splitlines()
    assert len(lines) == 1, lines
    assert f'port {port}' in lines[0], lines
    assert 'in use' in lines[0], lines
    assert 'port:=' in lines[0], lines


def _op(ws: ClientConnection, op: str, timeout: float, request_id: str | None = None
        ) -> dict[str, Any]:
    """The next JSON message with ``op`` (and ``id``, if given; all else skipped)."""
    deadline = time.monotonic() + timeout
    while True:
        frame = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(frame, str):
            msg: dict[str, Any] = json.loads(frame)
            if msg['op'] == op and (request_id is None or msg.get('id') == request_id):
                return msg


def _values(msg: dict[str, Any]) -> dict[str, Any]:
    return {p['name']: p.get('value') for p in msg['parameters']}


def test_gains_set_in_the_parameters_panel_apply_at_a_sample_and_a_refusal_shows_the_reason(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    url = start_viewer(procs, 'viewer')
    bag = tmp_path / 'bag'
    run = launch(procs, '--mode', 'lockstep', '--trajectory', 'sine', '--controller', 'smc',
                 '--seed', '4', '--duration', '12', '--bag', str(bag),
                 '--domain', ros_env['ROS_DOMAIN_ID'], '--no-summary')
    with connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        info = json.loads(ws.recv(timeout=10))
        assert 'parameters' in info['capabilities'], info
        advertised: dict[str, int] = {}
        while contract.CONTROLLER_STATE.name not in advertised:
            msg = _op(ws, 'advertise', 10)
            advertised.update({c['topic']: c['id'] for c in msg['channels']})
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': 0, 'channelId': advertised[contract.CONTROLLER_STATE.name]}]}))
        states = 0
        while states < 300:  # the run is going: sample 300 was controlled
            frame = ws.recv(timeout=30)
            states += isinstance(frame, bytes)
        ws.send(json.dumps({'op': 'unsubscribe', 'subscriptionIds': [0]}))
        # the panel lists the running law's gains, its soft limits, the observer's gains
        ws.send(json.dumps({'op': 'getParameters', 'parameterNames': [], 'id': 'all'}))
        listed = _values(_op(ws, 'parameterValues', 20))
        start = listed['/controller.smc.k1']  # the preset's
        new = start * 1.25  # keeps the surface Hurwitz (k2·k1 > k0)
        assert '/controller.safety.soft_max_angle' in listed
        assert '/observer.observer.omega0' in listed
        assert not any(n.startswith('/controller.pivf.') for n in listed), listed
        assert '/controller.safety.stale_periods' not in listed  # fixed for the run
        # refused by the controller (k2·k1 < k0): the reason as a status, the value unchanged
        ws.send(json.dumps({'op': 'setParameters', 'id': 'bad', 'parameters': [
            {'name': '/controller.smc.k1', 'value': 100}]}))
        status = _op(ws, 'status', 20)
        assert status['level'] == 2, status
        assert '/controller.smc.k1 = 100 refused' in status['message'], status
        assert 'non-Hurwitz' in status['message'], status
        refused = _op(ws, 'parameterValues', 20, 'bad')
        assert _values(refused) == {'/controller.smc.k1': start}
        # a fixed parameter is not offered: the status names what is
        ws.send(json.dumps({'op': 'setParameters', 'id': 'fixed', 'parameters': [
            {'name': '/controller.safety.stale_periods', 'value': 3}]}))
        status = _op(ws, 'status', 20)
        assert 'not a writable gain' in status['message'], status
        assert '/controller.<law>.*' in status['message'], status
        # accepted: read back at once, applied by the controller from a later sample
        ws.send(json.dumps({'op': 'setParameters', 'id': 'ok', 'parameters': [
            {'name': '/controller.smc.k1', 'value': new, 'type': 'float64'}]}))
        accepted = _op(ws, 'parameterValues', 20, 'ok')
        assert _values(accepted) == {'/controller.smc.k1': new}
    assert run.wait(timeout=60) == 0, procs.output('launch')
    data = load_run(bag)
    (event,) = data.tuning  # the refused value left no trace
    assert event.node == 'controller'
    assert event.change.values == {'smc.k1': new}
    assert 300 < event.change.index < len(data) - 1
    assert event.stamp_ns == event.change.index * 2_000_000


# ------------------------------------------------------------------ hostile and slow clients
#: What a hostile client sends, and what the error status it gets back says.
JUNK: tuple[tuple[str | bytes, str], ...] = (
    ('not json', 'Invalid message'),
    (json.dumps({'op': 'nope'}), 'unknown variant `nope`'),
    (json.dumps({'op': 'subscribe', 'subscriptions': [{'id': 7, 'channelId': 99999}]}),
     'Unknown channel ID: 99999'),
    (json.dumps({'op': 'subscribe', 'subscriptions': 'x'}), 'Invalid message'),
    (b'\x07garbage', 'Unknown binary opcode 7'),
)
_LAUNCH_VIEWER = re.compile(r'barrel_launch: viewer: (ws://[\d.]+:\d+)')


def launch_with_viewer(procs: Processes, ros_env: dict[str, str], tmp_path: Path,
                       *args: str) -> tuple[Any, str, Path]:
    """barrel_launch ``args`` with ``--viewer-port 0`` (reading reliably); (launch, URL, bag)."""
    params = tmp_path / 'viewer.yaml'
    params.write_text('viewer:\n  ros__parameters:\n    reliable: true\n')
    bag = tmp_path / 'bag'
    run = launch(procs, *args, '--viewer-port', '0', '--params-file', str(params),
                 '--bag', str(bag), '--domain', ros_env['ROS_DOMAIN_ID'], '--no-summary')
    found: list[str] = []

    def serving() -> bool:
        found[:] = _LAUNCH_VIEWER.findall(procs.output('launch'))
        assert run.poll() is None or found, procs.output('launch')
        return bool(found)

    wait_for(serving, 60, 'barrel_launch to start the viewer')
    return run, found[0], bag


def viewer_statuses(bag: Path) -> list[tuple[int, str]]:
    """(level, message) of every /diagnostics status of the viewer the bag recorded."""
    return [(s.level, s.message) for s in read_statuses(bag) if s.name == 'barrel_ros/viewer']


def assert_streamed_on(client: FoxgloveClient, bag: Path, after: int) -> None:
    """The client got the run's own encoder bytes, in order, and kept getting them after
    sample ``after`` (when the other client misbehaved) to the second half of the run.

    Not every sample: under load the viewer's best-effort readers lose what its socket could
    not hold while it (at nice 10) waited for the CPU; the run and its bag do not.
    """
    frames = client.received[contract.ENCODER.name].frames
    recorded = bag_messages(bag, contract.ENCODER)
    index = decoded_index(frames, contract.ENCODER)
    assert all(p == recorded[k] for k, (_, p) in zip(index, frames, strict=True))
    assert np.all(np.diff(index) > 0), 'a repeat or out of order'
    later = [k for k in index if k > after]
    assert len(later) >= 20, f'{len(later)} samples after sample {after}'
    assert later[-1] >= len(recorded) // 2, f'the last sample it got: {later[-1]}'


def _rss_mib(pid: int) -> float:
    """The resident memory of ``pid`` [MiB]; NaN once it is gone or exiting (no VmRSS)."""
    try:
        status = Path(f'/proc/{pid}/status').read_text()
    except OSError:
        return math.nan
    for line in status.splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    return math.nan


def test_hostile_clients_get_a_line_each_and_neither_the_run_nor_a_watching_client_notices(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    """Two hostile clients in one lockstep run, beside a client that watches the encoder:

    * one subscribes to every channel and then stops reading (a 4 kB receive buffer): the
      viewer's backlog for it stays bounded (its memory does not grow with the run), one line
      says it reads too slowly, and the viewer still ends on SIGINT by itself (foxglove-sdk's
      ``stop()`` alone waits for that client for ever);
    * one sends garbage and subscribes to an unknown channel: an error status back to it for
      each message, one line each naming it, WARN on /diagnostics.

    The run misses nothing and the watching client goes on getting the run's bytes.
    """
    run, url, bag = launch_with_viewer(procs, ros_env, tmp_path, '--mode', 'lockstep',
                                       '--trajectory', 'sine', '--duration', '10')
    (viewer,) = [p for p in processes_mentioning(f'{bag}.logs/run.yaml')
                 if 'barrel_ros/viewer' in Path(f'/proc/{p}/cmdline').read_text()]
    rss: list[float] = []  # the viewer's memory, every 0.2 s from now until the run ended

    def sample_rss() -> None:
        while run.poll() is None:
            rss.append(_rss_mib(viewer))
            time.sleep(0.2)

    sampler = threading.Thread(target=sample_rss, daemon=True)
    sampler.start()
    # the stalled client: a 4 kB receive buffer, subscribed to every channel, never reading
    raw = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    host, port = url.removeprefix('ws://').split(':')
    raw.connect((host, int(port)))
    stalled_port = raw.getsockname()[1]
    with connect(url, sock=raw, subprotocols=[SUBPROTOCOL], max_size=None,
                 max_queue=1) as stalled:
        assert json.loads(stalled.recv(timeout=10))['op'] == 'serverInfo'
        channels: dict[str, int] = {}
        while len(channels) < len(contract.RECORDED):
            advertised = _op(stalled, 'advertise', 10)['channels']
            channels.update({c['topic']: c['id'] for c in advertised})
        stalled.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': i, 'channelId': c} for i, c in enumerate(channels.values())]}))
        watcher = FoxgloveClient(url, (contract.ENCODER,)).start()
        wait_for(lambda: watcher.count(contract.ENCODER) >= 100 or run.poll() is not None, 60,
                 'the run to stream through the viewer')
        # the garbage client, while the stalled one is connected
        with connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
            assert json.loads(ws.recv(timeout=10))['op'] == 'serverInfo'
            garbage_port = ws.local_address[1]
            sent_at = decoded_index(watcher.received[contract.ENCODER.name].frames[-1:],
                                    contract.ENCODER)[0]
            for junk, reason in JUNK:
                ws.send(junk)
                status = _op(ws, 'status', 10)
                assert status['level'] == 2, status  # an error, to this client
                assert reason in status['message'], (junk, status)
        run.wait(timeout=120)
    sampler.join(timeout=5)
    assert run.returncode == 0, procs.output('launch')
    watcher.close()
    assert not watcher.errors, watcher.errors
    assert_streamed_on(watcher, bag, sent_at)  # the watching client went on watching
    assert len(bag_messages(bag, contract.ENCODER)) == 5000  # the run missed nothing
    log = (Path(f'{bag}.logs') / 'viewer.log').read_text()
    # the stalled client: one line; its backlog is bounded, the memory does not grow
    assert f'client 127.0.0.1:{stalled_port} reads too slowly' in log, log
    during = [r for r in rss if not math.isnan(r)]
    assert len(during) >= 5, rss
    assert max(during) - during[0] < 20, f'viewer RSS {during[0]:.0f} → {max(during):.0f} MiB'
    # the garbage client: one line per message it refused, naming it; WARN on /diagnostics
    named = [line for line in log.splitlines() if f'client 127.0.0.1:{garbage_port} ' in line]
    assert sum('cannot use' in line or 'unknown channel' in line for line in named) \
        == len(JUNK), named
    assert any(level == 1 and f'client 127.0.0.1:{garbage_port} ' in message
               for level, message in viewer_statuses(bag)), viewer_statuses(bag)
    # it ended on SIGINT by itself (foxglove-sdk's stop() alone would wait for that client)
    assert 'stopped (exit status' in log, log
    assert 'did not stop' not in procs.output('launch')


@pytest.mark.parametrize('port', ['70000', 'x', '-1', ''])
def test_barrel_launch_refuses_a_viewer_port_that_is_no_port_before_anything_starts(
        procs: Processes, tmp_path: Path, port: str) -> None:
    bag = tmp_path / 'bag'
    run = launch(procs, '--viewer-port', port, '--bag', str(bag), '--no-summary')
    assert run.wait(timeout=30) == EXIT_CONFIG
    lines = procs.output('launch').strip().splitlines()
    assert len(lines) == 1, lines
    assert ('--viewer-port must be an integer 0–65535' in lines[0] if port
            else '--viewer-port needs a value' in lines[0]), lines
    assert not Path(f'{bag}.logs').exists()  # nothing started


def test_barrel_launch_with_the_viewer_on_a_port_in_use_exits_2_and_starts_nothing(
        procs: Processes, ros_env: dict[str, str], tmp_path: Path) -> None:
    bag = tmp_path / 'bag'
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = launch(procs, '--viewer-port', str(port), '--bag', str(bag),
                     '--domain', ros_env['ROS_DOMAIN_ID'], '--no-summary')
        assert run.wait(timeout=60) == EXIT_CONFIG, procs.output('launch')
    out = procs.output('launch')
    refusal = [line for line in out.splitlines() if 'viewer:' in line]
    assert len(refusal) == 1, out
    assert f'port {port}' in refusal[0], refusal
    assert '--viewer-port N' in refusal[0], refusal
    assert not bag.exists(), 'the recorder started'
    assert sorted(p.name for p in Path(f'{bag}.logs').iterdir()) == ['run.yaml', 'viewer.log']
