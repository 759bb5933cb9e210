"""Calibration to the paper's PIVF rows: parameters, scenario, figures, the fit and its files."""

import math

import numpy as np
import pytest
import yaml

from barrel_ros.core.analysis import calibration as cal
from barrel_ros.core.config import build_section
from barrel_ros.core.control.trajectory import PtpParams
from barrel_ros.core.errors import ParameterError
from barrel_ros.core.rig.params import RigParameters, rig_parameters_from_mapping

ORIGIN = 'test fit'


@pytest.mark.parametrize('p', cal.PARAMETERS, ids=lambda p: p.name)
def test_every_parameter_maps_its_bounds_onto_the_unit_interval_and_back(p):
    assert p.to_unit(p.low) == pytest.approx(0.0, abs=1e-12)
    assert p.to_unit(p.high) == pytest.approx(1.0)
    assert p.low <= p.start <= p.high
    assert p.from_unit(p.to_unit(p.start)) == pytest.approx(p.start)
    assert p.from_unit(2.0) == pytest.approx(p.high)  # clipped


def test_the_default_scenario_is_the_default_rig_and_the_issues_ptp():
    sc = cal.scenario(cal.default_values())
    assert sc.rig == RigParameters()
    ptp = build_section(PtpParams, sc.ptp, 'ptp')
    assert (ptp.move_time, ptp.return_time, ptp.dwell, ptp.final_dwell) == (3.0, 3.0, 5.0, 5.0)
    assert ptp.valve_check == 1  # a saturating profile is a hypothesis, not an error


def test_friction_scale_scales_every_friction_term_and_nothing_else():
    sc = cal.scenario({'rig.friction_scale': 2.0})
    base = RigParameters()
    for section, field in cal.FRICTION_FIELDS:
        assert getattr(getattr(sc.rig, section), field) == pytest.approx(
            2.0 * getattr(getattr(base, section), field))
    assert sc.rig.cylinder.cap_area == base.cylinder.cap_area
    assert sc.rig.supply == base.supply


def test_a_value_outside_its_bounds_or_an_unknown_name_is_refused():
    with pytest.raises(ParameterError, match=r'rig\.supply\.relief_crack'):
        cal.scenario({'rig.supply.relief_crack': 12e6})
    with pytest.raises(ParameterError, match='not a calibration parameter'):
        cal.scenario({'rig.valve.rated_flow': 1e-4})


def test_log_ratio_is_symmetric_in_scale_and_punishes_the_wrong_sign():
    assert cal.log_ratio(1.3, 0.65) == pytest.approx(-cal.log_ratio(0.325, 0.65))
    assert cal.log_ratio(-2.0, -2.0) == 0.0
    assert cal.log_ratio(0.5, -2.0) > abs(cal.log_ratio(-0.5, -2.0))
    assert cal.log_ratio(math.nan, 1.0) == pytest.approx(math.log(100.0))


def test_the_fitted_values_written_as_files_load_back_as_the_same_emulator_and_profile():
    values = {**cal.default_values(), 'ptp.return_time': 3.4, 'ptp.dwell': 7.5,
              'rig.supply.relief_crack': 7.7e6, 'rig.friction_scale': 1.3,
              'rig.oil.air_fraction': 0.008}
    sc = cal.scenario(values)
    rig = rig_parameters_from_mapping(yaml.safe_load(cal.rig_yaml(values, ORIGIN)))
    for section, field in [*cal.FRICTION_FIELDS, ('supply', 'relief_crack'),
                           ('oil', 'air_fraction')]:
        assert getattr(getattr(rig, section), field) == pytest.approx(
            getattr(getattr(sc.rig, section), field), rel=1e-5)
    ptp = build_section(PtpParams, yaml.safe_load(cal.ptp_yaml(values, ORIGIN)), 'ptp')
    assert ptp == build_section(PtpParams, sc.ptp, 'ptp')
    assert (ptp.return_time, ptp.dwell, ptp.final_dwell, ptp.valve_check) == (3.4, 7.5, 7.5, 1)


def test_figures_read_the_steady_and_sine_rows_as_asked():
    f = cal.Figures(1.0, 6.0, 0.2, 0.1, 0.9, 0.7, -2.0, 1.5, -0.8, 1.7, 1.07)
    assert f.row('steady_after_ascent', 'max') == 0.2
    assert f.row('steady_after_ascent', 'mean') == 0.1
    assert f.row('sine_min', sine='start') == -2.0
    assert f.row('sine_min', sine='blend') == -0.8
    assert f.row('ptp_descending_max') == 6.0
    assert np.allclose(cal.residuals(f), [math.log(1 / 0.65), math.log(0.2 / 0.15),
                                          math.log(6 / 5.8), 0.0, 0.0, math.log(1.5 / 1.6)])


def test_a_fit_of_the_move_time_lowers_the_cost_within_its_bounds():
    result = cal.calibrate(fit=['ptp.move_time'], max_iterations=2, diff_step=0.05)
    assert result.cost < result.start_cost
    p = cal.parameter('ptp.move_time')
    assert p.low <= result.values['ptp.move_time'] <= p.high
    # only the fitted parameter moved
    assert {k: v for k, v in result.values.items() if k != p.name} == {
        k: v for k, v in result.start.items() if k != p.name}
    # the best evaluation's figures are those of its values, deterministically
    again = cal.measure('pivf', 'paper', cal.scenario(result.values))
    assert again == result.figures
