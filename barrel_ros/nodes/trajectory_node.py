"""``trajectory``: the reference for every sample, published ahead, and the run configuration.

At start-up it validates its trajectory (kind ``ptp``, ``sine``, ``multisine`` or
``excitation`` and that kind's ``<kind>.*`` parameters, each declared from the core's spec
with unit and range) and publishes the run configuration
(:class:`~barrel_ros.core.run_config.RunConfig` as JSON, latched) on ``/barrel/run_config``; the
plant starts from it and the recorder records it.

On the FIRST valid encoder sample k0 once its links are matched (``suite_nodes``: with a real
rig already streaming, references must not go out before the controller and recorder listen)
it builds the trajectory to blend in from that angle, as the offline loop does. The reference of
sample k is the trajectory at t = (k − k0)·Ts, published with ``frame_id`` k and stamped with
the sample's planned time (the latest encoder stamp + the samples in between × Ts: exactly
k·Ts in lockstep). The reference depends on nothing but k, so it is published **ahead**: the
node keeps the references of the next ``preview`` samples beyond the latest encoder sample on
the wire, refilling in bursts once fewer than half remain. The controller then never waits for
this node, and a burst of references costs one wake-up of each reader instead of one per
sample. The node takes the encoder stream every ``poll_period`` (``lockstep_poll_period`` in
lockstep, where samples come faster than real time): polled, it wakes 100 times a second
instead of once per sample. (In lockstep a late reference only slows the run down: the
controller waits for it, the plant for the command, and the data stay the same.)

It exits with status 0 once it has seen the encoder sample of the run's last sample (the run
config's duration), all references delivered.

Indices are hostile input: a ``frame_id`` that is not a sample index, or an encoder angle that
is not possible for the rig (outside its mechanical range, or not finite), is counted and
skipped; an index more than ``safety.stale_periods`` ahead of the latest, or any index behind
it, is taken only once the next sample continues from it (a stream that really jumped: samples
lost, or a rig that restarted its count, on which the timeline continues where it was), so a
single stray sample can neither end the run nor move its timeline. The level returns to OK
with the next valid sample.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings
from typing import Any

from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from barrel_ros.core import contract
from barrel_ros.core.config import spec
from barrel_ros.core.control.design import valve_limit
from barrel_ros.core.control.safety import GuardParams, SampleLimits
from barrel_ros.core.control.trajectory import (
    TRAJECTORY_KINDS,
    Trajectory,
    TrajectoryLimits,
    ValveWarning,
    check_trajectory,
    make_trajectory,
)
from barrel_ros.core.errors import ParameterError, TrajectoryError
from barrel_ros.core.run_config import RunConfig
from barrel_ros.nodes import conversions, wire
from barrel_ros.nodes.runtime.diagnostics import ERROR, OK, WARN, Diagnostics
from barrel_ros.nodes.runtime.exits import EXIT_FAILURE, EXIT_OK, StartupError
from barrel_ros.nodes.runtime.loop import run
from barrel_ros.nodes.runtime.params import declare_bool, declare_common, declare_section
from barrel_ros.nodes.runtime.polled import take_all
from barrel_ros.nodes.runtime.qos import LOCKSTEP_DEPTH, contract_qos, publisher_qos, reader_qos
from barrel_ros.nodes.runtime.suite_node import SuiteNode

USAGE = """usage: trajectory [--ros-args --params-file FILE -p name:=value ...]

Reference generator node. Subscribes to /barrel/encoder; publishes /barrel/reference (one per
sample, frame_id = its index, published `preview` samples ahead), /barrel/run_config (latched
JSON) and /diagnostics.
Parameters: trajectory (ptp|sine|multisine|excitation), ptp.*, sine.*, multisine.*, excitation.*
(SI units), duration,
controller, preset, seed, rig_params (recorded in the run config), exit_when_done, preview,
poll_period."""

#: Before the first encoder sample: poll this often, so the first reference is late by at most
#: this much [s].
_FIRST_POLL = 0.001
#: The part of the trajectory checked per poll after the first burst [s]: 2–3 ms of scan (the
#: rest of a 20 s run in one scan took 22–34 ms), while the run advances one poll (10 ms). In one
#: piece the scan held the node for longer than the first burst's 40 ms, and the references of
#: the second burst came late (the controller waited up to 47 ms for them on a loaded machine).
CHECK_PIECE = 1.0


@dataclasses.dataclass(frozen=True)
class TrajectorySettings:
    """Numeric parameters of the trajectory node.

    Attributes:
        preview: References kept published beyond the latest encoder sample [samples].
        poll_period: Real time: take the encoder stream this often [s].
        lockstep_poll_period: Lockstep: take the encoder stream this often [s, wall clock].
    """

    preview: int = spec(20, 'samples', (2, 50), 'designed',
                        'References kept published ahead of the latest encoder sample '
                        '(refilled when fewer than half remain); at most 50, under the '
                        "controller's 64-sample join buffer", integer=True)
    poll_period: float = spec(0.01, 's', (0.001, 0.05), 'designed',
                              'Real time: take the encoder stream this often; must stay under '
                              'preview/2 samples')
    lockstep_poll_period: float = spec(0.002, 's', (0.0005, 0.05), 'designed',
                                       'Lockstep: take the encoder stream this often (wall '
                                       'clock)')


class TrajectoryNode(SuiteNode):
    """The reference node (see the module docstring)."""

    ROLE = 'trajectory'

    def __init__(self) -> None:
        super().__init__(self.ROLE)
        c = declare_common(self)
        self.common = c
        sections = {kind: declare_section(self, cls, kind)
                    for kind, cls in TRAJECTORY_KINDS.items()}
        self.exit_when_done = declare_bool(
            self, 'exit_when_done', True,
            "Exit (status 0) once the encoder sample of the run's last sample arrived")
        self.params: dict[str, Any] = {k: list(v) if isinstance(v, tuple) else v
                                       for k, v in sections[c.trajectory].items()}
        self.config = RunConfig(
            trajectory=c.trajectory, controller=c.controller, preset=c.preset, seed=c.seed,
            trajectory_params=self.params, rig_params=c.rig_params_path or None,
            duration=c.duration if c.duration > 0.0 else None, run_id=c.run_id)
        self.config.validate()
        # fails here, at start-up; the moves are checked against the valve here only (the
        # pieces checked while running are checked for range and speed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always', ValveWarning)
            nominal = make_trajectory(c.trajectory, self.params, valve=valve_limit(c.rig))
        for w in caught:
            self.get_logger().warning(str(w.message))
        duration = c.duration if c.duration > 0.0 else nominal.duration
        self.samples = round(duration / c.sample_period)
        self.ts = c.sample_period
        self.settings = TrajectorySettings(**declare_section(self, TrajectorySettings))
        guard = GuardParams(**declare_section(self, GuardParams, 'safety'))
        self.max_jump = guard.stale_periods
        self.confirm = guard.recovery_samples
        self.sample_limits = SampleLimits.for_rig(c.rig, guard)
        self.lockstep = c.mode == 'lockstep'
        if not self.lockstep and self.settings.poll_period >= self.settings.preview // 2 * self.ts:
            msg = (f'trajectory: poll_period ({self.settings.poll_period:g} s) must be shorter '
                   f'than preview/2 samples ({self.settings.preview // 2 * self.ts:g} s), or the '
                   'controller would wait for references')
            raise StartupError(msg)
        self._ts_ns = round(self.ts * contract.NS)
        self.trajectory: Trajectory | None = None
        self.first_index = -1
        self.last_index = -1     # latest encoder sample seen
        self.last_stamp = 0      # its stamp [ns]
        self.published = -1      # latest sample index with a published reference
        self._limits = TrajectoryLimits()
        self._check_rest: float | None = None  # start [s] of the part still to check
        self._checked = 0  # samples from the start checked (sys.maxsize: all)
        self.skipped = 0
        self.out_of_sequence = 0
        self.rebased = 0
        # an out-of-sequence index and how many samples have followed it so far
        self._jump: tuple[int, int] | None = None
        self._ref = wire.NamedVectorEncoder(contract.REFERENCE.field_names)
        self.pub_ref = self.create_publisher(
            JointState, contract.REFERENCE.name,
            publisher_qos(contract.REFERENCE, self.lockstep))
        self.pub_cfg = self.create_publisher(String, contract.RUN_CONFIG.name,
                                             contract_qos(contract.RUN_CONFIG))
        # deep enough for the samples of one poll period, in lockstep too
        qos = reader_qos(contract.ENCODER, self.lockstep, depth=LOCKSTEP_DEPTH)
        sub = self._encoder = self.create_polled_subscription(JointState, contract.ENCODER.name,
                                                              qos)
        self._poll = (self.settings.lockstep_poll_period if self.lockstep
                      else self.settings.poll_period)
        self.deadline = time.monotonic() + _FIRST_POLL
        self.diag = Diagnostics(self, 'barrel_ros/trajectory')
        self.setup_links(self.diag, [(contract.REFERENCE, self.pub_ref),
                                     (contract.RUN_CONFIG, self.pub_cfg)],
                         [(contract.ENCODER, sub)])
        self.diag.refresh = self._refresh
        self.pub_cfg.publish(String(data=self.config.to_json()))
        self.diag.set(OK, f'{c.trajectory}: waiting for the first encoder sample',
                      publish_now=True)
        self.get_logger().info(f'{c.trajectory}, {self.samples} samples, references '
                               f'{self.settings.preview} samples ahead; run config published')

    def _refresh(self) -> None:
        self.diag.values = {'trajectory': self.common.trajectory,
                            'first_sample': str(self.first_index),
                            'last_sample': str(self.last_index),
                            'published_to': str(self.published),
                            'samples': str(self.samples), 'skipped_invalid': str(self.skipped),
                            'out_of_sequence': str(self.out_of_sequence),
                            'rebased': str(self.rebased)}

    def on_deadline(self, now: float) -> None:
        """Take the encoder samples that arrived, refill the references."""
        self.deadline = now + (self._poll if self.trajectory is not None else _FIRST_POLL)
        for data, _ in take_all(self._encoder):
            self._on_encoder(data)
            if self.exit_code is not None:
                return
        if self._check_rest is not None:
            self._finish_check()  # one piece per poll, after the batch's references went out

    def _on_encoder(self, data: bytes) -> None:
        if self.exit_code is not None:
            return  # finished (or failed): publish nothing more
        try:
            msg = conversions.decode_joint_positions(data)
        except wire.WireError as err:
            self.skipped += 1
            self.diag.set(WARN, f'malformed encoder message ({err}): skipped')
            return
        k = conversions.index_of_text(msg.frame_id)
        if not self._accept(k, msg):
            return
        if k <= self.last_index:
            return
        if self.diag.level != OK:
            self.diag.set(OK, f'running (sample {k})')
        self.last_index, self.last_stamp = k, msg.stamp_ns
        self._refill()
        if self.exit_when_done and k - self.first_index + 1 >= self.samples:
            self.finish(EXIT_OK, f'trajectory complete: {self.samples} samples')

    def _accept(self, k: int, msg: wire.JointPositions) -> bool:
        """Whether encoder sample ``k`` is taken (valid, the run started, in sequence)."""
        values = msg.position
        lim = self.sample_limits
        angle = values[0] if values else math.nan
        valid = k >= 0 and lim.min_angle <= angle <= lim.max_angle  # False for NaN too
        if not valid:
            # after the start its reference went out ahead; the observer and controller
            # reject the sample themselves
            self.skipped += 1
            self.diag.set(WARN, f'encoder sample {msg.frame_id[:40]!r} is invalid (angle '
                                f'{angle!r} rad): skipped')
            return False
        if self.trajectory is None:
            if self.suite_nodes and not self.ready:
                return False  # HIL: the rig streams already; start once our readers match
            self._start(k, angle)
            return self.trajectory is not None
        return self._in_sequence(k)

    def _in_sequence(self, k: int) -> bool:
        """Whether sample ``k`` continues the stream (else it is counted and held back).

        An index more than ``safety.stale_periods`` ahead of the latest, or behind it by more
        than that, is held back; it is taken once ``safety.recovery_samples`` samples have
        followed it one by one (a stream that really jumped). Behind: the timeline is re-based
        to continue where it was (a rig that restarted its count). Ahead past the run's last
        sample: the run fails (its timeline is lost), it is never reported complete.
        """
        last = self.last_index
        if last - self.max_jump <= k <= last + self.max_jump:
            self._jump = None
            return True
        jump = self._jump
        if jump is not None and k == jump[0] + jump[1]:
            self._jump = jump = (jump[0], jump[1] + 1)
        else:
            self._jump = jump = (k, 1)
            self.out_of_sequence += 1
            self.diag.set(WARN, f'encoder sample {k} is out of sequence (latest {last}): '
                                'held back')
        if jump[1] <= self.confirm:
            return False
        self._jump = None
        if k < last:
            elapsed = last - self.first_index + 1
            self.first_index = k - elapsed
            self.published = k - 1
            self.rebased += 1
            self.last_index = k - 1
            self.diag.set(WARN, f'the encoder index went back from {last} to {k}: the '
                                'timeline continues from where it was')
            return True
        if k - self.first_index + 1 > self.samples:
            self.finish(EXIT_FAILURE,
                        f'the encoder index jumped from {last} to {k}, past the run\'s last '
                        f'sample {self.first_index + self.samples - 1}: the run\'s timeline is '
                        'lost; this is not a completed run')
            return False
        self.diag.set(WARN, f'the encoder index jumped from {last} to {k}: '
                            f'{k - last - 1} samples lost')
        return True

    def _start(self, k: int, angle: float) -> None:
        """Build the trajectory from the first sample's angle, checked before it is published.

        A full feasibility scan takes 20–35 ms here, longer than a sample. So the first
        ``preview`` samples are checked and published at once, and the rest is checked in
        pieces of :data:`CHECK_PIECE` while the run goes on, one per poll (a 20 s run is
        checked within its first 20 polls, 0.2 s): no reference leaves this node before
        its part of the trajectory passed the check, and an infeasible run stops having
        followed only the checked beginning of the blend-in from rest.
        """
        name = self.common.trajectory
        try:
            traj = make_trajectory(name, self.params, initial_angle=angle, check=False)
            head = (self.settings.preview + 1) * self.ts
            check_trajectory(traj, self._limits, name, stop=head)
        except (TrajectoryError, ParameterError) as err:
            self.finish(EXIT_FAILURE, f'trajectory from the first sample {k} '
                                              f'({math.degrees(angle):.3f}°): {err}')
            return
        self.trajectory = traj
        self.first_index = k
        self.last_index, self.last_stamp = k - 1, 0  # _on_encoder sets them for k
        self.running = True
        self.diag.set(OK, f'running from sample {k}')
        self._check_rest = head
        self._checked = math.floor(head / self.ts + 1e-9)

    def _refill(self) -> None:
        """Publish references up to ``preview`` samples ahead once fewer than half remain."""
        assert self.trajectory is not None
        k, preview = self.last_index, self.settings.preview
        if self.published - k >= preview // 2:
            return
        last = min(k + preview, self.first_index + self.samples - 1,
                   self.first_index + self._checked)
        sample = self.trajectory.sample
        for i in range(max(self.published + 1, k), last + 1):
            ref = sample((i - self.first_index) * self.ts)
            stamp = self.last_stamp + (i - k) * self._ts_ns
            self.pub_ref.publish(self._ref.encode(stamp, str(i), (
                ref.position, ref.velocity, ref.acceleration, ref.jerk)))
        self.published = max(self.published, last)

    def _finish_check(self) -> None:
        """Check the next :data:`CHECK_PIECE` of the trajectory (after the first burst).

        No reference is published beyond the part checked (:meth:`_refill`); the pieces check
        exactly the instants one full scan does (:func:`check_trajectory`'s grid).
        """
        assert self.trajectory is not None
        assert self._check_rest is not None
        start = self._check_rest
        stop = start + CHECK_PIECE
        done = stop >= self.trajectory.duration
        self._check_rest = None if done else stop
        name = self.common.trajectory
        try:
            check_trajectory(self.trajectory, self._limits, name, start=start,
                             stop=None if done else stop)
            self._checked = sys.maxsize if done else math.floor(stop / self.ts + 1e-9)
        except TrajectoryError as err:
            self.diag.set(ERROR, f'infeasible trajectory: {err}')
            self.finish(EXIT_FAILURE, f'trajectory from sample {self.first_index}: '
                                              f'{err}; no reference published past sample '
                                              f'{self.published}')

    def on_shutdown(self) -> None:
        """Publish the final status; make sure the last reference was delivered."""
        self.diag.publish_final(self.flush_time_left())
        self.pub_ref.wait_for_all_acked(Duration(seconds=self.flush_time_left()))




def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``trajectory`` executable."""
    return run(TrajectoryNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
