"""Linearised characteristics of the rig: hydraulic stiffness, natural frequency, line modes.

About a hold point the oil columns act as springs on the barrel. With the chamber
capacitances C_i = V_cyl,i/β_c(p_i) + (V_hose + V_port)/β_h(p_i) (the hoses' lowest
resonances, 83–134 Hz, are far above the mechanical mode, so they act as plain compliance)::

    k_h = r(θ)²·(A1²/C1 + A2²/C2)        [N·m/rad]
    ω_h = sqrt(k_h / J)                  [rad/s]

The hose modes are the eigenvalues of the kernel's own Jacobian restricted to one line (its
nodes, flows and chamber) at the hold point: the barrel, at 3–4.5 Hz, stands still on their
time scale. On the full 23-state Jacobian the same frequencies come out to 0.1 Hz.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from barrel_ros.core.rig import kernel
from barrel_ros.core.rig.balancing import BalancingTable
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import RigEmulator, kernel_constants

#: Angle step of the grid over which :func:`natural_frequency_range` searches [rad].
FREQUENCY_GRID_STEP = math.radians(0.25)


def hydraulic_stiffness(params: RigParameters, angle: float, p_cap: float,
                        p_rod: float) -> float:
    """Rotational oil-column stiffness [N·m/rad] at ``angle`` [rad] and chamber pressures [Pa]."""
    c = kernel_constants(params)
    stroke, arm = kernel.linkage(angle, c)
    stroke = min(c.stroke, max(0.0, stroke))
    hose_volume = c.seg_volume * c.segments + c.port_volume

    def capacitance(p: float, v_cyl: float) -> float:
        liquid = kernel.liquid_air_modulus(p, c)
        beta_c = 1.0 / (1.0 / liquid + 1.0 / c.wall_modulus_cyl)
        beta_h = 1.0 / (1.0 / liquid + 1.0 / c.wall_modulus_hose)
        return v_cyl / beta_c + hose_volume / beta_h

    c1 = capacitance(p_cap, c.dead_cap + c.cap_area * stroke)
    c2 = capacitance(p_rod, c.dead_rod + c.rod_area * (c.stroke - stroke))
    return arm * arm * (c.cap_area**2 / c1 + c.rod_area**2 / c2)


def hydraulic_natural_frequency(params: RigParameters, angle: float, p_cap: float,
                                p_rod: float) -> float:
    """Undamped hydraulic natural frequency ω_h [rad/s] (see module docstring)."""
    return math.sqrt(hydraulic_stiffness(params, angle, p_cap, p_rod) / params.load.inertia)


@dataclasses.dataclass(frozen=True)
class FrequencyRange:
    """Extremes of the hold-point ω_h over the range free of the end stops.

    Attributes:
        low: Lowest ω_h [rad/s].
        low_angle: Angle at which it occurs [rad].
        high: Highest ω_h [rad/s].
        high_angle: Angle at which it occurs [rad].
    """

    low: float
    low_angle: float
    high: float
    high_angle: float


def natural_frequency_range(params: RigParameters) -> FrequencyRange:
    """ω_h at the hold equilibrium on a grid over [0, θmax), where no end stop carries load.

    At θmax itself the rod rests on its stop, which stiffens the hold: that point is not part of
    the working range (at the defaults it reads 3.4 Hz against 2.9 Hz just below it).
    """
    rig = RigEmulator(params)
    top = params.linkage.angle_max
    angles = np.arange(0.0, top - 0.5 * FREQUENCY_GRID_STEP, FREQUENCY_GRID_STEP)
    omega = np.empty(angles.size)
    for i, theta in enumerate(angles):
        hold = rig.hold_equilibrium(float(theta))
        omega[i] = hydraulic_natural_frequency(params, hold.angle, hold.port_a, hold.port_b)
    lo, hi = int(np.argmin(omega)), int(np.argmax(omega))
    return FrequencyRange(float(omega[lo]), float(angles[lo]), float(omega[hi]),
                          float(angles[hi]))


@dataclasses.dataclass(frozen=True)
class LineModes:
    """Lowest resonance of each hose line at a hold point.

    Attributes:
        angle: Hold angle [rad].
        cap_line: Lowest mode of line A (valve port A to the cap chamber) [rad/s].
        rod_line: Lowest mode of line B (valve port B to the rod chamber) [rad/s].
    """

    angle: float
    cap_line: float
    rod_line: float


def line_modes(params: RigParameters, angle: float) -> LineModes:
    """Lowest oscillatory eigenvalue of each line's block of the kernel Jacobian at hold.

    The Jacobian is taken by central differences of :func:`kernel.rhs` at the hold equilibrium
    (relative step 1e-6 on pressures and flows), columns and rows restricted to one line: its
    n port/segment nodes, n flows and the chamber.

    Args:
        params: Rig parameters.
        angle: Hold angle [rad], inside 0 … θmax.

    Returns:
        The two line modes (NaN for a line with no oscillatory mode, e.g. one segment).
    """
    rig = RigEmulator(params)
    rig.reset(angle)
    x0 = rig.state
    u = rig.hold_point.command
    c = rig.constants
    table = BalancingTable.build(params)
    n = c.segments
    size = x0.size

    def block_frequency(first: int) -> float:
        idx = list(range(first, first + 2 * n + 1))
        jac = np.empty((len(idx), len(idx)))
        f_plus = np.empty(size)
        f_minus = np.empty(size)
        for col, j in enumerate(idx):
            h = 1e-6 * max(abs(float(x0[j])), 1.0) if col < n or col == 2 * n else (
                1e-6 * max(abs(float(x0[j])), 1e-6))
            xp = x0.copy()
            xp[j] += h
            xm = x0.copy()
            xm[j] -= h
            kernel.rhs(xp, f_plus, u, 0.0, c, table.stroke, table.pressure)
            kernel.rhs(xm, f_minus, u, 0.0, c, table.stroke, table.pressure)
            jac[:, col] = (f_plus[idx] - f_minus[idx]) / (2.0 * h)
        eig = np.linalg.eigvals(jac)
        oscillatory = eig.imag[eig.imag > 0.0]
        return float(np.min(oscillatory)) if oscillatory.size else math.nan

    return LineModes(angle, block_frequency(kernel.LINE_A),
                     block_frequency(kernel.line_b_offset(n)))
