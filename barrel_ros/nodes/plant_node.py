"""``plant``: the rig emulator behind the topic contract, a drop-in stand-in for the real rig.

Publishes, per 2 ms sample k, the encoder (``sensor_msgs/JointState``, rad), the two port
pressures (``sensor_msgs/FluidPressure``, absolute Pa) and the emulator-only ground truth, all
stamped with the sample time and ``frame_id = k``; takes the valve voltage
(``std_msgs/Float64``) and holds it (zero-order hold, the rig's I/O delay is inside
:class:`~barrel_ros.core.rig.plant.RigEmulator`); reports on ``/diagnostics`` at about 1 Hz.

Safety, as the valve amplifier would behave: NaN/inf commands are rejected (the last valid one
stays held) and out-of-range commands are clamped to ±``command_limit``; both are counted in
the diagnostics and never integrated. Once commanded, with no valid command for
``watchdog_timeout`` the plant holds 0 V until commands return (before the first command it
holds 0 V alone, and the rig's hold voltage in a launched run, as the offline loop does: the
emulator starts at rest).

Time modes:

* ``realtime``: every 2 ms on the steady clock (a deadline of the spin loop, on an absolute
  schedule) the plant takes the commands that arrived since the last tick (the last valid one
  is held, as a DAQ samples its input; commands are polled, so they never wake the plant) and
  steps the emulator. The emulated time never stretches: a tick that comes more than a period
  late integrates every period that elapsed (each with the command the DAQ had at its
  deadline, by the commands' receive times) and publishes only the sample the time says, so
  the samples in between are an index gap, as a DAQ's dropped frames (counted in
  ``dropped_samples``; ``late_ticks`` counts the late ticks). The run's last sample is always
  published. A stall longer than :data:`CATCH_UP_LIMIT` (a suspended process) is integrated
  up to that limit; the clock then restarts from the wall clock, with a WARN.
* ``lockstep``: the plant publishes ``/clock`` (sample time k·Ts), publishes sample k and steps
  to k+1 only when the command for k has arrived; no command within ``lockstep_timeout`` stops
  the run with an error (exit 1). The run is then a pure function of the seed and parameters.

Start-up, alone (the default, as the rig does): the plant streams at once from
``initial_angle`` at rest, holding 0 V until valve commands arrive (the watchdog applies once
commanded), until stopped or for ``duration`` seconds if that is positive.

Start-up of a launched run (``start_handshake``, which ``barrel_launch`` sets): with
``initial_angle_from_run_config`` the plant waits for the latched ``/barrel/run_config``
(published by the trajectory node) and starts the barrel at rest where that trajectory starts,
holding the hold voltage, for the run's number of samples, exactly as the offline loop does. It
starts publishing only when every node of ``suite_nodes`` reports on /diagnostics that its
links are matched (:class:`~barrel_ros.nodes.runtime.SuiteNode`) and its own are, then waits
``start_settle`` more seconds, so sample 0 reaches every node.

Either way the compiled kernel is loaded (or compiled) while the node is built, before it
reports ready, so sample 1 does not wait for numba.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, String

from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.core.control.trajectory import make_trajectory
from barrel_ros.core.rig.plant import Measurement, RigEmulator
from barrel_ros.core.run_config import RunConfig
from barrel_ros.nodes import conversions, wire
from barrel_ros.nodes.runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import EXIT_CONFIG, EXIT_FAILURE, EXIT_OK
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    declare_bool,
    declare_common,
    declare_section,
    declare_string,
)
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.qos import contract_qos, publisher_qos, reader_qos
from barrel_ros.nodes.runtime.suite_node import SuiteNode

USAGE = """usage: plant [--ros-args --params-file FILE -p name:=value ...]

The barrel rig emulator node. Publishes /barrel/encoder, /barrel/pressure_a, /barrel/pressure_b,
/barrel/ground_truth (emulator only), /diagnostics and, in lockstep mode, /clock; subscribes to
/barrel/valve_command and /barrel/run_config. Parameters (ros2 param describe plant <name>):
mode, seed, rig_params, duration, start_handshake, initial_angle_from_run_config,
initial_angle, watchdog_timeout, command_limit, lockstep_timeout, start_timeout, start_settle,
clock_every, suite_nodes, latency_log. See config/suite.yaml.

Alone (no parameters) it streams at once from initial_angle, holding 0 V until commanded;
barrel_launch sets start_handshake (wait for the run config and the other nodes)."""

#: Longest stall the real-time tick catches up on [s]: beyond it (a suspended process, not
#: load) the emulated clock restarts from the wall clock rather than integrate for long.
CATCH_UP_LIMIT = 5.0


@dataclasses.dataclass(frozen=True)
class PlantSettings:
    """Numeric parameters of the plant node.

    Attributes:
        initial_angle: Barrel angle at rest at sample 0 when not taken from the run config [rad].
        watchdog_timeout: No valid command for this long → hold 0 V [s].
        command_limit: Commands beyond ±this are clamped (and counted) [V].
        lockstep_timeout: Lockstep: no command for a sample within this → stop with an error [s].
        start_timeout: With ``start_handshake``: longest wait for the run config and the
            other nodes [s].
        start_settle: With ``start_handshake``: extra wait once everything is matched, for
            the other nodes' links [s].
        clock_every: Lockstep: publish /clock every this many samples.
        diagnostics_period: /diagnostics period [s] (node clock).
    """

    initial_angle: float = spec(math.radians(36.0), 'rad', (0.0, 1.3089969389957472), 'paper',
                                'Initial barrel angle at rest (without a run config)')
    watchdog_timeout: float = spec(0.05, 's', (0.001, 60.0), 'designed',
                                   'No valid valve command for this long: hold 0 V')
    command_limit: float = spec(10.0, 'V', (0.01, 100.0), 'paper',
                                'Valve commands beyond ±this are clamped and counted')
    lockstep_timeout: float = spec(10.0, 's', (0.01, 3600.0), 'designed',
                                   'Lockstep: longest wait for the command of a sample')
    start_timeout: float = spec(60.0, 's', (0.0, 3600.0), 'designed',
                                'Longest wait for the run config and the other nodes')
    start_settle: float = spec(0.2, 's', (0.0, 60.0), 'designed',
                               'Wait after every subscriber is matched before sample 0')
    clock_every: int = spec(50, 'samples', (1, 1000), 'designed',
                            'Lockstep: publish /clock every this many samples', integer=True)
    diagnostics_period: float = spec(1.0, 's', (0.05, 60.0), 'designed',
                                     '/diagnostics period')


class PlantNode(SuiteNode):
    """The emulator node (see the module docstring)."""

    ROLE = 'plant'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        self.common = declare_common(self)
        s = PlantSettings(**declare_section(self, PlantSettings))
        self.settings = s
        self.handshake = declare_bool(
            self, 'start_handshake', False,
            'Start as a node of a launched run (barrel_launch sets it): wait for the run config '
            '(initial_angle_from_run_config) and for every node of suite_nodes to report its '
            'links matched, then start_settle (false: stream at once from initial_angle, '
            'holding 0 V until commanded, as the rig does)')
        from_run_config = declare_bool(
            self, 'initial_angle_from_run_config', True,
            'With start_handshake: wait for /barrel/run_config and start where its trajectory '
            'starts, for its duration (false: initial_angle and duration parameters)')
        #: Wait for the run config (only in a launched run: alone, the plant never waits).
        self.from_run_config = self.handshake and from_run_config
        self.latency_log = declare_string(
            self, 'latency_log', '',
            "Benchmark: write per-sample loop latency and tick times to this JSON file ('' = off)")
        c = self.common
        self.lockstep = c.mode == 'lockstep'
        if self.lockstep:  # a lockstep run is complete or it is not repeatable: wait longer
            self.flush_timeout = s.lockstep_timeout
        self._system_clock = not self.get_parameter('use_sim_time').value
        self.rig = RigEmulator(c.rig, seed=c.seed)
        # numba compiles (or loads from its cache) the kernel now, before the node reports
        # ready: at the first step it took seconds (about 20 ms from the cache), and the
        # controller's stale rule tripped at the start of runs
        self.rig.warm_up()
        self.ts = c.sample_period
        self._ts_ns = round(self.ts * contract.NS)
        sd = c.rig.sensors.pressure_noise * c.rig.sensors.pressure_range
        self._atm = c.atmospheric

        self._variance = sd * sd
        self._enc = wire.NamedVectorEncoder(contract.ENCODER.field_names)
        self._truth = wire.NamedVectorEncoder(contract.GROUND_TRUTH.field_names)
        self._clock_msg = ClockMsg()
        self.pub_enc = self.create_publisher(
            JointState, contract.ENCODER.name,
            publisher_qos(contract.ENCODER, self.lockstep))
        self.pub_pa = self.create_publisher(
            FluidPressure, contract.PRESSURE_A.name,
            publisher_qos(contract.PRESSURE_A, self.lockstep))
        self.pub_pb = self.create_publisher(
            FluidPressure, contract.PRESSURE_B.name,
            publisher_qos(contract.PRESSURE_B, self.lockstep))
        self.pub_truth = self.create_publisher(
            JointState, contract.GROUND_TRUTH.name,
            publisher_qos(contract.GROUND_TRUTH, self.lockstep))
        self.pub_clock = self.create_publisher(ClockMsg, contract.CLOCK.name,
                                               contract_qos(contract.CLOCK)) \
            if self.lockstep else None
        # Real time: the tick samples the latest command, as the rig's I/O loop does, so a
        # command never wakes the plant; lockstep: the command is what advances the plant.
        self.sub_cmd = self.create_subscription(
            Float64, contract.VALVE_COMMAND.name, self._on_command,
            contract_qos(contract.VALVE_COMMAND), raw=True) if self.lockstep else \
            self.create_polled_subscription(Float64, contract.VALVE_COMMAND.name,
                                            reader_qos(contract.VALVE_COMMAND, False))
        sub_cfg = self.create_subscription(String, contract.RUN_CONFIG.name,
                                           self._on_run_config,
                                           contract_qos(contract.RUN_CONFIG))
        self.diag = Diagnostics(self, 'barrel_ros/plant', s.diagnostics_period)
        self.setup_links(self.diag, [(contract.ENCODER, self.pub_enc),
                                     (contract.PRESSURE_A, self.pub_pa),
                                     (contract.PRESSURE_B, self.pub_pb),
                                     (contract.GROUND_TRUTH, self.pub_truth)],
                         [(contract.VALVE_COMMAND, self.sub_cmd), (contract.RUN_CONFIG, sub_cfg)])
        # the start-up handshake (launched runs only); dropped at sample 0
        if self.handshake:
            self.watch_peers(self.suite_nodes)

        self.samples: int | None = None  # None: run until stopped
        self.initial_angle: float | None = None if self.from_run_config else s.initial_angle
        if not self.from_run_config:
            self.samples = round(c.duration / self.ts) if c.duration > 0.0 else None
        self.started = False
        self.held = 0.0
        self.awaiting = False
        self.commands = 0
        self.rejected = 0
        self.clamped = 0
        self.watchdog_trips = 0
        self.watchdog_active = False
        self.missed_ticks = 0
        self.ticks = 0
        #: Real time: samples integrated but not published (late ticks: index gaps).
        self.dropped_samples = 0
        #: Real time: stalls beyond CATCH_UP_LIMIT after which the clock restarted.
        self.clock_restarts = 0
        self._cmd_since_tick = 0
        self._commanded = False
        self._last_valid = time.monotonic()
        self._published_at = time.monotonic()
        self._t0 = time.monotonic()
        self._matched_at: float | None = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._start_timer = self.create_timer(0.01, self._try_start, clock=steady)
        self._next_tick = 0.0
        self.late_ticks = 0
        self._timeout_timer = self.create_timer(0.05, self._check_lockstep, clock=steady) \
            if self.lockstep else None

        self._lat_pub_ns: dict[int, int] = {}
        self._lat_cmds: collections.deque[tuple[int, float]] = collections.deque()
        self._latencies: list[tuple[int, int, int]] = []
        self._tick_ns: list[int] = []
        self._sub_state = self.create_polled_subscription(
            JointState, contract.CONTROLLER_STATE.name,
            reader_qos(contract.CONTROLLER_STATE, self.lockstep)) \
            if self.latency_log else None
        self.diag.values = {'mode': c.mode, 'seed': str(c.seed)}
        self.diag.refresh = self._update_diag_values
        self.diag.set(OK, 'waiting for the run config and the other nodes' if self.handshake
                      else 'starting', publish_now=True)

    # ------------------------------------------------------------------ start-up
    def _on_run_config(self, msg: String) -> None:
        if not self.from_run_config or self.initial_angle is not None:
            return
        try:
            cfg = RunConfig.from_json(msg.data)
            cfg.validate()
            start = make_trajectory(cfg.trajectory, cfg.trajectory_params)
        except (ValueError, TypeError, KeyError) as err:
            self.finish(EXIT_CONFIG, f'invalid /barrel/run_config: {err}')
            return
        if self.common.run_id and cfg.run_id != self.common.run_id:
            self.finish(EXIT_FAILURE,
                        f'a run configuration of another run ({cfg.run_id!r}, not '
                        f'{self.common.run_id!r}) is on ROS_DOMAIN_ID {self.domain_id()}: two '
                        'runs on one domain would mix; stop the other run or use another '
                        'domain')
            return
        if cfg.seed != self.common.seed:
            self.finish(EXIT_CONFIG,
                        f'the run config has seed {cfg.seed} but parameter seed is '
                        f'{self.common.seed}; give both the same value (the /** section)')
            return
        self.samples = cfg.samples(self.ts)  # as the controller and observer count them
        self.initial_angle = start.initial_angle
        self.get_logger().info(f'run config: {cfg.trajectory}/{cfg.controller}/{cfg.preset} '
                               f'seed {cfg.seed}, {self.samples} samples, start at '
                               f'{math.degrees(start.initial_angle):.3f}°')

    def _links_ready(self) -> str:
        return self.links_pending() or self.peers_pending()

    def _try_start(self) -> None:
        if self.started:
            return
        if not self.handshake:
            self._start()  # alone, as the rig: at once
            return
        now = time.monotonic()
        waiting = 'the run config (/barrel/run_config)' if self.initial_angle is None else \
            self._links_ready()
        if waiting:
            self._matched_at = None
            if now - self._t0 > self.settings.start_timeout:
                self.finish(EXIT_FAILURE,
                            f'start-up timed out after {self.settings.start_timeout:g} s '
                            f'waiting for {waiting}; start the other nodes (or check '
                            'ROS_DOMAIN_ID / ROS_AUTOMATIC_DISCOVERY_RANGE)')
            return
        if self._matched_at is None:
            self._matched_at = now
        if now - self._matched_at < self.settings.start_settle:
            return
        self._start()

    def _start(self) -> None:
        """Publish sample 0 and start the clock."""
        self._start_timer.cancel()
        self.stop_watching_peers()
        assert self.initial_angle is not None
        m0 = self.rig.reset(self.initial_angle)
        # a launched run starts holding, as the offline loop does; alone, the valve amplifier
        # has had no command yet: 0 V (the emulator starts at rest, its I/O delay line full of
        # the hold voltage)
        self.held = self.rig.hold_point.command if self.handshake else 0.0
        self.started = True
        self.running = True
        self._last_valid = time.monotonic()
        self.diag.set(OK, 'running' if self.handshake else
                      'running alone: holding 0 V until valve commands arrive',
                      publish_now=True)
        how = '' if self.handshake else ' (alone: no start-up handshake; holding 0 V)'
        self.get_logger().info(
            f'{self.common.mode}: sample 0 at {math.degrees(m0.angle):.3f}°{how}')
        self._publish(m0)
        if not self.lockstep:
            self._next_tick = time.monotonic() + self.ts
            self.deadline = self._next_tick
            self.wake_loop()  # the current spin slice was cut for no deadline

    # ------------------------------------------------------------------ samples
    def _publish(self, m: Measurement) -> None:
        k = m.index
        if self.lockstep:
            stamp = k * self._ts_ns
            if self.pub_clock is not None and k % self.settings.clock_every == 0:
                self._clock_msg.clock = conversions.to_time(stamp)
                self.pub_clock.publish(self._clock_msg)
        else:
            # the node's ROS time; without sim time that is the system clock, read directly
            stamp = time.time_ns() if self._system_clock else self.get_clock().now().nanoseconds
        atm = self._atm
        frame = str(k)
        enc = self._enc.encode(stamp, frame, (m.angle,))
        pa = wire.encode_fluid_pressure(stamp, frame, conversions.absolute(m.pressure_a, atm),
                                        self._variance)
        pb = wire.encode_fluid_pressure(stamp, frame, conversions.absolute(m.pressure_b, atm),
                                        self._variance)
        self.awaiting = True
        self._cmd_since_tick = 0
        self._published_at = time.monotonic()
        if self.latency_log:
            self._lat_pub_ns[k] = time.time_ns()
        self.pub_enc.publish(enc)
        self.pub_pa.publish(pa)
        self.pub_pb.publish(pb)
        t = self.rig.truth()
        self.pub_truth.publish(self._truth.encode(stamp, frame, (
            t.angle, t.velocity, t.acceleration, t.chamber_a, t.chamber_b, t.port_a, t.port_b,
            t.supply, t.spool, t.command, t.disturbance)))

    def _left(self) -> int | None:
        """Samples still to publish (None: until stopped)."""
        return None if self.samples is None else self.samples - 1 - self.rig.index

    def _finish_run(self) -> None:
        self.awaiting = False
        dropped = '' if self.lockstep else f', {self.dropped_samples} samples dropped (late ticks)'
        reason = (f'run complete: {self.samples} samples ({(self.samples or 0) * self.ts:g} s), '
                  f'{self.rejected} rejected / {self.clamped} clamped commands, '
                  f'{self.watchdog_trips} watchdog trips{dropped}')
        if self.diag.level == OK:
            self.diag.set(OK, reason)
        self.finish(EXIT_OK, reason)

    def _step(self) -> None:
        """Lockstep: the command of the latest sample came; publish the next (or finish)."""
        left = self._left()
        if left is not None and left <= 0:
            self._finish_run()
            return
        self._publish(self.rig.step(self.held))

    def _on_command(self, data: bytes, received_ns: int | None = None,
                    at: float | None = None) -> None:
        """Take one valve command (rejected, clamped or held).

        Args:
            data: The CDR bytes.
            received_ns: When DDS received it [ns, system clock] (None: now).
            at: When the DAQ took it [s, steady clock] (None: now).
        """
        try:
            u = conversions.decode_float64(data)
        except wire.WireError as err:
            u = math.nan  # rejected below, like any command that is not a number
            self.get_logger().warning(f'malformed valve command ({err})', once=True)
        self.commands += 1
        self._cmd_since_tick += 1
        if self.latency_log:
            self._lat_cmds.append((time.time_ns() if received_ns is None else received_ns, u))
        if not math.isfinite(u):
            self.rejected += 1
            self.diag.set(WARN, f'rejected a non-finite valve command ({u}); holding '
                                f'{self.held:.3f} V')
        else:
            limit = self.settings.command_limit
            if abs(u) > limit:
                self.clamped += 1
                self.diag.set(WARN, f'clamped a valve command of {u:.3f} V to ±{limit:g} V')
                u = math.copysign(limit, u)
            self.held = u
            self._commanded = True
            self._last_valid = time.monotonic() if at is None else at
            if self.watchdog_active:
                self.watchdog_active = False
                self.diag.set(OK, 'valve commands are back')
        if self.lockstep and self.started and self.awaiting:
            self.awaiting = False
            self._step()

    def on_deadline(self, now: float) -> None:
        """Real time: the 2 ms tick is due (absolute schedule: the clock never stretches).

        Every period whose deadline has passed is a sample: a tick that comes late integrates
        them all and publishes the one the time says (see the module docstring).
        """
        first = self._next_tick
        due = int((now - first) / self.ts) + 1  # deadlines passed: first, first + Ts, ...
        if due > 1:
            self.late_ticks += 1
        limit = round(CATCH_UP_LIMIT / self.ts)
        if due > limit:
            self.clock_restarts += 1
            self.diag.set(WARN, f'the plant was stalled for {(due - 1) * self.ts:.1f} s (more '
                                f'than {CATCH_UP_LIMIT:g} s: a suspended process?): '
                                f'{limit} periods integrated, the clock restarts from now')
            due = limit
            self._next_tick = now + self.ts
        else:
            self._next_tick = first + due * self.ts
        self.deadline = self._next_tick
        self._tick(now, first, due)

    def _watchdog(self, t: float) -> None:
        """Hold 0 V once no valid command came for ``watchdog_timeout`` before ``t`` [s]."""
        if (self._commanded and not self.watchdog_active
                and t - self._last_valid > self.settings.watchdog_timeout):
            self.watchdog_active = True
            self.watchdog_trips += 1
            self.held = 0.0
            self.diag.set(ERROR, f'no valid valve command for '
                                 f'{self.settings.watchdog_timeout * 1e3:g} ms: holding 0 V')
        if self.watchdog_active:
            self.held = 0.0

    def _tick(self, now: float, first: float, due: int) -> None:
        """Take the commands, integrate ``due`` periods (deadlines from ``first``), publish.

        The periods before the last are the DAQ's dropped frames: each holds the command the
        DAQ had at its deadline (the commands received before it, by their receive times).
        """
        taken = take_all(self.sub_cmd)
        self.ticks += 1
        if self.latency_log:
            self._tick_ns.append(time.monotonic_ns())
        left = self._left()
        if left is not None:
            due = min(due, left)  # the run's last sample is always published
        i = 0
        if due > 1:
            offset_ns = time.time_ns() - time.monotonic_ns()  # system clock - steady clock
            for j in range(due - 1):
                t_j = first + j * self.ts
                limit_ns = round(t_j * contract.NS) + offset_ns
                while i < len(taken) and 0 < taken[i][1]['received_timestamp'] <= limit_ns:
                    data, info = taken[i]
                    self._on_command(data, int(info['received_timestamp']), at=t_j)
                    i += 1
                self._watchdog(t_j)
                self.rig.step(self.held)  # a dropped frame: integrated, never published
                self.dropped_samples += 1
        for data, info in taken[i:]:
            self._on_command(data, int(info['received_timestamp']))
        if self._sub_state is not None:  # the probe: after the commands it pairs them with
            for data, _ in take_all(self._sub_state):
                self._on_state(data)
        if self._cmd_since_tick == 0:
            self.missed_ticks += 1
        self._watchdog(now)
        if left is not None and left <= 0:
            self._finish_run()
            return
        self._publish(self.rig.step(self.held))

    def _check_lockstep(self) -> None:
        if self.started and self.awaiting and (
                time.monotonic() - self._published_at > self.settings.lockstep_timeout):
            self.finish(EXIT_FAILURE,
                        f'lockstep: no valve command for sample {self.rig.index} within '
                        f'{self.settings.lockstep_timeout:g} s; is the controller running? '
                        '(see its log)')

    # ------------------------------------------------------------------ benchmark probe
    def _on_state(self, data: bytes) -> None:
        try:
            msg = conversions.decode_joint_positions(data)
        except wire.WireError:
            return
        k = conversions.index_of_text(msg.frame_id)
        if k < 0 or not msg.position:
            return
        u = msg.position[0]
        sent = self._lat_pub_ns.pop(k, None)
        while self._lat_cmds:
            t_cmd, cmd = self._lat_cmds.popleft()
            if cmd == u or (math.isnan(cmd) and math.isnan(u)):
                if sent is not None:
                    self._latencies.append((k, sent, t_cmd))
                break
        for old in [i for i in self._lat_pub_ns if i < k - 100]:
            del self._lat_pub_ns[old]

    def _update_diag_values(self) -> None:
        self.diag.values.update({
            'sample': str(self.rig.index), 'commands': str(self.commands),
            'rejected_nonfinite': str(self.rejected), 'clamped': str(self.clamped),
            'watchdog_trips': str(self.watchdog_trips), 'missed_ticks': str(self.missed_ticks),
            'late_ticks': str(self.late_ticks), 'dropped_samples': str(self.dropped_samples),
            'clock_restarts': str(self.clock_restarts), 'held_command_V': f'{self.held:.4f}'})

    def drain(self, executor: object) -> None:
        """Nothing queued matters once stopped."""

    def on_shutdown(self) -> None:
        """Publish the final status and, when benchmarking, the latency log."""
        self.diag.publish_final(self.flush_time_left())
        if self.latency_log:
            data = {'latencies': self._latencies, 'tick_ns': self._tick_ns,
                    'ticks': self.ticks, 'missed_ticks': self.missed_ticks,
                    'late_ticks': self.late_ticks, 'dropped_samples': self.dropped_samples,
                    'samples': self.rig.index + 1 - self.dropped_samples,
                    'last_index': self.rig.index, 'commands': self.commands}
            Path(self.latency_log).write_text(json.dumps(data), encoding='utf-8')


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``plant`` executable."""
    return run(PlantNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
