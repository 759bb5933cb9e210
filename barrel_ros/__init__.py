"""barrel_ros: emulator and observer-based sliding-mode control of a hydraulic barrel servo rig.

The numerical core (:mod:`barrel_ros.core`) imports neither rclpy nor message types; the ROS 2
nodes (:mod:`barrel_ros.nodes`) are thin adapters over it.
"""

__version__ = '0.1.0'
