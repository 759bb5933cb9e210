"""Encode core records as the contract's messages (rosbags typestore, CDR bytes).

Per-sample messages carry ``header.stamp`` = the sample's stamp and ``header.frame_id`` = the
sample index as text (see :mod:`barrel_ros.core.contract`). Pressures become absolute Pa.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from barrel_ros.core import contract

if TYPE_CHECKING:  # the loop (and its compiled plant) only for the annotation
    from barrel_ros.core.loop import SampleRecord

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types
_Time = _T['builtin_interfaces/msg/Time']
_Header = _T['std_msgs/msg/Header']
_JointState = _T['sensor_msgs/msg/JointState']
_FluidPressure = _T['sensor_msgs/msg/FluidPressure']
_Float64 = _T['std_msgs/msg/Float64']
_String = _T['std_msgs/msg/String']
_DiagnosticArray = _T['diagnostic_msgs/msg/DiagnosticArray']
_DiagnosticStatus = _T['diagnostic_msgs/msg/DiagnosticStatus']
_KeyValue = _T['diagnostic_msgs/msg/KeyValue']
_EMPTY = np.zeros(0, dtype=np.float64)


def header(stamp_ns: int, index: int | None) -> Any:
    """A ``std_msgs/Header`` at ``stamp_ns`` whose frame_id is the sample index (or empty)."""
    return _Header(stamp=_Time(sec=stamp_ns // contract.NS, nanosec=stamp_ns % contract.NS),
                   frame_id='' if index is None else str(index))


def named_vector(stamp_ns: int, index: int, topic: contract.Topic,
                 values: tuple[float, ...]) -> memoryview:
    """CDR bytes of a contract named vector (JointState with ``name`` and ``position``)."""
    msg = _JointState(header=header(stamp_ns, index), name=topic.field_names,
                      position=np.asarray(values, dtype=np.float64), velocity=_EMPTY,
                      effort=_EMPTY)
    return TYPESTORE.serialize_cdr(msg, topic.msgtype)


def fluid_pressure(stamp_ns: int, index: int, absolute: float, variance: float) -> memoryview:
    """CDR bytes of a ``sensor_msgs/FluidPressure`` [Pa absolute, Pa²]."""
    msg = _FluidPressure(header=header(stamp_ns, index), fluid_pressure=absolute,
                         variance=variance)
    return TYPESTORE.serialize_cdr(msg, 'sensor_msgs/msg/FluidPressure')


def float64(value: float) -> memoryview:
    """CDR bytes of a ``std_msgs/Float64``."""
    return TYPESTORE.serialize_cdr(_Float64(data=value), 'std_msgs/msg/Float64')


def string(text: str) -> memoryview:
    """CDR bytes of a ``std_msgs/String``."""
    return TYPESTORE.serialize_cdr(_String(data=text), 'std_msgs/msg/String')


def diagnostics(stamp_ns: int, statuses: list[tuple[int, str, str, dict[str, str]]]) -> memoryview:
    """CDR bytes of a ``diagnostic_msgs/DiagnosticArray``: (level, name, message, values)."""
    status = [
        _DiagnosticStatus(level=level, name=name, message=message, hardware_id='barrel_ros',
                          values=[_KeyValue(key=k, value=v) for k, v in values.items()])
        for level, name, message, values in statuses]
    msg = _DiagnosticArray(header=header(stamp_ns, None), status=status)
    return TYPESTORE.serialize_cdr(msg, 'diagnostic_msgs/msg/DiagnosticArray')


def encode_sample(record: SampleRecord, stamp_ns: int, *, atmospheric: float,
                  pressure_variance: float) -> list[tuple[contract.Topic, memoryview]]:
    """All per-sample messages of ``record``, in the order the suite publishes them."""
    k = record.measurement.index
    m, t, r, e, c = (record.measurement, record.truth, record.reference, record.estimate,
                     record.control)
    return [
        (contract.ENCODER, named_vector(stamp_ns, k, contract.ENCODER, (m.angle,))),
        (contract.PRESSURE_A, fluid_pressure(stamp_ns, k, m.pressure_a + atmospheric,
                                             pressure_variance)),
        (contract.PRESSURE_B, fluid_pressure(stamp_ns, k, m.pressure_b + atmospheric,
                                             pressure_variance)),
        (contract.GROUND_TRUTH, named_vector(stamp_ns, k, contract.GROUND_TRUTH, (
            t.angle, t.velocity, t.acceleration, t.chamber_a, t.chamber_b, t.port_a,
            t.port_b, t.supply, t.spool, t.command, t.disturbance))),
        (contract.REFERENCE, named_vector(stamp_ns, k, contract.REFERENCE, (
            r.position, r.velocity, r.acceleration, r.jerk))),
        (contract.ESTIMATE, named_vector(stamp_ns, k, contract.ESTIMATE, (
            e.position, e.velocity, e.acceleration, e.disturbance, m.angle, m.pressure_a,
            m.pressure_b))),
        (contract.CONTROLLER_STATE, named_vector(stamp_ns, k, contract.CONTROLLER_STATE, (
            c.u, c.s, c.integral, 1.0 if c.saturated else 0.0, c.tracking_error))),
        (contract.VALVE_COMMAND, float64(c.u)),
    ]

