"""Active balancing: the residual torque curve of the paper's Figure 2."""

import dataclasses
import math

import pytest

from barrel_ros.core.rig.balancing import AccumulatorBank, balance_curve
from barrel_ros.core.rig.params import RigParameters

#: Design bound of the default accumulator set: 2 % of the gravity torque at 0°.
DESIGN_BOUND = 0.02


def test_residual_stays_within_the_design_bound_over_0_to_75_deg() -> None:
    params = RigParameters()
    curve = balance_curve(params, points=751)
    gravity0 = params.load.mass * params.load.gravity * params.load.cg_offset
    assert math.degrees(curve.angle[-1]) == pytest.approx(75.0)
    assert curve.max_abs_residual <= DESIGN_BOUND * gravity0
    # the balancing does real work: without it the drive would carry the full gravity torque
    assert curve.balance.min() > 0.2 * gravity0


def test_each_accumulator_empties_at_the_end_of_its_band() -> None:
    params = RigParameters()
    curve = balance_curve(params, points=751)
    abs_p = curve.pressure + params.oil.atmospheric
    p0 = params.balancing.precharge
    first_empty = [math.degrees(curve.angle[(abs_p < p).argmax()]) for p in p0[:2]]
    assert 35.0 < first_empty[0] < 45.0   # band 0–40°
    assert 55.0 < first_empty[1] < 65.0   # band 40–60°
    assert abs_p.min() > p0[2]            # the third carries 60–75°


def test_bank_pressure_inverts_oil_volume() -> None:
    bank = AccumulatorBank(RigParameters())
    for p_gauge in (2e6, 4e6, 7e6):
        vol = bank.oil_volume(p_gauge + 101325.0)
        assert bank.pressure(vol) == pytest.approx(p_gauge, rel=1e-6)


def test_disabled_balancing_leaves_full_gravity_torque() -> None:
    params = RigParameters()
    params = dataclasses.replace(params, balancing=dataclasses.replace(params.balancing,
                                                                       enabled=0))
    curve = balance_curve(params)
    assert curve.residual == pytest.approx(curve.gravity)
