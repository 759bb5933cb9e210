"""Pure-Python numerical core: rig physics, control, trajectories and analysis (no ROS)."""
