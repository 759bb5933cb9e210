"""Every control law behaves as the one interface the loop and the node rely on.

The offline loop and the controller node never ask which law they run; they rely on what
these tests check of every law in ``CONTROLLER_TYPES``: its name is its preset section, its
live gains are fields of that section, the output carries the integral the state topic
records, ``reset`` forgets the past, ``retune`` keeps the integral, and a non-finite sample
is refused without touching the state.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from barrel_ros.core.control.law import ControlOutput, ControlSample
from barrel_ros.core.control.presets import CONTROLLER_TYPES, CONTROLLERS, load_preset
from barrel_ros.core.control.trajectory import Reference
from barrel_ros.core.errors import ParameterError, SignalError

#: A barrel 0.01 rad below a resting reference at 0.5 rad (both laws push up).
BELOW = ControlSample(0.49, 0.0, 0.0, 0.0, 0.49, 2e6, 2e6)
REST = Reference(0.5, 0.0, 0.0, 0.0)


@pytest.mark.parametrize('name', CONTROLLERS)
def test_a_laws_name_is_its_preset_section_and_its_live_gains_are_its_fields(name: str) -> None:
    law = load_preset('tuned').make_controller(name)
    assert type(law) is CONTROLLER_TYPES[name]
    assert law.name == name
    assert law.params == load_preset('tuned').params_of(name)
    fields = {f.name for f in dataclasses.fields(law.params)}
    assert set(law.live_gains) <= fields
    assert 'u_max' not in law.live_gains  # the valve limit is never changed live


@pytest.mark.parametrize('name', CONTROLLERS)
def test_the_output_carries_the_integral_and_reset_forgets_it(name: str) -> None:
    law = load_preset('tuned').make_controller(name)
    outs = [law.update(REST, BELOW) for _ in range(20)]
    assert all(isinstance(o, ControlOutput) for o in outs)
    assert all(o.u > 0.0 for o in outs)  # the barrel is below: raise it
    assert outs[-1].integral == law.integral != 0.0
    assert abs(outs[-1].integral) > abs(outs[0].integral)
    law.reset()
    assert law.integral == 0.0
    assert law.update(REST, BELOW).integral == pytest.approx(outs[0].integral)


@pytest.mark.parametrize('name', CONTROLLERS)
def test_retune_keeps_the_integral_and_changes_the_command(name: str) -> None:
    law = load_preset('tuned').make_controller(name)
    for _ in range(10):
        before = law.update(REST, BELOW)
    integral = law.integral
    gain = law.live_gains[0]
    law.retune(dataclasses.replace(law.params, **{gain: 2.0 * getattr(law.params, gain)}))
    assert law.integral == integral
    assert law.update(REST, BELOW).u != pytest.approx(before.u)


@pytest.mark.parametrize('name', CONTROLLERS)
def test_a_non_finite_sample_is_refused_and_leaves_the_state_alone(name: str) -> None:
    law = load_preset('tuned').make_controller(name)
    for _ in range(5):
        law.update(REST, BELOW)
    integral = law.integral
    nan = math.nan
    with pytest.raises(SignalError):
        law.update(REST, ControlSample(nan, nan, nan, nan, nan, nan, nan))
    assert law.integral == integral


def test_an_unknown_controller_is_refused_naming_the_choices() -> None:
    with pytest.raises(ParameterError, match=r"unknown controller 'lqr'.*'smc', 'pivf'"):
        load_preset('tuned').make_controller('lqr')


@pytest.mark.parametrize('name', CONTROLLERS)
def test_the_output_carries_the_measured_tracking_error_whatever_error_the_law_uses(
        name: str) -> None:
    # the estimate ξ̂1 (0.49) is not the encoder angle (0.47): the recorded e is θ − θd
    sample = dataclasses.replace(BELOW, angle=0.47)
    out = load_preset('tuned').make_controller(name).update(REST, sample)
    assert out.tracking_error == 0.47 - 0.5
    assert math.isnan(ControlOutput.zero(1.0).tracking_error)  # a sample no law computed
