"""The ROS 2 node suite: thin rclpy adapters over :mod:`barrel_ros.core`, one node per module.

========================  ==============  ===================================================
module                    executable      role
========================  ==============  ===================================================
:mod:`.plant_node`        ``plant``       the rig emulator (sensors out, valve command in)
:mod:`.trajectory_node`   ``trajectory``  reference per encoder sample; publishes the run config
:mod:`.observer_node`     ``observer``    extended state observer per sample
:mod:`.controller_node`   ``controller``  SMC or PIVF command per sample, with the safety guard
:mod:`.recorder_node`     ``recorder``    rosbag2 MCAP recording of the contract topics
:mod:`.wait_for_rig`      ``wait_for_rig`` bounded wait for the rig's sensor topics (HIL)
========================  ==============  ===================================================

Shared pieces: :mod:`.runtime` (parameters, spin loop, shutdown, diagnostics),
:mod:`.conversions` (messages ⇄ core values at the edge) and :mod:`.safety` (the ROS-free
stream guard and soft limits used by the observer and controller nodes).
"""
