"""``controller``: the valve command for every sample (SMC or PIVF), behind a safety guard.

Event-driven: when sample k is complete — encoder and both pressures, the reference, and the
estimate (SMC; any controller in lockstep), matched by ``frame_id`` — it runs the preset's
controller (:class:`~barrel_ros.core.control.smc.SlidingModeController` or
:class:`~barrel_ros.core.control.pivf.PivfController`) and publishes the command
(``/barrel/valve_command``, first: it is on the critical path) and its stamped copy with the
controller internals (``/barrel/controller/state``, stamp and ``frame_id`` of sample k).

Safety (the same code faces the real rig):

* A sample whose encoder or pressure is NaN/inf, a jump of more than ``safety.stale_periods``
  in the sample index, or (real time) no sample for ``safety.stale_periods`` periods → 0 V,
  ERROR on ``/diagnostics``, integrators zeroed. Control resumes only after
  ``safety.recovery_samples`` consecutive valid samples (the observer re-initialised itself on
  the first of them, by the same rule); until then each sample gets 0 V. While stale, 0 V is
  re-sent every period. In lockstep, time stands still without samples, so there is no
  staleness timer (the plant's lockstep timeout covers a stopped loop).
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
from sensor_msgs.msg import FluidPressure, JointState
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

Controller node (SMC or PIVF). Subscribes to /barrel/encoder, /barrel/pressure_a,
/barrel/pressure_b, /barrel/reference, /barrel/estimate; publishes /barrel/valve_command,
/barrel/controller/state and /diagnostics. Parameters: controller (smc|pivf), preset, mode,
rig_params, safety.stale_periods, safety.recovery_samples, safety.soft_min_angle,
safety.soft_max_angle."""

BUFFER = 64
#: A decoded input message.
Fields = wire.JointStateFields | wire.FluidPressureFields
_ENC, _PA, _PB, _REF, _EST, _VERDICT = range(6)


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
        # PIVF needs no estimate, but in lockstep every per-sample stream is part of the
        # handshake (the observer must never fall behind, or the run would not be repeatable).
        self.need_estimate = self.smc or self.lockstep
        self.atm = c.atmospheric
        self.guard = StreamGuard(s.stale_periods, c.sample_period)
        self.faulted = False
        self.valid_run = 0
        self.ran = False
        # the five inputs of a sample, plus the verdict of its sensor check
        self._slots = runtime.SampleSlots(6, BUFFER)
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
        for topic, slot, mtype, decode in (
                (contract.ENCODER, _ENC, JointState, cv.decode_joint_state),
                (contract.PRESSURE_A, _PA, FluidPressure, cv.decode_fluid_pressure),
                (contract.PRESSURE_B, _PB, FluidPressure, cv.decode_fluid_pressure),
                (contract.REFERENCE, _REF, JointState, cv.decode_joint_state),
                (contract.ESTIMATE, _EST, JointState, cv.decode_joint_state)):
            subs.append((topic, self.create_subscription(
                mtype, topic.name, self._slot_callback(slot, decode), runtime.sample_qos(topic),
                raw=True)))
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
    def _slot_callback(self, slot: int,
                       decode: Callable[[bytes], Fields]) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            try:
                msg = decode(data)
            except wire.WireError as err:
                self.diag.set(WARN, f'malformed message on input {slot} ({err}): dropped')
                return
            self._take(msg, slot)
        return callback

    def _take(self, msg: Fields, slot: int) -> None:
        k = cv.index_of_text(msg.frame_id)
        entry = self._slots.put(k, slot, msg)
        if entry is None:
            return
        self.running = True
        if entry[_ENC] is None or entry[_PA] is None or entry[_PB] is None:
            return
        if entry[_VERDICT] is None:
            verdict = self._check_sensors(k, entry)
            entry[_VERDICT] = verdict
            if verdict == Verdict.INVALID or self.faulted:
                self._slots.close(k)
                enc = entry[_ENC]
                assert isinstance(enc, wire.JointStateFields)
                self._publish_zero(enc)
                return
        if entry[_REF] is None or (self.need_estimate and entry[_EST] is None):
            return
        self._slots.close(k)
        self._control(entry)

    def _check_sensors(self, k: int, entry: list[object]) -> str:
        enc, pa, pb = entry[_ENC], entry[_PA], entry[_PB]
        assert isinstance(enc, wire.JointStateFields)
        assert isinstance(pa, wire.FluidPressureFields)
        assert isinstance(pb, wire.FluidPressureFields)
        y = enc.position[0] if enc.position else math.nan
        now = enc.stamp_ns * 1e-9 if self.lockstep else time.monotonic()
        verdict = self.guard.sample(k, now, y, pa.fluid_pressure, pb.fluid_pressure)
        if not self.lockstep:
            self._arm_stale_check(now)
        if verdict == Verdict.INVALID:
            self._fault(f'sample {k}: non-finite encoder/pressure (y={y}, '
                        f'pa={pa.fluid_pressure}, pb={pb.fluid_pressure}): 0 V')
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
    def _publish_zero(self, enc: wire.JointStateFields) -> None:
        self.pub_cmd.publish(self._zero)
        self.pub_state.publish(self._state.encode(enc.stamp_ns, enc.frame_id, (
            0.0, math.nan, self.law.integral, 0.0)))
        self.zero_commands += 1

    def _control(self, entry: list[object]) -> None:
        enc, pa, pb, ref_msg, est_msg = entry[:_VERDICT]
        assert isinstance(enc, wire.JointStateFields)
        assert isinstance(pa, wire.FluidPressureFields)
        assert isinstance(pb, wire.FluidPressureFields)
        assert isinstance(ref_msg, wire.JointStateFields)
        r = ref_msg.position
        y = enc.position[0]
        p1 = cv.gauge(pa.fluid_pressure, self.atm)
        p2 = cv.gauge(pb.fluid_pressure, self.atm)
        try:
            if len(r) < 4:
                raise SignalError('reference message has fewer than 4 entries')
            ref = Reference(r[0], r[1], r[2], r[3])
            out: ControlOutput
            if isinstance(self.law, SlidingModeController):
                assert isinstance(est_msg, wire.JointStateFields)
                e = est_msg.position
                if len(e) < 4:
                    raise SignalError('estimate message has fewer than 4 entries')
                est = Estimate(e[0], e[1], e[2], e[3], e[2] - e[3], False)
                out = self.law.update(ref, est, p1, p2)
            else:
                out = self.law.update(ref, y)
        except SignalError as err:
            self._fault(f'sample {enc.frame_id}: {err}: 0 V')
            self._publish_zero(enc)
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
        self.pub_state.publish(self._state.encode(enc.stamp_ns, enc.frame_id, (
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
