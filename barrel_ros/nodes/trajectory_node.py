"""``trajectory``: the reference for every encoder sample, and the run configuration.

At start-up it validates its trajectory (kind ``ptp``, ``sine`` or ``multisine`` and that kind's
``<kind>.*`` parameters, each declared from the core's spec with unit and range) and publishes
the run configuration (:class:`~barrel_ros.core.loop.RunConfig` as JSON, latched) on
``/barrel/run_config``; the plant starts from it and the recorder records it.

On the FIRST valid encoder sample once its links are matched (``suite_nodes``: with a real rig
already streaming, references must not go out before the controller and recorder listen) it
builds the trajectory to blend in from that angle, as the
offline loop does; for every encoder sample k it publishes the reference at
t = (k − k_first)·Ts with the stamp and ``frame_id`` of sample k. Samples with a non-finite
angle get no reference (the controller commands 0 V for them). After the run's last sample
(the run config's duration) it exits with status 0.
"""

from __future__ import annotations

import math
import sys
from typing import Any

from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from barrel_ros.core import contract
from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS, Trajectory, make_trajectory
from barrel_ros.core.loop import RunConfig
from barrel_ros.nodes import conversions as cv
from barrel_ros.nodes import runtime, wire
from barrel_ros.nodes.runtime import OK, WARN

USAGE = """usage: trajectory [--ros-args --params-file FILE -p name:=value ...]

Reference generator node. Subscribes to /barrel/encoder; publishes /barrel/reference (one per
encoder sample, same stamp and frame_id), /barrel/run_config (latched JSON) and /diagnostics.
Parameters: trajectory (ptp|sine|multisine), ptp.*, sine.*, multisine.* (SI units), duration,
controller, preset, seed, rig_params (recorded in the run config), exit_when_done."""


class TrajectoryNode(runtime.SuiteNode):
    """The reference node (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__('trajectory')
        c = runtime.declare_common(self)
        self.common = c
        sections = {kind: runtime.declare_section(self, cls, kind)
                    for kind, cls in TRAJECTORY_KINDS.items()}
        self.exit_when_done = runtime.declare_bool(
            self, 'exit_when_done', True,
            'Exit (status 0) after the reference of the last sample of the run')
        self.params: dict[str, Any] = {k: list(v) if isinstance(v, tuple) else v
                                       for k, v in sections[c.trajectory].items()}
        self.config = RunConfig(
            trajectory=c.trajectory, controller=c.controller, preset=c.preset, seed=c.seed,
            trajectory_params=self.params, rig_params=c.rig_params_path or None,
            duration=c.duration if c.duration > 0.0 else None)
        self.config.validate()
        nominal = make_trajectory(c.trajectory, self.params)  # fails here, at start-up
        duration = c.duration if c.duration > 0.0 else nominal.duration
        self.samples = round(duration / c.sample_period)
        self.ts = c.sample_period
        self.trajectory: Trajectory | None = None
        self.first_index = -1
        self.last_index = -1
        self.skipped = 0
        self._ref = wire.NamedVectorEncoder(contract.REFERENCE.field_names)
        self.pub_ref = self.create_publisher(
            JointState, contract.REFERENCE.name,
            runtime.publisher_qos(contract.REFERENCE, c.mode == 'lockstep'))
        self.pub_cfg = self.create_publisher(String, contract.RUN_CONFIG.name,
                                             runtime.sample_qos(contract.RUN_CONFIG))
        sub = self.create_subscription(JointState, contract.ENCODER.name, self._on_encoder,
                                       runtime.sample_qos(contract.ENCODER), raw=True)
        self.diag = runtime.Diagnostics(self, 'barrel_ros/trajectory')
        self.setup_links(self.diag, [(contract.REFERENCE, self.pub_ref),
                                     (contract.RUN_CONFIG, self.pub_cfg)],
                         [(contract.ENCODER, sub)])
        self.diag.refresh = self._refresh
        self.pub_cfg.publish(String(data=self.config.to_json()))
        self.diag.set(OK, f'{c.trajectory}: waiting for the first encoder sample',
                      publish_now=True)
        self.get_logger().info(f'{c.trajectory}, {self.samples} samples; run config published')

    def _refresh(self) -> None:
        self.diag.values = {'trajectory': self.common.trajectory,
                            'first_sample': str(self.first_index),
                            'last_sample': str(self.last_index),
                            'samples': str(self.samples), 'skipped_invalid': str(self.skipped)}

    def _on_encoder(self, data: bytes) -> None:
        try:
            msg = cv.decode_joint_state(data)
        except wire.WireError as err:
            self.skipped += 1
            self.diag.set(WARN, f'malformed encoder message ({err}): no reference for it')
            return
        k = cv.index_of_text(msg.frame_id)
        values = msg.position
        if k < 0 or not values or not _finite(values[0]):
            self.skipped += 1
            self.diag.set(WARN, f'encoder sample {k} is invalid: no reference for it')
            return
        if self.trajectory is None:
            if self.suite_nodes and not self.ready:
                return  # HIL: the rig streams already; start once our readers are matched
            self.trajectory = make_trajectory(self.common.trajectory, self.params,
                                              initial_angle=values[0])
            self.first_index = k
            self.running = True
            self.diag.set(OK, f'running from sample {k}')
        n = k - self.first_index
        if n < 0:
            return
        ref = self.trajectory.sample(n * self.ts)
        self.pub_ref.publish(self._ref.encode(msg.stamp_ns, msg.frame_id, (
            ref.position, ref.velocity, ref.acceleration, ref.jerk)))
        self.last_index = k
        if self.exit_when_done and n + 1 >= self.samples:
            self.finish(runtime.EXIT_OK, f'trajectory complete: {self.samples} samples')

    def on_shutdown(self) -> None:
        """Publish the final status; make sure the last reference was delivered."""
        self.diag.publish()
        self.pub_ref.wait_for_all_acked(Duration(seconds=2.0))


def _finite(x: float) -> bool:
    return math.isfinite(x)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``trajectory`` executable."""
    return runtime.run(TrajectoryNode, usage=USAGE, argv=argv)


if __name__ == '__main__':
    sys.exit(main())
