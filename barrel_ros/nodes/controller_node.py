"""``controller``: the valve command for every sample (SMC or PIVF), behind a safety guard.

Event-driven: when sample k is complete — the estimate (which carries the sample as the
observer measured it: encoder angle and gauge port pressures) and the reference, matched by
``frame_id`` — it runs the preset's controller (a :class:`~barrel_ros.core.control.law.
Controller`: :class:`~barrel_ros.core.control.smc.SlidingModeController` or
:class:`~barrel_ros.core.control.pivf.PivfController`; the estimate's seven values are its
:class:`~barrel_ros.core.control.law.ControlSample` as they are) and publishes the command
(``/barrel/valve_command``, first: it is on the critical path) and its stamped copy with the
controller internals (``/barrel/controller/state``, stamp and ``frame_id`` of sample k).
Taking the sensor values from the estimate rather than from the sensor topics saves three
deliveries and a wake-up per sample, and pairs each estimate with exactly the sample it came
from.

Live tuning (:mod:`barrel_ros.core.control.tuning`): the active law's gains (``smc.*`` or
``pivf.*`` but ``u_max``; start-up values from the preset) and ``safety.soft_min_angle`` /
``safety.soft_max_angle`` are writable with ``ros2 param set``; every other parameter is
read-only. A change is checked (range, Hurwitz surface, loop-gain bound, soft-limit order) and
refused with the reason, or staged and applied before the next sample the node computes; the
node then publishes ``/barrel/controller/tuning`` stamped with that sample.

Safety (the same code faces the real rig; :class:`~barrel_ros.core.control.safety.CommandGate`,
the rule the offline loop applies too):

* A sample that is impossible for this rig (see :mod:`barrel_ros.core.control.safety`: non-finite,
  angle outside the mechanical range or stepping faster than the rig moves, pressure outside
  the transducers' range; the observer publishes a NaN estimate with the measured values for
  it), a non-finite estimate, a stream break (an index jump of more than
  ``safety.stale_periods`` ahead, or back) or (real time) no sample for
  ``safety.stale_periods`` periods → 0 V, ERROR on ``/diagnostics`` naming the reason,
  integrators zeroed. A stopped encoder or pressure stream, or a dead observer, stops the
  estimates, so it is seen here as a stale sample stream. Control resumes only after
  ``safety.recovery_samples`` consecutive valid samples (the observer went on over a short
  run of invalid samples, or re-initialised itself on the first valid one after a break, by
  the same rule); until then each sample gets 0 V and the level stays
  ERROR (not controlling), then returns to OK. While stale, 0 V is re-sent every period. In
  lockstep, time stands still without samples, so there is no staleness timer (the plant's
  lockstep timeout covers a stopped loop).
* Real time, once control has started: a reference that is late (the trajectory node starved
  for a moment: references are published ahead) is waited for; once none came for
  ``safety.stale_periods`` samples (the trajectory ended or stopped), every sample gets 0 V,
  with a WARN, so the valve never holds a command of a run that has ended, and the law's
  integral is cleared, so control resumes from the rig's state once references come again.
  Once control has begun, every sample the controller took gets one command and its state
  record: a sample still held for its reference when a later one is handled (its reference
  lost, or later than the wait) gets 0 V just before that one's command (the plant applies
  the newest it took: a record, not a dip of the valve).
* **The end of the run** (:class:`~barrel_ros.nodes.runtime.run_end.RunEnd`; in lockstep it
  only changes the status): the run config says how many samples the run has, the first
  reference where it starts. Once the run's last sample was handled (its command published),
  the run is complete: 0 V, OK ``run complete``, and a sensor stream that stops from then on
  is the end of the run, not a fault; every sample after the last one (the real rig streams
  on) gets 0 V at once, outside the run, and so does a sample of the run still held for its
  reference, or arriving late: nothing is controlled after the run's end. A stream that stops
  before the last sample is the stale-stream fault above.
* A message whose ``frame_id`` is not a sample index is counted and dropped.
* Soft angle limits: at or beyond ``safety.soft_max_angle`` a raising command (or at
  ``safety.soft_min_angle`` a lowering one) is replaced by 0 V, with a WARN.
* **Fail-safe stop** (real time): whatever ends the node — SIGINT/SIGTERM (taken by a thread of
  its own, :class:`~barrel_ros.nodes.runtime.StopSignals`), an exception in any callback, a
  run-time error — its first act is to publish 0 V and wait (bounded) until the plant or rig
  acknowledged it, before any draining; no command is published after it.
"""

from __future__ import annotations

import math
import sys
import threading
import time
import warnings
from collections.abc import Callable

from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from barrel_ros.core import contract
from barrel_ros.core.control.design import nominal_plant
from barrel_ros.core.control.law import Controller, ControlSample
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.control.safety import (
    CommandGate,
    Gate,
    GuardParams,
    SampleLimits,
    StreamGuard,
    soft_limit,
)
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.control.tuning import (
    LIVE_SAFETY,
    DesignBounds,
    controller_tuning,
    field_vector,
)
from barrel_ros.core.errors import SignalError
from barrel_ros.nodes import conversions, wire
from barrel_ros.nodes.runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import StartupError
from barrel_ros.nodes.runtime.join import SampleSlots
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    declare_common,
    declare_live,
    declare_section,
    stage_live_change,
)
from barrel_ros.nodes.runtime.qos import publisher_qos, reader_qos
from barrel_ros.nodes.runtime.run_end import RunEnd, ended
from barrel_ros.nodes.runtime.suite_node import SuiteNode

USAGE = """usage: controller [--ros-args --params-file FILE -p name:=value ...]

Controller node (SMC or PIVF). Subscribes to /barrel/estimate (which carries the measured
sample) and /barrel/reference; publishes /barrel/valve_command,
/barrel/controller/state and /diagnostics. Parameters: controller (smc|pivf), preset, mode,
rig_params, safety.stale_periods, safety.recovery_samples, safety.soft_min_angle,
safety.soft_max_angle."""

BUFFER = 64
_REF, _EST, _VERDICT = range(3)
#: The gate's decision for a sample, in its ``_VERDICT`` slot.
_CONTROL, _ZERO = 'control', 'zero'
#: How long the fail-safe 0 V waits for the plant's (or rig's) acknowledgement [s].
FAIL_SAFE_ACK = 0.5
#: Entries of the estimate: ξ̂1, ξ̂2, ξ̂3, d̂, then the measured angle, p1, p2.
_EST_FIELDS = len(contract.ESTIMATE.fields)


class ControllerNode(SuiteNode):
    """The controller node (see the module docstring)."""

    ROLE = 'controller'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        c = declare_common(self)
        self.common = c
        self.safety = GuardParams(**declare_section(self, GuardParams, 'safety',
                                                    writable=LIVE_SAFETY))
        s = self.safety
        if not s.soft_min_angle < s.soft_max_angle < c.rig.linkage.angle_max:
            msg = (f'controller: need 0 ≤ safety.soft_min_angle ({s.soft_min_angle:g}) < '
                   f'safety.soft_max_angle ({s.soft_max_angle:g}) < the end stop '
                   f'linkage.angle_max ({c.rig.linkage.angle_max:g}) rad')
            raise StartupError(msg)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            preset = load_preset(c.preset, plant=nominal_plant(c.rig))
        for w in caught:
            self.get_logger().warning(str(w.message))
        self.preset = preset
        self.law: Controller = preset.make_controller(c.controller)
        # live tuning: the law's gains and the soft limits (checked, staged, applied at a sample)
        declare_live(self, self.law.name, self.law.params, self.law.live_gains,
                     f'preset {preset.name}')
        self.tuning = controller_tuning(c.controller, preset, s,
                                        DesignBounds.for_preset(preset, c.rig.linkage.angle_max))
        self._u_max = self.law.params.u_max
        self.lockstep = c.mode == 'lockstep'
        self.gate = CommandGate(StreamGuard(s.stale_periods, c.sample_period,
                                            SampleLimits.for_rig(c.rig, s)),
                                s.recovery_samples)
        self.guard = self.gate.guard
        self.ran = False
        # The fail-safe stop: once set (under the lock), no command but 0 V is published.
        self._cmd_lock = threading.Lock()
        self.stopped = False
        self.no_reference = 0
        self._last_referenced = -1  # the latest sample controlled with its reference
        self.undecodable = 0
        # the two inputs of a sample, plus the verdict of its sensor check
        self._slots = SampleSlots(3, BUFFER)
        self.commands = 0
        self.zero_commands = 0
        self.soft_limited = 0
        #: The run's last sample (from the run config and the first reference). In lockstep
        #: it only changes the status: nothing comes after the last sample, and nothing is
        #: published that the offline loop does not.
        self.run_end: RunEnd | None = RunEnd(self, c.sample_period, c.run_id)
        #: The run's last sample was handled: a stream that ends now is the end of the run.
        self.reached_last = False
        self.run_completed = False
        #: Samples after the run's last (the rig streams on): 0 V each.
        self.after_run = 0
        self._zero = wire.encode_float64(0.0)
        self._state = wire.NamedVectorEncoder(contract.CONTROLLER_STATE.field_names)
        self.pub_cmd = self.create_publisher(
            Float64, contract.VALVE_COMMAND.name,
            publisher_qos(contract.VALVE_COMMAND, self.lockstep))
        self.pub_state = self.create_publisher(
            JointState, contract.CONTROLLER_STATE.name,
            publisher_qos(contract.CONTROLLER_STATE, self.lockstep))
        self.pub_tuning = self.create_publisher(
            JointState, contract.CONTROLLER_TUNING.name,
            publisher_qos(contract.CONTROLLER_TUNING, self.lockstep))
        self._tuning_msg = wire.NamedVectorEncoder(contract.CONTROLLER_TUNING.field_names)
        subs = []
        # The references arrive in bursts, up to 50 samples ahead (the trajectory's preview):
        # the reader keeps a join buffer's worth, so a burst never overwrites one unread.
        for topic, slot in ((contract.REFERENCE, _REF), (contract.ESTIMATE, _EST)):
            subs.append((topic, self.create_subscription(
                JointState, topic.name, self._slot_callback(slot),
                reader_qos(topic, self.lockstep, depth=BUFFER), raw=True)))
        self.diag = Diagnostics(self, 'barrel_ros/controller')
        self.setup_links(self.diag, [(contract.VALVE_COMMAND, self.pub_cmd),
                                     (contract.CONTROLLER_STATE, self.pub_state),
                                     (contract.CONTROLLER_TUNING, self.pub_tuning)], subs)
        self.diag.refresh = self._refresh
        self.diag.set(OK, f'{c.controller}/{preset.name}: waiting for samples',
                      publish_now=True)
        self.add_on_set_parameters_callback(
            lambda params: stage_live_change(self, self.tuning, params, self._slots.done,
                                             ended(self.run_end, self.reached_last)))

    def _refresh(self) -> None:
        self.diag.values = {
            'controller': self.common.controller, 'preset': self.preset.name,
            'commands': str(self.commands), 'zero_commands': str(self.zero_commands),
            'faults': str(self.gate.faults), 'soft_limited': str(self.soft_limited),
            'invalid_samples': str(self.guard.invalid_samples),
            'no_reference': str(self.no_reference),
            'malformed_messages': str(self._slots.malformed + self.undecodable),
            'late_messages': str(self._slots.stale), 'stream_resets': str(self._slots.resets),
            'conflicting_messages': str(self._slots.conflicts),
            'controlling': 'no' if self.gate.faulted or not self.ran or self.reached_last
            else 'yes',
            'last_sample': str(self._slots.done), 'after_run': str(self.after_run),
            'run_last_sample': str(self.run_end.last) if self.run_end is not None
            and self.run_end.last is not None else 'unknown',
            'tuning_changes': str(len(self.tuning.applied))}

    # ------------------------------------------------------------------ inputs
    def _slot_callback(self, slot: int) -> Callable[[bytes], None]:
        topic = (contract.REFERENCE if slot == _REF else contract.ESTIMATE).name

        def callback(data: bytes) -> None:
            try:
                msg = conversions.decode_joint_positions(data)
            except wire.WireError as err:
                self.undecodable += 1
                self.diag.set(WARN, f'malformed message on {topic} ({err}): dropped')
                return
            self._take(msg, slot, topic)
        return callback

    def _take(self, msg: wire.JointPositions, slot: int, topic: str) -> None:
        k = conversions.index_of_text(msg.frame_id)
        run_end = self.run_end
        if run_end is not None and k >= 0:
            if slot == _REF:
                run_end.saw_reference(k)
            elif run_end.after(k):
                self._after_run(k, msg)
                return
        self._join(k, msg, slot, topic)
        if self.reached_last and not self.run_completed:
            self._run_complete()  # after the last sample's own command

    def _join(self, k: int, msg: wire.JointPositions, slot: int, topic: str) -> None:
        """Store message ``msg`` of sample ``k``; handle the sample once it is complete."""
        slots = self._slots
        entry = slots.put(k, slot, msg)
        if entry is None:
            if k < 0:
                self.diag.set(WARN, f'malformed sample index {msg.frame_id[:40]!r} on {topic} '
                                    '(frame_id must be 1-12 ASCII digits): message dropped')
            elif k in slots.conflicted:
                self.diag.set(WARN, f'two messages for sample {k} on {topic} (a second '
                                    'writer?): 0 V for it')
            elif k >= 0 and slot == _EST:
                self.diag.set(WARN, f'an estimate for sample {k} arrived after the sample was '
                                    'handled (a second observer?): dropped')
            return
        self.running = True
        est = entry[_EST]
        if est is not None:
            assert isinstance(est, wire.JointPositions)
            self._handle(k, entry, est)

    def _handle(self, k: int, entry: list[object], est: wire.JointPositions) -> None:
        """Sample ``k``, whose estimate ``est`` came: its command, or wait for its reference."""
        if self.run_completed:  # a late sample of a run that has ended: 0 V, never control
            self._close(k)
            self._publish_zero(est)
            return
        if entry[_VERDICT] is None:
            entry[_VERDICT] = self._check_sample(k, est)
            if entry[_VERDICT] == _ZERO:
                self._close(k)
                self._publish_zero(est)
                return
        if entry[_REF] is None:
            # lockstep: it comes; before the first command: the run has not begun; a late
            # reference (the trajectory starved for a moment) is waited for, up to
            # safety.stale_periods samples after the last one: then 0 V
            if (self.lockstep or not self.ran
                    or k - self._last_referenced <= self.safety.stale_periods):
                return
            self._no_reference(k)
            return
        conflict = k in self._slots.conflicted
        self._close(k)
        if conflict:
            self.gate.faults += 1
            self.law.reset()
            self.diag.set(ERROR, f'sample {k}: two different messages for it on one topic (a '
                                 'second writer?): 0 V')
            self._publish_zero(est)
            return
        self._control(est, entry[_REF])

    def _no_reference(self, k: int) -> None:
        """No reference came for ``safety.stale_periods`` samples up to sample ``k``: 0 V.

        Sample ``k`` gets 0 V with its state record, and so does every earlier one still held
        for its reference (:meth:`_close`). The law's memory (its integral) is cleared, so
        control resumes with the references from the rig's state then, not from the one it had.
        """
        est = self._slots.pending[k][_EST]
        assert isinstance(est, wire.JointPositions)
        self.law.reset()
        self.no_reference += 1
        self._close(k)
        self._publish_zero(est)
        if self.diag.level == OK:
            self.diag.set(WARN, f'no reference since sample {self._last_referenced} (the '
                                'trajectory ended or stopped): 0 V')

    def _close(self, k: int) -> None:
        """Sample ``k`` is handled (whatever its command), and with it every sample before it.

        A sample before ``k`` still held for its reference (lost, or later than the wait) gets
        0 V with its state record first, in sample order (:meth:`_release_held`).
        """
        self._release_held(self._slots.close(k))
        if self.run_end is not None and self.run_end.is_last(k):
            self.reached_last = True

    def _release_held(self, forgotten: list[tuple[int, list[object]]]) -> None:
        """0 V and a state record for each forgotten sample held for its reference, in order.

        Once control has begun, every sample the controller took gets one command. Such a 0 V
        is published just before the command of the sample that supersedes it, and the plant
        (or rig) applies the newest command it took, so it is a record, not a dip of the valve;
        where nothing follows (the run's end), it is the 0 V. Before the first command the run
        has not begun: samples held then are outside it and are forgotten.
        """
        if not self.ran:
            return
        for _, entry in forgotten:
            est = entry[_EST]
            if est is None or entry[_VERDICT] != _CONTROL:
                continue
            assert isinstance(est, wire.JointPositions)
            self.no_reference += 1
            self._publish_zero(est)

    def _after_run(self, k: int, est: wire.JointPositions) -> None:
        """Sample ``k`` comes after the run's last (the rig streams on): 0 V, outside the run.

        The run is complete once the stream went past its last sample in sequence (the last
        one itself may have been lost); a stray index far ahead during the run is not its end.
        """
        self.after_run += 1
        self._publish_zero(est)
        if not self.reached_last and k - self._slots.done <= self.safety.stale_periods:
            self.reached_last = True
        if self.reached_last:
            self._run_complete()

    def _run_complete(self) -> None:
        """The run's last sample was handled: 0 V, OK, and no stale rule from now on."""
        if self.run_completed:
            return
        self.run_completed = True
        self.reached_last = True
        self.deadline = None
        # samples of the run still held for their references: 0 V, before the run's 0 V
        self._release_held(self._slots.drain())
        if self.after_run == 0 and not self.lockstep:
            self._command(0.0)  # the valve does not hold the last sample's command
            self.zero_commands += 1
        assert self.run_end is not None
        message = f'{self.run_end.describe()}: valve at 0 V'
        if self.diag.level == OK:  # (else set() logs it, as 'back to OK')
            self.get_logger().info(message)
        self.diag.set(OK, message, publish_now=True)

    def _check_sample(self, k: int, est: wire.JointPositions) -> str:
        """The gate's decision for sample ``k``: :data:`_CONTROL` or :data:`_ZERO`."""
        values = est.position
        now = est.stamp_ns * 1e-9 if self.lockstep else time.monotonic()
        gate = self.gate
        if len(values) < _EST_FIELDS:
            nan = math.nan
            allowed = gate.sample(k, now, nan, nan, nan)
            gate.message = (f'sample {k}: {contract.ESTIMATE.name} has {len(values)} entries, '
                            f'not {_EST_FIELDS} ({contract.ESTIMATE.field_names}): 0 V')
        else:
            xi1, xi2, xi3, d_hat, y, p1, p2 = values[:_EST_FIELDS]
            allowed = gate.sample(k, now, y, p1, p2, xi1, xi2, xi3, d_hat)
        if not self.lockstep:
            self._arm_stale_check(now)
        event = gate.event
        if event == Gate.FAULT:
            self.law.reset()
            self.diag.fault(gate.message)
        elif event == Gate.RECOVERED:
            self.law.reset()
            self.diag.set(OK, gate.message)
        elif event == Gate.RECOVERING:
            self.diag.set(ERROR, gate.message)
        return _CONTROL if allowed else _ZERO

    def _arm_stale_check(self, arrival: float) -> None:
        # Real time: the spin loop calls on_deadline when this sample is the last for
        # stale_periods periods; a sample arriving before then moves the deadline on.
        first = self.deadline is None
        self.deadline = arrival + self.guard.stale_after
        if first:
            self.wake_loop()

    def on_deadline(self, now: float) -> None:
        """Real time: no sample for ``stale_periods`` periods → 0 V, then 0 V every period.

        After the run's last sample, the stream ending is the end of the run (0 V, OK).
        """
        if self.reached_last:
            self._run_complete()
            return
        if not self.gate.stale(now):
            last = self.guard.last_arrival
            self.deadline = None if last is None else last + self.guard.stale_after
            return
        if self.gate.event == Gate.FAULT:
            self.law.reset()
            self.diag.fault(self.gate.message)
        self.deadline = now + self.common.sample_period
        if self.gate.faulted:
            self._command(0.0)
            self.zero_commands += 1

    # ------------------------------------------------------------------ outputs
    def _command(self, u: float) -> bool:
        """Publish valve command ``u`` [V] unless the fail-safe stop happened (then False).

        A command that is not a finite number within ±u_max is never published: 0 V instead.
        """
        if not (math.isfinite(u) and abs(u) <= self._u_max):
            self.diag.set(ERROR, f'refused to publish a valve command of {u!r} V: 0 V')
            u = 0.0
        with self._cmd_lock:
            if self.stopped:
                return False
            self.pub_cmd.publish(self._zero if u == 0.0 else wire.encode_float64(u))
            return True

    def _publish_zero(self, est: wire.JointPositions) -> None:
        if self.tuning.pending:
            self._apply_tuning(est)
        if not self._command(0.0):
            return
        self.pub_state.publish(self._state.encode(est.stamp_ns, est.frame_id, (
            0.0, math.nan, self.law.integral, 0.0, math.nan)))
        self.zero_commands += 1

    def _control(self, est_msg: wire.JointPositions, ref_msg: object) -> None:
        assert isinstance(ref_msg, wire.JointPositions)
        if self.tuning.pending:
            self._apply_tuning(est_msg)
        r = ref_msg.position
        sample = ControlSample(*est_msg.position[:_EST_FIELDS])
        y = sample.angle
        try:
            if len(r) < 4 or not all(math.isfinite(v) for v in r[:4]):
                raise SignalError(f'reference {r[:4]} is not four finite numbers')
            out = self.law.update(Reference(r[0], r[1], r[2], r[3]), sample)
        except SignalError as err:
            self.gate.faults += 1
            self.law.reset()
            self.diag.set(ERROR, f'sample {est_msg.frame_id}: {err}: 0 V')
            self._publish_zero(est_msg)
            return
        u, limited = soft_limit(out.u, y, self.safety.soft_min_angle, self.safety.soft_max_angle)
        if limited:
            self.soft_limited += 1
            self.diag.set(WARN, f'soft angle limit: {math.degrees(y):.2f}° is outside '
                                f'[{math.degrees(self.safety.soft_min_angle):.2f}, '
                                f'{math.degrees(self.safety.soft_max_angle):.2f}]°; '
                                f'{out.u:.3f} V replaced by 0 V')
        elif self.diag.level != OK:
            self.diag.set(OK, 'running')
        self._last_referenced = int(est_msg.frame_id)
        if not self._command(u):
            return
        self.pub_state.publish(self._state.encode(est_msg.stamp_ns, est_msg.frame_id, (
            u, out.s, out.integral, 1.0 if out.saturated else 0.0, out.tracking_error)))
        self.commands += 1
        if not self.ran:
            self.ran = True
            self.diag.set(OK, 'running')

    # ------------------------------------------------------------------ live tuning
    def _apply_tuning(self, est: wire.JointPositions) -> None:
        """Apply the staged change from sample ``est`` on (before its command) and record it."""
        change = self.tuning.take(int(est.frame_id))
        if change is None:
            return
        self.law.retune(self.tuning.section(self.law.name))
        self.safety = self.tuning.section('safety')
        self.pub_tuning.publish(self._tuning_msg.encode(est.stamp_ns, est.frame_id, field_vector(
            contract.CONTROLLER_TUNING.fields, change.values)))
        self.get_logger().info(f'sample {change.index}: applied {dict(change.values)}')

    def on_stop_signal(self, name: str) -> None:
        """The signal thread: 0 V at once (real time)."""
        self.fail_safe(f'stopping on {name}')

    def fail_safe(self, reason: str) -> None:
        """Real time: publish 0 V (no command after it) and wait until the plant acknowledged.

        Lockstep runs are emulator-only and stop between samples; their bags stay identical to
        the offline loop's, so nothing extra is published.
        """
        if self.lockstep:
            return
        with self._cmd_lock:
            if self.stopped:
                return
            self.pub_cmd.publish(self._zero)
            self.stopped = True
        self.zero_commands += 1
        self.get_logger().info(f'fail-safe: valve commanded to 0 V ({reason})')
        if not self.pub_cmd.wait_for_all_acked(Duration(seconds=FAIL_SAFE_ACK)):
            self.get_logger().warning('fail-safe: the 0 V command was not acknowledged within '
                                      f'{FAIL_SAFE_ACK:g} s by every subscriber')

    def on_shutdown(self) -> None:
        """Publish the final status (the 0 V went out in :meth:`fail_safe`, first)."""
        self.diag.publish_final(self.flush_time_left())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``controller`` executable."""
    return run(ControllerNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
