"""Rig parameter file: loading, units, completeness, and rejection of every kind of bad entry."""

import copy
import dataclasses
import math
from pathlib import Path
from typing import Any

import pytest
import yaml

from barrel_ros.core.config import iter_params
from barrel_ros.core.errors import (
    ConfigFileError,
    MissingKeyError,
    ParameterError,
    UnknownKeyError,
)
from barrel_ros.core.rig.__main__ import rig_yaml_text
from barrel_ros.core.rig.params import (
    RigParameters,
    load_rig_parameters,
    rig_parameters_from_mapping,
)

CONFIG = Path(__file__).resolve().parents[3] / 'config' / 'rig.yaml'
FULL: dict[str, Any] = yaml.safe_load(CONFIG.read_text())


def _all_keys() -> list[tuple[str, object]]:
    keys = []
    for section in dataclasses.fields(RigParameters):
        cls = section.default_factory  # type: ignore[misc]
        for name, info, _ in iter_params(cls):  # type: ignore[arg-type]
            keys.append((f'{section.name}.{name}', info))
    return keys


def _full_with(section: str, name: str, value: object) -> dict[str, Any]:
    """The complete config/rig.yaml mapping with one entry replaced."""
    data = copy.deepcopy(FULL)
    data['rig'][section][name] = value
    return data


def _override(section: str, name: str, value: object) -> dict[str, Any]:
    """A partial override file giving one key."""
    return {'base': 'defaults', 'rig': {section: {name: value}}}


def _write(path: Path, data: object) -> Path:
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    return path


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
        'base': 'defaults',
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
        rig_parameters_from_mapping(_full_with(section, name, bad[0]))
    assert 'allowed range' in str(err.value)


@pytest.mark.parametrize('bad', [
    float('nan'), float('inf'), 'seven', '450', '4.5e2', True, False, [450.0], [], None,
    {'value': '450', 'unit': 'kg*m^2'}, {'value': [450.0]}, {'value': True}, {'value': None},
    {'value': {'value': 450.0}}, {'unit': 'kg*m^2'},
], ids=repr)
def test_every_wrong_type_for_a_number_is_an_error_naming_the_key(bad: object) -> None:
    with pytest.raises(ParameterError, match=r'^load\.inertia: ') as err:
        rig_parameters_from_mapping(_full_with('load', 'inertia', bad))
    assert err.value.key == 'load.inertia'


@pytest.mark.parametrize('bad', ['450', '4.5e2', {'value': '450'}], ids=repr)
def test_a_quoted_number_is_refused_saying_to_drop_the_quotes(bad: object) -> None:
    with pytest.raises(ParameterError, match=r'load\.inertia: .*got the string .*without quotes'):
        rig_parameters_from_mapping(_full_with('load', 'inertia', bad))


@pytest.mark.parametrize(('bad', 'key'), [
    (4.25e6, 'balancing.precharge'), ('4.25e6', 'balancing.precharge'),
    ({'value': 4.25e6, 'unit': 'Pa'}, 'balancing.precharge'),
    ([4.25e6, '3.15e6', 1.58e6], r'balancing.precharge\[1\]'),
    ([4.25e6, [3.15e6], 1.58e6], r'balancing.precharge\[1\]'),
    ([True, 3.15e6, 1.58e6], r'balancing.precharge\[0\]'),
], ids=repr)
def test_a_list_parameter_refuses_scalars_and_bad_elements_naming_the_key(bad: object,
                                                                          key: str) -> None:
    with pytest.raises(ParameterError, match=rf'^{key}: '):
        rig_parameters_from_mapping(_full_with('balancing', 'precharge', bad))


@pytest.mark.parametrize(('bad', 'says'), [
    (8.5, 'whole number'), ('8', 'string'), ({'value': 8, 'unit': 5}, 'unit must be a string'),
    ({'value': 8, 'source': 3}, 'source must be a string'),
    ({'value': 8, 'valeu': 9}, "'valeu' \\(did you mean 'value'\\?\\)"),
], ids=repr)
def test_malformed_entries_are_errors_naming_the_key_and_the_problem(bad: object,
                                                                     says: str) -> None:
    with pytest.raises(ParameterError, match=rf'^integration\.substeps: .*{says}'):
        rig_parameters_from_mapping(_full_with('integration', 'substeps', bad))


def test_numbers_in_exponent_form_are_numbers_in_a_file(tmp_path: Path) -> None:
    text = CONFIG.read_text()
    text = text.replace('inertia: {value: 450.0,', 'inertia: {value: 4.5e2,')
    text = text.replace('internal_leakage: {value: 2.0e-13,', 'internal_leakage: {value: 2e-13,')
    assert 'value: 4.5e2,' in text
    assert 'value: 2e-13,' in text
    path = tmp_path / 'rig.yaml'
    path.write_text(text)
    params = load_rig_parameters(path)
    assert params.load.inertia == 450.0
    assert params.cylinder.internal_leakage == 2e-13


def test_wrong_unit_is_rejected_with_the_allowed_units() -> None:
    with pytest.raises(ParameterError, match=r'cylinder\.stroke.*mm'):
        rig_parameters_from_mapping(_full_with('cylinder', 'stroke', {'value': 311, 'unit': 'bar'}))


def test_an_unknown_key_is_refused_naming_the_closest_known_key() -> None:
    data = copy.deepcopy(FULL)
    data['rig']['valve']['rated_flw'] = data['rig']['valve'].pop('rated_flow')
    with pytest.raises(UnknownKeyError) as err:
        rig_parameters_from_mapping(data)
    assert str(err.value).startswith(
        'valve.rated_flw: unknown key (did you mean valve.rated_flow?); the keys of valve are: ')
    assert err.value.key == 'valve.rated_flw'
    assert err.value.suggestions == ('valve.rated_flow',)


def test_several_unknown_keys_are_all_named_with_their_closest_keys() -> None:
    data = copy.deepcopy(FULL)
    data['rig']['valve']['rated_flw'] = 1.0
    data['rig']['valve']['Damping'] = 1.0
    data['rig']['valve']['zzz'] = 1.0
    with pytest.raises(UnknownKeyError, match=(
            r'^valve: unknown keys rated_flw \(did you mean rated_flow\?\), Damping \(did you '
            r'mean damping\?\), zzz \(nothing close\)')):
        rig_parameters_from_mapping(data)


def test_an_unknown_key_wins_over_the_missing_key_it_was_meant_to_be() -> None:
    data = copy.deepcopy(FULL)
    data['rig']['load']['inertai'] = data['rig']['load'].pop('inertia')
    with pytest.raises(UnknownKeyError, match=r'load\.inertai.*did you mean load\.inertia\?'):
        rig_parameters_from_mapping(data)


@pytest.mark.parametrize(('data', 'expected'), [
    ({'rig': {**FULL['rig'], 'valves': {}}}, r'^valves: unknown key \(did you mean valve\?\)'),
    ({**FULL, 'bse': 'defaults'}, r'^bse: unknown key \(did you mean base\?\)'),
    ({**FULL, 'rigg': {}}, r'^rigg: unknown key \(did you mean rig\?\)'),
    ({'rig': {**FULL['rig'], 'load': {**FULL['rig']['load'], 1: 2.0}}},
     r'^load\.1: unknown key \(no known key is close to it\)'),
], ids=['section', 'top-level', 'rig', 'number-key'])
def test_unknown_sections_and_top_level_keys_are_refused_with_a_suggestion(
        data: dict[str, Any], expected: str) -> None:
    with pytest.raises(UnknownKeyError, match=expected):
        rig_parameters_from_mapping(data)


def test_a_section_next_to_rig_is_refused_as_misplaced() -> None:
    with pytest.raises(ParameterError, match=r'^load: must be inside "rig:"'):
        rig_parameters_from_mapping({**FULL, 'load': {'inertia': 500.0}})


def test_inconsistent_linkage_and_stroke_are_rejected() -> None:
    with pytest.raises(ParameterError, match=r'linkage.*stroke'):
        rig_parameters_from_mapping(_override('cylinder', 'stroke', 0.25))


def test_rod_area_must_be_smaller_than_cap_area() -> None:
    with pytest.raises(ParameterError, match=r'cylinder\.rod_area'):
        rig_parameters_from_mapping(_override('cylinder', 'rod_area', 2e-3))


def test_mismatched_accumulator_lists_are_rejected() -> None:
    with pytest.raises(ParameterError, match=r'balancing\.gas_volume'):
        rig_parameters_from_mapping(_full_with('balancing', 'gas_volume', [0.3e-3, 0.4e-3]))


def test_malformed_yaml_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / 'rig.yaml'
    path.write_text('rig: {valve: [unclosed\n')
    with pytest.raises(ConfigFileError, match=r'rig\.yaml: malformed YAML'):
        load_rig_parameters(path)


def test_missing_file_says_check_the_path(tmp_path: Path) -> None:
    with pytest.raises(ConfigFileError, match='check the path'):
        load_rig_parameters(tmp_path / 'nope.yaml')


@pytest.mark.parametrize('key', [k for k, _ in _all_keys()])
def test_a_complete_file_missing_any_key_is_refused_naming_that_key(key: str) -> None:
    section, name = key.split('.')
    data = copy.deepcopy(FULL)
    del data['rig'][section][name]
    with pytest.raises(MissingKeyError, match=rf'^missing 1 key: {section}\.{name}\. ') as err:
        rig_parameters_from_mapping(data)
    assert err.value.missing == (key,)
    assert err.value.key == key


def test_a_missing_key_error_names_the_file_the_key_and_both_fixes(tmp_path: Path) -> None:
    data = copy.deepcopy(FULL)
    del data['rig']['valve']['damping']
    del data['rig']['load']['gravity']
    path = _write(tmp_path / 'calibrated.yaml', data)
    with pytest.raises(MissingKeyError) as err:
        load_rig_parameters(path)
    text = str(err.value)
    assert text.startswith(f'{path}: missing 2 keys: load.gravity, valve.damping. ')
    assert 'python -m barrel_ros.core.rig --yaml' in text
    assert '"base: defaults"' in text
    assert err.value.file == str(path)


def test_a_missing_section_is_named_as_a_whole() -> None:
    data = copy.deepcopy(FULL)
    del data['rig']['hose']
    with pytest.raises(MissingKeyError, match=r'missing 4 keys: hose \(the whole section, 4 keys\)'
                       ) as err:
        rig_parameters_from_mapping(data)
    assert err.value.missing == ('hose.length', 'hose.diameter', 'hose.wall_modulus',
                                 'hose.segments')


def test_a_file_with_one_key_and_no_base_lists_what_is_missing_compactly() -> None:
    expected = (rf'^missing {len(_all_keys()) - 1} keys: linkage \(the whole section, 4 keys\), '
                r'load\.mass, .* and \d+ more\. A rig file must give every parameter')
    with pytest.raises(MissingKeyError, match=expected) as err:
        rig_parameters_from_mapping({'rig': {'load': {'inertia': 500.0}}})
    assert len(err.value.missing) == len(_all_keys()) - 1


def test_an_empty_file_is_missing_every_key(tmp_path: Path) -> None:
    path = tmp_path / 'empty.yaml'
    path.write_text('')
    with pytest.raises(MissingKeyError) as err:
        load_rig_parameters(path)
    assert len(err.value.missing) == len(_all_keys())


def test_a_partial_override_with_base_defaults_keeps_defaults_for_the_rest(
        tmp_path: Path) -> None:
    path = tmp_path / 'rig.yaml'
    path.write_text('base: defaults\nrig:\n  load:\n    inertia: {value: 500, unit: "kg*m^2", '
                    'source: measured}\n')
    params = load_rig_parameters(path)
    assert params.load.inertia == 500.0
    assert params.load.mass == RigParameters().load.mass
    assert params.valve == RigParameters().valve


def test_a_partial_override_still_refuses_typos_and_bad_values() -> None:
    with pytest.raises(UnknownKeyError, match=r'did you mean load\.inertia\?'):
        rig_parameters_from_mapping(_override('load', 'inerta', 500.0))
    with pytest.raises(ParameterError, match=r'^load\.inertia: .*string'):
        rig_parameters_from_mapping(_override('load', 'inertia', '500'))


@pytest.mark.parametrize('base', ['default', 'Defaults', 'config/rig.yaml', True, None, 1])
def test_base_other_than_defaults_is_refused(base: object) -> None:
    with pytest.raises(ParameterError, match=r"^base: must be 'defaults'") as err:
        rig_parameters_from_mapping({'base': base, 'rig': {'load': {'inertia': 500.0}}})
    assert err.value.key == 'base'


def test_base_inside_rig_is_refused_pointing_to_the_top_level() -> None:
    with pytest.raises(ParameterError, match=r'^rig\.base: .*belongs at the top level'):
        rig_parameters_from_mapping({'rig': {'base': 'defaults', 'load': {'inertia': 500.0}}})


def test_a_written_rig_file_is_complete_and_loads_back_equal(tmp_path: Path) -> None:
    # what a calibration (rig parameters identified from bags) writes must load as it is
    base = RigParameters()
    calibrated = dataclasses.replace(
        base, load=dataclasses.replace(base.load, inertia=512.25, trunnion_coulomb=41.5),
        valve=dataclasses.replace(base.valve, damping=0.83),
        hose=dataclasses.replace(base.hose, segments=6))
    path = tmp_path / 'calibrated.yaml'
    path.write_text(rig_yaml_text(calibrated))
    assert 'base' not in yaml.safe_load(path.read_text())
    assert load_rig_parameters(path) == calibrated


def test_a_key_given_twice_is_refused_naming_it_and_both_lines(tmp_path: Path) -> None:
    extra = '    inertia: {value: 900.0, unit: "kg*m^2", source: measured}'
    text = CONFIG.read_text().replace('    inertia: {value: 450.0,',
                                      f'{extra}\n    inertia: {{value: 450.0,')
    path = tmp_path / 'rig.yaml'
    path.write_text(text)
    first = text.splitlines().index(extra)
    with pytest.raises(ConfigFileError, match=(
            rf"rig\.yaml: line {first + 2}: key 'inertia' appears twice in one mapping "
            rf'\(first at line {first + 1}\); keep one')):
        load_rig_parameters(path)


def test_a_binary_file_is_refused_as_not_text(tmp_path: Path) -> None:
    path = tmp_path / 'rig.yaml'
    path.write_bytes(b'rig:\n  load: \xff\xfe\x00\n')
    with pytest.raises(ConfigFileError, match=r'rig\.yaml: not a UTF-8 text file'):
        load_rig_parameters(path)


@pytest.mark.parametrize('data', [[1, 2], 'rig', 3, {'rig': [1, 2]}, {'rig': 'x'}], ids=repr)
def test_a_file_that_is_not_a_mapping_of_sections_is_refused(data: object) -> None:
    with pytest.raises(ParameterError, match=r'^rig: expected a mapping'):
        rig_parameters_from_mapping(data)


def test_rig_file_errors_are_core_value_errors_the_executables_catch() -> None:
    for err in (MissingKeyError, UnknownKeyError):
        assert issubclass(err, ParameterError)
        assert issubclass(err, ValueError)
