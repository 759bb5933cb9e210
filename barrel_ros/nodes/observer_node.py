"""``observer``: the extended state observer, one estimate per sensor sample.

Event-driven: when the encoder and both pressures of sample k (matched by ``frame_id``) have
arrived, it updates the preset's :class:`~barrel_ros.core.control.observer.ExtendedStateObserver`
(gauge pressures, as the core takes them) and publishes ``/barrel/estimate`` with the stamp and
``frame_id`` of sample k: the estimate, then the measured angle and gauge pressures it used.
The controller takes the sample from this message alone, so each sensor message reaches two
readers (observer, recorder) rather than three, and the controller wakes once per sample.

Safety (:class:`~barrel_ros.core.control.safety.StreamGuard`, the same rule as the controller's
and the offline loop's): a sample that is impossible for this rig and its sensors (non-finite,
an angle outside the mechanical range or a step faster than the rig moves, a pressure outside
the transducers' range) gets a NaN estimate (with the values as measured, so the controller
sees them and commands 0 V), is never integrated, raises ERROR with the reason, and breaks the
stream. After invalid samples only, in sequence and no more than ``safety.stale_periods`` of
them, the observer goes on from its state and predicts over them, as over samples the stream
lost (re-initialised at zero velocity while the barrel moves, the law pushed it on until it had
to brake at full scale: seen in ``test/nodes/test_faults.py``); after a longer run of them, or
a break (an index jump of more than ``safety.stale_periods`` ahead or any jump back, or as long
a silence), it is re-initialised from the next valid sample, as at start-up. A message whose
``frame_id`` is not a sample index is counted and dropped.
Samples missing in sequence (the rig's dropped frames, fewer than ``safety.stale_periods``) are
periods the observer's prediction spans (``ExtendedStateObserver.update(..., periods)``).

Live tuning (:mod:`barrel_ros.core.control.tuning`): ``observer.omega0``, ``levant_gain``,
``h1``, ``h2``, ``h3`` (start-up values from the preset) are writable with ``ros2 param set``;
a change is checked (range, ω0·T bound) and refused with the reason, or staged and applied
before the next sample is estimated (the state is kept); the node then publishes
``/barrel/observer/tuning`` stamped with that sample.

The end of the run (:class:`~barrel_ros.nodes.runtime.run_end.RunEnd`): the run
config says how many samples the run has; the first reference says where it starts (read
from a polled subscription to ``/barrel/reference`` until the first one came, then dropped).
Once the run's last sample was handled, the run is complete (OK, ``run complete``) and a
stream that stops is the end of the run, not a stale stream (ERROR).
"""

from __future__ import annotations

import math
import sys
import time
import warnings
from collections.abc import Callable

from rclpy.subscription import Subscription
from sensor_msgs.msg import FluidPressure, JointState

from barrel_ros.core import contract
from barrel_ros.core.control.design import nominal_plant
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.control.safety import GuardParams, SampleLimits, StreamGuard, Verdict
from barrel_ros.core.control.tuning import (
    LIVE_OBSERVER,
    DesignBounds,
    field_vector,
    observer_tuning,
)
from barrel_ros.nodes import conversions, wire
from barrel_ros.nodes.runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.join import SampleSlots
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import (
    declare_common,
    declare_live,
    declare_section,
    stage_live_change,
)
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.qos import publisher_qos, reader_qos
from barrel_ros.nodes.runtime.run_end import RunEnd, ended
from barrel_ros.nodes.runtime.suite_node import SuiteNode

USAGE = """usage: observer [--ros-args --params-file FILE -p name:=value ...]

Extended state observer node. Subscribes to /barrel/encoder, /barrel/pressure_a,
/barrel/pressure_b; publishes /barrel/estimate (per sample, same stamp and frame_id: the
estimate and the measured sample) and /diagnostics. Parameters: preset, rig_params, mode,
safety.stale_periods."""

#: A decoded sensor message.
Fields = wire.JointPositions | wire.FluidPressureFields
#: Samples kept while waiting for the rest of a sample's messages.
BUFFER = 64
#: The inputs, by slot.
_TOPICS = (contract.ENCODER.name, contract.PRESSURE_A.name, contract.PRESSURE_B.name)


class ObserverNode(SuiteNode):
    """The observer node (see the module docstring)."""

    ROLE = 'observer'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        c = declare_common(self)
        self.common = c
        guard = GuardParams(**declare_section(self, GuardParams, 'safety'))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            preset = load_preset(c.preset, plant=nominal_plant(c.rig))
        for w in caught:
            self.get_logger().warning(str(w.message))
        self.observer = preset.make_observer()
        declare_live(self, 'observer', preset.observer, LIVE_OBSERVER, f'preset {preset.name}')
        self.tuning = observer_tuning(preset.observer,
                                      DesignBounds.for_preset(preset, c.rig.linkage.angle_max))
        self.lockstep = c.mode == 'lockstep'
        self.guard = StreamGuard(guard.stale_periods, c.sample_period,
                                 SampleLimits.for_rig(c.rig, guard))
        self.atm = c.atmospheric
        self._slots = SampleSlots(3, BUFFER)
        self.estimates = 0
        self.restarts = 0
        self.undecodable = 0
        self._est = wire.NamedVectorEncoder(contract.ESTIMATE.field_names)
        self.pub = self.create_publisher(
            JointState, contract.ESTIMATE.name,
            publisher_qos(contract.ESTIMATE, c.mode == 'lockstep'))
        self.pub_tuning = self.create_publisher(
            JointState, contract.OBSERVER_TUNING.name,
            publisher_qos(contract.OBSERVER_TUNING, self.lockstep))
        self._tuning_msg = wire.NamedVectorEncoder(contract.OBSERVER_TUNING.field_names)
        inputs: tuple[tuple[contract.Topic, type, Callable[[bytes], Fields]], ...] = (
            (contract.ENCODER, JointState, conversions.decode_joint_positions),
            (contract.PRESSURE_A, FluidPressure, conversions.decode_fluid_pressure),
            (contract.PRESSURE_B, FluidPressure, conversions.decode_fluid_pressure))
        subs = [(topic, self.create_subscription(
            mtype, topic.name, self._slot_callback(slot, decode),
            reader_qos(topic, self.lockstep),
            raw=True)) for slot, (topic, mtype, decode) in enumerate(inputs)]
        #: The run's last sample; the first reference is taken from a polled subscription
        #: (best effort: it never holds the writer up), dropped once it came.
        self.run_end: RunEnd | None = RunEnd(self, c.sample_period, c.run_id)
        self._references: Subscription | None = self.create_polled_subscription(
            JointState, contract.REFERENCE.name,
            reader_qos(contract.REFERENCE, False, depth=BUFFER))
        #: The run's last sample was handled: a stream that ends now is the end of the run.
        self.reached_last = False
        self.diag = Diagnostics(self, 'barrel_ros/observer')
        self.setup_links(self.diag, [(contract.ESTIMATE, self.pub),
                                     (contract.OBSERVER_TUNING, self.pub_tuning)], subs)
        self.diag.refresh = self._refresh
        self.diag.set(OK, f'preset {preset.name}: waiting for samples', publish_now=True)
        self.add_on_set_parameters_callback(
            lambda params: stage_live_change(self, self.tuning, params, self._slots.done,
                                             ended(self.run_end, self.reached_last)))

    def _refresh(self) -> None:
        now = self._now(None)
        if (not self.lockstep and not self.reached_last and self.guard.is_stale(now)
                and self.diag.level < ERROR):
            self.diag.level, self.diag.message = ERROR, 'sensor stream is stale'
        slots = self._slots
        self.diag.values = {'estimates': str(self.estimates), 'restarts': str(self.restarts),
                            'invalid_samples': str(self.guard.invalid_samples),
                            'malformed_messages': str(slots.malformed + self.undecodable),
                            'late_messages': str(slots.stale),
                            'conflicting_messages': str(slots.conflicts),
                            'stream_resets': str(slots.resets),
                            'last_sample': str(slots.done),
                            'tuning_changes': str(len(self.tuning.applied))}

    def _now(self, msg: wire.JointPositions | None) -> float:
        # Lockstep: the sample's own time (deterministic); real time: the steady clock.
        if self.lockstep and msg is not None:
            return msg.stamp_ns * 1e-9
        return time.monotonic()

    def _slot_callback(self, slot: int,
                       decode: Callable[[bytes], Fields]) -> Callable[[bytes], None]:
        def callback(data: bytes) -> None:
            try:
                msg = decode(data)
            except wire.WireError as err:
                self.undecodable += 1
                self.diag.set(WARN, f'malformed message on {_TOPICS[slot]} ({err}): dropped')
                return
            self._take(msg, slot)
        return callback

    def _take(self, msg: Fields, slot: int) -> None:
        k = conversions.index_of_text(msg.frame_id)
        slots = self._slots
        entry = slots.put(k, slot, msg)
        if entry is None:
            if k < 0:
                self.diag.set(WARN, f'malformed sample index {msg.frame_id[:40]!r} on '
                                    f'{_TOPICS[slot]} (frame_id must be 1-12 ASCII digits): '
                                    'message dropped')
            elif k in slots.conflicted:
                self.diag.set(WARN, f'two messages for sample {k} on {_TOPICS[slot]} (a second '
                                    'writer?): the sample is invalid')
            else:
                self.diag.set(WARN, f'a message for sample {k} on {_TOPICS[slot]} arrived after '
                                    'the sample was complete (a second writer?): dropped')
            return
        self.running = True
        if entry[0] is None or entry[1] is None or entry[2] is None:
            return
        self._slots.close(k)
        if self._references is not None:
            self._first_reference()
        enc, pa, pb = entry
        assert isinstance(enc, wire.JointPositions)
        assert isinstance(pa, wire.FluidPressureFields)
        assert isinstance(pb, wire.FluidPressureFields)
        self._process(k, enc, pa, pb)
        if self.run_end is not None and self.run_end.is_last(k):
            self.reached_last = True
            message = f'{self.run_end.describe()}: the stream may end now'
            if self.diag.level == OK:  # (else set() logs it, as 'back to OK')
                self.get_logger().info(message)
            self.diag.set(OK, message, publish_now=True)

    def _first_reference(self) -> None:
        """Take the references that came; once one did, the run's first sample is known."""
        assert self._references is not None
        assert self.run_end is not None
        for data, _ in take_all(self._references):
            try:
                k = conversions.index_of_text(conversions.decode_joint_positions(data).frame_id)
            except wire.WireError:
                continue
            if k >= 0:
                self.run_end.saw_reference(k)
        if self.run_end.first is not None:
            self.destroy_polled_subscription(self._references)
            self._references = None

    def _process(self, k: int, enc: wire.JointPositions, pa: wire.FluidPressureFields,
                 pb: wire.FluidPressureFields) -> None:
        if self.tuning.pending:
            self._apply_tuning(enc)
        y = float(enc.position[0]) if len(enc.position) else float('nan')
        p1 = conversions.gauge(float(pa.fluid_pressure), self.atm)
        p2 = conversions.gauge(float(pb.fluid_pressure), self.atm)
        conflict = k in self._slots.conflicted
        nan = math.nan
        previous = self.guard.last_index
        verdict = self.guard.sample(k, self._now(enc), *((nan, nan, nan) if conflict
                                                         else (y, p1, p2)))
        if verdict == Verdict.INVALID:
            # skipped, as a sample the stream lost: the next valid one's update predicts over
            # it (re-initialised only if the stream stays invalid longer than stale_periods)
            reason = ('two different messages for it on one topic (a second writer?)'
                      if conflict else self.guard.reason)
            self.diag.fault(f'sample {k}: {reason}: NaN estimate; skipped')
            self.pub.publish(self._est.encode(enc.stamp_ns, enc.frame_id,
                                              (nan, nan, nan, nan, y, p1, p2)))
            return
        resume = self.guard.resume_periods if verdict == Verdict.RESTART else 0
        if verdict == Verdict.RESTART and resume:
            self.diag.set(WARN, f'stream resumed at sample {k} after invalid samples: the '
                                f'observer predicted over {resume} periods')
        elif verdict == Verdict.RESTART:
            if self.estimates:
                self.restarts += 1
                self.diag.set(WARN, f'stream restarted at sample {k} ({self.guard.reason}): '
                                    'observer re-initialised')
            self.observer.reset()
        elif self.diag.level != OK:
            self.diag.set(OK, 'running')
        # in sequence, samples the stream lost (the rig's dropped frames, at most
        # safety.stale_periods) are periods the observer's prediction spans
        periods = (resume if resume else
                   k - previous if verdict == Verdict.VALID and previous is not None else 1)
        est = self.observer.update(y, p1, p2, periods)
        self.pub.publish(self._est.encode(enc.stamp_ns, enc.frame_id, (
            est.position, est.velocity, est.acceleration, est.disturbance, y, p1, p2)))
        self.estimates += 1
        if self.estimates == 1:
            self.diag.set(OK, 'running')

    # ------------------------------------------------------------------ live tuning
    def _apply_tuning(self, enc: wire.JointPositions) -> None:
        """Apply the staged change from sample ``enc`` on (before its estimate), record it."""
        change = self.tuning.take(int(enc.frame_id))
        if change is None:
            return
        self.observer.retune(self.tuning.section('observer'))
        self.pub_tuning.publish(self._tuning_msg.encode(enc.stamp_ns, enc.frame_id, field_vector(
            contract.OBSERVER_TUNING.fields, change.values)))
        self.get_logger().info(f'sample {change.index}: applied {dict(change.values)}')

    def on_shutdown(self) -> None:
        """Publish the final status (its counters), so the bag has them."""
        self.diag.publish_final(self.flush_time_left())


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``observer`` executable."""
    return run(ObserverNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
