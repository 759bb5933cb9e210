"""Linearised characteristics of the rig: hydraulic stiffness and natural frequency.

About a hold point the oil columns act as springs on the barrel. With the chamber
capacitances C_i = V_cyl,i/β_c(p_i) + (V_hose + V_port)/β_h(p_i) (the hoses' lowest
resonance, ~78 Hz, is far above the mechanical mode, so they act as plain compliance)::

    k_h = r(θ)²·(A1²/C1 + A2²/C2)        [N·m/rad]
    ω_h = sqrt(k_h / J)                  [rad/s]
"""

from __future__ import annotations

import math

from barrel_ros.core.rig import kernel
from barrel_ros.core.rig.params import RigParameters
from barrel_ros.core.rig.plant import kernel_constants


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
