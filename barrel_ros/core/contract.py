"""The suite's topic contract: names, message types, units, QoS, and how samples align.

One table, shared by the offline closed loop (which writes bags directly) and the ROS 2 nodes
(which publish and record the same topics), so both produce bags with exactly the same topics,
types and QoS. Message types are named here as strings; the core imports none of them.

**Alignment by sample.** Every stream that belongs to a 2 ms sample k carries a
``std_msgs/Header`` whose ``frame_id`` holds the sample index ``k`` as decimal text — the join
key — and whose ``stamp`` is the time of sample k as the plant stamped its encoder message
(``k·Ts`` exactly in lockstep and offline runs; the plant's clock in real time). Nodes
downstream copy that stamp into what they derive from the sample (estimate, controller state).
The reference depends only on k, so the trajectory publishes it ahead of its sample, stamped
with the sample's planned time: ``k·Ts`` exactly in lockstep and offline runs, in real time the
latest encoder stamp plus the samples in between × Ts (within the plant's jitter of the
encoder's own stamp). The valve command the hardware takes is a bare ``std_msgs/Float64``; its
stamped copy, with the stamp of the sample it was computed from, is the ``u`` entry of
``/barrel/controller/state``.

**Named vectors.** Streams with several scalars (reference and its derivatives, the estimate,
the controller's internals, the emulator's ground truth) are ``sensor_msgs/JointState`` used as
a stamped named vector: ``name[i]`` labels ``position[i]``, in the unit this table gives for it
(``velocity`` and ``effort`` stay empty). The encoder is a true joint state:
``name = ['barrel_elevation']``, ``position`` in rad.

**Live tuning** (:mod:`barrel_ros.core.control.tuning`) is recorded as what the node did, not
what was asked: when the controller (or observer) applies a change made with ``ros2 param
set``, it publishes ``/barrel/controller/tuning`` (``/barrel/observer/tuning``), a named vector
with the writable parameters as fields, stamped and indexed like sample k, the first sample
computed with the new values; an entry is the new value, or NaN where the change left it
alone. Refused changes publish nothing. The bag thus holds the index of every change, which
``analyze`` reports and the offline loop and ``replay_offline`` apply at the same sample. A run
without changes has no message on either topic.

**Pressures** are ``sensor_msgs/FluidPressure``: absolute Pa as the message defines (the core's
gauge pressure plus atmospheric), ``variance`` the sensor noise variance [Pa²].
"""

from __future__ import annotations

import dataclasses
from enum import Enum

#: Nanoseconds per second.
NS = 1_000_000_000


class Reliability(Enum):
    """QoS reliability."""

    RELIABLE = 'reliable'
    BEST_EFFORT = 'best_effort'


class Durability(Enum):
    """QoS durability."""

    VOLATILE = 'volatile'
    TRANSIENT_LOCAL = 'transient_local'


@dataclasses.dataclass(frozen=True)
class QosSpec:
    """A QoS profile (history is always KEEP_LAST with ``depth``)."""

    reliability: Reliability
    durability: Durability
    depth: int


#: The streams: the per-sample topics, where every sample must arrive (lockstep needs it) and
#: only the latest few matter, and the live-tuning events. In lockstep the nodes deepen their
#: per-sample publishers' history to :data:`LOCKSTEP_DEPTH` so that a recorder that falls
#: behind under load still receives every sample.
STREAM_QOS = QosSpec(Reliability.RELIABLE, Durability.VOLATILE, 10)
#: Publisher history depth of per-sample streams in lockstep mode [messages].
LOCKSTEP_DEPTH = 5000
#: Publisher history depth of per-sample streams in real time [messages]: 1 s at 500 Hz, so a
#: reliable reader that falls behind (the recorder at nice 10 on a loaded machine) is repaired
#: from it; 10 deep, the recorder lost up to 319 of 10 000 encoder samples beside two busy
#: loops. The control path's best-effort readers take only the newest, whatever it holds.
REALTIME_DEPTH = 500
#: Run configuration: latched, so a late-joining recorder still gets it.
LATCHED_QOS = QosSpec(Reliability.RELIABLE, Durability.TRANSIENT_LOCAL, 1)
#: /diagnostics, as diagnostic_updater publishes it.
DIAGNOSTICS_QOS = QosSpec(Reliability.RELIABLE, Durability.VOLATILE, 10)
#: /clock, as rclpy's time source subscribes to it.
CLOCK_QOS = QosSpec(Reliability.BEST_EFFORT, Durability.VOLATILE, 1)


@dataclasses.dataclass(frozen=True)
class Topic:
    """One topic of the contract.

    Attributes:
        name: Topic name.
        msgtype: ROS 2 message type, ``pkg/msg/Type``.
        qos: QoS profile (publishers and the recorder use it).
        publisher: Node that publishes it.
        description: What it carries.
        fields: For named vectors, ``(name, unit)`` of each entry in order.
        per_sample: One message per 2 ms sample, stamped with that sample's time.
        emulator_only: Published by the emulator only; the real rig has no such topic, and
            nothing downstream of the plant may depend on it.
        recorded: Part of the recorded bag.
    """

    name: str
    msgtype: str
    qos: QosSpec
    publisher: str
    description: str
    fields: tuple[tuple[str, str], ...] = ()
    per_sample: bool = True
    emulator_only: bool = False
    recorded: bool = True

    @property
    def field_names(self) -> list[str]:
        """The ``name`` list of a named vector."""
        return [name for name, _ in self.fields]


ENCODER = Topic(
    '/barrel/encoder', 'sensor_msgs/msg/JointState', STREAM_QOS, 'plant',
    '14-bit absolute encoder angle of the barrel (the rig publishes it)',
    fields=(('barrel_elevation', 'rad'),))
PRESSURE_A = Topic(
    '/barrel/pressure_a', 'sensor_msgs/msg/FluidPressure', STREAM_QOS, 'plant',
    'Valve port A (cap side, P1) pressure, absolute Pa')
PRESSURE_B = Topic(
    '/barrel/pressure_b', 'sensor_msgs/msg/FluidPressure', STREAM_QOS, 'plant',
    'Valve port B (rod side, P2) pressure, absolute Pa')
VALVE_COMMAND = Topic(
    '/barrel/valve_command', 'std_msgs/msg/Float64', STREAM_QOS, 'controller',
    'Servo-valve voltage [V], ±10 V; the plant (or the rig) holds it until the next one',
    per_sample=False)
REFERENCE = Topic(
    '/barrel/reference', 'sensor_msgs/msg/JointState', STREAM_QOS, 'trajectory',
    'Desired angle and its first three derivatives for the sample (published ahead of it, '
    'stamped with its planned time)',
    fields=(('xd', 'rad'), ('xd_dot', 'rad/s'), ('xd_ddot', 'rad/s^2'),
            ('xd_dddot', 'rad/s^3')))
ESTIMATE = Topic(
    '/barrel/estimate', 'sensor_msgs/msg/JointState', STREAM_QOS, 'observer',
    'Extended state observer output ξ̂1, ξ̂2, ξ̂3 and the disturbance estimate d̂ (NaN: the '
    'sample was invalid), then the sample it was computed from: the encoder angle and the '
    'gauge port pressures (the controller takes the sample from here)',
    fields=(('xi1', 'rad'), ('xi2', 'rad/s'), ('xi3', 'rad/s^2'), ('d_hat', 'rad/s^2'),
            ('theta_measured', 'rad'), ('p1', 'Pa'), ('p2', 'Pa')))
CONTROLLER_STATE = Topic(
    '/barrel/controller/state', 'sensor_msgs/msg/JointState', STREAM_QOS, 'controller',
    'Stamped command and controller internals: u [V], sliding variable s (NaN for PIVF), '
    'the integral of the error, 1.0 while the command saturates, and the tracking error '
    'θ − θd of the sample (its encoder angle minus its reference; NaN on a 0 V sample no law '
    'computed)',
    fields=(('u', 'V'), ('s', 'rad/s^2'), ('error_integral', 'rad*s'), ('saturated', '1'),
            ('tracking_error', 'rad')))
GROUND_TRUTH = Topic(
    '/barrel/ground_truth', 'sensor_msgs/msg/JointState', STREAM_QOS, 'plant',
    "The emulator's true state at the sample (emulator only)",
    fields=(('theta', 'rad'), ('omega', 'rad/s'), ('alpha', 'rad/s^2'),
            ('chamber_a', 'Pa'), ('chamber_b', 'Pa'), ('port_a', 'Pa'), ('port_b', 'Pa'),
            ('supply', 'Pa'), ('spool', '1'), ('u_applied', 'V'), ('disturbance', 'rad/s^2')),
    emulator_only=True)
CONTROLLER_TUNING = Topic(
    '/barrel/controller/tuning', 'sensor_msgs/msg/JointState', STREAM_QOS, 'controller',
    'A live change of the controller\'s gains or soft limits (ros2 param set), published when '
    'it applies: stamp and frame_id of the first sample computed with it; NaN = not changed',
    fields=(('smc.k0', '1/s^3'), ('smc.k1', '1/s^2'), ('smc.k2', '1/s'), ('smc.ks', '1/s'),
            ('smc.ksw', 'rad/s^3'), ('smc.epsilon', 'rad/s^2'), ('smc.phi10', 'rad/(s^3*V)'),
            ('smc.phi20', 'rad/(s^3*Pa)'), ('smc.cv', '1/s^2'), ('pivf.kp', 'V/rad'),
            ('pivf.ki', 'V/(rad*s)'), ('pivf.kv', 'V*s/rad'), ('safety.soft_min_angle', 'rad'),
            ('safety.soft_max_angle', 'rad')),
    per_sample=False)
OBSERVER_TUNING = Topic(
    '/barrel/observer/tuning', 'sensor_msgs/msg/JointState', STREAM_QOS, 'observer',
    'A live change of the observer\'s gains (ros2 param set), published when it applies: stamp '
    'and frame_id of the first sample estimated with it; NaN = not changed',
    fields=(('observer.omega0', 'rad/s'), ('observer.levant_gain', 'rad/s^3'),
            ('observer.h1', '1'), ('observer.h2', '1'), ('observer.h3', '1')),
    per_sample=False)
RUN_CONFIG = Topic(
    '/barrel/run_config', 'std_msgs/msg/String', LATCHED_QOS, 'trajectory',
    'The run configuration (controller, preset, trajectory, seed, versions) as JSON',
    per_sample=False)
DIAGNOSTICS = Topic(
    '/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DIAGNOSTICS_QOS, 'every node',
    'Health of each node (OK / WARN / ERROR / STALE), about 1 Hz', per_sample=False)
CLOCK = Topic(
    '/clock', 'rosgraph_msgs/msg/Clock', CLOCK_QOS, 'plant',
    'Simulated time in lockstep mode (emulator only)', per_sample=False, emulator_only=True,
    recorded=False)

#: Every topic of the suite, in the order bags list them.
TOPICS: tuple[Topic, ...] = (ENCODER, PRESSURE_A, PRESSURE_B, VALVE_COMMAND, REFERENCE,
                             ESTIMATE, CONTROLLER_STATE, GROUND_TRUTH, CONTROLLER_TUNING,
                             OBSERVER_TUNING, RUN_CONFIG, DIAGNOSTICS, CLOCK)
#: The topics a recorded bag holds.
RECORDED: tuple[Topic, ...] = tuple(t for t in TOPICS if t.recorded)
#: Topics the real rig publishes or takes (what a HIL bag can contain from the hardware side).
RIG_TOPICS: tuple[Topic, ...] = (ENCODER, PRESSURE_A, PRESSURE_B, VALVE_COMMAND)


def topic(name: str) -> Topic:
    """Look up a topic of the contract by name.

    Raises:
        KeyError: With the known names, if ``name`` is not in the contract.
    """
    for t in TOPICS:
        if t.name == name:
            return t
    msg = f'{name!r} is not in the topic contract; known topics: {[t.name for t in TOPICS]}'
    raise KeyError(msg)


#: Longest sample index text accepted in ``header.frame_id`` [digits]: 10¹² samples is 63 years
#: at 500 Hz, so anything longer is not a sample index.
MAX_INDEX_DIGITS = 12
#: What :func:`parse_index` returns for a ``frame_id`` that is not a sample index.
NO_INDEX = -1


def parse_index(frame_id: str) -> int:
    """The sample index k in a ``header.frame_id``: the one place indices are parsed.

    A sample index is 1 to :data:`MAX_INDEX_DIGITS` plain ASCII digits (``'0'`` … ``'9'``).
    Anything else — empty, signed, spaced, non-ASCII digits such as ``'²'`` or ``'٣'`` (which
    ``str.isdigit`` accepts and ``int`` may refuse or read), or longer — is not an index.

    Returns:
        k ≥ 0, or :data:`NO_INDEX` (−1) for a malformed ``frame_id``; never raises.
    """
    if 0 < len(frame_id) <= MAX_INDEX_DIGITS and frame_id.isascii() and frame_id.isdigit():
        return int(frame_id)
    return NO_INDEX


def stamp_ns(index: int, sample_period: float) -> int:
    """Exact stamp [ns] of sample ``index`` in lockstep/offline runs (k·Ts, integer ns)."""
    return index * round(sample_period * NS)


def markdown_table() -> str:
    """The contract as a Markdown table (for the README)."""
    rows = ['| topic | type | publisher | QoS | per sample | content |',
            '|---|---|---|---|---|---|']
    for t in TOPICS:
        qos = f'{t.qos.reliability.value}, {t.qos.durability.value}, depth {t.qos.depth}'
        content = t.description
        if t.fields:
            content += ': ' + ', '.join(f'`{n}` [{u}]' for n, u in t.fields)
        if t.emulator_only:
            content += ' *(emulator only)*'
        rows.append(f'| `{t.name}` | `{t.msgtype}` | {t.publisher} | {qos} | '
                    f'{"yes" if t.per_sample else "no"} | {content} |')
    return '\n'.join(rows)
