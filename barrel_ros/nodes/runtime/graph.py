"""The graph check: runs never mix (a second writer, or a second node of a suite name)."""

from __future__ import annotations

from rclpy.node import Node

from barrel_ros.core import contract

#: How often every node looks for a second node of the suite's names on its domain [s].
GRAPH_CHECK_PERIOD = 0.5
#: How long a node that found a conflict stays on the graph, silent, before it goes [s]: the
#: other run's nodes discover it about when it discovered them, and check every
#: :data:`GRAPH_CHECK_PERIOD`.
GRAPH_LINGER = 2.0
#: Topics of the control path written by one suite node only: a second writer on any of them
#: (a second observer, trajectory or controller, a stray publisher) stops the run. The sensor
#: topics are not among them: the rig's driver is not ours, and its faults are the guards' job.
EXCLUSIVE_TOPICS = (contract.ESTIMATE, contract.REFERENCE, contract.VALVE_COMMAND,
                    contract.CONTROLLER_STATE)


def graph_conflict(node: Node, suite_nodes: frozenset[str]) -> str:
    """Why this run must stop because of what else is on its domain, or ''.

    Two runs on one domain would exchange samples and commands: more than one writer on an
    :data:`EXCLUSIVE_TOPICS` topic, or a second node with this node's name or the name of one
    of ``suite_nodes``, is a conflict; the reason names the domain and the fix.
    """
    domain = int(node.context.get_domain_id())
    for topic in EXCLUSIVE_TOPICS:
        writers = node.count_publishers(topic.name)
        if writers > 1:
            return (f'{writers} writers on {topic.name} on ROS_DOMAIN_ID {domain} (one '
                    f'{topic.publisher} only): a second {topic.publisher} or a stray publisher '
                    'would mix its messages into this run; stop it or use another domain')
    watched = suite_nodes | {node.get_name()}
    counts: dict[str, int] = {}
    for name, _ns in node.get_node_names_and_namespaces():
        if name in watched:
            counts[name] = counts.get(name, 0) + 1
    twice = sorted(n for n, c in counts.items() if c > 1)
    if twice:
        return (f'a second {twice[0]!r} node is on ROS_DOMAIN_ID {domain}: two runs on one '
                'domain would mix their samples and commands; stop the other run or use '
                'another domain (barrel_launch picks a free one)')
    return ''
