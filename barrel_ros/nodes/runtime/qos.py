"""QoS of the suite's readers and writers, from the contract's."""

from __future__ import annotations

from typing import Any

from barrel_ros.core import contract
from barrel_ros.nodes.conversions import qos_profile


def contract_qos(topic: contract.Topic) -> Any:
    """The contract's QoS of ``topic`` as an rclpy profile, unchanged.

    For any topic; the control path's per-sample readers and writers use :func:`reader_qos`
    and :func:`publisher_qos`.
    """
    return qos_profile(topic.qos)


#: Publisher history depth of per-sample topics in lockstep. The contract's depth (10) is what
#: the bag records; the writers keep more history, so a reader that falls behind for a moment
#: (the recorder on a loaded machine) is repaired by the reliable protocol instead of losing
#: samples: in lockstep the run must be complete to be repeatable, in real time
#: (:data:`REALTIME_DEPTH`, 1 s) no recorded data may be lost.
LOCKSTEP_DEPTH = contract.LOCKSTEP_DEPTH
REALTIME_DEPTH = contract.REALTIME_DEPTH


def reader_qos(topic: contract.Topic, lockstep: bool, depth: int | None = None) -> Any:
    """QoS of a control-path reader of a per-sample stream (observer, controller, plant, ...).

    Real time: best effort (REP 2003: drivers publish reliable, consumers may read best
    effort). A sample that is late is worth nothing to the loop, and a reliable reader costs
    its writer acknowledgements and its own event thread repairs: about 5 % of the suite's CPU
    here (measured back to back). Lockstep: reliable, since every sample must arrive for the
    run to be repeatable. The recorder always reads reliably.
    """
    return qos_profile(topic.qos, depth=depth, best_effort=not lockstep)


def publisher_qos(topic: contract.Topic, lockstep: bool) -> Any:
    """QoS of a per-sample publisher, and the valve command's: the contract's, deeper.

    The history is :data:`LOCKSTEP_DEPTH` or :data:`REALTIME_DEPTH` deep; every other topic
    keeps the contract's QoS as it is.
    """
    if not (topic.per_sample or topic is contract.VALVE_COMMAND):
        return qos_profile(topic.qos)
    return qos_profile(topic.qos, depth=max(topic.qos.depth,
                                            LOCKSTEP_DEPTH if lockstep else REALTIME_DEPTH))
