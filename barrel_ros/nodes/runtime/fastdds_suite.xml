<?xml version="1.0" encoding="UTF-8" ?>
<!--
  barrel_ros: the Fast DDS profile of a suite process when ROS_AUTOMATIC_DISCOVERY_RANGE is not
  LOCALHOST, or with BARREL_DDS_TRANSPORT=shm (barrel_ros/nodes/runtime/transport.py sets
  FASTRTPS_DEFAULT_PROFILES_FILE to it unless it is set already; transports then come from
  FASTDDS_BUILTIN_TRANSPORTS). fastdds_localhost_udp.xml carries the same two settings.

  Participants announce themselves every 0.5 s instead of every 3 s: a participant that missed
  another's first announcements (a process that starts while the others are busy) discovered
  it only at the next one, and a run's start waited 2.2-2.5 s for its nodes to match; with
  this profile 0.1-0.5 s.

  Reliable writers announce their history every 50 ms instead of Fast DDS's default 3 s. A
  reliable reader acknowledges only in answer to a heartbeat, so with the default a writer that
  waits for its last messages to be acknowledged (a node's flush at shutdown, the controller's
  fail-safe 0 V) waited up to 3 s for nothing: measured, 1.8-3.0 s per wait against 55 ms with
  this profile. ROS QoS (history, depth, reliability, durability) still comes from the node.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="barrel_ros_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="barrel_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
