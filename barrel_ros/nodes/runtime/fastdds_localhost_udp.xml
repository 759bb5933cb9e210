<?xml version="1.0" encoding="UTF-8"?>
<!--
  barrel_ros: the Fast DDS participant of a suite process when ROS_AUTOMATIC_DISCOVERY_RANGE is
  LOCALHOST (see barrel_ros/nodes/runtime/transport.py and README "DDS transport").

  The same discovery as rmw_fastrtps_cpp's LOCALHOST range (no multicast; the peers are the
  participants on 127.0.0.1, up to 32 of them), but over UDPv4 only: rmw_fastrtps_cpp adds its
  shared-memory transport to every LOCALHOST participant and no setting turns it off, so the
  suite runs these processes with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT and this profile.
  Shared memory is not used because a peer process that dies while it holds the lock of a
  shared-memory port (SIGKILL, a crash) leaves it locked, and every later send to that port
  waits 1 s for it inside the sender's publish: the controller's 0 V reached the rig seconds late.

  It also carries fastdds_suite.xml's other settings (the reasons are there): participants
  announce every 0.5 s, reliable writers heartbeat every 50 ms, each socket may queue 4 MiB, and
  the flow controllers' sender thread runs under SCHED_OTHER.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>barrel_ros_udpv4</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="barrel_ros_localhost_udpv4" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>barrel_ros_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      <!-- the flow controllers' sender thread (dds.asyn.*) at SCHED_OTHER: see fastdds_suite.xml -->
      <builtin_controllers_sender_thread>
        <scheduling_policy>0</scheduling_policy>
      </builtin_controllers_sender_thread>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
          <!-- a unicast locator and no multicast one: no default multicast locator -->
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4/>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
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
</dds>
