"""rosbag2 MCAP bags of the topic contract: writing (rosbags Writer), encoding and reading.

Uses rosbags' pure-Python typestore and CDR serializer, never rclpy, so bags are written and
read offline the same way the ROS recorder writes them.
"""
