"""Write rosbag2 MCAP bags of the topic contract (metadata v9, explicit QoS).

:class:`BagWriter` is a context manager in the rosbags style: it opens in ``__enter__`` and
always finalises (chunk index, summary, ``metadata.yaml``) in ``__exit__``, even when the block
raises, so recorded data is never left in a half-written bag. :meth:`BagWriter.flush` closes
the pending MCAP chunk and flushes it to disk: a recorder calling it about once a second loses
at most that much if it is killed outright (a truncated bag is still readable up to its last
complete chunk).
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType

from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError

from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.bag.errors import BagError
from barrel_ros.core import contract

_ZERO = QosTime(sec=0, nsec=0)


def rosbags_qos(spec: contract.QosSpec) -> Qos:
    """The rosbags QoS profile of a contract QoS."""
    return Qos(
        history=QosHistory.KEEP_LAST, depth=spec.depth,
        reliability=(QosReliability.RELIABLE if spec.reliability is contract.Reliability.RELIABLE
                     else QosReliability.BEST_EFFORT),
        durability=(QosDurability.TRANSIENT_LOCAL
                    if spec.durability is contract.Durability.TRANSIENT_LOCAL
                    else QosDurability.VOLATILE),
        deadline=_ZERO, lifespan=_ZERO, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_ZERO, avoid_ros_namespace_conventions=False)


class BagWriter:
    """A rosbag2 (MCAP, v9) bag with one connection per recorded contract topic.

    Args:
        path: Bag directory to create (must not exist).
        topics: Topics to register (default: every recorded topic of the contract).
        compress: zstd-compress each MCAP chunk (about 5× smaller; rosbag2 reads it as
            ``compression_mode: storage``).

    Raises:
        BagError: If the directory exists already.
    """

    def __init__(self, path: str | Path,
                 topics: tuple[contract.Topic, ...] = contract.RECORDED, *,
                 compress: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists():
            msg = f'{self.path} exists already; choose a new bag directory (bags are never ' \
                  'overwritten)'
            raise BagError(msg)
        self.topics = topics
        self.compress = compress
        self._writer: Writer | None = None
        self._connections: dict[str, Connection] = {}
        self.counts: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def open(self) -> None:
        """Create the bag and register the topics."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            if self.compress:
                writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            writer.open()
        except WriterError as err:
            raise BagError(f'{self.path}: {err}') from err
        self._writer = writer
        for t in self.topics:
            self._connections[t.name] = writer.add_connection(
                t.name, t.msgtype, typestore=TYPESTORE,
                offered_qos_profiles=[rosbags_qos(t.qos)])
            self.counts[t.name] = 0

    def write(self, topic_name: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one CDR-serialised message received (or published) at ``timestamp_ns``.

        Raises:
            BagError: If the bag is not open or the topic is not registered.
        """
        if self._writer is None:
            raise BagError(f'{self.path}: bag is not open')
        conn = self._connections.get(topic_name)
        if conn is None:
            msg = f'{topic_name!r} is not a topic of this bag ({sorted(self._connections)})'
            raise BagError(msg)
        self._writer.write(conn, timestamp_ns, data)
        self.counts[topic_name] += 1

    def flush(self) -> None:
        """Close the pending MCAP chunk and push it to disk (bounded loss on a hard kill)."""
        if self._writer is None:
            return
        storage = self._writer.storage
        close_chunk = getattr(storage, 'close_chunk', None)
        chunk = getattr(storage, 'chunk', None)
        if close_chunk is not None and chunk is not None and chunk.bio.tell():
            close_chunk()
        bio = getattr(storage, 'bio', None)
        if bio is not None:
            bio.flush()

    def close(self) -> None:
        """Finalise the bag (idempotent)."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()
