"""Servo valve flow law against the rating and the paper's eq. (4)-(5)."""

import dataclasses
import math

import pytest

from barrel_ros.core.rig.characterize import valve_flow
from barrel_ros.core.rig.params import RigParameters

L_PER_MIN = 1e-3 / 60.0


def test_full_opening_passes_rated_flow_at_rated_total_drop() -> None:
    base = RigParameters()
    # 7 MPa across the valve, 3.5 MPa across each land: supply 7 MPa, port A at 3.5, tank 0.
    params = dataclasses.replace(base, supply=dataclasses.replace(base.supply, tank_pressure=0.0))
    q_a, _ = valve_flow(params, 1.0, 7e6, 3.5e6, 0.0)
    assert q_a / L_PER_MIN == pytest.approx(30.0, rel=2e-3)


def test_flow_scales_with_square_root_of_land_drop() -> None:
    base = RigParameters()
    params = dataclasses.replace(
        base, supply=dataclasses.replace(base.supply, tank_pressure=0.0),
        valve=dataclasses.replace(base.valve, null_leakage=0.0))
    q_low, _ = valve_flow(params, 0.5, 7e6, 7e6 - 1e6, 0.0)
    q_high, _ = valve_flow(params, 0.5, 7e6, 7e6 - 4e6, 0.0)
    # far from the regularisation (δ = 0.1 MPa): ratio √4 = 2 within the 0.5 % error bound
    assert q_high / q_low == pytest.approx(2.0, rel=5e-3)


def test_negative_spool_connects_port_a_to_tank_and_b_to_supply() -> None:
    params = RigParameters()
    q_a, q_b = valve_flow(params, -1.0, 7e6, 3e6, 3e6)
    assert q_a < 0.0 < q_b


def test_flow_is_finite_and_zero_crossing_at_equal_pressures() -> None:
    params = RigParameters()
    # spool open to supply with no drop: only the null-leakage path to tank flows out
    q_a, _ = valve_flow(params, 1.0, 5e6, 5e6, 5e6)
    assert math.isfinite(q_a)
    assert q_a < 0.0
    assert abs(q_a) < 0.05 * 30 * L_PER_MIN
