"""Read contract bags back into numpy arrays, one :class:`TopicSeries` per topic."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from rosbags.rosbag2 import Reader, ReaderError

from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.bag.errors import BagError
from barrel_ros.core import contract

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class TopicSeries:
    """All messages of one topic.

    Attributes:
        name: Topic name.
        msgtype: Message type.
        log_ns: Bag (receive) timestamps [ns].
        stamp_ns: Header stamps [ns] (−1 where the type has no header).
        index: Sample indices from ``header.frame_id`` (−1 where absent).
        values: One row per message: JointState ``position``, FluidPressure [Pa abs],
            Float64 ``data``; empty columns for other types.
        field_names: Column names of ``values`` (named vectors), else the type's field.
        texts: ``std_msgs/String`` payloads (empty for other types).
        qos: The offered QoS profiles recorded for the topic (YAML text or list).
    """

    name: str
    msgtype: str
    log_ns: IntArray
    stamp_ns: IntArray
    index: IntArray
    values: FloatArray
    field_names: tuple[str, ...]
    texts: tuple[str, ...]
    qos: Any

    def __len__(self) -> int:
        return int(self.log_ns.shape[0])

    def column(self, field: str) -> FloatArray:
        """The column of named entry ``field``.

        Raises:
            BagError: If the topic has no such entry.
        """
        if field not in self.field_names:
            raise BagError(f'{self.name} has no entry {field!r}; it has {list(self.field_names)}')
        return self.values[:, self.field_names.index(field)]


def _decode(msgtype: str, msg: Any) -> tuple[int, int, list[float], tuple[str, ...], str]:
    stamp, index, text = -1, -1, ''
    values: list[float] = []
    names: tuple[str, ...] = ()
    head = getattr(msg, 'header', None)
    if head is not None:
        stamp = head.stamp.sec * contract.NS + head.stamp.nanosec
        index = int(head.frame_id) if head.frame_id.isdigit() else -1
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


def read_bag(path: str | Path, topics: list[str] | None = None) -> dict[str, TopicSeries]:
    """Read every (or the named) topics of the rosbag2 directory ``path``.

    Raises:
        BagError: If ``path`` is not a readable rosbag2 bag.
    """
    path = Path(path)
    try:
        reader = Reader(path)
        reader.open()
    except ReaderError as err:
        raise BagError(f'{path}: not a readable rosbag2 bag ({err})') from err
    try:
        rows: dict[str, list[tuple[int, int, int, list[float], str]]] = {}
        names: dict[str, tuple[str, ...]] = {}
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
            stamp, index, values, fields, text = _decode(conn.msgtype, msg)
            rows.setdefault(conn.topic, []).append((log_ns, stamp, index, values, text))
            names.setdefault(conn.topic, fields)
        out = {}
        for conn in conns:
            data = rows.get(conn.topic, [])
            width = max((len(r[3]) for r in data), default=0)
            table = np.full((len(data), width), np.nan)
            for i, r in enumerate(data):
                table[i, :len(r[3])] = r[3]
            out[conn.topic] = TopicSeries(
                conn.topic, conn.msgtype,
                np.array([r[0] for r in data], dtype=np.int64),
                np.array([r[1] for r in data], dtype=np.int64),
                np.array([r[2] for r in data], dtype=np.int64),
                table, names.get(conn.topic, ()), tuple(r[4] for r in data if r[4]),
                getattr(conn.ext, 'offered_qos_profiles', None))
        return out
    finally:
        reader.close()
