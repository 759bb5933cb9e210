"""What the viewer's Foxglove clients do, as foxglove-sdk reports it: one line each, and counts.

foxglove-sdk (0.30) reports through Python's :mod:`logging`, logger ``foxglove`` and its
children, from its own threads: a client registered or left, a message from a client it could
not use (``Invalid message from <client>: …``, ``Client <client> attempted to subscribe to
unknown channel: …``: the client gets an error status too), a client whose outbox is full
(``outbox for client <client> full``: it reads too slowly, and the server drops its oldest
messages, ``message_backlog_size`` per client). :class:`ClientEvents` is the handler: it only
queues the records (bounded, counted when full) under a lock, so the SDK's threads never wait
for the node; the node takes them in its own loop (:meth:`ClientEvents.take`) and logs one line
per event, at most :data:`LINES_PER_TAKE` a batch, the rest counted.

Without this the SDK's warnings went to stderr bare (``logging``'s last-resort handler) and
nothing reached /diagnostics.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import re
import threading

#: The SDK's logger.
SDK_LOGGER = 'foxglove'
#: Records kept between two takes; more are counted, not kept.
MAX_QUEUED = 256
#: Lines logged per take; the rest of a burst (a client flooding garbage) are counted.
LINES_PER_TAKE = 5

#: What the SDK says, the event kind it is, and the line the viewer logs for it.
_EVENTS: tuple[tuple[re.Pattern[str], str, str], ...] = (
    (re.compile(r'^Registered client (?P<client>\S+)$'), 'connected',
     'client {client} connected'),
    (re.compile(r'^Unregistered client (?P<client>\S+)$'), 'left', 'client {client} left'),
    (re.compile(r'^outbox for client (?P<client>\S+) full$'), 'slow',
     'client {client} reads too slowly: the server drops its oldest messages '
     '(message_backlog_size); the run is not affected'),
    (re.compile(r'^Invalid message from (?P<client>[^:]+:\d+): (?P<reason>.*)$'), 'invalid',
     'client {client} sent a message the server cannot use ({reason}): refused with an error '
     'status'),
    (re.compile(r'^Client (?P<client>\S+) attempted to subscribe to unknown channel: '
                r'(?P<channel>.*)$'), 'invalid',
     'client {client} subscribed to unknown channel {channel}: refused with an error status'),
)


@dataclasses.dataclass(frozen=True)
class ClientEvent:
    """One thing a client did that the viewer reports.

    Attributes:
        kind: ``connected``, ``left``, ``slow``, ``invalid`` (a message it sent that the server
            could not use) or ``warning`` (anything else the SDK warned about).
        text: The line to log (names the client and the reason).
    """

    kind: str
    text: str


def classify(record: logging.LogRecord) -> ClientEvent | None:
    """The event a record of the SDK reports, or None if it is not one the viewer reports."""
    message = record.getMessage()
    for pattern, kind, line in _EVENTS:
        if m := pattern.match(message):
            return ClientEvent(kind, line.format(**m.groupdict()))
    if record.levelno >= logging.WARNING:
        return ClientEvent('warning', f'foxglove-sdk: {message}')
    return None


class ClientEvents(logging.Handler):
    """A logging handler queueing the SDK's client events for the node (see the module doc).

    Attributes:
        counts: Events taken so far, by kind.
        lost: Events not kept because the queue was full.
    """

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self._queue: collections.deque[ClientEvent] = collections.deque()
        self._guard = threading.Lock()
        self.counts: collections.Counter[str] = collections.Counter()
        self.lost = 0

    def emit(self, record: logging.LogRecord) -> None:
        """Queue the event ``record`` reports (called on the SDK's threads)."""
        event = classify(record)
        if event is None:
            return
        with self._guard:
            if len(self._queue) < MAX_QUEUED:
                self._queue.append(event)
            else:
                self.lost += 1

    def take(self) -> list[ClientEvent]:
        """The events queued since the last take, counted in :attr:`counts`."""
        with self._guard:
            events = list(self._queue)
            self._queue.clear()
        self.counts.update(e.kind for e in events)
        return events

    def install(self) -> None:
        """Receive the SDK's records (INFO and up) instead of the root logger."""
        logger = logging.getLogger(SDK_LOGGER)
        logger.setLevel(logging.INFO)
        logger.propagate = False
        logger.addHandler(self)

    def uninstall(self) -> None:
        """Stop receiving the SDK's records."""
        logging.getLogger(SDK_LOGGER).removeHandler(self)
