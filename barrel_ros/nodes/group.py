"""``group``: several nodes of the suite in one process, on one executor.

As a ROS 2 component container runs components: ``group observer controller`` runs the
observer and the controller nodes in one process, on one EventsExecutor, each with its own
name, parameters, diagnostics, topics and exit status (:func:`runtime.loop.run_nodes`). The
messages between them still go through DDS (rclpy has no intra-process transport), but the
process, its executor wake-ups and its DDS participant's threads are shared: measured in
``bench/suite_realtime.py``.

A node that fails stops the group (the others fail safe and stop); one that finishes with
status 0 leaves it; ``--until NODE`` ends the group, as a stop does, once NODE finished with 0
(``barrel_launch`` uses it for the process holding the run's master). The exit status is the
failed node's, else 0, else 128 + the signal that stopped the group.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Sequence

from barrel_ros.nodes.runtime.exits import EXIT_CONFIG, EXIT_OK
from barrel_ros.nodes.runtime.loop import run_nodes
from barrel_ros.nodes.runtime.suite_node import SuiteNode

#: The nodes a group can hold: name → (module, class). The name is the node's own.
NODES: dict[str, tuple[str, str]] = {
    'plant': ('barrel_ros.nodes.plant_node', 'PlantNode'),
    'trajectory': ('barrel_ros.nodes.trajectory_node', 'TrajectoryNode'),
    'observer': ('barrel_ros.nodes.observer_node', 'ObserverNode'),
    'controller': ('barrel_ros.nodes.controller_node', 'ControllerNode'),
    'recorder': ('barrel_ros.nodes.recorder_node', 'RecorderNode'),
}

USAGE = f"""usage: group NODE [NODE ...] [--until NODE] [--ros-args --params-file FILE ...]

Runs several nodes of barrel_ros in one process on one executor (as a component container).
NODE: one of {', '.join(NODES)}, each at most once. Every node keeps its own name, parameters
(the sections of the params files for its name, and /**), diagnostics and topics. Do not remap
__node (it would rename every node of the group).

  --until NODE   end the group (stopping the others as on Ctrl-C) once NODE finished with 0

Exit status: 0 when every node finished (or NODE did), the first failed node's status
(1 run-time failure, 2 configuration error), 128 + the signal when stopped from outside."""


class UsageError(Exception):
    """The command line names no node, an unknown one, or one twice."""


def parse(own: Sequence[str]) -> tuple[list[str], str]:
    """The node names and the ``--until`` node of the group's own arguments.

    Raises:
        UsageError: Naming the bad argument and the allowed names.
    """
    names: list[str] = []
    until = ''
    args = list(own)
    while args:
        arg = args.pop(0)
        if arg == '--until':
            if not args:
                msg = '--until needs a node name'
                raise UsageError(msg)
            until = args.pop(0)
            continue
        if arg.startswith('-'):
            msg = f'unknown option {arg!r}'
            raise UsageError(msg)
        if arg not in NODES:
            msg = f'unknown node {arg!r}: a group can hold {", ".join(NODES)}'
            raise UsageError(msg)
        if arg in names:
            msg = f'node {arg!r} named twice: one node of each name per process'
            raise UsageError(msg)
        names.append(arg)
    if not names:
        msg = 'name at least one node'
        raise UsageError(msg)
    if until and until not in names:
        msg = f'--until {until!r}: not a node of this group ({", ".join(names)})'
        raise UsageError(msg)
    return names, until


def factory(name: str) -> Callable[[], SuiteNode]:
    """The class of node ``name`` (imported only when the group holds it)."""
    module, cls = NODES[name]
    built: Callable[[], SuiteNode] = getattr(importlib.import_module(module), cls)
    return built


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``group`` executable."""
    args = list(sys.argv if argv is None else argv)
    cut = args.index('--ros-args') if '--ros-args' in args else len(args)
    own, ros = args[1:cut], args[cut:]
    if '-h' in own or '--help' in own:
        print(USAGE)
        return EXIT_OK
    try:
        names, until = parse(own)
    except UsageError as err:
        print(f'error: group: {err}\n{USAGE}', file=sys.stderr)
        return EXIT_CONFIG
    return run_nodes([factory(n) for n in names], usage=USAGE, argv=[args[0], *ros],
                     until=until)


if __name__ == '__main__':
    sys.exit(main())
