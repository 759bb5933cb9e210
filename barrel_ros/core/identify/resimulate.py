"""Re-simulate the rig open loop from a bag's recorded commands, window by window.

The plant's own compiled sample step (:func:`barrel_ros.core.rig.kernel.exponential_sample`,
or :func:`~barrel_ros.core.rig.kernel.rk4_sample` with ``integration.exponential: 0``, with the
rig file's sub-steps) advances the state under the command the valve held over each
sample period: the command computed at sample k drives the interval k + d → k + d + 1, d =
``sensors.command_delay`` (the emulator's ZOH and delay queue, as in
:meth:`~barrel_ros.core.rig.plant.RigEmulator.step`). No sensor noise is added.

**Multiple shooting.** Open loop, a hydraulic position drive integrates every flow error into
angle, so a bag is not re-simulated in one piece: it is cut into windows, each started from a
state estimated from the measurements at its first sample (:func:`window_states`): the
encoder angle and its Savitzky–Golay derivative, chamber pressures from the port pressures
less the sensor offsets and the hoses' quasi-steady laminar drop, hose flows at the
quasi-steady chamber flows. Four corrections per window (angle, velocity and both chamber
pressures) may be fitted with the parameters. The states the sensors do not see carry over
from the previous window where windows are contiguous: the spool (its dynamics are linear and
driven by the command alone) and the supply pressure (slow: pump, relief and accumulator);
the first window starts them at the spool's quasi-steady position and the supply's
equilibrium.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt
from numba import njit

from barrel_ros.core.rig import kernel
from barrel_ros.core.rig.balancing import BalancingTable
from barrel_ros.core.rig.kernel import KernelConstants
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import kernel_constants

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

#: Output channels of a re-simulation, in column order.
CHANNELS = ('angle', 'pressure_a', 'pressure_b')
#: Per-window initial-state corrections, in column order, and their scales.
CORRECTIONS = ('angle', 'velocity', 'chamber_a', 'chamber_b')
CORRECTION_SCALES = np.array([1e-3, 1e-2, 1e5, 1e5])


@njit(cache=True, nogil=True)
def _simulate(states: FloatArray, starts: IntArray, lengths: IntArray, carry: BoolArray,
              applied: FloatArray, steps: int, h: float, exponential: bool, refine: int,
              c: KernelConstants, bal_x: FloatArray, bal_p: FloatArray,
              out: FloatArray) -> None:
    """Integrate each window from its initial state; write angle and port pressures to ``out``.

    Row j + 1 of ``out`` is the state after the interval j → j + 1, driven by ``applied[j]``;
    each interval is integrated as the plant does (``exponential``: :func:`kernel.
    exponential_sample` with ``refine``, else :func:`kernel.rk4_sample`).
    """
    m = states.shape[1]
    x = np.zeros(m)
    work = np.zeros((6, m))
    coef = np.zeros((9, kernel.STIFF_NODES))
    ob = kernel.LINE_A + 2 * c.segments + 1
    for w in range(states.shape[0]):
        spool = x[kernel.SPOOL]
        spool_rate = x[kernel.SPOOL_RATE]
        supply = x[kernel.SUPPLY]
        for i in range(m):
            x[i] = states[w, i]
        if carry[w]:
            x[kernel.SPOOL] = spool
            x[kernel.SPOOL_RATE] = spool_rate
            x[kernel.SUPPLY] = supply
        s = starts[w]
        for j in range(s, s + lengths[w]):
            if exponential:
                kernel.exponential_sample(x, applied[j], 0.0, steps, h, refine, c, bal_x,
                                          bal_p, work, coef)
            else:
                kernel.rk4_sample(x, applied[j], 0.0, steps, h, c, bal_x, bal_p, work)
            out[j + 1, 0] = x[kernel.THETA]
            out[j + 1, 1] = x[kernel.LINE_A]
            out[j + 1, 2] = x[ob]


@dataclasses.dataclass(frozen=True)
class Windows:
    """The windows a bag is cut into (rows of the sample grid).

    Attributes:
        starts: Row of each window's initial state.
        lengths: Samples simulated in each window (rows start + 1 … start + length compared).
        carry: Whether a window continues the previous one (spool and supply carried over).
        validation: Whether a window is held out (not fitted, only validated).
    """

    starts: IntArray
    lengths: IntArray
    carry: BoolArray
    validation: BoolArray

    def __len__(self) -> int:
        return int(self.starts.shape[0])

    def rows(self, w: int) -> IntArray:
        """Rows compared in window ``w``."""
        s = int(self.starts[w])
        return np.arange(s + 1, s + 1 + int(self.lengths[w]), dtype=np.int64)

    def mask(self, size: int, *, validation: bool) -> BoolArray:
        """Rows compared in the fitted (or held-out) windows, as a mask over ``size`` rows."""
        out = np.zeros(size, dtype=np.bool_)
        for w in range(len(self)):
            if bool(self.validation[w]) == validation:
                out[self.rows(w)] = True
        return out


def make_windows(size: int, first: int, window: int, validation_share: float,
                 startable: BoolArray | None = None) -> Windows:
    """Cut rows ``first`` … ``size − 1`` into contiguous windows of about ``window`` samples.

    A window starts at the first row from its nominal start on (within half a window) where
    ``startable`` holds (both pressures well inside the sensors' range: the state estimate is
    poor where a reading is clipped, e.g. in cavitation); the previous window ends there. The
    last ``validation_share`` of the windows (at least one when the share is positive and
    there are two or more) are held out.

    Raises:
        ValueError: If not even one window fits.
    """
    nominal = list(range(first, size - window, window))
    if not nominal:
        msg = f'{size - first} samples do not make one window of {window} samples'
        raise ValueError(msg)
    starts = []
    for s in nominal:
        ok = (np.flatnonzero(startable[s:s + window // 2]) if startable is not None
              else np.zeros(1, dtype=np.int64))
        starts.append(s + int(ok[0]) if ok.size else s)
    ends = [*starts[1:], min(size - 1, nominal[-1] + window)]
    n = len(starts)
    held = min(n - 1, math.ceil(validation_share * n)) if validation_share > 0.0 else 0
    return Windows(np.array(starts, dtype=np.int64),
                   np.array([e - s for s, e in zip(starts, ends, strict=True)], dtype=np.int64),
                   np.array([False] + [True] * (n - 1)),
                   np.array([i >= n - held for i in range(n)]))


@dataclasses.dataclass(frozen=True)
class Measured:
    """The smoothed measurements windows start from (one row per sample of the grid).

    Attributes:
        angle: Encoder angle, smoothed [rad].
        velocity: Its derivative [rad/s].
        pressure_a: Port A gauge pressure, smoothed, offset not removed [Pa].
        pressure_b: Port B gauge pressure, smoothed [Pa].
        applied: Command held over each interval j → j + 1 [V].
    """

    angle: FloatArray
    velocity: FloatArray
    pressure_a: FloatArray
    pressure_b: FloatArray
    applied: FloatArray


def supply_equilibrium(c: KernelConstants, draw: float) -> float:
    """Supply pressure [Pa] at which pump, leakage, relief and a valve ``draw`` [m³/s] balance."""
    above = (c.pump_flow - draw - c.pump_leakage * c.relief_crack) / (
        c.relief_gain + c.pump_leakage)
    if above >= 0.0:
        return c.relief_crack + above
    return max(0.0, (c.pump_flow - draw) / c.pump_leakage) if c.pump_leakage > 0 else 0.0


def window_states(c: KernelConstants, measured: Measured, windows: Windows,
                  offsets: tuple[float, float], corrections: FloatArray) -> FloatArray:
    """The initial state of each window (see the module docstring).

    Args:
        c: Kernel constants of the parameters tried.
        measured: Smoothed measurements.
        windows: The windows.
        offsets: Pressure sensor offsets (A, B) [Pa], subtracted from the readings.
        corrections: (windows × 4) corrections of angle [rad], velocity [rad/s] and the two
            chamber pressures [Pa].

    Returns:
        One state vector per window (layout of :mod:`barrel_ros.core.rig.kernel`).
    """
    n = c.segments
    ob = kernel.line_b_offset(n)
    states = np.zeros((len(windows), kernel.state_size(n)))
    for w in range(len(windows)):
        s = int(windows.starts[w])
        theta = float(measured.angle[s]) + float(corrections[w, 0])
        omega = float(measured.velocity[s]) + float(corrections[w, 1])
        _, arm = kernel.linkage(theta, c)
        rate = arm * omega
        pa = float(measured.pressure_a[s]) - offsets[0]
        pb = float(measured.pressure_b[s]) - offsets[1]
        # quasi-steady laminar drop along each hose: p_k = p_chamber + (n − k)·R·q
        leak = c.leakage * (pa - pb)
        qa = c.cap_area * rate + leak
        qb = -c.rod_area * rate - leak
        p1 = pa - n * c.seg_resistance * qa + float(corrections[w, 2])
        p2 = pb - n * c.seg_resistance * qb + float(corrections[w, 3])
        x = states[w]
        x[kernel.THETA] = theta
        x[kernel.OMEGA] = omega
        u_prev = float(measured.applied[s - 1]) if s > 0 else float(measured.applied[s])
        x[kernel.SPOOL] = min(1.0, max(-1.0, u_prev / c.input_limit))
        for o, p_ch, q in ((kernel.LINE_A, p1, qa), (ob, p2, qb)):
            for k in range(n):
                x[o + k] = p_ch + (n - k) * c.seg_resistance * q
                x[o + n + k] = q
            x[o + 2 * n] = p_ch
        x[kernel.SUPPLY] = supply_equilibrium(c, 0.0)
        _, _, draw = kernel.valve_flows(x, c)
        x[kernel.SUPPLY] = supply_equilibrium(c, draw)
    return states


class Resimulator:
    """Re-simulates one bag's windows for any trial of rig parameters.

    Args:
        params: Rig parameters whose balancing, linkage and integration settings are kept.
        measured: Smoothed measurements and the applied commands.
        windows: The windows.
    """

    def __init__(self, params: RigParameters, measured: Measured, windows: Windows) -> None:
        table = BalancingTable.build(params)
        self._bal_x = np.ascontiguousarray(table.stroke, dtype=np.float64)
        self._bal_p = np.ascontiguousarray(
            table.pressure if params.balancing.enabled else np.zeros_like(table.pressure),
            dtype=np.float64)
        self.steps = params.integration.substeps
        self.h = params.sensors.sample_period / self.steps
        self.exponential = bool(params.integration.exponential)
        self.refine = params.integration.kink_refinement
        self.measured = measured
        self.windows = windows

    def run(self, params: RigParameters, offsets: tuple[float, float],
            corrections: FloatArray) -> FloatArray:
        """Angle [rad] and sensed port pressures [Pa] (offsets added) on every row.

        Each window starts from :func:`window_states`. Rows outside the windows, and each
        window's initial row, are NaN.
        """
        c = kernel_constants(params)
        states = window_states(c, self.measured, self.windows, offsets, corrections)
        return self.run_states(params, states, offsets, c)

    def run_states(self, params: RigParameters, states: FloatArray,
                   offsets: tuple[float, float] = (0.0, 0.0),
                   constants: KernelConstants | None = None) -> FloatArray:
        """As :meth:`run`, each window starting from the given state (windows × state size)."""
        c = constants or kernel_constants(params)
        size = self.measured.angle.shape[0]
        out = np.full((size, 3), np.nan)
        w = self.windows
        _simulate(np.ascontiguousarray(states, dtype=np.float64), w.starts, w.lengths,
                  w.carry, self.measured.applied, self.steps, self.h, self.exponential,
                  self.refine, c, self._bal_x, self._bal_p, out)
        out[:, 1] += offsets[0]
        out[:, 2] += offsets[1]
        return out
