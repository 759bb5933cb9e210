"""What identification takes from a bag: commands and measurements on a gap-free sample grid.

:func:`identification_data` puts a run (:class:`~barrel_ros.bag.dataset.RunData`: encoder,
port pressures and the valve command, aligned on the sample index) on one row per sample
index from its first command on: samples the rig's stream lost are rows without measurements
(left out of the comparison); a sample without a command holds the previous one (the valve
holds its last command). A pressure reading at the sensor's limits (0 or full scale: clipped)
is left out too.

:func:`excitation` measures what the bag exercises (range, speed each way, saturation), so a
refusal can say what a bag lacks; :func:`smoothed` gives the smoothed angle, velocity and
pressures windows start from.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.signal import savgol_filter

from barrel_ros.core import contract
from barrel_ros.core.errors import IdentificationError
from barrel_ros.core.identify.resimulate import Measured
from barrel_ros.core.rig.params import RigParameters

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Savitzky–Golay window of the angle and its derivative [samples] (40 ms at 2 ms).
ANGLE_WINDOW = 21
#: Savitzky–Golay window of the pressures [samples].
PRESSURE_WINDOW = 11
#: Speed above which the barrel counts as moving [rad/s] (1°/s).
MOVING_SPEED = math.radians(1.0)


@dataclasses.dataclass(frozen=True)
class IdentificationData:
    """One bag's commands and measurements, one row per sample index (NaN: not measured).

    Attributes:
        source: The bag.
        sample_period: Ts [s].
        index: Sample index k of each row (contiguous).
        angle: Encoder angle [rad].
        pressure_a: Port A gauge pressure [Pa].
        pressure_b: Port B gauge pressure [Pa].
        command: Valve command computed at each sample [V] (held over missing ones).
        notes: What was filled in or left out.
    """

    source: str
    sample_period: float
    index: IntArray
    angle: FloatArray
    pressure_a: FloatArray
    pressure_b: FloatArray
    command: FloatArray
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.index.shape[0])

    @property
    def time(self) -> FloatArray:
        """Time of each row from the first [s]."""
        return np.arange(len(self), dtype=np.float64) * self.sample_period

    def measurements(self) -> FloatArray:
        """(rows × 3): angle, pressure A, pressure B (the order of the re-simulation)."""
        return np.column_stack([self.angle, self.pressure_a, self.pressure_b])

    def sliced(self, first: int, last: int) -> IdentificationData:
        """Rows ``first`` … ``last − 1``."""
        return dataclasses.replace(
            self, index=self.index[first:last], angle=self.angle[first:last],
            pressure_a=self.pressure_a[first:last], pressure_b=self.pressure_b[first:last],
            command=self.command[first:last])


def from_arrays(source: str, sample_period: float, index: IntArray, angle: FloatArray,
                pressure_a: FloatArray | None, pressure_b: FloatArray | None,
                command: FloatArray | None, *, full_scale: float) -> IdentificationData:
    """Place a run's rows on a gap-free grid (see the module docstring).

    Args:
        source: The bag (for messages).
        sample_period: Ts [s].
        index: Sample index of each row (increasing).
        angle: Encoder angle [rad].
        pressure_a: Port A gauge pressure [Pa] (``None``: the bag has none).
        pressure_b: Port B gauge pressure [Pa] (``None``: the bag has none).
        command: Valve command [V] (``None``: the bag has none).
        full_scale: Pressure sensor full scale (gauge) [Pa]: readings at it are clipped.

    Raises:
        IdentificationError: Naming the missing topic if the bag has no command or no
            pressures, or if no sample has a command.
    """
    missing = []
    if command is None or not np.isfinite(command).any():
        missing.append(f'valve command ({contract.CONTROLLER_STATE.name} entry u or '
                       f'{contract.VALVE_COMMAND.name})')
    if pressure_a is None or not np.isfinite(pressure_a).any():
        missing.append(f'port A pressure ({contract.PRESSURE_A.name})')
    if pressure_b is None or not np.isfinite(pressure_b).any():
        missing.append(f'port B pressure ({contract.PRESSURE_B.name})')
    if missing:
        msg = (f'{source}: the bag has no {" and no ".join(missing)}: identification '
               're-simulates the rig '
               'from the commands it was given and compares the encoder and both port '
               'pressures, so it cannot identify any parameter from this bag')
        raise IdentificationError(msg)
    assert command is not None
    assert pressure_a is not None
    assert pressure_b is not None
    notes = []
    first_cmd = int(np.flatnonzero(np.isfinite(command))[0])
    k0 = int(index[first_cmd])
    keep = index >= k0
    idx, ang = index[keep], angle[keep]
    size = int(idx[-1]) - k0 + 1
    rows = idx - k0

    def place(values: FloatArray) -> FloatArray:
        out = np.full(size, np.nan)
        out[rows] = values[keep]
        return out

    grid_angle = place(ang)
    grid_a, grid_b = place(pressure_a), place(pressure_b)
    grid_u = place(command)
    lost = size - int(np.isfinite(grid_angle).sum())
    if lost:
        notes.append(f'{lost} of {size} samples have no encoder reading (lost by the stream): '
                     'left out of the comparison')
    held = int((~np.isfinite(grid_u)).sum())
    if held:
        notes.append(f'{held} samples have no command: the previous one is held (as the valve '
                     'does)')
        ok = np.isfinite(grid_u)
        last = np.maximum.accumulate(np.where(ok, np.arange(size), 0))
        grid_u = grid_u[last]
    for name, grid in (('A', grid_a), ('B', grid_b)):
        clipped = (grid <= 0.0) | (grid >= full_scale)
        if clipped.any():
            notes.append(f'{int(clipped.sum())} port {name} readings at the sensor limits '
                         f'(0 or {full_scale / 1e6:g} MPa gauge, clipped): left out')
            grid[clipped] = np.nan
    if first_cmd:
        notes.append(f'{first_cmd} samples before the first command: left out')
    return IdentificationData(source, sample_period, np.arange(k0, k0 + size, dtype=np.int64),
                              grid_angle, grid_a, grid_b, grid_u, tuple(notes))


def identification_data(run: object, params: RigParameters) -> IdentificationData:
    """The identification data of a bag read with :func:`barrel_ros.bag.dataset.load_run`.

    Args:
        run: A :class:`~barrel_ros.bag.dataset.RunData`.
        params: The rig's parameters (sensor full scale).

    Raises:
        IdentificationError: As :func:`from_arrays`.
    """
    from barrel_ros.bag.dataset import RunData  # noqa: PLC0415  (the core stays bag-free)

    assert isinstance(run, RunData)
    return from_arrays(str(run.path), run.sample_period, run.index, run.angle, run.pressure_a,
                       run.pressure_b, run.command, full_scale=params.sensors.pressure_range)


def _filled(values: FloatArray) -> FloatArray:
    """``values`` with NaNs linearly interpolated (for filtering only)."""
    ok = np.isfinite(values)
    if ok.all():
        return values
    x = np.arange(values.shape[0])
    return np.interp(x, x[ok], values[ok])


def smoothed(data: IdentificationData, command_delay: int) -> Measured:
    """Smoothed angle, velocity and pressures, and the command held over each interval.

    Args:
        data: The bag's data.
        command_delay: Samples between a command and the interval it drives.
    """
    ts = data.sample_period
    angle = _filled(data.angle)
    applied = np.empty(len(data))
    d = command_delay
    applied[d:] = data.command[:len(data) - d] if d else data.command
    applied[:d] = data.command[0]
    return Measured(
        savgol_filter(angle, ANGLE_WINDOW, 2),
        savgol_filter(angle, ANGLE_WINDOW, 2, deriv=1, delta=ts),
        savgol_filter(_filled(data.pressure_a), PRESSURE_WINDOW, 2),
        savgol_filter(_filled(data.pressure_b), PRESSURE_WINDOW, 2),
        applied)


@dataclasses.dataclass(frozen=True)
class Excitation:
    """What a bag exercises.

    Attributes:
        duration: Length [s].
        angle_low: Lowest angle [rad].
        angle_high: Highest angle [rad].
        speed_up: Highest upward speed [rad/s].
        speed_down: Highest downward speed [rad/s] (positive).
        moving_up: Share of the samples moving upward faster than 1°/s.
        moving_down: Share moving downward faster than 1°/s.
        saturated: Share of the commands at the valve's input limit.
        pressure_a_span: Range of the port A pressure [Pa].
        pressure_b_span: Range of the port B pressure [Pa].
    """

    duration: float
    angle_low: float
    angle_high: float
    speed_up: float
    speed_down: float
    moving_up: float
    moving_down: float
    saturated: float
    pressure_a_span: float
    pressure_b_span: float

    def lacking(self) -> list[str]:
        """What the bag never does, in words (empty: nothing obvious is missing)."""
        out = []
        deg = math.degrees
        if self.angle_high - self.angle_low < math.radians(1.0):
            out.append(f'never moves (angle range {deg(self.angle_high - self.angle_low):.2f}°)')
        else:
            if self.moving_up == 0.0:
                out.append(f'never moves upward (peak {deg(self.speed_up):.2f}°/s)')
            if self.moving_down == 0.0:
                out.append(f'never moves downward (peak {deg(self.speed_down):.2f}°/s)')
        if self.saturated == 0.0:
            out.append('never saturates the valve command')
        return out

    def to_dict(self) -> dict[str, float]:
        """Human units: s, deg, deg/s, %, MPa."""
        deg = math.degrees
        return {'duration_s': self.duration, 'angle_low_deg': deg(self.angle_low),
                'angle_high_deg': deg(self.angle_high), 'speed_up_deg_s': deg(self.speed_up),
                'speed_down_deg_s': deg(self.speed_down),
                'moving_up_pct': 100.0 * self.moving_up,
                'moving_down_pct': 100.0 * self.moving_down,
                'saturated_pct': 100.0 * self.saturated,
                'pressure_a_span_mpa': self.pressure_a_span / 1e6,
                'pressure_b_span_mpa': self.pressure_b_span / 1e6}


def excitation(data: IdentificationData, measured: Measured, input_limit: float) -> Excitation:
    """Measure what ``data`` exercises (``measured``: its :func:`smoothed` signals)."""
    v = measured.velocity
    ang = data.angle[np.isfinite(data.angle)]

    def span(p: FloatArray) -> float:
        p = p[np.isfinite(p)]
        return float(p.max() - p.min()) if p.size else 0.0

    return Excitation(
        duration=len(data) * data.sample_period, angle_low=float(ang.min()),
        angle_high=float(ang.max()), speed_up=max(0.0, float(v.max())),
        speed_down=max(0.0, float(-v.min())), moving_up=float(np.mean(v > MOVING_SPEED)),
        moving_down=float(np.mean(v < -MOVING_SPEED)),
        saturated=float(np.mean(np.abs(data.command) >= 0.999 * input_limit)),
        pressure_a_span=span(data.pressure_a), pressure_b_span=span(data.pressure_b))


def bag_name(path: str) -> str:
    """Short name of a bag path (directory or file stem)."""
    p = Path(path)
    return p.stem if p.suffix == '.mcap' else p.name
