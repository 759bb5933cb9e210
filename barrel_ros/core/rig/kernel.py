"""Compiled right-hand side and fixed-step RK4 integrator of the rig's state equations.

The equations are those of ``plant_model.md`` section 4 (see :mod:`barrel_ros.core.rig.plant`
for the model summary). They are written once, as :func:`numba.njit` functions over a
:class:`KernelConstants` named tuple, because plain Python cannot meet the 500 Hz budget: one
2 ms sample needs 8 RK4 steps × 4 evaluations of a 23-state right-hand side (about 1 ms in
CPython, about 15 µs compiled). Setting ``NUMBA_DISABLE_JIT=1`` runs the very same code as
ordinary Python (slow, but debuggable). ``fastmath`` is off, so results are bit-reproducible.

Pressures are gauge [Pa] throughout; gas laws use absolute pressure (gauge + atmospheric).

State vector (``n`` = hose segments)::

    0 θ [rad]   1 θ̇ [rad/s]   2 spool x_v [-]   3 spool ẋ_v [1/s]   4 supply p_S [Pa]
    5 … 5+2n      line A: nodes p_0 … p_{n-1} [Pa], flows q_1 … q_n [m³/s], cap chamber p_1m
    6+2n … 6+4n   line B: the same, ending in the rod chamber p_2m

Node 0 of each line is the valve port (what the pressure sensor reads); flow q_k runs from
node k−1 to node k, and node n is the chamber.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

FloatArray = npt.NDArray[np.float64]

THETA, OMEGA, SPOOL, SPOOL_RATE, SUPPLY = 0, 1, 2, 3, 4
LINE_A = 5


def line_b_offset(segments: int) -> int:
    """Index of line B's port node for ``segments`` hose segments."""
    return LINE_A + 2 * segments + 1


def state_size(segments: int) -> int:
    """Length of the state vector for ``segments`` hose segments."""
    return LINE_A + 2 * (2 * segments + 1)


class KernelConstants(NamedTuple):
    """Flat, SI, derived constants the compiled kernel reads (built by the plant)."""

    # linkage
    lever: float
    base: float
    psi0: float
    length_min: float
    stroke: float
    # mechanics
    inertia: float
    gravity_torque: float
    trunnion_viscous: float
    trunnion_coulomb: float
    trunnion_smoothing: float
    # cylinder (drive and balancing)
    cap_area: float
    rod_area: float
    dead_cap: float
    dead_rod: float
    leakage: float
    fric_preload: float
    fric_pressure: float
    fric_breakaway: float
    fric_stribeck: float
    fric_viscous: float
    fric_smoothing: float
    stop_stiffness: float
    stop_damping: float
    wall_modulus_cyl: float
    # fluid
    liquid_modulus: float
    air_fraction: float
    air_polytropic: float
    atmospheric: float
    pressure_floor: float
    # hose line
    segments: int
    seg_volume: float
    port_volume: float
    seg_resistance: float
    seg_inertance: float
    wall_modulus_hose: float
    # valve
    valve_gain: float
    null_leakage: float
    regularization: float
    spool_omega: float
    spool_zeta: float
    input_limit: float
    # supply
    pump_flow: float
    pump_leakage: float
    relief_crack: float
    relief_gain: float
    port_relief_crack: float
    port_relief_gain: float
    tank_pressure: float
    supply_volume: float
    acc_enabled: float
    acc_precharge: float
    acc_volume: float
    acc_polytropic: float


@njit(cache=True)
def reg_root(dp: float, delta: float) -> float:
    """Regularised signed root Δp/(Δp²+δ²)^¼ [√Pa] (MSL ``regRoot``), finite slope at 0."""
    return dp / math.sqrt(math.sqrt(dp * dp + delta * delta))


@njit(cache=True)
def liquid_air_modulus(p: float, c: KernelConstants) -> float:
    """Effective bulk modulus [Pa] of oil with entrained air at gauge pressure ``p`` [Pa].

    Simscape ``hydraulicfluid`` mixture formula; tends to the liquid modulus at high pressure
    and towards zero near vacuum.
    """
    pa = c.atmospheric
    pabs = max(p + pa, c.pressure_floor + pa)
    n = c.air_polytropic
    ratio = math.pow(pa / pabs, 1.0 / n)
    num = 1.0 + c.air_fraction * ratio
    den = 1.0 + c.air_fraction * c.liquid_modulus * math.pow(pa, 1.0 / n) / (
        n * math.pow(pabs, (n + 1.0) / n))
    return c.liquid_modulus * num / den


@njit(cache=True)
def cylinder_friction(v: float, pressure_sum: float, c: KernelConstants) -> float:
    """Seal friction force [N] at rod speed ``v`` [m/s] (Stribeck + pressure-dependent Coulomb).

    F = [F_C + (F_S − F_C)·exp(−(v/v_s)²)]·tanh(v/v_ε) + b·v, F_C = F_pr + f_p·Σp, F_S = K·F_C.
    """
    fc = c.fric_preload + c.fric_pressure * max(pressure_sum, 0.0)
    fs = c.fric_breakaway * fc
    vs = v / c.fric_stribeck
    return (fc + (fs - fc) * math.exp(-vs * vs)) * math.tanh(v / c.fric_smoothing) + (
        c.fric_viscous * v)


@njit(cache=True)
def gas_capacitance(p: float, precharge: float, volume: float, n: float, pa: float) -> float:
    """Oil-side capacitance dV/dp [m³/Pa] of a gas accumulator at gauge pressure ``p``.

    Zero while the accumulator is empty (absolute pressure below precharge).
    """
    pabs = p + pa
    if pabs <= precharge:
        return 0.0
    return volume / n * math.pow(precharge, 1.0 / n) * math.pow(pabs, -1.0 / n - 1.0)


@njit(cache=True)
def linkage(theta: float, c: KernelConstants) -> tuple[float, float]:
    """Return stroke x [m] and moment arm r [m/rad] at barrel angle ``theta`` [rad]."""
    psi = c.psi0 + theta
    length = math.sqrt(c.lever * c.lever + c.base * c.base
                       - 2.0 * c.lever * c.base * math.cos(psi))
    return length - c.length_min, c.lever * c.base * math.sin(psi) / length


@njit(cache=True)
def valve_flows(x: FloatArray, c: KernelConstants) -> tuple[float, float, float]:
    """Valve flows [m³/s]: into line A, into line B, and drawn from the supply."""
    n = c.segments
    pa0 = x[LINE_A]
    pb0 = x[LINE_A + 2 * n + 1]
    ps = x[SUPPLY]
    pt = c.tank_pressure
    spool = min(1.0, max(-1.0, x[SPOOL]))
    a_plus = max(spool, 0.0) + c.null_leakage
    a_minus = max(-spool, 0.0) + c.null_leakage
    dl = c.regularization
    s_a = a_plus * reg_root(ps - pa0, dl)
    s_b = a_minus * reg_root(ps - pb0, dl)
    q_a = c.valve_gain * (s_a - a_minus * reg_root(pa0 - pt, dl))
    q_b = c.valve_gain * (s_b - a_plus * reg_root(pb0 - pt, dl))
    return q_a, q_b, c.valve_gain * (s_a + s_b)


@njit(cache=True)
def _line_rhs(x: FloatArray, dx: FloatArray, o: int, q_in: float, c: KernelConstants) -> float:
    """Segmented hose from valve port (node 0) to chamber (node n); returns flow into chamber."""
    n = c.segments
    wall = 1.0 / c.wall_modulus_hose
    for k in range(n):
        p = x[o + k]
        beta = 1.0 / (1.0 / liquid_air_modulus(p, c) + wall)
        q_left = q_in if k == 0 else x[o + n + k - 1]
        q_right = x[o + n + k]
        vol = c.seg_volume * 0.5 + c.port_volume if k == 0 else c.seg_volume
        dx[o + k] = beta * (q_left - q_right) / vol
    for k in range(n):
        q = x[o + n + k]
        p_down = x[o + k + 1] if k < n - 1 else x[o + 2 * n]  # the last node is the chamber
        dx[o + n + k] = (x[o + k] - p_down - c.seg_resistance * q) / c.seg_inertance
    return float(x[o + 2 * n - 1])


@njit(cache=True)
def _chamber_capacitance(p: float, volume: float, c: KernelConstants) -> float:
    liquid = liquid_air_modulus(p, c)
    beta_cyl = 1.0 / (1.0 / liquid + 1.0 / c.wall_modulus_cyl)
    beta_hose = 1.0 / (1.0 / liquid + 1.0 / c.wall_modulus_hose)
    return volume / beta_cyl + 0.5 * c.seg_volume / beta_hose


@njit(cache=True)
def end_stop_force(stroke: float, rate: float, c: KernelConstants) -> float:
    """One-sided spring-damper force [N] of the end stops at 0 and S (pushes only outward)."""
    if stroke > c.stroke:
        return min(0.0, -c.stop_stiffness * (stroke - c.stroke) - c.stop_damping * rate)
    if stroke < 0.0:
        return max(0.0, -c.stop_stiffness * stroke - c.stop_damping * rate)
    return 0.0


@njit(cache=True)
def balancing_pressure(stroke: float, bal_x: FloatArray, bal_p: FloatArray) -> float:
    """Gauge pressure [Pa] of the balancing accumulators at stroke ``stroke`` (table lookup)."""
    return float(np.interp(stroke, bal_x, bal_p))


@njit(cache=True)
def rhs(x: FloatArray, dx: FloatArray, u: float, torque_ext: float, c: KernelConstants,
        bal_x: FloatArray, bal_p: FloatArray) -> None:
    """Write the state derivative of ``x`` into ``dx``.

    Args:
        x: State vector (see module docstring).
        dx: Output derivative, same layout.
        u: Valve command [V], saturated at ±``input_limit``.
        torque_ext: External torque on the barrel [N·m], positive raises it.
        c: Kernel constants.
        bal_x: Stroke grid of the balancing table [m].
        bal_p: Balancing accumulator gauge pressure on that grid [Pa].
    """
    n = c.segments
    theta = x[THETA]
    omega = x[OMEGA]
    stroke, arm = linkage(theta, c)
    rate = arm * omega

    # spool: second-order lag of the saturated, normalised command
    u_n = min(1.0, max(-1.0, u / c.input_limit))
    dx[SPOOL] = x[SPOOL_RATE]
    dx[SPOOL_RATE] = c.spool_omega * c.spool_omega * (u_n - x[SPOOL]) - (
        2.0 * c.spool_zeta * c.spool_omega * x[SPOOL_RATE])

    q_a, q_b, q_supply = valve_flows(x, c)
    q_a -= c.port_relief_gain * max(0.0, x[LINE_A] - c.port_relief_crack)
    q_b -= c.port_relief_gain * max(0.0, x[LINE_A + 2 * n + 1] - c.port_relief_crack)
    ob = LINE_A + 2 * n + 1
    qa_in = _line_rhs(x, dx, LINE_A, q_a, c)
    qb_in = _line_rhs(x, dx, ob, q_b, c)

    # chambers
    p1 = x[LINE_A + 2 * n]
    p2 = x[ob + 2 * n]
    s_c = min(c.stroke, max(0.0, stroke))
    cap1 = _chamber_capacitance(p1, c.dead_cap + c.cap_area * s_c, c)
    cap2 = _chamber_capacitance(p2, c.dead_rod + c.rod_area * (c.stroke - s_c), c)
    leak = c.leakage * (p1 - p2)
    dx[LINE_A + 2 * n] = (qa_in - c.cap_area * rate - leak) / cap1
    dx[ob + 2 * n] = (qb_in + c.rod_area * rate + leak) / cap2

    # mechanics
    force = (c.cap_area * p1 - c.rod_area * p2 - cylinder_friction(rate, p1 + p2, c)
             + end_stop_force(stroke, rate, c))
    p_bal = balancing_pressure(stroke, bal_x, bal_p)
    torque_bal = arm * (c.cap_area * p_bal - cylinder_friction(rate, p_bal, c))
    torque_trn = c.trunnion_viscous * omega + c.trunnion_coulomb * math.tanh(
        omega / c.trunnion_smoothing)
    dx[THETA] = omega
    dx[OMEGA] = (arm * force + torque_bal - c.gravity_torque * math.cos(theta) - torque_trn
                 + torque_ext) / c.inertia

    # supply node: pump, pump leakage, relief, valve draw; line volume plus accumulator
    ps = x[SUPPLY]
    cap_s = c.supply_volume / liquid_air_modulus(ps, c)
    if c.acc_enabled > 0.5:
        cap_s += gas_capacitance(ps, c.acc_precharge, c.acc_volume, c.acc_polytropic,
                                 c.atmospheric)
    relief = c.relief_gain * max(0.0, ps - c.relief_crack)
    dx[SUPPLY] = (c.pump_flow - c.pump_leakage * max(ps, 0.0) - q_supply - relief) / cap_s


@njit(cache=True)
def _clamp_pressures(x: FloatArray, c: KernelConstants) -> None:
    """Cavitation clamp: no pressure state below −atmospheric + margin."""
    floor = c.pressure_floor
    x[SUPPLY] = max(x[SUPPLY], floor)
    n = c.segments
    for o in (LINE_A, LINE_A + 2 * n + 1):
        for k in range(n):
            x[o + k] = max(x[o + k], floor)
        x[o + 2 * n] = max(x[o + 2 * n], floor)


@njit(cache=True)
def rk4_sample(x: FloatArray, u: float, torque_ext: float, steps: int, h: float,
               c: KernelConstants, bal_x: FloatArray, bal_p: FloatArray,
               work: FloatArray) -> None:
    """Advance ``x`` in place by ``steps`` classical RK4 steps of ``h`` [s], inputs held.

    Args:
        x: State vector, updated in place.
        u: Valve command [V] (zero-order hold over the interval).
        torque_ext: External torque [N·m] (held).
        steps: Number of RK4 steps.
        h: Step size [s].
        c: Kernel constants.
        bal_x: Balancing table stroke grid [m].
        bal_p: Balancing table pressures [Pa].
        work: Scratch array of shape (5, len(x)).
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    xt = work[4]
    m = x.shape[0]
    for _ in range(steps):
        rhs(x, k1, u, torque_ext, c, bal_x, bal_p)
        for i in range(m):
            xt[i] = x[i] + 0.5 * h * k1[i]
        rhs(xt, k2, u, torque_ext, c, bal_x, bal_p)
        for i in range(m):
            xt[i] = x[i] + 0.5 * h * k2[i]
        rhs(xt, k3, u, torque_ext, c, bal_x, bal_p)
        for i in range(m):
            xt[i] = x[i] + h * k3[i]
        rhs(xt, k4, u, torque_ext, c, bal_x, bal_p)
        for i in range(m):
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        _clamp_pressures(x, c)
