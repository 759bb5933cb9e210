"""``controller``: the valve command for every sample (SMC or PIVF), behind a safety guard.

Event-driven: when sample k is complete — the estimate (which carries the sample as the
observer measured it: encoder angle and gauge port pressures) and the reference, matched by
``frame_id`` — it runs the preset's controller
(:class:`~barrel_ros.core.control.smc.SlidingModeController` or
:class:`~barrel_ros.core.control.pivf.PivfController`) and publishes the command
(``/barrel/valve_command``, first: it is on the critical path) and its stamped copy with the
controller internals (``/barrel/controller/state``, stamp and ``frame_id`` of sample k).
Taking the sensor values from the estimate rather than from the sensor topics saves three
deliveries and a wake-up per sample, and pairs each estimate with exactly the sample it came
from.

Safety (the same code faces the real rig):

* A sample whose encoder, pressure or estimate is NaN/inf (the observer publishes a NaN
  estimate, with the measured values, for an invalid sensor sample), a jump of more than
  ``safety.stale_periods`` in the sample index, or (real time) no sample for
  ``safety.stale_periods`` periods → 0 V, ERROR on ``/diagnostics``, integrators zeroed. A
  stopped encoder or pressure stream stops the observer's estimates, so it is seen here as a
  stale sample stream. Control resumes only after ``safety.recovery_samples`` consecutive valid
  samples (the observer re-initialised itself on the first of them, by the same rule); until
  then each sample gets 0 V. While stale, 0 V is re-sent every period. In lockstep, time stands
  still without samples, so there is no staleness timer (the plant's lockstep timeout covers a
  stopped loop).
* Soft angle limits: at or beyond ``safety.soft_max_angle`` a raising command (or at
  ``safety.soft_min_angle`` a lowering one) is replaced by 0 V, with a WARN.
* At shutdown (real time) a last 0 V is sent.
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable

from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from barrel_ros.core import contract
from barrel_ros.core.control.observer import Estimate
from barrel_ros.core.control.pivf import PivfController
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.control.safety import GuardParams, StreamGuard, Verdict, soft_limit
from barrel_ros.core.control.smc import ControlOutput, SlidingModeController
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.errors import SignalError
from barrel_ros.core.loop import nominal_plant
from barrel_ros.nodes import conversions as cv
from barrel_ros.nodes import runtime, wire
from barrel_ros.nodes.runtime import ERROR, OK, WARN

USAGE = """usage: controller [--ros-args --params-file FILE -p name:=value ...]

Controller node (SMC or PIVF). Subscribes to /barrel/estimate (which carries the measured
sample) and /barrel/reference; publishes /barrel/valve_command,
/barrel/controller/state and /diagnostics. Parameters: controller (smc|pivf), preset, mode,
rig_params, safety.stale_periods, safety.recovery_samples, safety.soft_min_angle,
safety.soft_max_angle."""

BUFFER = 64
_REF, _EST, _VERDICT = range(3)
#: Entries of the estimate: ξ̂1, ξ̂2, ξ̂3, d̂, then the measured angle, p1, p2.
_EST_FIELDS = len(contract.ESTIMATE.fields)


class ControllerNode(runtime.SuiteNode):
    """The controller node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('controller')
        c = runtime.declare_common(self)
        self.common = c
        self.safety = GuardParams(**runtime.declare_section(self, GuardParams, 'safety'))
        s = self.safety
        if not s.soft_min_angle < s.soft_max_angle < c.rig.linkage.angle_max:
            msg = (f'controller: need 0 ≤ safety.soft_min_angle ({s.soft_min_angle:g}) < '
                   f'safety.soft_max_angle ({s.soft_max_angle:g}) < the end stop '
                   f'linkage.angle_max ({c.rig.linkage.angle_max:g}) rad')
            raise runtime.StartupError(msg)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            preset = load_preset(c.preset, plant=nominal_plant(c.rig))
        for w in caught:
            self.get_logger().warning(str(w.message))
        self.preset = preset
        self.law: SlidingModeController | PivfController = (
            preset.make_smc() if c.controller == 'smc' else preset.make_pivf())
        self.smc = isinstance(self.law, SlidingModeController)
        self.lockstep = c.mode == 'lockstep'
        self.guard = StreamGuard(s.stale_periods, c.sample_period)
        self.faulted = False
        self.valid_run = 0
        self.ran = False
        # the two inputs of a sample, plus the verdict of its sensor check
        self._slots = runtime.SampleSlots(3, BUFFER)
        self.commands = 0
        self.zero_commands = 0
        self.soft_limited = 0
        self.faults = 0
        self._zero = wire.encode_float64(0.0)
        self._state = wire.NamedVectorEncoder(contract.CONTROLLER_STATE.field_names)
        self.pub_cmd = self.create_publisher(
            Float64, contract.VALVE_COMMAND.name,
            runtime.publisher_qos(contract.VALVE_COMMAND, self.lockstep))
        self.pub_state = self.create_publisher(
            JointState, contract.CONTROLLER_STATE.name,
            runtime.publisher_qos(contract.CONTROLLER_STATE, self.lockstep))
        subs = []
        # The references arrive in bursts, up to 50 samples ahead (the trajectory's preview):
        # the reader keeps a join buffer's worth, so a burst never overwrites one unread.
        for topic, slot in ((contract.REFERENCE, _REF), (contract.ESTIMATE, _EST)):
            subs.append((topic, self.create_subscription(
                JointState, topic.name, self._slot_callback(slot),
                runtime.reader_qos(topic, self.lockstep, depth=BUFFER), raw=True)))
        self.diag = runtime.Diagnostics(self, 'barrel_ros/controller')
        self.setup_links(self.diag, [(contract.VALVE_COMMAND, self.pub_cmd),
                                     (contract.CONTROLLER_STATE, self.pub_state)], subs)
        self.diag.refresh = self._refresh
        self.diag.set(OK, f'{c.controller}/{preset.name}: waiting for samples',
                      publish_now=True)

    def _refresh(self) -> None:
        self.diag.values = {
            'controller': self.common.controller, 'preset': self.preset.name,
            'commands': str(self.commands), 'zero_commands': str(self.zero_commands),
            'faults': str(self.faults), 'soft_limited': str(self.soft_limited),
            'invalid_samples': str(self.guard.invalid_samples),
            'last_sample': str(self._slots.done)}

    # ------------------------------------------------------------------ inputs
    def _slot_callback(self, slot: int) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            try:
                msg = cv.decode_joint_positions(data)
            except wire.WireError as err:
                topic = (contract.REFERENCE if slot == _REF else contract.ESTIMATE).name
                self.diag.set(WARN, f'malformed message on {topic} ({err}): dropped')
                return
            self._take(msg, slot)
        return callback

    def _take(self, msg: wire.JointPositions, slot: int) -> None:
        k = cv.index_of_text(msg.frame_id)
        entry = self._slots.put(k, slot, msg)
        if entry is None:
            return
        self.running = True
        est = entry[_EST]
        if est is None:
            return
        assert isinstance(est, wire.JointPositions)
        if entry[_VERDICT] is None:
            verdict = self._check_sample(k, est)
            entry[_VERDICT] = verdict
            if verdict == Verdict.INVALID or self.faulted:
                self._slots.close(k)
                self._publish_zero(est)
                return
        if entry[_REF] is None:
            return
        self._slots.close(k)
        self._control(est, entry[_REF])

    def _check_sample(self, k: int, est: wire.JointPositions) -> str:
        values = est.position
        now = est.stamp_ns * 1e-9 if self.lockstep else time.monotonic()
        if len(values) < _EST_FIELDS:
            verdict = self.guard.sample(k, now, math.nan)
            detail = (f'{contract.ESTIMATE.name} has {len(values)} entries, not '
                      f'{_EST_FIELDS} ({contract.ESTIMATE.field_names})')
        else:
            verdict = self.guard.sample(k, now, *values)
            detail = (f'non-finite sample or estimate (y={values[4]}, p1={values[5]}, '
                      f'p2={values[6]}, estimate={values[:4]})')
        if not self.lockstep:
            self._arm_stale_check(now)
        if verdict == Verdict.INVALID:
            self._fault(f'sample {k}: {detail}: 0 V')
        elif verdict == Verdict.RESTART:
            if self.ran and not self.faulted:
                # a gap in the stream that the timer did not see (index jump)
                self._fault(f'sample {k}: the stream jumped from sample '
                            f'{self._slots.done}: 0 V, re-initialising')
            self.valid_run = 1
        else:
            self.valid_run += 1
        if self.faulted and verdict != Verdict.INVALID and (
                self.valid_run >= self.safety.recovery_samples):
            self.faulted = False
            self.law.reset()
            self.diag.set(OK, f'recovered at sample {k} after {self.valid_run} valid samples: '
                              'control resumed (integrators zeroed)')
        elif self.faulted and verdict != Verdict.INVALID:
            self.diag.set(WARN, f'recovering: {self.valid_run}/{self.safety.recovery_samples} '
                                'valid samples, commanding 0 V')
        return verdict

    def _fault(self, message: str) -> None:
        if not self.faulted:
            self.faults += 1
        self.faulted = True
        self.valid_run = 0
        self.law.reset()
        self.diag.set(ERROR, message)

    def _arm_stale_check(self, arrival: float) -> None:
        # Real time: the spin loop calls on_deadline when this sample is the last for
        # stale_periods periods; a sample arriving before then moves the deadline on.
        first = self.deadline is None
        self.deadline = arrival + self.guard.stale_after
        if first:
            self.wake_loop()

    def on_deadline(self, now: float) -> None:
        """Real time: no sample for ``stale_periods`` periods → 0 V, then 0 V every period."""
        if not self.guard.is_stale(now):
            last = self.guard.last_arrival
            self.deadline = None if last is None else last + self.guard.stale_after
            return
        if self.ran and not self.faulted:
            self._fault(f'no sensor sample for {self.safety.stale_periods} periods '
                        f'(last: sample {self._slots.done}): 0 V')
        self.deadline = now + self.common.sample_period
        if self.faulted:
            self.pub_cmd.publish(self._zero)
            self.zero_commands += 1

    # ------------------------------------------------------------------ outputs
    def _publish_zero(self, est: wire.JointPositions) -> None:
        self.pub_cmd.publish(self._zero)
        self.pub_state.publish(self._state.encode(est.stamp_ns, est.frame_id, (
            0.0, math.nan, self.law.integral, 0.0)))
        self.zero_commands += 1

    def _control(self, est_msg: wire.JointPositions, ref_msg: object) -> None:
        assert isinstance(ref_msg, wire.JointPositions)
        r = ref_msg.position
        xi1, xi2, xi3, d_hat, y, p1, p2 = est_msg.position[:_EST_FIELDS]
        try:
            if len(r) < 4:
                raise SignalError('reference message has fewer than 4 entries')
            ref = Reference(r[0], r[1], r[2], r[3])
            out: ControlOutput
            if isinstance(self.law, SlidingModeController):
                est = Estimate(xi1, xi2, xi3, d_hat, xi3 - d_hat, False)
                out = self.law.update(ref, est, p1, p2)
            else:
                out = self.law.update(ref, y)
        except SignalError as err:
            self._fault(f'sample {est_msg.frame_id}: {err}: 0 V')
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
        self.pub_cmd.publish(wire.encode_float64(u))
        self.pub_state.publish(self._state.encode(est_msg.stamp_ns, est_msg.frame_id, (
            u, out.s, self.law.integral, 1.0 if out.saturated else 0.0)))
        self.commands += 1
        if not self.ran:
            self.ran = True
            self.diag.set(OK, 'running')

    def on_shutdown(self) -> None:
        """Real time: leave the valve at 0 V (a real rig keeps the last command)."""
        if not self.lockstep:
            self.pub_cmd.publish(self._zero)
            self.pub_cmd.wait_for_all_acked(Duration(seconds=0.5))
        self.diag.publish()


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``controller`` executable."""
    return runtime.run(ControllerNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
