"""Polled subscriptions: raw subscriptions no executor dispatches, read in batches."""

from __future__ import annotations

from typing import Any

from rclpy.subscription import Subscription


def no_callback(_data: bytes) -> None:
    """The callback of a polled subscription (never dispatched)."""


def take_all(sub: Subscription) -> list[tuple[bytes, dict[str, Any]]]:
    """Every message queued on a polled raw subscription, oldest first.

    Returns:
        ``(cdr_bytes, info)`` pairs; ``info['received_timestamp']`` is when DDS received the
        message [ns, system clock].
    """
    out: list[tuple[bytes, dict[str, Any]]] = []
    # the take an executor does (rclpy.executors.Executor._take_subscription), without a wake
    with sub.handle:
        take = sub.handle.take_message
        msg_type = sub.msg_type
        while (got := take(msg_type, True)) is not None:
            out.append(got)
    return out
