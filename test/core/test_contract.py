"""The topic contract's invariants."""

from barrel_ros.core import contract

STAMPED = {'sensor_msgs/msg/JointState', 'sensor_msgs/msg/FluidPressure',
           'diagnostic_msgs/msg/DiagnosticArray'}


def test_topic_names_are_unique_and_absolute() -> None:
    names = [t.name for t in contract.TOPICS]
    assert len(names) == len(set(names))
    assert all(n.startswith('/') for n in names)


def test_every_per_sample_topic_has_a_header_stamp() -> None:
    for t in contract.TOPICS:
        if t.per_sample:
            assert t.msgtype in STAMPED, t.name


def test_named_vectors_declare_their_fields_and_units() -> None:
    for t in contract.TOPICS:
        if t.msgtype == 'sensor_msgs/msg/JointState':
            assert t.fields, t.name
            assert all(unit for _, unit in t.fields)


def test_the_rig_side_has_no_emulator_only_topic() -> None:
    assert all(not t.emulator_only for t in contract.RIG_TOPICS)
    assert contract.GROUND_TRUTH.emulator_only


def test_per_sample_streams_are_reliable() -> None:
    for t in contract.TOPICS:
        if t.per_sample:
            assert t.qos.reliability is contract.Reliability.RELIABLE


def test_sample_stamps_are_exact_integer_nanoseconds() -> None:
    assert contract.stamp_ns(0, 0.002) == 0
    assert contract.stamp_ns(12345, 0.002) == 24_690_000_000


def test_markdown_table_lists_every_topic() -> None:
    table = contract.markdown_table()
    for t in contract.TOPICS:
        assert f'`{t.name}`' in table
