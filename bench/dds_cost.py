"""What a message costs between rclpy processes here: typed vs raw, and a ring's round trip (JSON).

Two measurements the node design rests on (see ``barrel_ros/nodes/wire.py`` and the README's
performance section), each with real processes talking over Fast DDS on this machine:

* **Per-message cost.** A publisher process sends ``--topics`` ``sensor_msgs/JointState``
  topics at 500 Hz (a 2 ms timer) to one subscriber process: typed messages both ends; typed
  publication, ``raw=True`` subscription; and ``bytes`` from the nodes' wire codec into a raw
  subscription (what the suite does). Reported: CPU of each process
  [% of one core] over the steady part, and per message [µs].
* **Round trip.** ``--ring`` processes pass one ``std_msgs/Float64`` around a ring as fast as it
  goes (each publishes on receipt, raw, EventsExecutor): round trips per second and µs per hop,
  the floor under any lockstep loop of that many nodes.

Usage: ``python bench/dds_cost.py [--seconds 8] [--topics 4] [--ring 3] [--out F]``
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

_CLK = os.sysconf('SC_CLK_TCK')

# The two child programs (one process each). They use only rclpy and the message packages.
_PUB = r'''
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.experimental.events_executor import EventsExecutor
from sensor_msgs.msg import JointState
topics, mode, seconds = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('bench_pub')
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
pubs = [node.create_publisher(JointState, f'/bench/t{i}', qos) for i in range(topics)]
names = ['xd', 'xd_dot', 'xd_ddot', 'xd_dddot']
from barrel_ros.nodes.wire import NamedVectorEncoder
encoder = NamedVectorEncoder(names)
k = [0]
def tick():
    k[0] += 1
    for p in pubs:
        if mode == 'bytes':  # as the nodes publish: the wire codec's bytes
            p.publish(encoder.encode(k[0] * 2_000_000, str(k[0]), (1.0, 2.0, 3.0, float(k[0]))))
            continue
        m = JointState()
        m.header.stamp.sec, m.header.frame_id = k[0] // 500, str(k[0])
        m.name, m.position = names, [1.0, 2.0, 3.0, float(k[0])]
        p.publish(m)
node.create_timer(0.002, tick)
ex = EventsExecutor(); ex.add_node(node)
end = time.monotonic() + seconds
while time.monotonic() < end:
    ex.spin_until_future_complete(Future(), timeout_sec=0.05)
'''
_SUB = r'''
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.experimental.events_executor import EventsExecutor
from sensor_msgs.msg import JointState
topics, mode, seconds = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('bench_sub')
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
count = [0]
def cb(_msg):
    count[0] += 1
subs = [node.create_subscription(JointState, f'/bench/t{i}', cb, qos, raw=mode == 'raw')
        for i in range(topics)]
ex = EventsExecutor(); ex.add_node(node)
end = time.monotonic() + seconds
while time.monotonic() < end:
    ex.spin_until_future_complete(Future(), timeout_sec=0.05)
print(count[0])
'''
_RING = r'''
import sys, time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rclpy.experimental.events_executor import EventsExecutor
from std_msgs.msg import Float64
me, n, seconds = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node(f'bench_ring{me}')
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(Float64, f'/bench/ring{(me + 1) % n}', qos)
data = b'\x00\x01\x00\x00' + bytes(8)
count = [0]
def cb(_msg):
    count[0] += 1
    pub.publish(data)
node.create_subscription(Float64, f'/bench/ring{me}', cb, qos, raw=True)
ex = EventsExecutor(); ex.add_node(node)
t_end = time.monotonic() + seconds
start = None
while time.monotonic() < t_end:
    if me == 0 and start is None and pub.get_subscription_count() > 0 and \
            time.monotonic() > t_end - seconds + 3.0:
        start = (time.monotonic(), count[0])
        pub.publish(data)
    ex.spin_until_future_complete(Future(), timeout_sec=0.05)
if me == 0 and start is not None:
    print((count[0] - start[1]) / (time.monotonic() - start[0]))
'''


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(random.randint(10, 100))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def _ticks(pid: int) -> int:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return int(fields[11]) + int(fields[12])


def _script(tmp: Path, name: str, text: str) -> str:
    path = tmp / name
    path.write_text(text, encoding='utf-8')
    return str(path)


def per_message(tmp: Path, topics: int, seconds: float, pub_mode: str,
                sub_mode: str) -> dict[str, Any]:
    """CPU of a 500 Hz publisher of ``topics`` JointStates and of their one subscriber."""
    env = _env()
    total = seconds + 4.0
    sub = subprocess.Popen([sys.executable, _script(tmp, 'sub.py', _SUB), str(topics), sub_mode,
                            str(total)], env=env, stdout=subprocess.PIPE, text=True)
    pub = subprocess.Popen([sys.executable, _script(tmp, 'pub.py', _PUB), str(topics), pub_mode,
                            str(total)], env=env)
    time.sleep(3.0)  # start-up and discovery
    t0, p0, s0 = time.monotonic(), _ticks(pub.pid), _ticks(sub.pid)
    time.sleep(seconds)
    elapsed = time.monotonic() - t0
    p1, s1 = _ticks(pub.pid), _ticks(sub.pid)
    pub.wait(timeout=60)
    out, _ = sub.communicate(timeout=60)
    rate = topics / 0.002
    pub_cpu = 100.0 * (p1 - p0) / _CLK / elapsed
    sub_cpu = 100.0 * (s1 - s0) / _CLK / elapsed
    return {'publication': pub_mode, 'subscription': sub_mode, 'messages_per_s': rate,
            'received': int(out.strip() or 0),
            'publisher_cpu_percent': round(pub_cpu, 1), 'subscriber_cpu_percent': round(sub_cpu, 1),
            'publisher_us_per_message': round(pub_cpu / 100.0 / rate * 1e6, 1),
            'subscriber_us_per_message': round(sub_cpu / 100.0 / rate * 1e6, 1)}


def ring(tmp: Path, nodes: int, seconds: float) -> dict[str, Any]:
    """Round trips per second of one message passed around ``nodes`` processes."""
    env = _env()
    path = _script(tmp, 'ring.py', _RING)
    total = seconds + 3.0
    others = [subprocess.Popen([sys.executable, path, str(i), str(nodes), str(total)], env=env)
              for i in range(1, nodes)]
    first = subprocess.run([sys.executable, path, '0', str(nodes), str(total)], env=env,
                           capture_output=True, text=True, check=False, timeout=total + 60)
    for p in others:
        p.wait(timeout=60)
    rate = float(first.stdout.strip() or 'nan')
    return {'processes': nodes, 'round_trips_per_s': round(rate, 1),
            'us_per_round_trip': round(1e6 / rate, 1), 'us_per_hop': round(1e6 / rate / nodes, 1)}


def main(argv: list[str] | None = None) -> int:
    """Run both measurements and print (or write) the JSON report."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--seconds', type=float, default=8.0, help='measured span per case [s]')
    parser.add_argument('--topics', type=int, default=4, help='JointState topics at 500 Hz')
    parser.add_argument('--ring', type=int, default=3, help='processes in the ring')
    parser.add_argument('--out', type=Path, help='also write the JSON here')
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='barrel_dds_') as tmp:
        cases = [per_message(Path(tmp), args.topics, args.seconds, p, s)
                 for p, s in (('typed', 'typed'), ('typed', 'raw'), ('bytes', 'raw'))]
        loop = ring(Path(tmp), args.ring, args.seconds)
    report = {'machine': {'cpus': os.cpu_count(), 'load_avg_1m_at_end': os.getloadavg()[0]},
              'per_message': cases, 'ring': loop}
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + '\n', encoding='utf-8')
    return 0


if __name__ == '__main__':
    sys.exit(main())
