"""Property tests of the bag reader: any file, cut anywhere or garbled, raises only BagError.

``open_bag``, ``iter_raw``, ``run_from_bag`` (and ``analyze`` on top) are fed random bytes,
valid bags truncated at any byte, valid bags with bytes overwritten, valid MCAP whose message
payloads are random, and well-formed messages with random stamps, frame_ids and values (a
second writer). Each either reads or refuses with the documented :class:`BagError`; analyze
exits 0 or 2. ``BARREL_HYPOTHESIS_EXAMPLES`` raises the number of examples for a longer hunt.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import struct
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.opcode import Opcode

from barrel_ros.bag import encode
from barrel_ros.bag.dataset import run_from_bag
from barrel_ros.bag.errors import BagError
from barrel_ros.bag.reader import StreamState, iter_raw, open_bag
from barrel_ros.bag.writer import BagWriter
from barrel_ros.cli import analyze
from barrel_ros.core import contract
from test.bag.synthetic import Extra, joint_state, pressure, ptp_run, write_bag

EXAMPLES = int(os.environ.get('BARREL_HYPOTHESIS_EXAMPLES', '40'))
PROPERTY = settings(max_examples=EXAMPLES, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
MAGIC = b'\x89MCAP0\r\n'


@contextlib.contextmanager
def mcap_file(data: bytes) -> Iterator[Path]:
    """``data`` as a bare ``.mcap`` file in a fresh directory."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'run.mcap'
        path.write_bytes(data)
        yield path


def read_or_refuse(path: Path) -> None:
    """The property: every reader entry point reads ``path`` or raises BagError only."""
    state = StreamState()
    with contextlib.suppress(BagError):
        for _ in iter_raw(path, None, state):
            pass
    try:
        bag = open_bag(path)
    except BagError:
        return
    with contextlib.suppress(BagError):
        run_from_bag(bag)


def analyze_exits_cleanly(path: Path) -> None:
    """analyze on ``path``: exit 0 or 2, never an exception."""
    with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stdout(io.StringIO()), \
            contextlib.redirect_stderr(io.StringIO()):
        code = analyze.main([str(path), '--no-figures', '--json', f'{tmp}/m.json'])
    assert code in (0, 2)


@functools.cache
def small_bag() -> bytes:
    """A finalised contract bag of 60 samples (every recorded topic), as bytes."""
    run = ptp_run()
    for name in ('index', 'xd', 'xd_dot', 'theta', 'u', 'pa', 'pb'):
        setattr(run, name, getattr(run, name)[:60])
    with tempfile.TemporaryDirectory() as tmp:
        bag = write_bag(Path(tmp) / 'small', run)
        return (bag / 'small.mcap').read_bytes()


@PROPERTY
@given(st.binary(max_size=2048), st.booleans())
def test_random_bytes_are_read_or_refused_with_a_bag_error(data: bytes, magic: bool) -> None:
    with mcap_file((MAGIC if magic else b'') + data) as path:
        read_or_refuse(path)


@PROPERTY
@given(cut=st.floats(0.0, 1.0))
def test_a_bag_cut_at_any_byte_is_read_or_refused_with_a_bag_error(cut: float) -> None:
    data = small_bag()
    with mcap_file(data[:round(cut * len(data))]) as path:
        read_or_refuse(path)
        analyze_exits_cleanly(path)


@PROPERTY
@given(st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(0, 255)),
                min_size=1, max_size=8))
def test_a_bag_with_overwritten_bytes_is_read_or_refused_with_a_bag_error(
        edits: list[tuple[float, int]]) -> None:
    data = bytearray(small_bag())
    for where, byte in edits:
        data[int(where * len(data))] = byte
    with mcap_file(bytes(data)) as path:
        read_or_refuse(path)
        analyze_exits_cleanly(path)


@PROPERTY
@given(st.lists(st.tuples(st.sampled_from(contract.RECORDED), st.binary(max_size=96)),
                max_size=30))
def test_random_message_payloads_are_read_or_refused_with_a_bag_error(
        messages: list[tuple[contract.Topic, bytes]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        with BagWriter(Path(tmp) / 'b') as w:
            for i, (topic, payload) in enumerate(messages):
                w.write(topic.name, i * 2_000_000, payload)
        read_or_refuse(Path(tmp) / 'b')
        analyze_exits_cleanly(Path(tmp) / 'b')


FRAME_IDS = st.one_of(st.integers(0, 50).map(str), st.sampled_from(['', 'x', '²', '-1', '9' * 13]),
                      st.text(max_size=6))
STAMPS = st.one_of(st.integers(0, 50).map(lambda k: k * 2_000_000),
                   st.integers(-(2**31) * 10**9, (2**31 - 1) * 10**9))
VALUES = st.floats(allow_nan=True, allow_infinity=True)


@st.composite
def second_writer(draw: st.DrawFn) -> tuple[str, int, int, bytes]:
    """One well-formed contract message with any stamp, frame_id and values."""
    topic = draw(st.sampled_from((contract.ENCODER, contract.REFERENCE, contract.PRESSURE_A,
                                  contract.CONTROLLER_STATE, contract.ESTIMATE,
                                  contract.GROUND_TRUTH, contract.VALVE_COMMAND)))
    stamp, frame = draw(STAMPS), draw(FRAME_IDS)
    log = draw(st.integers(0, 2**63 - 1))
    if topic is contract.VALVE_COMMAND:
        data = bytes(encode.float64(draw(VALUES)))
    elif topic is contract.PRESSURE_A:
        data = pressure(stamp, frame, draw(VALUES))
    else:
        width = draw(st.integers(0, len(topic.field_names) + 1))
        values = tuple(draw(VALUES) for _ in range(width))
        data = joint_state(topic, stamp // contract.NS, stamp % contract.NS, frame, values)
    return topic.name, log, stamp, data


@PROPERTY
@given(st.lists(second_writer(), max_size=40), st.booleans())
def test_any_stamps_frame_ids_and_values_are_analysed_or_refused(
        messages: list[tuple[str, int, int, bytes]], with_run: bool) -> None:
    run = ptp_run()
    for name in ('index', 'xd', 'xd_dot', 'theta', 'u', 'pa', 'pb'):
        setattr(run, name, getattr(run, name)[:40])
    extra = tuple(Extra(i % run.n, topic, log, data)
                  for i, (topic, log, _, data) in enumerate(messages))
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'b'
        if with_run:  # a second writer among a run's messages
            write_bag(bag, run, extra=extra)
        else:  # the second writer alone
            with BagWriter(bag) as w:
                for x in extra:
                    w.write(x.topic, x.log_ns, x.data)
        read_or_refuse(bag)
        analyze_exits_cleanly(bag)


# ------------------------------------------------ what the properties found, kept as examples
def test_a_length_field_claiming_a_terabyte_is_refused_without_allocating_it() -> None:
    chunk = (struct.pack('<QQQI', 0, 0, 10, 0) + struct.pack('<I', 0)  # times, sizes, ''
             + struct.pack('<Q', 2**40) + b'\x00' * 64)  # data length: 1 TiB, 64 bytes follow
    data = MAGIC + bytes([Opcode.CHUNK]) + struct.pack('<Q', len(chunk)) + chunk
    with mcap_file(data) as path, pytest.raises(BagError, match='not readable as MCAP'):
        open_bag(path)


def test_a_log_time_beyond_int64_is_read_as_unknown() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'b'
        with BagWriter(bag) as w:
            w.write(contract.VALVE_COMMAND.name, 2**64 - 1, encode.float64(1.5))
        series = open_bag(bag).series[contract.VALVE_COMMAND.name]
    assert series.log_ns.tolist() == [-1]
    assert series.values[:, 0].tolist() == [1.5]
