"""A contract bag as one run: every stream aligned on the encoder's sample index.

:func:`load_run` reads a bag (rosbag2 MCAP directory, bare ``.mcap``, unfinalised or truncated;
see :mod:`barrel_ros.bag.reader`) into a :class:`RunData`: one row per encoder sample, the
encoder being the time base. Streams with a header are joined on ``header.frame_id`` (the sample
index), else on ``header.stamp``; the bare ``/barrel/valve_command`` (Float64, no header) is
joined by order, and only when the stamped copy ``u`` of ``/barrel/controller/state`` is absent.
Missing samples are NaN.

What a bag from the real rig (through HIL) lacks, the run simply does not have: ground truth
(``truth is None``), perhaps the estimate or the controller state. :meth:`RunData.require_tracking`
says, in one sentence, what is missing for tracking metrics and what can still be analysed.

**Loop timing** comes from the recorder's receive times (the bag's log time) where the bag has
them: the latency proxy is log time of controller state k − log time of encoder k (or, when the
recorder wrote sample stamps as log times, the bare valve command's receive time − stamp of its
sample, which in real time is the plant's clock at publication). Offline and lockstep bags
are stamped k·Ts exactly and their commands carry no receive times: no latency is reported.
Missed samples are gaps in the encoder indices plus samples without a command.

:func:`raw_messages` yields the raw CDR bytes of chosen topics in log-time order (for replay).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt

from barrel_ros.bag.errors import BagError
from barrel_ros.bag.reader import (
    Bag,
    BagInfo,
    RawMessage,
    TopicSeries,
    iter_raw,
    locate_mcap,
    open_bag,
)
from barrel_ros.core import contract
from barrel_ros.core.loop import RunConfig

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Atmospheric pressure used to turn the bag's absolute pressures into gauge [Pa].
ATMOSPHERIC = 101325.0
#: Sample period assumed when the bag has no usable stamps [s].
DEFAULT_SAMPLE_PERIOD = 0.002
#: Topics a bag of this suite is recognised by.
CONTRACT_NAMES = frozenset(t.name for t in contract.TOPICS)


@dataclasses.dataclass(frozen=True)
class LoopTiming:
    """Loop timing of a run, from the bag's stamps and receive times.

    Attributes:
        samples: Encoder samples in the bag.
        first_index: First sample index.
        last_index: Last sample index.
        missed_encoder: Sample indices absent between the first and last (gaps) [samples].
        missing_command: Encoder samples without a command [samples].
        period_p50: Median spacing of the encoder stamps [ms].
        period_p99: 99th percentile of the spacing [ms].
        period_max: Largest spacing [ms].
        latency_source: How the latency proxy was measured ('' when not measurable).
        latency: The per-sample latency proxy [ms] (empty when not measurable).
        note: Why latency is not reported, if it is not.
    """

    samples: int
    first_index: int
    last_index: int
    missed_encoder: int
    missing_command: int
    period_p50: float
    period_p99: float
    period_max: float
    latency_source: str
    latency: FloatArray
    note: str

    @property
    def missed(self) -> int:
        """Missed samples: encoder gaps plus samples without a command."""
        return self.missed_encoder + self.missing_command

    def latency_percentiles(self) -> dict[str, float]:
        """p50, p90, p99 and max of the latency proxy [ms] (empty if not measured)."""
        if not self.latency.size:
            return {}
        p50, p90, p99 = np.percentile(self.latency, [50.0, 90.0, 99.0])
        return {'p50': float(p50), 'p90': float(p90), 'p99': float(p99),
                'max': float(self.latency.max())}


@dataclasses.dataclass(frozen=True)
class RunData:
    """One run, one row per encoder sample (SI units; NaN where a stream has no sample).

    Attributes:
        path: The bag.
        info: What the reader found (completeness, problems).
        config: The recorded run configuration (``None`` if the bag has none).
        config_text: Its JSON text.
        index: Sample index k of each row.
        stamp_ns: Encoder header stamps [ns].
        time: Sample times relative to the first row [s].
        sample_period: Median sample period [s].
        angle: Encoder angle [rad].
        reference: xd, ẋd, ẍd, x‴d [rad, rad/s, rad/s², rad/s³] (``None`` if absent).
        command: Valve command u [V] (``None`` if absent).
        command_source: Topic ``command`` came from ('' if absent).
        sliding: Sliding variable s [rad/s²] (NaN for PIVF; ``None`` if absent).
        saturated: 1.0 while the command saturated (``None`` if absent).
        pressure_a: Port A gauge pressure [Pa] (``None`` if absent).
        pressure_b: Port B gauge pressure [Pa] (``None`` if absent).
        estimate: ξ̂1, ξ̂2, ξ̂3, d̂ [rad, rad/s, rad/s², rad/s²] (``None`` if absent).
        truth: Ground-truth columns by contract field name (``None``: not an emulator bag).
        timing: Loop timing.
        warnings: Notes on partial data (truncation, gaps, missing streams).
    """

    path: Path
    info: BagInfo
    config: RunConfig | None
    config_text: str | None
    index: IntArray
    stamp_ns: IntArray
    time: FloatArray
    sample_period: float
    angle: FloatArray
    reference: FloatArray | None
    command: FloatArray | None
    command_source: str
    sliding: FloatArray | None
    saturated: FloatArray | None
    pressure_a: FloatArray | None
    pressure_b: FloatArray | None
    estimate: FloatArray | None
    truth: dict[str, FloatArray] | None
    timing: LoopTiming
    warnings: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.index.shape[0])

    @property
    def name(self) -> str:
        """Short name of the bag (directory or file stem)."""
        return self.path.stem if self.path.suffix == '.mcap' else self.path.name

    @property
    def tracked_angle(self) -> FloatArray:
        """The angle tracking is judged on [rad]: true angle if the bag has it, else encoder."""
        if self.truth is not None:
            theta = self.truth['theta']
            if np.isfinite(theta).all():
                return theta
        return self.angle

    @property
    def angle_source(self) -> str:
        """Which angle :attr:`tracked_angle` is: ``'ground truth'`` or ``'encoder'``."""
        if self.truth is not None and np.isfinite(self.truth['theta']).all():
            return 'ground truth'
        return 'encoder'

    @property
    def trajectory(self) -> str:
        """Trajectory kind: from the run configuration, else inferred from the reference.

        A reference that is at rest (ẋd = 0) for more than a fifth of the run is taken as PTP,
        else as a sine; ``'unknown'`` without a reference.
        """
        if self.config is not None:
            return self.config.trajectory
        if self.reference is None:
            return 'unknown'
        vd = self.reference[:, 1]
        vd = vd[np.isfinite(vd)]
        if not vd.size:
            return 'unknown'
        return 'ptp' if float(np.mean(np.abs(vd) < 1e-9)) > 0.2 else 'sine'

    def title(self) -> str:
        """Figure title: controller / preset / trajectory / seed and the bag name."""
        c = self.config
        if c is None:
            return f'{self.name}: {self.trajectory} (no run configuration recorded)'
        return (f'{self.name}: {c.controller.upper()}, preset {c.preset}, {c.trajectory}, '
                f'seed {c.seed}')

    def require_tracking(self) -> None:
        """Check the bag has what tracking metrics need (reference and encoder).

        Raises:
            BagError: Naming the missing stream and what can still be analysed.
        """
        if self.reference is None or not np.isfinite(self.reference[:, 0]).any():
            can = ['encoder']
            if self.pressure_a is not None and self.pressure_b is not None:
                can.append('port pressures (replay_offline runs the observer on them)')
            if self.command is not None:
                can.append('command')
            msg = (f'{self.path}: missing {contract.REFERENCE.name}: tracking metrics need the '
                   f'reference; still analysable: {", ".join(can)}')
            raise BagError(msg)


def load_run(path: str | Path) -> RunData:
    """Read a bag into a :class:`RunData` aligned on the encoder's sample index.

    Args:
        path: rosbag2 MCAP directory or ``.mcap`` file.

    Returns:
        The run, as far as the bag is intact (see :attr:`RunData.warnings`).

    Raises:
        BagError: If ``path`` is not a bag, is empty, is a bag of another robot, or has no
            encoder stream (the time base); the message names what is missing and what the
            bag does have.
    """
    bag = open_bag(path)
    return run_from_bag(bag)


def _describe(bag: Bag) -> str:
    have = sorted(f'{n} ({s.msgtype})' for n, s in bag.series.items() if len(s))
    return ', '.join(have) if have else 'no readable messages'


def _check_bag(bag: Bag, series: dict[str, TopicSeries]) -> TopicSeries:
    """The encoder series, after checking the bag is a non-empty contract bag.

    Raises:
        BagError: Empty bag, another robot's bag, wrong types, or no encoder.
    """
    info = bag.info
    if not series:
        if info.messages == 0 and not any('not decoded' in p for p in info.problems):
            msg = (f'{info.path}: empty bag: no messages recorded (the recorder stopped before '
                   'the first sample?); nothing to analyse')
        else:
            msg = f'{info.path}: no readable messages ({"; ".join(info.problems)})'
        raise BagError(msg)
    if not CONTRACT_NAMES & set(series):
        msg = (f'{info.path}: not a barrel_ros bag (another robot?): it has {_describe(bag)} but '
               f'none of the contract topics ({contract.ENCODER.name}, '
               f'{contract.REFERENCE.name}, ...); nothing to analyse')
        raise BagError(msg)
    for name, s in series.items():
        if name in CONTRACT_NAMES and s.msgtype != contract.topic(name).msgtype:
            msg = (f'{info.path}: {name} has type {s.msgtype}, the contract says '
                   f'{contract.topic(name).msgtype}: not a barrel_ros bag')
            raise BagError(msg)
    enc = series.get(contract.ENCODER.name)
    if enc is None:
        can = [n for n in sorted(series) if n in CONTRACT_NAMES]
        msg = (f'{info.path}: missing {contract.ENCODER.name}, the time base every stream is '
               f'aligned on; the bag has only {can}, which cannot be aligned into a run')
        raise BagError(msg)
    return enc


def run_from_bag(bag: Bag) -> RunData:
    """Align the series of an already-read bag (see :func:`load_run`).

    Raises:
        BagError: As :func:`load_run`.
    """
    info = bag.info
    series = {n: s for n, s in bag.series.items() if len(s)}
    warnings = list(info.problems)
    enc = _check_bag(bag, series)

    index, stamp, keep = _time_base(enc, warnings)
    n = index.size
    ts = _sample_period(index, stamp)
    time = ((stamp - stamp[0]) / contract.NS if (stamp >= 0).all()
            else (index - index[0]) * ts).astype(np.float64)
    angle = _column(enc, 'barrel_elevation')[keep]

    def vec(topic: contract.Topic, fields: int | None = None) -> FloatArray | None:
        s = series.get(topic.name)
        if s is None:
            return None
        return _join(s, index, stamp,
                     [_column_or_nan(s, f) for f in topic.field_names[:fields]], warnings)

    reference = vec(contract.REFERENCE)
    estimate = vec(contract.ESTIMATE, 4)  # the measured sample it carries is in the sensors
    state = vec(contract.CONTROLLER_STATE)
    truth_mat = vec(contract.GROUND_TRUTH)
    truth = (None if truth_mat is None else
             {f: truth_mat[:, i] for i, f in enumerate(contract.GROUND_TRUTH.field_names)})
    pa = _pressure(series.get(contract.PRESSURE_A.name), index, stamp, warnings)
    pb = _pressure(series.get(contract.PRESSURE_B.name), index, stamp, warnings)

    command, source, sliding, saturated = _command(state, series.get(contract.VALVE_COMMAND.name),
                                                   n, warnings)
    for label, arr in (('reference', reference), ('command', command)):
        if arr is not None:
            bad = int((~np.isfinite(arr if arr.ndim == 1 else arr[:, 0])).sum())
            if bad:
                warnings.append(f'{bad} of {n} samples have no {label}')
    if reference is None:
        warnings.append(f'no {contract.REFERENCE.name}: no tracking metrics')
    if command is None:
        warnings.append(f'no command ({contract.CONTROLLER_STATE.name} or '
                        f'{contract.VALVE_COMMAND.name}): no effort or chattering metrics')

    config, text = _config(series.get(contract.RUN_CONFIG.name), warnings)
    timing = _timing(enc, keep, index, stamp, series, command)
    if timing.missed_encoder:
        warnings.append(f'{timing.missed_encoder} encoder samples missing between '
                        f'{timing.first_index} and {timing.last_index}')
    return RunData(
        path=info.path, info=info, config=config, config_text=text, index=index,
        stamp_ns=stamp, time=time, sample_period=ts, angle=angle, reference=reference,
        command=command, command_source=source, sliding=sliding, saturated=saturated,
        pressure_a=pa, pressure_b=pb, estimate=estimate, truth=truth, timing=timing,
        warnings=tuple(warnings))


def _command(state: FloatArray | None, cmd: TopicSeries | None, n: int, warnings: list[str]
             ) -> tuple[FloatArray | None, str, FloatArray | None, FloatArray | None]:
    """Command, its source topic, sliding variable and saturation flags."""
    if state is not None:
        return state[:, 0], contract.CONTROLLER_STATE.name, state[:, 1], state[:, 3]
    if cmd is None:
        return None, '', None, None
    command = np.full(n, np.nan)
    m = min(n, len(cmd))
    command[:m] = cmd.values[:m, 0]
    if len(cmd) != n:
        warnings.append(f'{contract.VALVE_COMMAND.name} has {len(cmd)} messages for {n} '
                        'encoder samples: joined by order, alignment approximate')
    return command, contract.VALVE_COMMAND.name, None, None


def _column(s: TopicSeries, field: str) -> FloatArray:
    if field in s.field_names:
        return s.column(field)
    if s.values.shape[1]:
        return s.values[:, 0]
    return np.full(len(s), np.nan)


def _column_or_nan(s: TopicSeries, field: str) -> FloatArray:
    if field in s.field_names:
        return s.column(field)
    return np.full(len(s), np.nan)


def _time_base(enc: TopicSeries, warnings: list[str]) -> tuple[IntArray, IntArray, IntArray]:
    """Sorted unique sample indices of the encoder, their stamps, and the rows kept."""
    if (enc.index >= 0).all():
        keys = enc.index
    elif (enc.stamp_ns >= 0).all():
        warnings.append(f'{contract.ENCODER.name} has no sample index in frame_id: samples '
                        'numbered by stamp order')
        order = np.argsort(enc.stamp_ns, kind='stable')
        keys = np.empty(len(enc), dtype=np.int64)
        keys[order] = np.arange(len(enc))
    else:
        keys = np.arange(len(enc), dtype=np.int64)
    index, first = np.unique(keys, return_index=True)
    if index.size != keys.size:
        warnings.append(f'{keys.size - index.size} duplicate encoder samples ignored')
    keep = first.astype(np.int64)
    stamp = enc.stamp_ns[keep]
    if not (stamp >= 0).all() or np.any(np.diff(stamp) <= 0):
        stamp = np.full(index.size, -1, dtype=np.int64)
    return index.astype(np.int64), stamp.astype(np.int64), keep


def _sample_period(index: IntArray, stamp: IntArray) -> float:
    if index.size >= 2 and (stamp >= 0).all():
        di = np.diff(index).astype(np.float64)
        per = np.diff(stamp) / contract.NS / di
        return float(np.median(per))
    return DEFAULT_SAMPLE_PERIOD


def _join(s: TopicSeries, index: IntArray, stamp: IntArray, columns: list[FloatArray],
          warnings: list[str]) -> FloatArray:
    """Place the rows of ``s`` on the encoder's rows (by index, else stamp, else order)."""
    n = index.size
    out = np.full((n, len(columns)), np.nan)
    values = np.column_stack(columns) if columns else np.zeros((len(s), 0))
    if (s.index >= 0).all():
        axis, keys = index, s.index
    elif (s.stamp_ns >= 0).all() and (stamp >= 0).all():
        axis, keys = stamp, s.stamp_ns
    else:
        m = min(n, len(s))
        out[:m] = values[:m]
        warnings.append(f'{s.name} has no sample index or stamp: joined by order')
        return out
    pos = np.searchsorted(axis, keys)
    ok = pos < n
    ok[ok] = axis[pos[ok]] == keys[ok]
    out[pos[ok]] = values[ok]
    extra = int((~ok).sum())
    if extra:
        warnings.append(f'{s.name}: {extra} messages for samples the encoder does not have')
    return out


def _pressure(s: TopicSeries | None, index: IntArray, stamp: IntArray,
              warnings: list[str]) -> FloatArray | None:
    if s is None:
        return None
    return _join(s, index, stamp, [s.values[:, 0]], warnings)[:, 0] - ATMOSPHERIC


def _config(s: TopicSeries | None, warnings: list[str]) -> tuple[RunConfig | None, str | None]:
    if s is None or not s.texts:
        warnings.append(f'no {contract.RUN_CONFIG.name}: controller, preset and seed unknown')
        return None, None
    text = s.texts[-1]
    try:
        return RunConfig.from_json(text), text
    except (ValueError, TypeError) as err:
        warnings.append(f'{contract.RUN_CONFIG.name} is not a run configuration ({err})')
        return None, text


def _timing(enc: TopicSeries, keep: IntArray, index: IntArray, stamp: IntArray,
            series: dict[str, TopicSeries], command: FloatArray | None) -> LoopTiming:
    n = index.size
    gaps = int(np.sum(np.maximum(np.diff(index) - 1, 0))) if n >= 2 else 0
    missing_cmd = n if command is None else int((~np.isfinite(command)).sum())
    if n >= 2 and (stamp >= 0).all():
        per = np.diff(stamp) / 1e6
        p50, p99 = (float(v) for v in np.percentile(per, [50.0, 99.0]))
        pmax = float(per.max())
    else:
        p50 = p99 = pmax = math.nan
    latency = np.zeros(0)
    source, note = '', ''
    enc_log = enc.log_ns[keep]
    state = series.get(contract.CONTROLLER_STATE.name)
    cmd = series.get(contract.VALVE_COMMAND.name)
    received = not np.array_equal(enc_log, enc.stamp_ns[keep])
    # offline and lockstep stamps are exactly k·Ts; real-time stamps are the plant's clock
    synthetic = n >= 2 and bool(np.array_equal(stamp, index * round(float(np.median(
        np.diff(stamp) / np.maximum(np.diff(index), 1))))))
    if state is not None and (state.index >= 0).all() and received:
        pos = np.searchsorted(index, state.index)
        ok = pos < n
        ok[ok] = index[pos[ok]] == state.index[ok]
        latency = (state.log_ns[ok] - enc_log[pos[ok]]) / 1e6
        source = (f'receive time of {contract.CONTROLLER_STATE.name} k − receive time of '
                  f'{contract.ENCODER.name} k')
    elif cmd is not None and (stamp >= 0).all() and not synthetic:
        m = min(n, len(cmd))
        lat = (cmd.log_ns[:m] - stamp[:m]) / 1e6
        if np.any(lat != 0.0):
            latency = lat
            source = (f'receive time of {contract.VALVE_COMMAND.name} (by order) − stamp of '
                      f'{contract.ENCODER.name} k')
    if not latency.size:
        note = ('no receive times in the bag (its log times are the sample stamps: offline or '
                'lockstep recording): latency not measured')
    return LoopTiming(n, int(index[0]), int(index[-1]), gaps, missing_cmd, p50, p99, pmax,
                      source, latency.astype(np.float64), note)


def raw_messages(path: str | Path, topics: list[str]) -> Iterator[RawMessage]:
    """The raw messages of ``topics`` in file order, up to the last complete chunk.

    Args:
        path: rosbag2 MCAP directory or ``.mcap`` file.
        topics: Topic names to yield.

    Raises:
        BagError: If ``path`` is not a bag or not readable as MCAP at all.
    """
    mcap_path, _ = locate_mcap(path)
    yield from iter_raw(mcap_path, set(topics))
