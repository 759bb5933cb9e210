"""What ``ros2 param dump/get/set`` do, as a separate process: rcl_interfaces service clients.

ros2cli is not installed here; this helper calls the same services ``ros2 param`` calls on
``/<node>/...`` and writes what came back as JSON:

* ``dump NODE``: ListParameters, then GetParameters and DescribeParameters of every name (as
  ``ros2 param dump`` does: one GetParameters request with every name);
* ``set NODE name=value ...``: SetParameters (one result per parameter, as ``ros2 param set``),
  or with ``--atomic`` SetParametersAtomically (one result); ``--after-state N`` first waits
  until N ``/barrel/controller/state`` messages were seen (a change in the middle of a run).

Values are parsed as YAML (``1.5`` a double, ``3`` an integer), as ``ros2 param set`` does.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
import yaml
from rcl_interfaces.srv import (
    DescribeParameters,
    GetParameters,
    ListParameters,
    SetParameters,
    SetParametersAtomically,
)
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from barrel_ros.core import contract


def client_for(node: Node, srv: Any, name: str, timeout: float) -> Any:
    client = node.create_client(srv, name)
    deadline = time.monotonic() + timeout
    while not client.wait_for_service(timeout_sec=0.1):
        if time.monotonic() > deadline:
            raise SystemExit(f'param_client: no service {name} within {timeout} s')
    return client


def call(node: Node, executor: SingleThreadedExecutor, srv: Any, name: str, request: Any,
         timeout: float, client: Any = None) -> Any:
    client = client or client_for(node, srv, name, timeout)
    deadline = time.monotonic() + timeout
    future = client.call_async(request)
    while not future.done():
        if time.monotonic() > deadline:
            raise SystemExit(f'param_client: no answer from {name} within {timeout} s')
        executor.spin_once(timeout_sec=0.05)
    return future.result()


def dump(node: Node, executor: SingleThreadedExecutor, target: str, timeout: float
         ) -> dict[str, Any]:
    listed = call(node, executor, ListParameters, f'/{target}/list_parameters',
                  ListParameters.Request(), timeout)
    names = sorted(listed.result.names)
    got = call(node, executor, GetParameters, f'/{target}/get_parameters',
               GetParameters.Request(names=names), timeout)
    described = call(node, executor, DescribeParameters, f'/{target}/describe_parameters',
                     DescribeParameters.Request(names=names), timeout)
    values = {n: parameter_value_to_python(v) for n, v in zip(names, got.values, strict=False)}
    return {'names': names, 'values': values, 'returned': len(got.values),
            'descriptors': {d.name: {'read_only': d.read_only, 'description': d.description,
                                     'type': d.type}
                            for d in described.descriptors}}


def parse(assignment: str) -> Parameter:
    name, _, text = assignment.partition('=')
    return Parameter(name, value=yaml.safe_load(text))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('command', choices=('dump', 'set'))
    parser.add_argument('target')
    parser.add_argument('assignments', nargs='*')
    parser.add_argument('--atomic', action='store_true')
    parser.add_argument('--after-state', type=int, default=0)
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--timeout', type=float, default=60.0)
    args = parser.parse_args()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node('param_client')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if args.command == 'dump':
            doc: Any = dump(node, executor, args.target, args.timeout)
        else:
            seen: list[str] = []
            srv, suffix = ((SetParametersAtomically, 'set_parameters_atomically') if args.atomic
                           else (SetParameters, 'set_parameters'))
            name = f'/{args.target}/{suffix}'
            client = client_for(node, srv, name, args.timeout)
            if args.after_state:
                node.create_subscription(
                    JointState, contract.CONTROLLER_STATE.name,
                    lambda m: seen.append(m.header.frame_id),
                    QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
                deadline = time.monotonic() + args.timeout
                while len(seen) < args.after_state and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.01)
            asked = seen[-1] if seen else None  # (states still come in during the call)
            params = [parse(a).to_parameter_msg() for a in args.assignments]
            res = call(node, executor, srv, name, srv.Request(parameters=params),
                       args.timeout, client)
            results = [res.result] if args.atomic else list(res.results)
            doc = {'after_sample': asked,
                   'results': [{'successful': r.successful, 'reason': r.reason}
                               for r in results]}
        args.out.write_text(json.dumps(doc))
    finally:
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
