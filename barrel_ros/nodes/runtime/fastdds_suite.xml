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

  Each socket a participant listens on may queue 4 MiB (Linux grants up to net.core.rmem_max,
  doubled for its bookkeeping; the system default is 208 KiB). The recorder reads some 4000
  messages a second on one socket; stopped for a moment (a loaded machine, nice 10), it overran
  208 KiB in about 50 ms, and the kernel dropped what came after. Reliable readers are repaired
  from the writers' history (1 s in real time), but the repairs came in bursts that overran
  the buffer again: beside two busy loops a recorder stopped for 0.85 s lost 3 to 140 encoder
  samples in each of 4 runs, and with 4 MiB none in 4 (test_realtime.py's frozen recorder).

  The flow controllers' sender thread (dds.asyn.*: it sends a reliable writer's repairs) runs
  under SCHED_OTHER even in a SCHED_FIFO process. While a publishing thread removes a sample
  from a full history that is still queued for a repair, that thread spins, waiting for it
  (Fast DDS 2.14 FlowControllerImpl::run: 'if (0 != writers_interested_in_remove) continue;').
  At the publisher's own SCHED_FIFO priority the spin never yields to the publisher it waits
  for: a recorder stopped for 6 s beside two busy loops left the plant and the observer's
  process each spinning at 95 % of a core for minutes, the plant stuck in a publish and its
  run never ending, nothing else on the 2 cores running. Under SCHED_OTHER the publisher preempts
  it. The launch script's raise of the trajectory leaves it out too.

  Reliable writers announce their history every 50 ms instead of Fast DDS's default 3 s. A
  reliable reader acknowledges only in answer to a heartbeat, so with the default a writer that
  waits for its last messages to be acknowledged (a node's flush at shutdown, the controller's
  fail-safe 0 V) waited up to 3 s for nothing: measured, 1.8-3.0 s per wait against 55 ms with
  this profile. ROS QoS (history, depth, reliability, durability) still comes from the node.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="barrel_ros_participant" is_default_profile="true">
    <rtps>
      <listenSocketBufferSize>4194304</listenSocketBufferSize>
      <!-- the flow controllers' sender thread (dds.asyn.*) at SCHED_OTHER: see above -->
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
