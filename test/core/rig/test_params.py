"""Rig parameter file: loading, units, and rejection of every kind of invalid entry."""

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from barrel_ros.core.config import iter_params
from barrel_ros.core.errors import ConfigFileError, ParameterError
from barrel_ros.core.rig.__main__ import rig_yaml_text
from barrel_ros.core.rig.params import (
    RigParameters,
    load_rig_parameters,
    rig_parameters_from_mapping,
)

CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'rig.yaml'


def _all_keys() -> list[tuple[str, object]]:
    keys = []
    for section in dataclasses.fields(RigParameters):
        cls = section.default_factory  # type: ignore[misc]
        for name, info, _ in iter_params(cls):  # type: ignore[arg-type]
            keys.append((f'{section.name}.{name}', info))
    return keys


def test_config_file_holds_exactly_the_defaults() -> None:
    assert load_rig_parameters(CONFIG) == RigParameters()
    assert CONFIG.read_text() == rig_yaml_text()


def test_every_parameter_has_unit_source_and_description() -> None:
    for key, info in _all_keys():
        assert info.unit, key  # type: ignore[attr-defined]
        assert info.source, key  # type: ignore[attr-defined]
        assert info.description, key  # type: ignore[attr-defined]


def test_human_units_are_converted_to_si() -> None:
    params = rig_parameters_from_mapping({
        'rig': {'valve': {'rated_flow': {'value': 30, 'unit': 'L/min'}},
                'cylinder': {'cap_area': {'value': 1963.5, 'unit': 'mm^2'}},
                'linkage': {'angle_max': {'value': 75, 'unit': 'deg'}}}})
    assert params.valve.rated_flow == pytest.approx(5e-4)
    assert params.cylinder.cap_area == pytest.approx(1963.5e-6)
    assert params.linkage.angle_max == pytest.approx(math.radians(75))


@pytest.mark.parametrize(('key', 'info'), _all_keys(), ids=[k for k, _ in _all_keys()])
def test_every_out_of_range_value_is_rejected_with_its_key(key: str, info: object) -> None:
    section, name = key.split('.')
    high = info.high  # type: ignore[attr-defined]
    bad = [high * 2 + 1] if not isinstance(getattr(RigParameters(), section).__dict__[name],
                                             tuple) else [[high * 2 + 1]]
    with pytest.raises(ParameterError, match=rf'{section}\.{name}') as err:
        rig_parameters_from_mapping({section: {name: bad[0]}})
    assert 'allowed range' in str(err.value)


@pytest.mark.parametrize('bad', [float('nan'), float('inf'), 'seven', True, [1.0], None])
def test_non_numbers_are_rejected_with_the_key_named(bad: object) -> None:
    with pytest.raises(ParameterError, match=r'load\.inertia'):
        rig_parameters_from_mapping({'load': {'inertia': bad}})


def test_wrong_unit_is_rejected_with_the_allowed_units() -> None:
    with pytest.raises(ParameterError, match=r'cylinder\.stroke.*mm'):
        rig_parameters_from_mapping({'cylinder': {'stroke': {'value': 311, 'unit': 'bar'}}})


def test_unknown_key_is_rejected_with_the_known_keys() -> None:
    with pytest.raises(ParameterError, match=r'valve: unknown keys \[.rated_flw.\]'):
        rig_parameters_from_mapping({'valve': {'rated_flw': 5e-4}})


def test_inconsistent_linkage_and_stroke_are_rejected() -> None:
    with pytest.raises(ParameterError, match=r'linkage.*stroke'):
        rig_parameters_from_mapping({'cylinder': {'stroke': 0.25}})


def test_rod_area_must_be_smaller_than_cap_area() -> None:
    with pytest.raises(ParameterError, match=r'cylinder\.rod_area'):
        rig_parameters_from_mapping({'cylinder': {'rod_area': 2e-3}})


def test_mismatched_accumulator_lists_are_rejected() -> None:
    with pytest.raises(ParameterError, match=r'balancing\.gas_volume'):
        rig_parameters_from_mapping({'balancing': {'gas_volume': [0.3e-3, 0.4e-3]}})


def test_malformed_yaml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / 'rig.yaml'
    path.write_text('rig: {valve: [unclosed\n')
    with pytest.raises(ConfigFileError, match=r'rig\.yaml: malformed YAML'):
        load_rig_parameters(path)


def test_missing_file_says_check_the_path(tmp_path: Path) -> None:
    with pytest.raises(ConfigFileError, match='check the path'):
        load_rig_parameters(tmp_path / 'nope.yaml')


def test_partial_file_keeps_defaults_for_the_rest(tmp_path: Path) -> None:
    path = tmp_path / 'rig.yaml'
    path.write_text(yaml.safe_dump({'rig': {'load': {'inertia': 500.0}}}))
    params = load_rig_parameters(path)
    assert params.load.inertia == 500.0
    assert params.valve == RigParameters().valve
