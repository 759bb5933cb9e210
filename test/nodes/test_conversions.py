"""The node edge's decoders never let an undecodable message through as anything but WireError.

Bytes in an encapsulation the codec does not read go to rclpy's deserializer; when rclpy cannot
read them either (it raises its own RMWError), the node must see a malformed message (counted
and dropped), not an exception that kills it.
"""

from __future__ import annotations

import contextlib

import pytest

from barrel_ros.nodes import conversions as cv
from barrel_ros.nodes import wire

GARBAGE = [b'\x01\x00\x00\x00' + b'\xff' * 40, b'\x00\x03\x00\x00' + b'\xff' * 40,
           b'\x00\x07\x00\x00', b'\x00\x02\x00\x00' + b'\x01' * 7]


@pytest.mark.parametrize('data', GARBAGE)
@pytest.mark.parametrize('decode', [cv.decode_joint_positions, cv.decode_fluid_pressure,
                                    cv.decode_float64])
def test_undecodable_foreign_encodings_are_malformed_messages(data: bytes, decode: object) -> None:
    assert callable(decode)
    # WireError is the documented outcome (decoding into some value is fine too); anything
    # else, rclpy's RMWError above all, fails the test
    with contextlib.suppress(wire.WireError):
        decode(data)
