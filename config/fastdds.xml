<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the barrel_ros nodes (barrel_ros/nodes/runtime/dds.py sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it is set already).

  Reliable writers announce their history every 50 ms instead of Fast DDS's default 3 s. A
  reliable reader acknowledges only in answer to a heartbeat, so with the default a writer that
  waits for its last messages to be acknowledged (a node's flush at shutdown, the controller's
  fail-safe 0 V) waited up to 3 s for nothing: measured, 1.8-3.0 s per wait against 55 ms with
  this profile. ROS QoS (history, depth, reliability, durability) still comes from the node.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="barrel_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
