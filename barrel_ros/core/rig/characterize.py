"""Characterisation experiments on the emulator: valve flow, hold points, open-loop steps.

These are the checks a rig engineer runs when commissioning: does the valve pass its rated
flow, what voltage holds the barrel, how does it ring after a small valve step.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from barrel_ros.core.rig import kernel
from barrel_ros.core.rig.kernel import FloatArray
from barrel_ros.core.rig.linear import hydraulic_natural_frequency
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import RigEmulator, kernel_constants


def valve_flow(params: RigParameters, spool: float, supply: float, port_a: float,
               port_b: float) -> tuple[float, float]:
    """Steady valve flows [m³/s] into ports A and B at spool position ``spool`` [-1, 1].

    Args:
        params: Rig parameters.
        spool: Normalised spool position.
        supply: Supply gauge pressure [Pa].
        port_a: Port A gauge pressure [Pa].
        port_b: Port B gauge pressure [Pa].
    """
    c = kernel_constants(params)
    x = np.zeros(kernel.state_size(c.segments))
    x[kernel.SPOOL] = spool
    x[kernel.SUPPLY] = supply
    x[kernel.LINE_A] = port_a
    x[kernel.line_b_offset(c.segments)] = port_b
    q_a, q_b, _ = kernel.valve_flows(x, c)
    return q_a, q_b


@dataclasses.dataclass(frozen=True)
class StepResponse:
    """Open-loop response to a valve step from the hold point.

    Attributes:
        time: Sample times [s].
        angle: True angle [rad].
        velocity: True angular velocity [rad/s].
        port_a: True port A pressure [Pa].
        port_b: True port B pressure [Pa].
        chamber_a: Cap chamber pressure [Pa].
        chamber_b: Rod chamber pressure [Pa].
        ringing_frequency: Frequency of the velocity oscillation [rad/s] (peak spacing), NaN
            if fewer than three peaks.
        predicted_frequency: Linearised ω_h [rad/s] at the pressures of the second peak.
    """

    time: FloatArray
    angle: FloatArray
    velocity: FloatArray
    port_a: FloatArray
    port_b: FloatArray
    chamber_a: FloatArray
    chamber_b: FloatArray
    ringing_frequency: float
    predicted_frequency: float


def step_response(params: RigParameters, angle: float, step: float, *, duration: float = 2.0,
                  seed: int = 0) -> StepResponse:
    """Hold at ``angle`` [rad], then add ``step`` [V] to the hold voltage for ``duration`` [s]."""
    rig = RigEmulator(params, seed=seed)
    rig.reset(angle)
    command = rig.hold_point.command + step
    samples = round(duration / rig.sample_period)
    rows = np.empty((samples, 7))
    for k in range(samples):
        rig.step(command)
        t = rig.truth()
        rows[k] = (t.time, t.angle, t.velocity, t.port_a, t.port_b, t.chamber_a, t.chamber_b)
    vel = rows[:, 2]
    sign = 1.0 if step >= 0.0 else -1.0
    v = sign * vel
    peaks = [i for i in range(1, samples - 1) if v[i] > v[i - 1] and v[i] >= v[i + 1]]
    ringing = math.nan
    predicted = math.nan
    if len(peaks) >= 3:
        ringing = 2.0 * math.pi / float(np.mean(np.diff(rows[peaks[:3], 0])))
        i = peaks[1]
        predicted = hydraulic_natural_frequency(params, rows[i, 1], rows[i, 5], rows[i, 6])
    return StepResponse(rows[:, 0], rows[:, 1], vel, rows[:, 3], rows[:, 4], rows[:, 5],
                        rows[:, 6], ringing, predicted)
