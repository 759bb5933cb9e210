import dataclasses
import math

import numpy as np
import pytest

from barrel_ros.core.control.nominal import NominalPlant
from barrel_ros.core.control.observer import (
    ExtendedStateObserver,
    ObserverParams,
    discrete_gains,
    error_matrix,
    linear_noise_gains,
)
from barrel_ros.core.errors import SignalError

T = 0.002
PLANT = NominalPlant()
Q = 2.0 * math.pi / 16384.0
P2 = 5e6


def _phi_and_gain(omega0):
    """Build (I − l·C)·Φ here, from the textbook formulas, independently of error_matrix."""
    z = math.exp(-omega0 * T)
    l1 = 1.0 - z**3
    l2 = 1.5 / T * (1.0 - z) ** 2 * (1.0 + z)
    l3 = (1.0 - z) ** 3 / T**2
    phi = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    gain = np.array([[l1], [l2], [l3]])
    return (np.eye(3) - gain @ np.array([[1.0, 0.0, 0.0]])) @ phi, (l1, l2, l3)


def _pressure_for(theta, b):
    """Port-A pressure that makes a(θ)(A1·P1 − A2·P2)/J equal ``b``."""
    arm = PLANT.moment_arm(theta)
    return (b * PLANT.inertia / arm + PLANT.rod_area * P2) / PLANT.cap_area


def _truth(t):
    """θ = 0.6 + 0.1 sin 1.5t rad with disturbance d1 = 0.2 + 0.1 sin 2t rad/s²."""
    theta = 0.6 + 0.1 * math.sin(1.5 * t)
    vel = 0.15 * math.cos(1.5 * t)
    acc = -0.225 * math.sin(1.5 * t)
    dist = 0.2 + 0.1 * math.sin(2.0 * t)
    return theta, vel, acc, dist


def _run(params, *, quantise, seconds=10.0):
    obs = ExtendedStateObserver(params, PLANT, sample_time=T)
    errs = []
    for k in range(int(seconds / T)):
        t = k * T
        theta, vel, acc, dist = _truth(t)
        y = Q * round(theta / Q) if quantise else theta
        est = obs.update(y, _pressure_for(theta, acc - dist), P2)
        if t > 1.0:  # after ~40 time constants 1/ω0
            errs.append((est.velocity - vel, est.disturbance - dist, est.acceleration - acc))
    return np.array(errs)


@pytest.mark.parametrize('omega0', [10.0, 40.0, 60.0, 300.0])
def test_discrete_gains_place_all_three_poles_at_exp_minus_omega0_t(omega0):
    m, gains = _phi_and_gain(omega0)
    assert discrete_gains(omega0, T) == pytest.approx(gains, rel=1e-12)
    z = math.exp(-omega0 * T)
    # A triple eigenvalue is computed to ~(machine eps)^(1/3) ≈ 6e-6.
    eig = np.linalg.eigvals(m)
    assert np.abs(eig - z).max() < 1e-4
    # The characteristic polynomial is exact: (λ − z)³.
    assert np.poly(m) == pytest.approx(np.poly([z, z, z]), abs=1e-12)
    assert error_matrix(omega0, T) == pytest.approx(m, rel=1e-12, abs=1e-12)


def test_gains_tend_to_continuous_bandwidth_form_for_small_omega0_t():
    w = 1.0
    l1, l2, l3 = discrete_gains(w, T)
    assert l1 / T == pytest.approx(3 * w, rel=1e-2)
    assert l2 / T == pytest.approx(3 * w**2, rel=1e-2)
    assert l3 / T == pytest.approx(w**3, rel=1e-2)


def test_implementation_error_follows_the_closed_error_matrix_exactly():
    # Linear observer only (L = 0, no ramp): the estimation error must evolve as M^k·e0.
    params = ObserverParams(omega0=40.0, levant_gain=0.0, ramp_time=0.0)
    obs = ExtendedStateObserver(params, PLANT, sample_time=T)
    m, _ = _phi_and_gain(40.0)
    v_true = 0.3  # rad/s; constant velocity, no acceleration, pressures give b = 0
    p1_zero = PLANT.rod_area * P2 / PLANT.cap_area
    obs.update(0.5, p1_zero, P2)  # initialises x̂ = (0.5, 0, 0)
    err = np.array([0.0, v_true, 0.0])
    for k in range(1, 200):
        err = m @ err
        est = obs.update(0.5 + v_true * k * T, p1_zero, P2)
        got = np.array([0.5 + v_true * k * T - est.position, v_true - est.velocity,
                        -est.disturbance])
        assert got == pytest.approx(err, abs=1e-9)


def test_noise_free_constant_acceleration_converges_to_zero_error_without_levant():
    params = ObserverParams(omega0=40.0, levant_gain=0.0, ramp_time=0.1)
    obs = ExtendedStateObserver(params, PLANT, sample_time=T)
    b, d = 0.3, -0.1  # model and disturbance accelerations [rad/s²]
    for k in range(3000):
        t = k * T
        theta = 0.4 + 0.5 * (b + d) * t * t
        est = obs.update(theta, _pressure_for(theta, b), P2)
    assert est.velocity == pytest.approx((b + d) * 2999 * T, abs=1e-8)
    assert est.disturbance == pytest.approx(d, abs=1e-6)
    assert est.acceleration == pytest.approx(b + d, abs=1e-6)


def test_noise_free_tracking_with_levant_terms_has_small_lag_error():
    errs = _run(ObserverParams(), quantise=False)
    # Lag of a triple-pole ESO to a ramping disturbance: x̃e ≈ 3·|ḋ|/ω0 = 3·0.2/40 = 0.015
    # rad/s², x̃2 ≈ 3·|ḋ|/ω0² ≈ 4e-4 rad/s; the Levant step T·H1·L adds 0.004 rad/s².
    assert np.abs(errs[:, 0]).max() < 4e-4
    assert np.abs(errs[:, 1]).max() < 0.015 + 0.004
    assert np.abs(errs[:, 2]).max() < 0.015 + 0.004


def test_quantised_encoder_gives_bounded_velocity_and_disturbance_errors():
    errs = _run(ObserverParams(), quantise=True)
    ev, ed = errs[:, 0], errs[:, 1]
    # Quantisation (q = 2π/16384, sd q/√12 = 1.1e-4 rad) at ω0 = 40: control_design.md §4 gives
    # sd(x̂e) ≈ 0.46·ω0^2.5·(q/√12)·√T ≈ 0.023 rad/s², and sd(x̂2) ≈ sd(x̂e)/ω0 ≈ 6e-4 to
    # 2e-3 rad/s. Tolerances: RMS within 2× those, max within ~6 RMS, bias within the lag.
    assert abs(ev.mean()) < 5e-4
    assert np.sqrt(np.mean(ev**2)) < 4e-3
    assert np.abs(ev).max() < 0.02
    assert abs(ed.mean()) < 0.015
    assert np.sqrt(np.mean(ed**2)) < 0.05
    assert np.abs(ed).max() < 0.3
    # ξ̂3 = b + d̂, so its error equals the disturbance error.
    # (b is evaluated at the quantised angle, so allow a(θ) − a(y) ≈ 1e-5 relative.)
    assert errs[:, 2] == pytest.approx(ed, abs=1e-4)


def test_first_sample_initialises_at_rest_with_measured_position():
    obs = ExtendedStateObserver(ObserverParams(), PLANT)
    p1 = 3e6
    est = obs.update(0.7, p1, P2)
    b = PLANT.moment_arm(0.7) * (PLANT.cap_area * p1 - PLANT.rod_area * P2) / PLANT.inertia
    assert est.position == 0.7
    assert est.velocity == 0.0
    assert est.model_acceleration == pytest.approx(b, rel=1e-12)
    assert est.disturbance == pytest.approx(-b, rel=1e-12)
    assert est.acceleration == pytest.approx(0.0, abs=1e-12)


def test_start_up_ramp_reduces_peaking_after_an_initial_position_error():
    def peak(ramp):
        obs = ExtendedStateObserver(ObserverParams(ramp_time=ramp, max_velocity=100.0,
                                                   max_acceleration=1e4), PLANT)
        p1 = PLANT.rod_area * P2 / PLANT.cap_area
        obs.update(0.50, p1, P2)           # initialised 0.05 rad away from the truth
        return max(abs(obs.update(0.55, p1, P2).velocity) for _ in range(500))
    assert peak(0.2) < 0.5 * peak(0.0)


def test_outputs_are_clamped_and_flagged():
    params = ObserverParams(ramp_time=0.0, max_velocity=0.5, max_acceleration=5.0)
    obs = ExtendedStateObserver(params, PLANT)
    p1 = PLANT.rod_area * P2 / PLANT.cap_area
    obs.update(0.2, p1, P2)
    est = obs.update(0.4, p1, P2)  # a 0.2 rad jump in one sample
    assert est.clamped
    assert abs(est.velocity) == 0.5
    assert abs(est.acceleration) == 5.0


@pytest.mark.parametrize(('y', 'p1', 'p2'), [
    (math.nan, 1e6, 1e6), (0.3, math.inf, 1e6), (0.3, 1e6, -math.inf),
])
def test_non_finite_inputs_raise_signal_error(y, p1, p2):
    obs = ExtendedStateObserver()
    obs.update(0.3, 1e6, 1e6)
    with pytest.raises(SignalError, match='not finite'):
        obs.update(y, p1, p2)
    fresh = ExtendedStateObserver()
    with pytest.raises(SignalError):
        fresh.update(y, p1, p2)


def test_reset_forgets_the_state():
    obs = ExtendedStateObserver()
    obs.update(0.3, 1e6, 1e6)
    obs.update(0.31, 1e6, 1e6)
    obs.reset()
    assert not obs.initialized
    assert obs.update(0.9, 1e6, 1e6).position == 0.9


def test_noise_gain_matches_simulated_quantisation_noise():
    # White noise of known sd on y through the linear observer: the empirical sd of x̂e must
    # match the H2-norm prediction within sampling error (~3 % for 50000 samples).
    rng = np.random.default_rng(1)
    params = ObserverParams(omega0=40.0, levant_gain=0.0, ramp_time=0.0)
    obs = ExtendedStateObserver(params, PLANT)
    p1 = PLANT.rod_area * P2 / PLANT.cap_area
    sd_y = 1e-4
    obs.update(0.0, p1, P2)
    xe = np.array([obs.update(float(n), p1, P2).disturbance
                   for n in rng.normal(0.0, sd_y, 50_000)])[1000:]
    g_y, g_b = linear_noise_gains(40.0, T)
    assert xe.std() == pytest.approx(g_y * sd_y, rel=0.05)
    assert g_b > 1.0  # ξ̂3 = b_k + x̂e: at least the direct path


def test_pressure_lowpass_attenuates_aliased_hose_ringing() -> None:
    def ripple(cutoff: float) -> float:
        obs = ExtendedStateObserver(dataclasses.replace(ObserverParams(), pressure_cutoff=cutoff,
                                                ramp_time=0.0))
        y = 0.6
        xi3 = []
        for k in range(2000):
            p1 = 1.1e6 + 0.5e6 * math.sin(2 * math.pi * 90.0 * k * 0.002)
            est = obs.update(y, p1, 6.2e6)
            if k > 1000:
                xi3.append(est.model_acceleration)
        return max(xi3) - min(xi3)

    raw, filtered = ripple(0.0), ripple(2 * math.pi * 30.0)
    # a critically damped 2nd-order low-pass at 30 Hz passes |H(90 Hz)| ≈ 0.1 (matched-z)
    assert filtered < 0.2 * raw
    assert raw > 0.0


def test_a_gap_in_the_stream_is_spanned_by_the_prediction_not_taken_for_one_period():
    def run(spanned: bool) -> list[float]:
        obs = ExtendedStateObserver(ObserverParams(), PLANT, sample_time=T)
        errs, last = [], None
        for k in range(3000):
            if k >= 1000 and k % 1000 < 9:
                continue  # 9 samples lost every second (the rig's dropped frames)
            theta, vel, acc, dist = _truth(k * T)
            periods = 1 if last is None or not spanned else k - last
            last = k
            est = obs.update(theta, _pressure_for(theta, acc - dist), P2, periods)
            if k > 1000:
                errs.append(abs(est.velocity - vel))
        return errs

    assert max(run(spanned=True)) < 2e-4  # rad/s: as without a gap (5e-5 here)
    assert max(run(spanned=False)) > 10 * max(run(spanned=True))


def test_one_period_is_the_plain_update_bit_for_bit():
    a = ExtendedStateObserver(ObserverParams(), PLANT, sample_time=T)
    b = ExtendedStateObserver(ObserverParams(), PLANT, sample_time=T)
    for k in range(500):
        theta, _, acc, dist = _truth(k * T)
        p1 = _pressure_for(theta, acc - dist)
        assert a.update(theta, p1, P2) == b.update(theta, p1, P2, 1)
