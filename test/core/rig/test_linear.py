"""Linearised characteristics: the hold frequency over the range and the hose line modes."""

import math

import pytest

from barrel_ros.core.rig.linear import (
    hydraulic_natural_frequency,
    line_modes,
    natural_frequency_range,
)
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import RigEmulator, kernel_constants


def test_each_hose_line_rings_between_its_quarter_and_half_wave_limits() -> None:
    params = RigParameters()
    c = kernel_constants(params)
    # one-way wave delay of the lumped line: sqrt(total inertance × total capacitance)
    liquid = 1.0 / (1.0 / params.oil.bulk_modulus + 1.0 / c.wall_modulus_hose)
    delay = c.segments * math.sqrt(c.seg_inertance * c.seg_volume / liquid)
    assert delay == pytest.approx(3.2e-3, rel=0.05)
    quarter, half = math.pi / (2.0 * delay), math.pi / delay
    for deg in (20.0, 36.0, 50.0):
        modes = line_modes(params, math.radians(deg))
        # a closed valve port at one end, a compliant chamber at the other
        assert quarter < modes.cap_line < half
        assert quarter < modes.rod_line < half
        # the cap chamber (larger and at lower pressure) is the softer end
        assert modes.cap_line < modes.rod_line


def test_the_cap_line_mode_falls_and_the_rod_line_mode_rises_as_the_barrel_rises() -> None:
    params = RigParameters()
    low, high = (line_modes(params, math.radians(deg)) for deg in (20.0, 50.0))
    assert high.cap_line < low.cap_line   # the cap chamber grows
    assert high.rod_line > low.rod_line   # the rod chamber shrinks


def test_the_hold_frequency_range_leaves_out_the_end_stop() -> None:
    params = RigParameters()
    found = natural_frequency_range(params)
    rig = RigEmulator(params)
    top = params.linkage.angle_max
    at_stop = rig.hold_equilibrium(top)
    stiff = hydraulic_natural_frequency(params, top, at_stop.port_a, at_stop.port_b)
    assert found.low_angle < top
    assert found.low < stiff   # resting on the stop would have hidden the softest hold
    mid = rig.hold_equilibrium(math.radians(36.0))
    at_36 = hydraulic_natural_frequency(params, mid.angle, mid.port_a, mid.port_b)
    assert found.low < at_36 < found.high
