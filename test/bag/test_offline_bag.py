"""The offline loop's bag: rosbag2 MCAP v9 with every contract topic, aligned by sample."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from barrel_ros.bag.errors import BagError
from barrel_ros.bag.offline import DIAGNOSTICS_EVERY, record_offline
from barrel_ros.bag.reader import read_bag, read_statuses
from barrel_ros.core import contract
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.run_config import RunConfig

DURATION = 2.0
SAMPLES = 1000


@pytest.fixture(scope='module')
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp('bags') / 'sine_smc'
    record_offline(RunConfig('sine', 'smc', 'tuned', seed=4, duration=DURATION), path)
    return path


def test_metadata_is_version_9_mcap_with_explicit_qos(bag: Path) -> None:
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == 'mcap'
    topics = {t['topic_metadata']['name']: t['topic_metadata']
              for t in meta['topics_with_message_count']}
    for name, md in topics.items():
        assert md['offered_qos_profiles'], name
        assert md['type_description_hash'].startswith('RIHS01_')
    assert topics['/barrel/run_config']['offered_qos_profiles'][0]['durability'] == (
        'transient_local')


def test_bag_has_every_recorded_topic_with_its_type_and_count(bag: Path) -> None:
    series = read_bag(bag)
    # the tuning topics hold a message only where a live change applied: none here
    tuning = {contract.CONTROLLER_TUNING.name, contract.OBSERVER_TUNING.name}
    assert set(series) == {t.name for t in contract.RECORDED} - tuning
    for t in contract.RECORDED:
        if t.name in tuning:
            continue
        assert series[t.name].msgtype == t.msgtype
        if t.per_sample or t is contract.VALVE_COMMAND:
            assert len(series[t.name]) == SAMPLES, t.name
    assert len(series['/barrel/run_config']) == 1
    assert len(series['/diagnostics']) == SAMPLES // 500


def test_per_sample_streams_align_by_stamp_and_index(bag: Path) -> None:
    series = read_bag(bag)
    expected = np.arange(SAMPLES, dtype=np.int64)
    for t in contract.RECORDED:
        if t.per_sample:
            s = series[t.name]
            assert np.array_equal(s.index, expected), t.name
            assert np.array_equal(s.stamp_ns, expected * 2_000_000), t.name


def test_recorded_values_are_physical_and_consistent(bag: Path) -> None:
    series = read_bag(bag)
    enc = series['/barrel/encoder'].column('barrel_elevation')
    truth = series['/barrel/ground_truth']
    assert np.max(np.abs(enc - truth.column('theta'))) <= np.pi / 16384 + 1e-12
    pa = series['/barrel/pressure_a'].values[:, 0]
    assert np.all(pa > 101325.0 - 1.0)  # absolute pressure
    u_state = series['/barrel/controller/state'].column('u')
    u_cmd = series['/barrel/valve_command'].values[:, 0]
    assert np.array_equal(u_state, u_cmd)
    config = RunConfig.from_json(series['/barrel/run_config'].texts[0])
    assert (config.trajectory, config.controller, config.seed) == ('sine', 'smc', 4)


def test_mcap_ros2_decodes_every_message(bag: Path) -> None:
    count = 0
    with (bag / f'{bag.name}.mcap').open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            assert msg is not None, channel.topic
            count += 1
    assert count == sum(len(s) for s in read_bag(bag).values())


def test_same_seed_gives_the_same_bag_contents(bag: Path, tmp_path: Path) -> None:
    again = tmp_path / 'again'
    record_offline(RunConfig('sine', 'smc', 'tuned', seed=4, duration=DURATION), again)
    a, b = read_bag(bag), read_bag(again)
    for name in a:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
        assert np.array_equal(a[name].log_ns, b[name].log_ns), name


def test_an_existing_bag_is_never_overwritten(bag: Path) -> None:
    before = (bag / 'metadata.yaml').read_bytes()
    with pytest.raises(BagError, match='exists already'):
        record_offline(RunConfig('sine', 'smc', 'tuned', duration=0.1), bag)
    assert (bag / 'metadata.yaml').read_bytes() == before


def test_compressed_bag_reads_back_the_same_values(bag: Path, tmp_path: Path) -> None:
    small = tmp_path / 'zstd'
    record_offline(RunConfig('sine', 'smc', 'tuned', seed=4, duration=DURATION), small,
                   compress=True)
    assert (small / 'zstd.mcap').stat().st_size < 0.5 * (bag / f'{bag.name}.mcap').stat().st_size
    a, b = read_bag(bag), read_bag(small)
    for name in a:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_the_runs_named_signals_are_the_bags_topics_field_by_field(tmp_path: Path) -> None:
    """Each named signal of the offline run is the recorded topic field of the same name in
    the contract (a signal wired to the wrong column would show here)."""
    result = record_offline(RunConfig('ptp', 'smc', 'tuned', seed=3, duration=1.0),
                            tmp_path / 'bag')
    s = read_bag(tmp_path / 'bag')
    ref, est = s[contract.REFERENCE.name], s[contract.ESTIMATE.name]
    state, truth = s[contract.CONTROLLER_STATE.name], s[contract.GROUND_TRUTH.name]
    pairs = {
        'time': s[contract.ENCODER.name].stamp_ns * 1e-9,
        'angle': s[contract.ENCODER.name].column('barrel_elevation'),
        'true_angle': truth.column('theta'),
        'reference_position': ref.column('xd'), 'reference_velocity': ref.column('xd_dot'),
        'reference_acceleration': ref.column('xd_ddot'),
        'reference_jerk': ref.column('xd_dddot'),
        'command': s[contract.VALVE_COMMAND.name].values[:, 0],
        'sliding': state.column('s'), 'saturated': state.column('saturated'),
        'error_integral': state.column('error_integral'),
        'estimate_position': est.column('xi1'), 'estimate_velocity': est.column('xi2'),
        'estimate_acceleration': est.column('xi3'),
        'estimate_disturbance': est.column('d_hat'),
        'true_velocity': truth.column('omega'), 'true_disturbance': truth.column('disturbance'),
        # FluidPressure is absolute; the run's signals are gauge
        'pressure_a': s[contract.PRESSURE_A.name].values[:, 0] - RigParameters().oil.atmospheric,
        'pressure_b': s[contract.PRESSURE_B.name].values[:, 0] - RigParameters().oil.atmospheric,
    }
    assert set(pairs) == {f.name for f in dataclasses.fields(result)}
    for name, recorded in pairs.items():
        np.testing.assert_allclose(getattr(result, name), recorded, rtol=0, atol=1e-9,
                                   err_msg=name)
    assert np.ptp(result.reference_velocity) > 0.0  # the check is not between zeros
    assert np.ptp(result.estimate_disturbance) > 0.0


def test_the_recorded_statuses_read_back_with_their_stamps_levels_and_values(
        bag: Path, tmp_path: Path) -> None:
    statuses = read_statuses(bag)
    samples = [int(s.values['sample']) for s in statuses]
    assert samples == list(range(0, samples[-1] + 1, DIAGNOSTICS_EVERY))
    assert len(samples) > 1
    assert {s.name for s in statuses} == {'barrel_ros/offline_loop'}
    assert all(s.level in (0, 1) and s.message in ('running', 'saturated') for s in statuses)
    assert all(s.stamp_ns == k * 2_000_000 for s, k in zip(statuses, samples, strict=True))
    with pytest.raises(BagError, match='no such bag'):
        read_statuses(tmp_path / 'missing')
