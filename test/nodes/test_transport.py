"""The suite's DDS transport: UDPv4 only, with the discovery the environment asks for."""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from barrel_ros.nodes.controller_node import FAIL_SAFE_ACK
from barrel_ros.nodes.runtime.exits import StartupError
from barrel_ros.nodes.runtime.transport import (
    LOCALHOST_PROFILE,
    PROFILES_ENV,
    RECEIVE_BUFFER,
    SUITE_PROFILE,
    configure_transport,
    receive_buffer_note,
)

from .conftest import PYTHON, Processes

NS = {'f': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def test_localhost_runs_the_udp_only_profile_with_the_same_discovery() -> None:
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    note = configure_transport(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(LOCALHOST_PROFILE)
    assert 'FASTDDS_BUILTIN_TRANSPORTS' not in env
    assert 'no shared memory' in note
    # the profile: UDPv4 the only transport, 127.0.0.1 the peers, no multicast locator
    root = ET.parse(LOCALHOST_PROFILE).getroot()
    types = [t.text for t in root.iterfind('.//f:transport_descriptor/f:type', NS)]
    assert types == ['UDPv4']
    assert root.findtext('.//f:useBuiltinTransports', namespaces=NS) == 'false'
    assert [a.text for a in root.iterfind('.//f:initialPeersList//f:address', NS)] == ['127.0.0.1']
    assert root.find('.//f:metatrafficMulticastLocatorList', NS) is None


@pytest.mark.parametrize('discovery', ['SUBNET', 'SYSTEM_DEFAULT', 'OFF', None])
def test_other_ranges_keep_their_discovery_over_udpv4_only(discovery: str | None) -> None:
    env = {} if discovery is None else {'ROS_AUTOMATIC_DISCOVERY_RANGE': discovery}
    configure_transport(env)
    assert env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == discovery
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'
    assert env[PROFILES_ENV] == str(SUITE_PROFILE)


def test_a_profile_chosen_for_a_rigs_network_is_left_alone() -> None:
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', PROFILES_ENV: '/etc/rig/fastdds.xml'}
    configure_transport(env)
    assert env[PROFILES_ENV] == '/etc/rig/fastdds.xml'
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'


@pytest.mark.parametrize('profile', [LOCALHOST_PROFILE, SUITE_PROFILE], ids=lambda p: p.name)
def test_reliable_writers_heartbeat_often_enough_for_the_suites_acknowledgement_waits(
        profile: Path) -> None:
    root = ET.parse(profile).getroot()
    writers = [w for w in root.iterfind('.//f:data_writer', NS) if w.get('is_default_profile')]
    assert len(writers) == 1
    period = writers[0].find('f:times/f:heartbeatPeriod', NS)
    assert period is not None
    seconds = int(period.findtext('f:sec', '0', NS)) + int(
        period.findtext('f:nanosec', '0', NS)) * 1e-9
    # a reliable reader acknowledges in answer to a heartbeat: the fail-safe 0 V's wait (and a
    # node's flush at shutdown, 3 s) must each span several
    assert 0.0 < seconds * 5 <= FAIL_SAFE_ACK
    # and participants announce themselves often: a start-up never waits Fast DDS's 3 s
    announce = root.find('.//f:participant//f:discovery_config/f:leaseAnnouncement', NS)
    assert announce is not None
    assert int(announce.findtext('f:sec', '0', NS)) + int(
        announce.findtext('f:nanosec', '0', NS)) * 1e-9 <= 0.5


@pytest.mark.parametrize(('profile', 'path'), [
    (LOCALHOST_PROFILE, './/f:transport_descriptor/f:receiveBufferSize'),
    (SUITE_PROFILE, './/f:participant/f:rtps/f:listenSocketBufferSize'),
], ids=['localhost', 'suite'])
def test_sockets_queue_the_receive_buffer_and_the_sender_thread_runs_normally(
        profile: Path, path: str) -> None:
    # (the buffer: a recorder stopped for 0.85 s lost samples with the system's 208 KiB; the
    # sender thread under SCHED_OTHER: test_scheduling.py checks it in the running processes)
    root = ET.parse(profile).getroot()
    assert int(root.findtext(path, '0', NS)) == RECEIVE_BUFFER
    assert root.findtext('.//f:participant/f:rtps/f:builtin_controllers_sender_thread/'
                         'f:scheduling_policy', None, NS) == '0'  # SCHED_OTHER


def test_a_kernel_limit_below_the_receive_buffer_is_said_with_the_fix(tmp_path: Path) -> None:
    limit = tmp_path / 'rmem_max'
    limit.write_text('212992\n')
    note = receive_buffer_note(limit)
    assert 'capped at 208 KiB by net.core.rmem_max' in note
    assert f'sudo sysctl -w net.core.rmem_max={RECEIVE_BUFFER}' in note
    limit.write_text(f'{RECEIVE_BUFFER}\n')
    assert receive_buffer_note(limit) == ''
    assert receive_buffer_note(tmp_path / 'absent') == ''  # not Linux: nothing to say
    limit.write_text('not a number\n')
    assert receive_buffer_note(limit) == ''  # unreadable: nothing claimed, nothing crashes


def test_shm_and_other_middlewares_are_left_as_they_are() -> None:
    env = {'BARREL_DDS_TRANSPORT': 'shm', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    configure_transport(env)
    assert env == {'BARREL_DDS_TRANSPORT': 'shm', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                   PROFILES_ENV: str(SUITE_PROFILE)}  # the suite's timing, no transport
    env = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    configure_transport(env)
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env


@pytest.mark.parametrize(('env', 'named'), [
    ({'BARREL_DDS_TRANSPORT': 'tcp'}, 'BARREL_DDS_TRANSPORT'),
    ({'FASTDDS_BUILTIN_TRANSPORTS': 'SHM'}, 'FASTDDS_BUILTIN_TRANSPORTS=SHM'),
    ({'FASTDDS_BUILTIN_TRANSPORTS': 'LARGE_DATA'}, 'FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '10.0.0.2'},
     'ROS_STATIC_PEERS'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'FASTRTPS_DEFAULT_PROFILES_FILE': 'my.xml'},
     'FASTRTPS_DEFAULT_PROFILES_FILE'),
])
def test_a_setting_that_would_bring_shared_memory_back_is_refused_by_name(
        env: dict[str, str], named: str) -> None:
    with pytest.raises(StartupError, match=named) as err:
        configure_transport(env)
    assert 'shm' in str(err.value)


SCRIPT = '''
import os, sys, time
from barrel_ros.nodes.runtime.transport import configure_transport
if sys.argv[1] == 'suite':
    configure_transport()
import rclpy
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node('transport_' + sys.argv[1])
got = []
if sys.argv[2] == 'pub':
    pub = node.create_publisher(Float64, '/transport_probe', 10)
else:
    node.create_subscription(Float64, '/transport_probe', lambda m: got.append(m.data), 10)
end = time.monotonic() + 20
while time.monotonic() < end and len(got) < 20:
    if sys.argv[2] == 'pub':
        pub.publish(Float64(data=1.0))
    rclpy.spin_once(node, timeout_sec=0.01)
shm = {l.split()[-1] for l in open('/proc/self/maps') if '/dev/shm/fastrtps_' in l}
print(len(got), len(shm))
'''


def test_a_suite_process_talks_to_a_shared_memory_peer_over_udp_only(
        procs: Processes, tmp_path: Path) -> None:
    # the peer: a program with the middleware's defaults on LOCALHOST (the rig's driver, ros2)
    script = tmp_path / 'probe.py'
    script.write_text(SCRIPT)
    peer = procs.start([PYTHON, str(script), 'peer', 'pub'], 'peer')
    suite = subprocess.run([PYTHON, str(script), 'suite', 'sub'], env=procs.env,
                           capture_output=True, text=True, timeout=60, check=True)
    Processes.stop(peer)
    received, segments = (int(x) for x in suite.stdout.split())
    assert received >= 20, suite.stderr
    assert segments == 0
