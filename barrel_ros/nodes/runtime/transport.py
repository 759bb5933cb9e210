"""The DDS transport of a suite process: UDPv4 only, never Fast DDS's shared memory.

Fast DDS (rmw_fastrtps_cpp) sends to a participant on the same machine through a shared-memory
port: a ring buffer in ``/dev/shm`` with an interprocess mutex that every sender locks for each
message. A process that dies while it holds that mutex (SIGKILL, a crash: it sends to its
peers' ports hundreds of times a second) leaves it locked, and from then on every send to that
port waits out Boost's 1 s lock timeout, inside the sender's ``publish`` (synchronous
publication) with the Python GIL held. Measured (``bench/fail_safe_stall.py``): an observer
killed while it held the recorder's port lock kept the controller's stale-rule 0 V from the
rig for seconds, blocked in ``interprocess_mutex::lock`` under ``Publisher.publish``; with UDP
a dead peer holds nothing that a sender waits for. So every suite process configures its
participant, before ``rclpy.init``, from ``BARREL_DDS_TRANSPORT``:

* ``udp`` (default): UDPv4 only. With ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, for which
  rmw_fastrtps_cpp adds its shared-memory transport and no setting removes it, the process runs
  with ``SYSTEM_DEFAULT`` and :data:`LOCALHOST_PROFILE` (the same discovery: no multicast, the
  participants on 127.0.0.1); with any other range (SUBNET for a rig on the network),
  ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``.
* ``shm``: the middleware's own default (shared memory and UDP), for comparisons only.

Either way the participant gets the suite's two timing settings and its receive buffer
(:data:`SUITE_PROFILE`: announcements every 0.5 s, reliable writers' heartbeats every 50 ms,
:data:`RECEIVE_BUFFER` per listening socket; the LOCALHOST profile carries them too), unless a
profile file is chosen already (outside LOCALHOST: e.g. for a real rig's network; it should
then carry them). Linux grants a socket at most ``net.core.rmem_max``; where that is lower, the
transport's log line says so and how to raise it.

Another RMW implementation is left alone. The rig's driver and other ROS programs may use
shared memory among themselves; with the suite's processes they talk UDP.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

from barrel_ros.nodes.runtime.exits import StartupError

#: The environment variable that selects the transport.
TRANSPORT_ENV = 'BARREL_DDS_TRANSPORT'
#: The transports it may name: ``udp`` (the default) and ``shm`` (the middleware's own).
TRANSPORTS = ('udp', 'shm')
#: The Fast DDS profile of a LOCALHOST process (UDPv4 only, the suite's timing).
LOCALHOST_PROFILE = Path(__file__).with_name('fastdds_localhost_udp.xml')
#: The Fast DDS profile of any other process: the suite's timing, the transports left alone.
SUITE_PROFILE = Path(__file__).with_name('fastdds_suite.xml')
#: The variable Fast DDS 2.x reads its XML profiles from.
PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'
#: What each listening socket of a suite participant may queue [bytes] (both profiles say it).
RECEIVE_BUFFER = 4 * 1024 * 1024
#: Where Linux keeps the largest receive buffer a process may ask for.
RMEM_MAX = Path('/proc/sys/net/core/rmem_max')
#: FASTDDS_BUILTIN_TRANSPORTS values without shared memory.
_UDP_ONLY = ('UDPv4', 'UDPv6')


def configure_transport(environ: MutableMapping[str, str] | None = None) -> str:
    """Set this process's DDS environment for :data:`TRANSPORT_ENV` (call before rclpy.init).

    Args:
        environ: The environment to change (default ``os.environ``, which the middleware
            reads when rclpy initialises).

    Returns:
        What the participant will use, in a few words (for a log line).

    Raises:
        StartupError: The variable names no transport, or the environment asks for shared
            memory in a way this cannot override silently.
    """
    env = os.environ if environ is None else environ
    note = _configure(env)
    if env.get(PROFILES_ENV) in (str(LOCALHOST_PROFILE), str(SUITE_PROFILE)):
        note += receive_buffer_note()
    return note


def receive_buffer_note(rmem_max: Path = RMEM_MAX) -> str:
    """'' when sockets get :data:`RECEIVE_BUFFER`, else a clause saying what caps them.

    Args:
        rmem_max: The kernel's limit file (``net.core.rmem_max``, bytes); absent off Linux.
    """
    try:
        limit = int(rmem_max.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return ''
    if limit >= RECEIVE_BUFFER:
        return ''
    return (f'; receive buffers capped at {limit // 1024} KiB by net.core.rmem_max, not '
            f'{RECEIVE_BUFFER // 1024} KiB: a recorder that stalls may lose samples '
            f'(raise it: sudo sysctl -w net.core.rmem_max={RECEIVE_BUFFER}; README, DDS '
            'transport)')


def _configure(env: MutableMapping[str, str]) -> str:
    """:func:`configure_transport` without the receive-buffer clause."""
    kind = env.get(TRANSPORT_ENV, 'udp') or 'udp'
    if kind not in TRANSPORTS:
        raise StartupError(f'{TRANSPORT_ENV}={kind!r} names no transport: use udp (the '
                           'default) or shm (the middleware default, for comparisons)')
    if env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
        return f'DDS transport: the default of {env["RMW_IMPLEMENTATION"]}'
    if kind == 'shm':
        env.setdefault(PROFILES_ENV, str(SUITE_PROFILE))
        return 'DDS transport: the middleware default (shared memory and UDP)'
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '').upper() == 'LOCALHOST':
        for name in ('ROS_STATIC_PEERS', 'FASTRTPS_DEFAULT_PROFILES_FILE'):
            if env.get(name, '') and env[name] != str(LOCALHOST_PROFILE):
                raise StartupError(
                    f'{name} is set, and with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST the '
                    f'UDP-only transport replaces it ({LOCALHOST_PROFILE.name}): unset it, '
                    f'use ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, or {TRANSPORT_ENV}=shm '
                    '(shared memory: see README, DDS transport)')
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(LOCALHOST_PROFILE)
        env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)
        return 'DDS transport: UDPv4 on localhost (no shared memory)'
    given = env.get('FASTDDS_BUILTIN_TRANSPORTS', '')
    if given and given.split('?')[0] not in _UDP_ONLY:
        raise StartupError(f'FASTDDS_BUILTIN_TRANSPORTS={given} may use shared memory: unset '
                           f'it, set it to UDPv4, or set {TRANSPORT_ENV}=shm (see README, DDS '
                           'transport)')
    env['FASTDDS_BUILTIN_TRANSPORTS'] = given or 'UDPv4'
    env.setdefault(PROFILES_ENV, str(SUITE_PROFILE))
    return f'DDS transport: {env["FASTDDS_BUILTIN_TRANSPORTS"]} (no shared memory)'
