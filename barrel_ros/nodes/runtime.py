"""What every node of the suite shares: parameters, the spin loop, shutdown and diagnostics.

**Parameters.** :func:`declare_section` declares one ROS parameter per field of a spec'd core
dataclass (:func:`barrel_ros.core.config.spec`) with a ``ParameterDescriptor`` carrying the
description, SI unit and range, so ``ros2 param describe`` shows them and rclpy rejects
out-of-range values. A value out of range in a ``--params-file`` raises at declaration; it is
turned into a :class:`StartupError` naming the key and the range, and the node exits with
:data:`EXIT_CONFIG` before it publishes anything.

**Spin loop and shutdown.** :func:`run` owns the process: it initialises rclpy *without* its
signal handlers and installs its own for SIGINT/SIGTERM, which only set a flag. The loop hands
the EventsExecutor slices of time (:func:`spin_slice`: ``spin_once`` calls until the slice,
bounded by ``poll`` and by the node's next :attr:`SuiteNode.deadline`, is over or a callback
woke the loop with :meth:`SuiteNode.wake_loop`). Not ``spin_until_future_complete``, which
would run a slice's callbacks back to back in C++: in rclpy 7.1.6 every call of it leaks 32
bytes (the done-callback it creates is a pybind11 function whose record object pybind11 < 3.0.3
never frees), 55 MB an hour at the plant's 500 slices a second; ``spin_once`` creates none, and
costs less per slice but a return to Python per callback (issue 9). ``spin()`` stalls in this
rclpy (see ``ros2_conventions.md``). Periodic work that must be on time —
the plant's 2 ms tick, the controller's staleness check — is a *deadline* the loop keeps
(:meth:`SuiteNode.on_deadline`) rather than an rclpy timer, whose extra timer thread costs a
thread wake-up per period. When the loop ends, the node's :meth:`SuiteNode.on_shutdown` runs
while the context is still valid (the controller publishes a last 0 V, the recorder finalises
its bag), and only then is the node destroyed and rclpy shut down. No spin thread.
"""

from __future__ import annotations

import dataclasses
import difflib
import gc
import math
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.utilities import ok, try_shutdown

from barrel_ros.core import contract
from barrel_ros.core.config import iter_params
from barrel_ros.core.errors import BarrelError
from barrel_ros.nodes.conversions import qos_profile

#: Exit status of a clean run (finished, or stopped by SIGINT/SIGTERM).
EXIT_OK = 0
#: Exit status of a run-time failure (lockstep timeout, lost stream, bag error).
EXIT_FAILURE = 1
#: Exit status of a configuration error found at start-up (parameter out of range, bad file).
EXIT_CONFIG = 2

#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus), as plain ints for the core-free helpers.
OK = 0
WARN = 1
ERROR = 2
STALE = 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}

#: The sample-triggered nodes and the plant's startup handshake depend on these names.
HARDWARE_ID = 'barrel_ros'
#: Shortest interval between two fault reports published at the same ERROR level [s].
FAULT_REPORT_PERIOD = 0.05
#: How often every node looks for a second node of the suite's names on its domain [s].
GRAPH_CHECK_PERIOD = 0.5
#: Topics of the control path written by one suite node only: a second writer on any of them
#: (a second observer, trajectory or controller, a stray publisher) stops the run. The sensor
#: topics are not among them: the rig's driver is not ours, and its faults are the guards' job.
EXCLUSIVE_TOPICS = (contract.ESTIMATE, contract.REFERENCE, contract.VALVE_COMMAND,
                    contract.CONTROLLER_STATE)


class StartupError(Exception):
    """The node cannot start; the message says which parameter or resource and how to fix it.

    Attributes:
        exit_code: Process exit status to use.
    """

    def __init__(self, message: str, exit_code: int = EXIT_CONFIG) -> None:
        super().__init__(message)
        self.exit_code = exit_code


class RunError(Exception):
    """The run failed while running (raised from callbacks, reported, non-zero exit)."""


# ---------------------------------------------------------------------------- parameters
def _override_text(node: Node, name: str) -> str:
    """What a parameter file or ``-p`` gave for ``name``: its type and value, for messages."""
    override = node._parameter_overrides.get(name)
    if override is None:
        return 'no value'
    kind = override.type_.name.lower().replace('_', ' ')
    return f'{kind} {override.value!r}'


def _suite_keys() -> frozenset[str]:
    """Every parameter key of the suite: the installed ``config/suite.yaml``, flattened."""
    from ament_index_python.packages import (  # noqa: PLC0415
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        path = Path(get_package_share_directory('barrel_ros')) / 'config' / 'suite.yaml'
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (PackageNotFoundError, OSError, yaml.YAMLError):
        return frozenset()

    def flat(mapping: dict[str, Any], prefix: str = '') -> Iterator[str]:
        for key, value in mapping.items():
            if isinstance(value, dict):
                yield from flat(value, f'{prefix}{key}.')
            else:
                yield f'{prefix}{key}'

    keys: set[str] = set()
    for section in data.values():
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            keys.update(flat(section['ros__parameters']))
    return frozenset(keys)


#: Keys rclpy or barrel_launch set for every node, beyond config/suite.yaml.
_RUNTIME_KEYS = frozenset({'use_sim_time', 'bag', 'start_type_description_service'})


def check_overrides(node: Node) -> None:
    """Refuse a parameter given to this node that no node of the suite knows (a typo).

    A key this node did not declare may belong to another node (``/**`` keys reach every
    node); one that no node of the suite declares (config/suite.yaml lists them all) is an
    error naming it and the closest known key.

    Raises:
        StartupError: Naming the unknown key.
    """
    declared = set(node._parameters)
    unknown = sorted(k for k in node._parameter_overrides
                     if k not in declared)
    if not unknown:
        return
    known = _suite_keys() | _RUNTIME_KEYS | declared
    for key in unknown:
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            msg = (f'{node.get_name()}: unknown parameter {key!r}{hint}: no node of barrel_ros '
                   'declares it; fix the key in the params file or on the command line '
                   '(config/suite.yaml lists every parameter)')
            raise StartupError(msg)


def _range_text(low: float, high: float, unit: str) -> str:
    return f'[{low:g}, {high:g}] {unit}'


def declare_number(node: Node, name: str, default: float | int, unit: str,
                   valid: tuple[float, float], description: str, *,
                   integer: bool = False, read_only: bool = True) -> Any:
    """Declare one numeric parameter with a descriptor (description, unit, range) and read it.

    Args:
        node: The node.
        name: Parameter name (dots for sections, ``ptp.target``).
        default: Default value (SI ``unit``).
        unit: SI unit, appended to the description.
        valid: Inclusive range.
        description: One line.
        integer: Integer parameter (``IntegerRange``) instead of double.
        read_only: Refuse changes after start-up (the core objects are built once).

    Returns:
        The value (int or float).

    Raises:
        StartupError: If the value given (params file or command line) is out of range or of
            the wrong type, naming the key, the range and the unit.
    """
    low, high = valid
    desc = ParameterDescriptor(description=f'{description} [{unit}], range '
                                           f'{_range_text(low, high, unit)}',
                               read_only=read_only)
    if integer:
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        value: Any = int(default)
    else:
        desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                        to_value=float(high), step=0.0)]
        value = float(default)
    try:
        param = node.declare_parameter(name, value, desc)
    except InvalidParameterValueException as err:
        msg = (f'{node.get_name()}: parameter {name!r} is out of range: allowed '
               f'{_range_text(low, high, unit)} ({description}); fix it in the params file or '
               f'on the command line ({err})')
        raise StartupError(msg) from err
    except InvalidParameterTypeException as err:
        given = _override_text(node, name)
        kind = 'an integer' if integer else (
            'a floating-point number (write 6.0, not 6)' if given.startswith('integer')
            else 'a floating-point number')
        msg = f'{node.get_name()}: parameter {name!r} must be {kind} in {unit}, got {given}'
        raise StartupError(msg) from err
    got = param.value
    if not integer and not math.isfinite(got):
        msg = f'{node.get_name()}: parameter {name!r} must be finite, got {got}'
        raise StartupError(msg)
    return got


def declare_vector(node: Node, name: str, default: Sequence[float], unit: str,
                   valid: tuple[float, float], description: str) -> tuple[float, ...]:
    """Declare a double-array parameter; every element must lie in ``valid``.

    Raises:
        StartupError: If an element is out of range or not a number.
    """
    low, high = valid
    desc = ParameterDescriptor(
        description=f'{description} [{unit}] per element, range {_range_text(low, high, unit)}',
        read_only=True)
    try:
        param = node.declare_parameter(name, [float(v) for v in default], desc)
    except (InvalidParameterValueException, InvalidParameterTypeException) as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a list of numbers in {unit} ({err})'
        raise StartupError(msg) from err
    values = tuple(float(v) for v in param.value)
    for i, v in enumerate(values):
        if not (math.isfinite(v) and low <= v <= high):
            msg = (f'{node.get_name()}: parameter {name}[{i}] = {v:g} is out of range: allowed '
                   f'{_range_text(low, high, unit)} ({description})')
            raise StartupError(msg)
    return values


def declare_string(node: Node, name: str, default: str, description: str, *,
                   choices: Sequence[str] | None = None, read_only: bool = True) -> str:
    """Declare a string parameter (optionally one of ``choices``) and read it.

    Raises:
        StartupError: If the value is not a string or not one of ``choices``.
    """
    extra = f'one of {list(choices)}' if choices else ''
    desc = ParameterDescriptor(description=description, additional_constraints=extra,
                               read_only=read_only)
    try:
        value = node.declare_parameter(name, default, desc).value
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a string ({err})'
        raise StartupError(msg) from err
    if choices is not None and value not in choices:
        msg = (f'{node.get_name()}: parameter {name!r} is {value!r}; allowed values: '
               f'{list(choices)}')
        raise StartupError(msg)
    return str(value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a boolean parameter and read it.

    Raises:
        StartupError: If the value is not a boolean.
    """
    desc = ParameterDescriptor(description=description, read_only=True)
    try:
        return bool(node.declare_parameter(name, default, desc).value)
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be true or false ({err})'
        raise StartupError(msg) from err


def declare_string_list(node: Node, name: str, default: Sequence[str],
                        description: str) -> list[str]:
    """Declare a string-array parameter and read it (an empty list is allowed).

    Raises:
        StartupError: If the value is not a list of strings.
    """
    desc = ParameterDescriptor(description=description, read_only=True)
    try:
        param = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc) if not default \
            else node.declare_parameter(name, list(default), desc)
        value = param.value
    except ParameterUninitializedException:
        return []
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a list of strings ({err})'
        raise StartupError(msg) from err
    return [str(v) for v in (value or [])]


def declare_section(node: Node, cls: type, prefix: str = '') -> dict[str, Any]:
    """Declare every spec'd field of the core dataclass ``cls`` as ``<prefix>.<field>``.

    Returns:
        ``{field: value}`` in SI units (tuples for vector fields), ready for
        :func:`barrel_ros.core.config.build_section`.

    Raises:
        StartupError: On any out-of-range or mistyped value, naming the key and range.
    """
    out: dict[str, Any] = {}
    for name, info, default in iter_params(cls):
        key = f'{prefix}.{name}' if prefix else name
        if isinstance(default, tuple):
            out[name] = declare_vector(node, key, default, info.unit, (info.low, info.high),
                                       info.description)
        else:
            out[name] = declare_number(node, key, default, info.unit, (info.low, info.high),
                                       info.description, integer=info.integer)
    return out


def section_values(instance: object) -> dict[str, Any]:
    """The field values of a spec'd dataclass instance (for building a section from it)."""
    return {f.name: getattr(instance, f.name) for f in dataclasses.fields(instance)}  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- diagnostics
class Diagnostics:
    """One node's ``DiagnosticStatus`` on ``/diagnostics`` (about 1 Hz, and on every change).

    Args:
        node: The node (publishes with its clock: sim time in lockstep).
        name: Status name, ``barrel_ros/<node>``.
        period: Publication period [s] on the node's clock.
    """

    def __init__(self, node: Node, name: str, period: float = 1.0) -> None:
        self._node = node
        self.name = name
        self.level = OK
        self.message = 'starting'
        self.values: dict[str, str] = {}
        self._last_fault = -math.inf
        #: Start-up link status ('yes' or what is pending), published as the ``ready`` value.
        self.ready = ''
        #: Called before each publication to refresh :attr:`values` (counters).
        self.refresh: Callable[[], None] | None = None
        self._pub = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS.name,
                                          qos_profile(contract.DIAGNOSTICS.qos))
        self._timer = node.create_timer(period, self.publish)

    def set(self, level: int, message: str, *, publish_now: bool = False) -> None:
        """Set the level and message; publish at once if the level changed (or if asked)."""
        changed = level != self.level
        # (rclpy refuses one call site logging at different severities: one line per level)
        if changed and level >= ERROR:
            self._node.get_logger().error(f'ERROR: {message}')
        elif changed and level == WARN:
            self._node.get_logger().warning(f'WARN: {message}')
        elif changed and self.level >= WARN:
            self._node.get_logger().info(f'back to {LEVEL_NAMES.get(level, level)}: {message}')
        self.level = level
        self.message = message
        if changed or publish_now:
            self.publish()

    def fault(self, message: str) -> None:
        """A new fault (ERROR): seen at once even if the level is ERROR already.

        A fault that follows another while still at ERROR (a NaN sample during a recovery)
        would otherwise only change the message until the next periodic publication; its line
        is logged and published at once, at most every :data:`FAULT_REPORT_PERIOD` seconds
        (a sustained fault, every sample, must not flood /diagnostics and the log).
        """
        if self.level >= ERROR and message != self.message:
            now = time.monotonic()
            self.message = message
            if now - self._last_fault >= FAULT_REPORT_PERIOD:
                self._last_fault = now
                self._node.get_logger().error(f'ERROR: {message}')
                self.publish()
            return
        self._last_fault = time.monotonic()
        self.set(ERROR, message)

    def publish(self) -> None:
        """Publish the current status."""
        if self.refresh is not None:
            self.refresh()
        values = [KeyValue(key=k, value=v) for k, v in self.values.items()]
        if self.ready:
            values.append(KeyValue(key='ready', value=self.ready))
        status = DiagnosticStatus(level=bytes([self.level]), name=self.name,
                                  message=self.message, hardware_id=HARDWARE_ID,
                                  values=values)
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


# ---------------------------------------------------------------------------- node base
#: Which nodes subscribe to each per-sample topic (the suite's wiring), for the start-up check.
SUBSCRIBERS: dict[str, frozenset[str]] = {
    contract.ENCODER.name: frozenset({'trajectory', 'observer', 'recorder'}),
    contract.PRESSURE_A.name: frozenset({'observer', 'recorder'}),
    contract.PRESSURE_B.name: frozenset({'observer', 'recorder'}),
    contract.GROUND_TRUTH.name: frozenset({'recorder'}),
    contract.REFERENCE.name: frozenset({'controller', 'recorder'}),
    contract.ESTIMATE.name: frozenset({'controller', 'recorder'}),
    contract.VALVE_COMMAND.name: frozenset({'plant', 'recorder'}),
    contract.CONTROLLER_STATE.name: frozenset({'recorder'}),
    contract.RUN_CONFIG.name: frozenset({'plant', 'recorder'}),
}
#: Which node publishes each topic in this suite (the run config comes from the trajectory).
PUBLISHER: dict[str, str] = {**{t.name: t.publisher for t in contract.TOPICS},
                             contract.RUN_CONFIG.name: 'trajectory'}


class SuiteNode(Node):
    """Base of every node: start-up link check, finish flag, shutdown hook.

    **Start-up links.** With the ``suite_nodes`` parameter (the nodes of this run), a node is
    *ready* once each of its publishers has matched every subscriber the suite's wiring
    (:data:`SUBSCRIBERS`) expects among those nodes, and each of its subscriptions has matched
    the expected publisher; it reports ``ready: yes`` (or what is pending) on /diagnostics
    (steady clock) until its first sample. The plant starts only when every node
    is ready, so sample 0 reaches every node over links that are up in both directions.
    (The status is checked every 0.1 s and published on every change and every 0.5 s.)

    **Finishing.** A callback that ends the run sets :meth:`finish` (exit status and reason);
    the spin loop then stops, calls :meth:`on_shutdown` and exits with that status.
    """

    exit_code: int | None = None
    exit_reason: str = ''
    running: bool = False
    ready: bool = False
    #: Steady-clock time [s, ``time.monotonic``] at which the spin loop calls
    #: :meth:`on_deadline` (``None``: no deadline).
    deadline: float | None = None
    #: :func:`spin_slice` is spinning (in the thread :attr:`_spin_thread`); :meth:`wake_loop`
    #: then sets :attr:`_woken`.
    _spinning: bool = False
    _spin_thread: int = 0
    _woken: bool = False
    _polled: tuple[Subscription, ...] = ()
    #: Nodes whose start-up readiness :meth:`peers_pending` waits for (:meth:`watch_peers`).
    peers: frozenset[str] = frozenset()

    @property
    def subscriptions(self) -> Iterator[Subscription]:
        """The subscriptions the executor dispatches: every one but the polled ones."""
        polled = self._polled
        for sub in super().subscriptions:
            if not any(sub is p for p in polled):
                yield sub

    def create_polled_subscription(self, msg_type: type, topic: str,
                                   qos: Any) -> Subscription:
        """A raw subscription that no executor dispatches: read it with :func:`take_all`.

        DDS still receives and queues its messages (up to the QoS depth), but no message wakes
        the node: a node that samples a stream at its own pace (the plant's tick, the recorder's
        batches) saves a thread wake-up per message.
        """
        sub = self.create_subscription(msg_type, topic, _no_callback, qos, raw=True)
        self._polled = (*self._polled, sub)
        return sub

    def setup_links(self, diag: Diagnostics, pubs: Sequence[tuple[contract.Topic, Any]],
                    subs: Sequence[tuple[contract.Topic, Any]]) -> None:
        """Declare ``suite_nodes`` and start reporting readiness of ``pubs``/``subs``."""
        self.suite_nodes = frozenset(declare_string_list(
            self, 'suite_nodes', [],
            'Nodes of this run; start-up waits until the links among them are matched '
            '(empty: no start-up check)'))
        self._diag = diag
        self._pubs = list(pubs)
        self._subs = list(subs)
        from rclpy.clock import Clock  # noqa: PLC0415
        from rclpy.clock_type import ClockType  # noqa: PLC0415

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ready_timer = self.create_timer(0.1, self._report_ready, clock=steady)

    def domain_id(self) -> int:
        """The ROS domain this node is on."""
        return int(self.context.get_domain_id())

    def check_graph(self) -> None:
        """Stop the run if a second node of this suite's names is on the domain (runs mixing).

        Two runs on one domain would exchange samples and commands: a node that sees another
        node with its own name, or with the name of one of ``suite_nodes``, fails safe and
        stops with an error naming the domain.
        """
        for topic in EXCLUSIVE_TOPICS:
            writers = self.count_publishers(topic.name)
            if writers > 1 and self.exit_code is None:
                reason = (f'{writers} writers on {topic.name} on ROS_DOMAIN_ID '
                          f'{self.domain_id()} (one {topic.publisher} only): a second '
                          f'{topic.publisher} or a stray publisher would mix its messages into '
                          'this run; stop it or use another domain')
                self.fail_safe(reason)
                self._diag.set(ERROR, reason)
                self.finish(EXIT_FAILURE, reason)
                return
        watched = self.suite_nodes | {self.get_name()}
        counts: dict[str, int] = {}
        for name, _ns in self.get_node_names_and_namespaces():
            if name in watched:
                counts[name] = counts.get(name, 0) + 1
        twice = sorted(n for n, c in counts.items() if c > 1)
        if twice and self.exit_code is None:
            reason = (f'a second {twice[0]!r} node is on ROS_DOMAIN_ID {self.domain_id()}: two '
                      'runs on one domain would mix their samples and commands; stop the other '
                      'run or use another domain (barrel_launch picks a free one)')
            self.fail_safe(reason)
            self._diag.set(ERROR, reason)
            self.finish(EXIT_FAILURE, reason)

    def links_pending(self) -> str:
        """'' when every expected link is matched, else what is missing."""
        nodes = self.suite_nodes
        for topic, pub in self._pubs:
            want = len(SUBSCRIBERS.get(topic.name, frozenset()) & nodes)
            have = pub.get_subscription_count()
            if have < want:
                return f'{topic.name}: {have}/{want} subscribers matched'
        for topic, sub in self._subs:
            want = 1 if PUBLISHER.get(topic.name) in nodes else 0
            have = sub.get_publisher_count()
            if have < want:
                return f'{topic.name}: {have}/{want} publishers matched'
        return ''

    def _report_ready(self) -> None:
        if self.running:
            self._ready_timer.cancel()
            return
        pending = self.links_pending()
        self.ready = not pending
        state = 'yes' if self.ready else f'no: {pending}'
        self._ready_ticks = getattr(self, '_ready_ticks', 0) + 1
        if state != self._diag.ready or self._ready_ticks % 5 == 0:
            self._diag.ready = state
            self._diag.publish()

    def watch_peers(self, peers: Iterable[str]) -> None:
        """Follow the ``ready`` status that ``peers`` report on /diagnostics (start-up only)."""
        self.peers = frozenset(peers)
        self.peers_ready: dict[str, str] = {}
        self._sub_peers = self.create_subscription(
            DiagnosticArray, contract.DIAGNOSTICS.name, self._on_peer_status,
            qos_profile(contract.DIAGNOSTICS.qos))

    def _on_peer_status(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            for kv in status.values:
                if kv.key == 'ready':
                    self.peers_ready[status.name.removeprefix(f'{HARDWARE_ID}/')] = kv.value

    def peers_pending(self) -> str:
        """'' once every watched peer reported its links matched, else the first one waited for."""
        for name in sorted(self.peers - {self.get_name()}):
            state = self.peers_ready.get(name)
            if state != 'yes':
                return f'node {name!r} ({state or "not heard from"})'
        return ''

    def stop_watching_peers(self) -> None:
        """Drop the /diagnostics subscription: the run's status traffic need not reach us."""
        self.destroy_subscription(self._sub_peers)

    def finish(self, code: int, reason: str) -> None:
        """Ask the spin loop to stop after this callback with exit status ``code``."""
        if self.exit_code is None:
            self.exit_code = code
            self.exit_reason = reason
        self.wake_loop()

    def wake_loop(self) -> None:
        """End the current spin slice early (a new :attr:`deadline`, or finishing).

        From a callback the slice ends when the callback returns. From another thread a no-op
        task is queued, which ends the executor's wait at once (``spin_once`` returns after any
        task or callback). Outside a slice (in :meth:`on_deadline`) there is nothing to end: the
        loop looks at the deadline and the exit status before it spins again.
        """
        if not self._spinning:
            return
        self._woken = True
        if threading.get_ident() != self._spin_thread:
            executor = self.executor
            if executor is not None:
                executor.create_task(_no_task)

    def on_deadline(self, now: float) -> None:
        """Called by the spin loop once ``time.monotonic()`` reached :attr:`deadline`.

        Set the next :attr:`deadline` (or ``None``) here.

        Args:
            now: The steady-clock time of the call [s].
        """
        self.deadline = None

    def on_shutdown(self) -> None:
        """Called once, with the context still valid, before the node is destroyed."""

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

    def flush_publishers(self, timeout: float = 3.0) -> None:
        """Wait (bounded) until every reliable reader acknowledged what this node published.

        So the last samples of a run reach the recorder before the node goes away.
        """
        from rclpy.duration import Duration  # noqa: PLC0415

        deadline = time.monotonic() + timeout
        for _, pub in getattr(self, '_pubs', []):
            left = deadline - time.monotonic()
            if left <= 0.0 or not pub.wait_for_all_acked(Duration(seconds=left)):
                self.get_logger().warning(f'{pub.topic_name}: not every subscriber '
                                          'acknowledged the last messages')

    def drain(self, executor: Any) -> None:
        """Called after a stop request, before :meth:`on_shutdown`.

        The recorder empties its queues here.
        """


def _no_callback(_data: bytes) -> None:
    """The callback of a polled subscription (never dispatched)."""


def _no_task() -> None:
    """A task that does nothing: queued by :meth:`SuiteNode.wake_loop` to end a slice."""


def take_all(sub: Subscription) -> list[tuple[bytes, dict[str, Any]]]:
    """Every message queued on a polled raw subscription, oldest first.

    Returns:
        ``(cdr_bytes, info)`` pairs; ``info['received_timestamp']`` is when DDS received the
        message [ns, system clock].
    """
    out: list[tuple[bytes, dict[str, Any]]] = []
    # the take an executor does (rclpy.executors.Executor._take_subscription), without a wake
    with sub.handle:
        take = sub.handle.take_message
        msg_type = sub.msg_type
        while (got := take(msg_type, True)) is not None:
            out.append(got)
    return out


class StopSignals:
    """SIGINT/SIGTERM/SIGHUP, acted on by a thread of their own, not after the loop's slice.

    Python runs its signal handlers only between bytecodes of the main thread, which can be
    blocked in the executor's C++ wait for a whole spin slice. So the C-level handler's wake-up
    byte (:func:`signal.set_wakeup_fd`, written at once by whichever thread the kernel
    delivered the signal to) is read by a daemon thread, which records the signal, calls
    :meth:`SuiteNode.on_stop_signal` (the controller publishes 0 V there, within a sample
    period of the signal) and ends the current spin slice. The Python-level handler only
    records the signal, in case the thread has not.
    """

    #: The signals that stop a node (SIGHUP: the terminal or the launch script went away).
    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self) -> None:
        self.received: list[str] = []
        self.node: SuiteNode | None = None
        #: The parent process at start-up: if it goes away (the launch script was killed) the
        #: node is orphaned, and stops failing safe rather than run unsupervised.
        self.parent = os.getppid()
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        for signum in self.SIGNALS:
            signal.signal(signum, self._handler)
        signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        self._thread = threading.Thread(target=self._wait, args=(read_fd,),
                                        name='stop-signals', daemon=True)
        self._thread.start()

    def _handler(self, signum: int, _frame: object) -> None:
        if not self.received:
            self.received.append(signal.Signals(signum).name)

    def _wait(self, read_fd: int) -> None:
        while True:
            data = os.read(read_fd, 64)
            if not data:
                return
            for signum in data:
                if signum in self.SIGNALS:
                    self._act(signal.Signals(signum).name)

    def _act(self, name: str) -> None:
        self.received.append(name)
        node = self.node
        if node is not None:
            node.on_stop_signal(self.received[0])
            node.wake_loop()

    def exit_status(self) -> int:
        """128 + the first signal's number (130 SIGINT, 143 SIGTERM, 129 SIGHUP), as shells do."""
        name = self.received[0] if self.received else ''
        try:
            return 128 + int(signal.Signals[name])
        except KeyError:
            return EXIT_FAILURE  # an external shutdown, or the parent went away

    def __bool__(self) -> bool:
        return bool(self.received)


def make_executor(kind: str) -> Any:
    """The executor: ``events`` (rclpy.experimental.EventsExecutor) or ``single``."""
    if kind == 'events':
        from rclpy.experimental.events_executor import EventsExecutor  # noqa: PLC0415

        return EventsExecutor()
    return SingleThreadedExecutor()


def wants_help(argv: Sequence[str], usage: str) -> bool:
    """Print ``usage`` and return True if ``-h``/``--help`` comes before ``--ros-args``."""
    own = list(argv[1:argv.index('--ros-args')] if '--ros-args' in argv else argv[1:])
    if '-h' in own or '--help' in own:
        print(usage)
        return True
    return False


def run(factory: Callable[[], SuiteNode], *, usage: str, argv: Sequence[str] | None = None,
        executor_kind: str = 'events', poll: float = 0.05) -> int:
    """Run one node until it finishes, fails or is stopped, then shut down cleanly.

    Whatever ends the loop — the node finishing, SIGINT/SIGTERM (taken at once by
    :class:`StopSignals`), a :class:`RunError`, or any other exception raised by a callback —
    the node's :meth:`SuiteNode.fail_safe` runs first (the controller's 0 V), then, in a
    ``finally``, the drain, the flush of the publishers, :meth:`SuiteNode.on_shutdown` (the
    recorder finalises its bag) and the destruction of the node, each step guarded so a
    failing one does not skip the next.

    Args:
        factory: Builds the node (after ``rclpy.init``); raises :class:`StartupError` or a
            core :class:`~barrel_ros.core.errors.BarrelError` on bad configuration.
        usage: Text printed for ``--help``.
        argv: Process arguments (default ``sys.argv``).
        executor_kind: ``events`` or ``single``.
        poll: Longest time one spin slice blocks [s].

    Returns:
        The process exit status: :data:`EXIT_OK`, :data:`EXIT_FAILURE` or :data:`EXIT_CONFIG`.
    """
    args = list(sys.argv if argv is None else argv)
    if wants_help(args, usage):
        return EXIT_OK
    stop = StopSignals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: SuiteNode | None = None
    executor: Any = None
    code = EXIT_FAILURE
    try:
        try:
            node = factory()
            check_overrides(node)
        except StartupError as err:
            print(f'error: {err}', file=sys.stderr)
            return err.exit_code
        except BarrelError as err:
            print(f'error: configuration: {err}', file=sys.stderr)
            return EXIT_CONFIG
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            # a parameter rclpy itself declares (use_sim_time) given a wrong value
            print(f'error: parameter: {err}; fix it in the params file or on the command '
                  'line', file=sys.stderr)
            return EXIT_CONFIG
        stop.node = node
        executor = make_executor(os.environ.get('BARREL_ROS_EXECUTOR', executor_kind))
        executor.add_node(node)
        # Everything built so far (rclpy, numpy, numba's compiled kernels, the node) lives for
        # the whole run: take it out of the cyclic collector's sight, so that a full collection
        # scans only what the loop allocates — a few µs instead of tens of milliseconds with the
        # plant's compiled kernel loaded, a stall no 2 ms loop can absorb.
        gc.collect()
        gc.freeze()
        node.get_logger().info('started')
        _spin(executor, node, stop, poll)
    finally:
        if node is not None:
            code = _shut_down(node, executor, stop)
        try_shutdown()
    return code


def _spin(executor: Any, node: SuiteNode, stop: StopSignals, poll: float) -> None:
    """The loop: spin slices until the node finishes or a stop is asked; failures finish it."""
    parent = stop.parent
    # the graph check runs between slices, not on an rclpy timer (one wake-up less per check)
    next_graph = time.monotonic() + GRAPH_CHECK_PERIOD
    try:
        while not stop and node.exit_code is None and ok():
            spin_slice(executor, node, poll)
            now = time.monotonic()
            if now >= next_graph and hasattr(node, '_diag'):
                next_graph = now + GRAPH_CHECK_PERIOD
                node.check_graph()
            if parent != 1 and os.getppid() != parent:
                reason = (f'the parent process {parent} (the launch script?) went away: '
                          'stopping rather than running unsupervised')
                node.get_logger().error(reason)
                stop.received.append('orphaned')
                node.fail_safe(reason)
    except RunError as err:
        node.fail_safe(str(err))
        node.finish(EXIT_FAILURE, str(err))
    except ExternalShutdownException:
        stop.received.append('external shutdown')
    except Exception as err:  # noqa: BLE001 - any callback's exception: fail safe, then report
        reason = f'unexpected {type(err).__name__} in a callback: {err}'
        node.fail_safe(reason)
        traceback.print_exc(file=sys.stderr)
        node.finish(EXIT_FAILURE, reason)


def _shut_down(node: SuiteNode, executor: Any, stop: StopSignals) -> int:
    """Fail safe, drain, flush, ``on_shutdown``, destroy: each step runs whatever the others do.

    Returns:
        The exit status.
    """
    t_stop = time.monotonic()
    steps: list[tuple[str, Callable[[], object]]] = [
        ('fail-safe', lambda: node.fail_safe(stop.received[0] if stop else
                                             node.exit_reason or 'the run ended'))]
    if stop:
        node.get_logger().info(f'stopping on {stop.received[0]}')
        if executor is not None:
            steps.append(('drain', lambda: node.drain(executor)))
    steps += [('flush', node.flush_publishers), ('shutdown', node.on_shutdown)]
    if executor is not None:
        steps += [('executor', lambda: (executor.remove_node(node),
                                        executor.shutdown(timeout_sec=1.0)))]
    failed = ''
    for what, step in steps:
        try:
            step()
        except Exception as err:  # noqa: BLE001 - a failing step must not skip the next
            failed = failed or f'{what} failed: {type(err).__name__}: {err}'
            print(f'error: {node.get_name()}: {what} failed: {type(err).__name__}: {err}',
                  file=sys.stderr)
    if node.exit_code is not None:
        code = node.exit_code
    elif stop:
        code = stop.exit_status()  # stopped from outside: never a completed run
    else:
        code = EXIT_OK
    if failed and code == EXIT_OK:
        code = EXIT_FAILURE
    if node.exit_reason and code == EXIT_OK:
        node.get_logger().info(node.exit_reason)
    elif node.exit_reason:
        node.get_logger().error(node.exit_reason)
        print(f'error: {node.get_name()}: {node.exit_reason}', file=sys.stderr)
    node.get_logger().info(f'stopped (exit status {code}) in '
                           f'{time.monotonic() - t_stop:.2f} s')
    node.destroy_node()
    return code


def spin_slice(executor: Any, node: SuiteNode, poll: float) -> None:
    """Run callbacks for up to ``poll`` seconds, then keep the node's deadline if it is due.

    The slice ends early at :attr:`SuiteNode.deadline` or when the node calls
    :meth:`SuiteNode.wake_loop` (``finish`` does). On the EventsExecutor it is a series of
    ``spin_once`` calls (each returns after one callback, or at the slice's end): no
    ``spin_until_future_complete``, which leaks 32 bytes a call in rclpy 7.1.6 (issue 9).
    """
    now = time.monotonic()
    deadline = node.deadline
    if deadline is not None and now >= deadline:
        node.on_deadline(now)
        return
    timeout = poll if deadline is None else min(poll, deadline - now)
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin_once(timeout_sec=timeout)
    else:
        end = now + timeout
        spin_once = executor.spin_once
        node._woken = False
        node._spin_thread = threading.get_ident()
        node._spinning = True
        try:
            while True:
                spin_once(timeout_sec=timeout)
                if node._woken:
                    break
                timeout = end - time.monotonic()
                if timeout <= 0.0:
                    break
        finally:
            node._spinning = False
    deadline = node.deadline
    if deadline is not None:
        now = time.monotonic()
        if now >= deadline:
            node.on_deadline(now)


def spin_until(node: Node, executor: Any, condition: Callable[[], bool], timeout: float,
               stop: Callable[[], bool] | None = None) -> bool:
    """Spin ``executor`` until ``condition()`` holds or ``timeout`` [s, wall] passes."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline or (stop is not None and stop()):
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


# ---------------------------------------------------------------------------- shared run keys
#: Time modes.
MODES = ('realtime', 'lockstep')
#: Executors.
EXECUTORS = ('events', 'single')


@dataclasses.dataclass(frozen=True)
class Common:
    """The run-level parameters every node of a run shares (the ``/**`` section).

    Attributes:
        mode: ``realtime`` or ``lockstep``.
        seed: Sensor noise seed.
        rig_params_path: Rig parameter YAML ('' = built-in defaults).
        rig: The loaded, validated rig parameters.
        sample_period: Ts [s].
        atmospheric: Atmospheric pressure [Pa] (absolute ⇄ gauge).
        trajectory: Trajectory kind.
        controller: ``smc`` or ``pivf``.
        preset: Controller preset name or YAML path.
        duration: Run length [s] (0 = the trajectory's own).
        run_id: This run's identity ('' = none); a run configuration with another is refused.
    """

    mode: str
    seed: int
    rig_params_path: str
    rig: Any
    sample_period: float
    atmospheric: float
    trajectory: str
    controller: str
    preset: str
    duration: float
    run_id: str = ''


def declare_common(node: Node) -> Common:
    """Declare and read the shared run parameters and load the rig parameters.

    Raises:
        StartupError: On a bad value, naming the key.
        BarrelError: If the rig parameter file is invalid (the core names the key).
    """
    from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS  # noqa: PLC0415
    from barrel_ros.core.loop import CONTROLLERS  # noqa: PLC0415
    from barrel_ros.core.rig.params import load_rig_parameters  # noqa: PLC0415

    mode = declare_string(node, 'mode', 'realtime',
                          'Time mode: realtime (2 ms wall clock) or lockstep (the plant steps '
                          'only after each command; sim time on /clock)', choices=MODES)
    seed = declare_number(node, 'seed', 0, '1', (0, 2**31 - 1), 'Sensor noise seed',
                          integer=True)
    path = declare_string(node, 'rig_params', '',
                          "Rig parameter YAML file ('' = the built-in defaults)")
    trajectory = declare_string(node, 'trajectory', 'ptp', 'Trajectory kind',
                                choices=sorted(TRAJECTORY_KINDS))
    controller = declare_string(node, 'controller', 'smc', 'Controller', choices=CONTROLLERS)
    preset = declare_string(node, 'preset', 'tuned',
                            'Controller preset: a shipped name (tuned, paper) or a YAML path')
    duration = declare_number(node, 'duration', 0.0, 's', (0.0, 86400.0),
                              "Run length (0 = the trajectory's own duration)")
    run_id = declare_run_id(node)
    rig = load_rig_parameters(path or None)
    return Common(run_id=run_id, mode=mode, seed=int(seed), rig_params_path=path, rig=rig,
                  sample_period=rig.sensors.sample_period, atmospheric=rig.oil.atmospheric,
                  trajectory=trajectory, controller=controller, preset=preset,
                  duration=float(duration))


def declare_run_id(node: Node) -> str:
    """Declare and read ``run_id`` (set by barrel_launch; '' = no check)."""
    return declare_string(node, 'run_id', '',
                          "This run's identity (barrel_launch sets it): a run configuration "
                          "with another run_id on the domain stops the node ('' = no check)")


def sample_qos(topic: contract.Topic) -> Any:
    """The contract QoS of ``topic`` as an rclpy profile."""
    return qos_profile(topic.qos)


#: Publisher history depth of per-sample topics in lockstep. The contract's depth (10) is what
#: the bag records and what real time uses; in lockstep the writers keep more history, so a
#: reader that falls behind for a moment (the recorder on a loaded machine) is repaired by the
#: reliable protocol instead of losing samples — the run must be complete to be repeatable.
LOCKSTEP_DEPTH = contract.LOCKSTEP_DEPTH


def reader_qos(topic: contract.Topic, lockstep: bool, depth: int | None = None) -> Any:
    """QoS of a control-path reader of a per-sample stream (observer, controller, plant, ...).

    Real time: best effort (REP 2003: drivers publish reliable, consumers may read best
    effort). A sample that is late is worth nothing to the loop, and a reliable reader costs
    its writer acknowledgements and its own event thread repairs: about 5 % of the suite's CPU
    here (measured back to back). Lockstep: reliable, since every sample must arrive for the
    run to be repeatable. The recorder always reads reliably.
    """
    return qos_profile(topic.qos, depth=depth, best_effort=not lockstep)


def publisher_qos(topic: contract.Topic, lockstep: bool) -> Any:
    """QoS of a per-sample publisher: the contract's, deeper history in lockstep."""
    return qos_profile(topic.qos, depth=max(topic.qos.depth, LOCKSTEP_DEPTH)
                       if lockstep and (topic.per_sample or topic is contract.VALVE_COMMAND)
                       else None)


class SampleSlots:
    """The messages of one sample from several topics, joined by sample index.

    Messages of sample k (``header.frame_id``, parsed by :func:`contract.parse_index`) are
    collected in ``width`` slots until the node closes k; at most ``buffer`` incomplete samples
    are kept (the oldest is dropped first), so a lost message cannot grow the table.

    Indices are hostile input: a malformed ``frame_id`` (−1) is counted in :attr:`malformed`
    and dropped; a message of a sample already closed, up to ``buffer`` samples back, is a
    late duplicate and dropped (counted in :attr:`stale`); one more than ``buffer`` samples
    back is a *stream break* (a restarted writer, or a stray sample far ahead that was closed):
    the table accepts the samples from there on again (counted in :attr:`resets`), so a single
    sample far ahead can never make every later sample look old; when the table is full, the
    entry farthest from the message being stored is dropped (a stray far away, or a sample
    left incomplete long ago; never the live stream's next samples). A second message for a slot already filled is
    a conflict (two writers disagree about sample k): the first is kept, the sample is marked
    in :attr:`conflicted` (the node treats it as invalid) and counted in :attr:`conflicts`.

    Args:
        width: Slots per sample.
        buffer: Most incomplete samples kept, and how far back a sample is a late duplicate.
    """

    def __init__(self, width: int, buffer: int = 64) -> None:
        self.width = width
        self.buffer = buffer
        self.pending: dict[int, list[object]] = {}
        self.done = -1
        self.malformed = 0
        self.stale = 0
        self.resets = 0
        self.conflicts = 0
        self.conflicted: set[int] = set()

    def put(self, k: int, slot: int, value: object) -> list[object] | None:
        """Store ``value`` in ``slot`` of sample ``k``; its slots, or ``None`` if dropped."""
        if k < 0:
            self.malformed += 1
            return None
        if k <= self.done:
            if self.done - k <= self.buffer:
                self.stale += 1
                return None
            # a new stream (or the live one after a stray far ahead was closed): accept what
            # comes up to ``buffer`` samples behind this message too (a reference, published
            # ahead, may come before the estimates of the samples before it), and keep the
            # entries pending (the live stream's references published ahead are among them;
            # strays far away are the first evicted)
            self.done = k - 1 - self.buffer
            self.resets += 1
        entry = self.pending.get(k)
        if entry is None:
            if len(self.pending) >= self.buffer:
                # the entry farthest from this message goes (the older of two as far): what
                # arrives is the live stream almost always, so strays far ahead that never
                # complete, and samples left incomplete long ago (estimates from before the
                # first reference), go first; never the references published just ahead
                del self.pending[max(self.pending, key=lambda i: (abs(i - k), -i))]
            entry = self.pending[k] = [None] * self.width
        elif entry[slot] is not None:
            self.conflicts += 1
            self.conflicted.add(k)
            return None
        entry[slot] = value
        return entry

    def close(self, k: int) -> None:
        """Sample ``k`` is handled: forget it and every older sample.

        A sample far ahead of the latest closed one (a stray) is forgotten alone: the live
        stream's entries stay, so it goes on when its next message arrives.
        """
        if k - self.done > self.buffer and self.done >= 0:
            self.pending.pop(k, None)
            self.done = k
            return
        self.done = k
        for i in [i for i in self.pending if i <= k]:
            del self.pending[i]
        if self.conflicted:
            self.conflicted = {i for i in self.conflicted if i > k}
