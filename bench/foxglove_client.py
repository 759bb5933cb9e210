"""A Foxglove WebSocket client that subscribes to every channel and reads everything (JSON).

With ``--layout config/foxglove_layout.json`` it subscribes only to the topics the layout's
panels read, as the Foxglove app with that layout does.

The load a Foxglove app puts on the viewer node: one connection (subprotocol
``foxglove.sdk.v1``, as foxglove-sdk requires), the server's ``serverInfo`` and ``advertise``
read until ``--channels`` channels are known, one ``subscribe`` to all of them at full rate,
then every frame read until the server closes the connection (the viewer stops, at the end of
the run) or SIGINT/SIGTERM. Binary frames are Message Data (opcode 0x01, ``<BIQ``: opcode,
subscription id, log time [ns], then the CDR payload); they are counted per topic, with their
payload bytes, not decoded. A process of its own, so that its CPU is not the benchmark's.

Prints ``subscribed`` on stdout once the subscription is sent, and writes its counts as JSON
to ``--out`` when it ends. Used by ``bench/viewer_cost.py``.

Usage: ``python bench/foxglove_client.py --url ws://127.0.0.1:PORT --channels 12 --out F``
"""

from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect
from websockets.typing import Subprotocol

SUBPROTOCOL = Subprotocol('foxglove.sdk.v1')
#: The Message Data frame's header: opcode, subscription id, log time [ns].
HEADER = struct.Struct('<BIQ')
MESSAGE_DATA = 0x01


def layout_topics(path: Path) -> frozenset[str]:
    """The topics a Foxglove layout reads: its plot series' and its diagnostics panel's."""
    found: set[str] = set()

    def walk(node: dict[str, Any]) -> None:
        if node['type'] == 'split':
            for item in node['items']:
                walk(item['content'])
        elif node['type'] == 'tabs':
            for tab in node['tabs']:
                walk(tab['content'])
        elif node['panelType'] == 'Plot':
            found.update(s['id'].rsplit(':', 1)[0] for s in node['config']['paths'])
        elif node['panelType'] == 'DiagnosticsSummary':
            found.add(node['config']['topicToRender'])

    walk(json.loads(path.read_text(encoding='utf-8'))['content'])
    return frozenset(found)


def subscribe_all(ws: ClientConnection, channels: int, timeout: float,
                  only: frozenset[str] | None = None) -> dict[int, str]:
    """Read ``serverInfo`` and ``advertise`` until ``channels`` are known; subscribe.

    To every channel, or to those of ``only``.

    Returns:
        The topic of each subscription id.

    Raises:
        RuntimeError: If the server does not advertise that many channels in ``timeout`` [s].
    """
    deadline = time.monotonic() + timeout
    advertised: dict[str, int] = {}
    while len(advertised) < channels:
        left = deadline - time.monotonic()
        if left <= 0:
            msg = f'{len(advertised)} of {channels} channels advertised in {timeout} s'
            raise RuntimeError(msg)
        frame = ws.recv(timeout=left)
        if isinstance(frame, str):
            message = json.loads(frame)
            if message.get('op') == 'advertise':
                advertised.update({c['topic']: int(c['id']) for c in message['channels']})
    topics = dict(enumerate(sorted(t for t in advertised if only is None or t in only)))
    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
        {'id': i, 'channelId': advertised[t]} for i, t in topics.items()]}))
    return topics


def read_all(ws: ClientConnection, topics: dict[int, str],
             stop: threading.Event) -> dict[str, Any]:
    """Read every frame until the connection closes or ``stop`` is set; count them.

    Returns:
        Per topic: frames, payload bytes, first and last arrival [s, system clock]; the text
        messages and the reason reading ended.
    """
    frames = dict.fromkeys(topics, 0)
    payload = dict.fromkeys(topics, 0)
    first: dict[int, float] = {}
    last: dict[int, float] = {}
    texts = 0
    ended = 'stopped'
    unpack = HEADER.unpack_from
    size = HEADER.size
    while not stop.is_set():
        try:
            frame = ws.recv(timeout=0.2)
        except TimeoutError:
            continue
        except ConnectionClosed:
            ended = 'server closed the connection'
            break
        if isinstance(frame, str):
            texts += 1
            continue
        opcode, sub_id, _log_time = unpack(frame)
        if opcode != MESSAGE_DATA:
            continue
        now = time.time()
        frames[sub_id] += 1
        payload[sub_id] += len(frame) - size
        first.setdefault(sub_id, now)
        last[sub_id] = now
    return {
        'topics': {topics[i]: {'frames': frames[i], 'payload_bytes': payload[i],
                               'first_s': first.get(i), 'last_s': last.get(i)}
                   for i in topics},
        'text_messages': texts, 'ended': ended,
    }


def main(argv: list[str] | None = None) -> int:
    """Connect, subscribe to every channel, read until the end; write the counts."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--url', required=True, help='the viewer, ws://HOST:PORT')
    parser.add_argument('--channels', type=int, required=True,
                        help='channels to wait for before subscribing (the viewer logs it)')
    parser.add_argument('--out', type=Path, required=True, help='write the counts here')
    parser.add_argument('--timeout', type=float, default=30.0,
                        help='longest wait for the advertisements [s]')
    parser.add_argument('--layout', type=Path,
                        help='subscribe only to the topics this Foxglove layout reads '
                             '(config/foxglove_layout.json: what the app with it subscribes to)')
    args = parser.parse_args(argv)
    stop = threading.Event()

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    connected = time.time()
    with connect(args.url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        if ws.subprotocol != SUBPROTOCOL:
            print(f'server chose subprotocol {ws.subprotocol!r}', file=sys.stderr)
            return 1
        only = layout_topics(args.layout) if args.layout else None
        topics = subscribe_all(ws, args.channels, args.timeout, only)
        subscribed = time.time()
        print('subscribed', flush=True)
        counts = read_all(ws, topics, stop)
    report = {'url': args.url, 'connected_s': connected, 'subscribed_s': subscribed,
              'ended_s': time.time(), **counts}
    args.out.write_text(json.dumps(report, indent=2) + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
