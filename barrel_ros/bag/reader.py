"""Read contract bags back into numpy arrays, one :class:`TopicSeries` per topic.

Reads the MCAP file sequentially (``mcap.stream_reader``) rather than through its summary, so
the same path handles a finalised rosbag2 directory, a bare ``.mcap`` file, a directory whose
recorder was killed before writing ``metadata.yaml``, and a file cut off mid-write: everything
up to the last complete chunk is read, and :class:`BagInfo` says what was missing. Messages are
decoded with rosbags' typestore (CDR); channels of types it does not know are listed, not read.
"""

from __future__ import annotations

import dataclasses
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt
import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.serde import SerdeError
from rosbags.typesys import TypesysError

from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.bag.errors import BagError
from barrel_ros.core import contract

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
_INT64_MAX = 2**63 - 1


@dataclasses.dataclass(frozen=True)
class TopicSeries:
    """All messages of one topic.

    Attributes:
        name: Topic name.
        msgtype: Message type.
        log_ns: Bag (receive) timestamps [ns] (−1 where beyond int64: a corrupt log time).
        stamp_ns: Header stamps [ns] (−1 where the type has no header).
        index: Sample indices from ``header.frame_id`` (−1 where absent).
        values: One row per message: JointState ``position``, FluidPressure [Pa abs],
            Float64 ``data``, DiagnosticArray highest level; NaN-padded.
        field_names: Column names of ``values``.
        texts: ``std_msgs/String`` payloads (empty for other types).
        qos: The offered QoS profiles recorded for the topic (YAML text), if any.
    """

    name: str
    msgtype: str
    log_ns: IntArray
    stamp_ns: IntArray
    index: IntArray
    values: FloatArray
    field_names: tuple[str, ...]
    texts: tuple[str, ...]
    qos: str | None

    def __len__(self) -> int:
        return int(self.log_ns.shape[0])

    def column(self, field: str) -> FloatArray:
        """The column of named entry ``field``.

        Raises:
            BagError: If the topic has no such entry.
        """
        if field not in self.field_names:
            raise BagError(f'{self.name} has no entry {field!r}; it has {list(self.field_names)}')
        i = self.field_names.index(field)
        if i >= self.values.shape[1]:  # named, but no message carried a value for it
            return np.full(len(self), np.nan)
        return self.values[:, i]


@dataclasses.dataclass(frozen=True)
class BagInfo:
    """What was found when reading a bag.

    Attributes:
        path: The bag as given.
        mcap: The MCAP file read.
        metadata: Whether a rosbag2 ``metadata.yaml`` exists next to it.
        complete: Whether the file ended with a valid MCAP footer (finalised).
        messages: Messages read.
        problems: Human-readable notes: truncation, missing metadata, undecodable channels.
    """

    path: Path
    mcap: Path
    metadata: bool
    complete: bool
    messages: int
    problems: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class Bag:
    """A bag read into memory: its topics and what was found."""

    series: dict[str, TopicSeries]
    info: BagInfo



def locate_mcap(path: str | Path) -> tuple[Path, Path | None]:
    """Find the MCAP file of a bag: a ``.mcap`` file, or a rosbag2 directory.

    Returns:
        The MCAP file and the ``metadata.yaml`` (``None`` if absent).

    Raises:
        BagError: If ``path`` does not exist, or is a directory without an MCAP file.
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'{path}: no such bag (give a rosbag2 directory or a .mcap file)')
    if path.is_file():
        if path.suffix != '.mcap':
            msg = f'{path}: not an MCAP file (barrel_ros bags are rosbag2 MCAP: *.mcap)'
            raise BagError(msg)
        meta = path.parent / 'metadata.yaml'
        return path, meta if meta.is_file() else None
    meta = path / 'metadata.yaml'
    files = [f for f in _listed_files(meta) if (path / f).is_file()] if meta.is_file() else []
    found = [path / f for f in files] or sorted(p for p in path.glob('*.mcap') if p.is_file())
    if not found:
        listed = ('metadata.yaml lists no MCAP file that exists and there is no *.mcap inside'
                  if meta.is_file() else 'no metadata.yaml and no *.mcap inside')
        msg = f'{path}: a directory without an MCAP file is not a bag ({listed})'
        raise BagError(msg)
    return found[0], meta if meta.is_file() else None


def _listed_files(meta: Path) -> list[str]:
    """The ``.mcap`` files a rosbag2 ``metadata.yaml`` lists (none if it is unreadable)."""
    try:
        doc = yaml.safe_load(meta.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return []
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    paths = info.get('relative_file_paths') if isinstance(info, dict) else None
    if not isinstance(paths, list):
        return []
    return [f for f in paths if isinstance(f, str) and f.endswith('.mcap')]


@dataclasses.dataclass(frozen=True)
class RawMessage:
    """One message of a bag as recorded.

    Attributes:
        topic: Topic name.
        msgtype: Message type (``pkg/msg/Type``; empty if the channel has no schema).
        log_ns: Bag (receive) time [ns].
        data: CDR bytes, as published.
        qos: The channel's offered QoS profiles (YAML text), if recorded.
    """

    topic: str
    msgtype: str
    log_ns: int
    data: bytes
    qos: str | None


@dataclasses.dataclass
class StreamState:
    """How far :func:`iter_raw` got: filled in while iterating.

    Attributes:
        topics: Every channel's topic seen so far.
        complete: Whether the file ended with a valid MCAP footer.
        error: Why reading stopped early (``''`` if it did not).
    """

    topics: set[str] = dataclasses.field(default_factory=set)
    complete: bool = False
    error: str = ''


#: Largest uncompressed chunk read [bytes]: recorders write chunks of about 1 MiB; a larger
#: declared size is a corrupt file, refused before anything is allocated for it.
MAX_CHUNK_BYTES = 1 << 30
#: What a corrupt or cut-off MCAP file raises while it is read (mcap, struct, zstandard).
_MCAP_ERRORS = (McapError, struct.error, EOFError, ValueError, OverflowError,
                zstandard.ZstdError)


class _Bounded:
    """A binary file whose reads never ask for more than is left in it.

    A corrupt length field (a chunk claiming a terabyte) then reads what the file has, and the
    parser fails on the short record, instead of allocating the claimed size first.
    """

    def __init__(self, stream: BinaryIO, size: int) -> None:
        self._stream = stream
        self._left = size

    def read(self, n: int = -1) -> bytes:
        """At most ``n`` bytes (all that is left if ``n`` < 0)."""
        data = self._stream.read(self._left if n < 0 else min(n, self._left))
        self._left -= len(data)
        return data


def _records(stream: BinaryIO, size: int) -> Iterator[McapRecord]:
    """The records of an MCAP stream, chunks opened here with bounded sizes.

    Raises:
        McapError: On a record longer than the file, or a chunk of unknown compression, of a
            declared size above :data:`MAX_CHUNK_BYTES`, or that does not decompress.
    """
    bounded: Any = _Bounded(stream, size)
    for record in StreamReader(bounded, emit_chunks=True, record_size_limit=size).records:
        if not isinstance(record, Chunk):
            yield record
            continue
        if record.compression not in ('', 'zstd', 'lz4'):
            raise McapError(f'a chunk uses the unknown compression {record.compression!r}')
        if record.uncompressed_size > MAX_CHUNK_BYTES:
            raise McapError(f'a chunk declares {record.uncompressed_size} bytes uncompressed '
                            f'(more than {MAX_CHUNK_BYTES}): corrupt')
        try:
            inner = breakup_chunk(record)
        except RuntimeError as err:  # lz4.frame reports undecodable frames so
            raise McapError(f'an lz4 chunk does not decompress ({err})') from err
        yield from inner


def _cause(err: BaseException) -> str:
    """The cause of a read error in words (mcap's EndOfFile carries no message)."""
    text = str(err).strip()
    if isinstance(err, EOFError | struct.error) or (isinstance(err, McapError) and not text):
        return 'the file ends inside a record'
    return f'{type(err).__name__}: {text}' if text else type(err).__name__


def iter_raw(mcap_path: Path, topics: set[str] | None = None,
             state: StreamState | None = None) -> Iterator[RawMessage]:
    """The raw messages of an MCAP file in file order, up to the last complete chunk.

    A file cut off or corrupt after its first channel ends the iteration (``state.error``
    says why) instead of raising.

    Args:
        mcap_path: The MCAP file.
        topics: Topics to yield (``None``: all).
        state: Filled in with the channels seen and how the file ended.

    Raises:
        BagError: If the file cannot be opened, is empty (0 bytes), or is not readable as MCAP
            up to its first channel; the message names the file and the cause.
    """
    state = state if state is not None else StreamState()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    count = 0
    try:
        size = mcap_path.stat().st_size
        stream = mcap_path.open('rb')
    except OSError as err:
        raise BagError(f'{mcap_path}: cannot read the file ({err.strerror or err})') from err
    if size == 0:
        stream.close()
        msg = (f'{mcap_path}: empty file (0 bytes), not an MCAP bag: the recorder stopped '
               'before writing anything?')
        raise BagError(msg)
    with stream:
        try:
            for record in _records(stream, size):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    state.topics.add(record.topic)
                elif isinstance(record, Message):
                    ch = channels.get(record.channel_id)
                    if ch is None or (topics is not None and ch.topic not in topics):
                        continue
                    schema = schemas.get(ch.schema_id)
                    count += 1
                    yield RawMessage(ch.topic, schema.name if schema is not None else '',
                                     record.log_time, bytes(record.data),
                                     ch.metadata.get('offered_qos_profiles'))
            state.complete = True
        except _MCAP_ERRORS as err:
            if count == 0 and not channels:
                msg = (f'{mcap_path}: not readable as MCAP ({_cause(err)}; '
                       f'{size} bytes, no channel before the error)')
                raise BagError(msg) from err
            state.error = _cause(err)
        except OSError as err:
            raise BagError(f'{mcap_path}: read error ({err.strerror or err})') from err


def _decode(msgtype: str, msg: Any) -> tuple[int, int, list[float], tuple[str, ...], str]:
    stamp, index, text = -1, -1, ''
    values: list[float] = []
    names: tuple[str, ...] = ()
    head = getattr(msg, 'header', None)
    if head is not None:
        stamp = head.stamp.sec * contract.NS + head.stamp.nanosec
        index = contract.parse_index(str(head.frame_id))
    if msgtype == 'sensor_msgs/msg/JointState':
        values, names = [float(v) for v in msg.position], tuple(msg.name)
    elif msgtype == 'sensor_msgs/msg/FluidPressure':
        values, names = [float(msg.fluid_pressure)], ('fluid_pressure',)
    elif msgtype == 'std_msgs/msg/Float64':
        values, names = [float(msg.data)], ('data',)
    elif msgtype == 'std_msgs/msg/String':
        text = str(msg.data)
    elif msgtype == 'diagnostic_msgs/msg/DiagnosticArray':
        values, names = [float(max((s.level for s in msg.status), default=0))], ('max_level',)
    return stamp, index, values, names, text


@dataclasses.dataclass
class _Rows:
    msgtype: str
    qos: str | None
    rows: list[tuple[int, int, int, list[float], str]] = dataclasses.field(default_factory=list)
    names: tuple[str, ...] = ()


def open_bag(path: str | Path, topics: list[str] | None = None) -> Bag:
    """Read every (or the named) topics of a bag, as far as it is intact.

    Raises:
        BagError: If ``path`` is not a bag, or holds no readable MCAP data at all.
    """
    mcap_path, meta = locate_mcap(path)
    problems: list[str] = []
    if meta is None:
        problems.append('no metadata.yaml: the bag was not finalised (recorder killed?); '
                        'read from the MCAP file directly')
    state = StreamState()
    data: dict[str, _Rows] = {}
    undecodable: set[str] = set()
    count = 0
    for raw in iter_raw(mcap_path, None if topics is None else set(topics), state):
        try:
            msg = TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)
        except (KeyError, TypesysError, SerdeError, ValueError, struct.error):
            undecodable.add(f'{raw.topic} ({raw.msgtype or "no schema"})')
            continue
        rows = data.get(raw.topic)
        if rows is None:
            rows = data[raw.topic] = _Rows(raw.msgtype, raw.qos)
        stamp, index, values, names, text = _decode(raw.msgtype, msg)
        log = raw.log_ns if raw.log_ns <= _INT64_MAX else -1  # MCAP's uint64, beyond year 2262
        rows.rows.append((log, stamp, index, values, text))
        if not rows.names:
            rows.names = names
        count += 1
    if state.error:
        problems.append(f'truncated: the MCAP file ends mid-record or is corrupt from there on '
                        f'({state.error}); read {count} messages up to the last complete chunk')
    if undecodable:
        problems.append(f'not decoded (unknown message types): {sorted(undecodable)}')
    series = {topic: _series(topic, rows) for topic, rows in data.items()}
    info = BagInfo(Path(path), mcap_path, meta is not None, state.complete, count,
                   tuple(problems))
    return Bag(series, info)


def _series(topic: str, rows: _Rows) -> TopicSeries:
    width = max((len(r[3]) for r in rows.rows), default=0)
    table = np.full((len(rows.rows), width), np.nan)
    for i, r in enumerate(rows.rows):
        table[i, :len(r[3])] = r[3]
    return TopicSeries(
        topic, rows.msgtype,
        np.array([r[0] for r in rows.rows], dtype=np.int64),
        np.array([r[1] for r in rows.rows], dtype=np.int64),
        np.array([r[2] for r in rows.rows], dtype=np.int64),
        table, rows.names, tuple(r[4] for r in rows.rows if r[4]), rows.qos)


def read_bag(path: str | Path, topics: list[str] | None = None) -> dict[str, TopicSeries]:
    """The topics of a bag (see :func:`open_bag` for what is tolerated)."""
    return open_bag(path, topics).series


@dataclasses.dataclass(frozen=True)
class Status:
    """One node's status as a bag's ``/diagnostics`` recorded it.

    Attributes:
        stamp_ns: The array's header stamp [ns].
        name: The status name (``barrel_ros/<node>``).
        level: 0 OK, 1 WARN, 2 ERROR, 3 STALE.
        message: The one-line message.
        values: Its key-values.
    """

    stamp_ns: int
    name: str
    level: int
    message: str
    values: dict[str, str]


def read_statuses(path: str | Path) -> list[Status]:
    """Every status recorded on ``/diagnostics`` in a bag, in file order.

    Raises:
        BagError: If the bag cannot be found or read (see :func:`iter_raw`).
    """
    mcap_path, _ = locate_mcap(path)
    out = []
    for raw in iter_raw(mcap_path, {contract.DIAGNOSTICS.name}):
        try:
            msg: Any = TYPESTORE.deserialize_cdr(raw.data, raw.msgtype)
        except (SerdeError, TypesysError, ValueError) as err:
            raise BagError(f'{mcap_path}: a /diagnostics message is unreadable ({err})') from err
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for s in msg.status:
            level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, 'little')
            out.append(Status(stamp, s.name, level, s.message,
                              {kv.key: kv.value for kv in s.values}))
    return out
