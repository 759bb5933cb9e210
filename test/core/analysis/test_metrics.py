import math

import numpy as np
import pytest

from barrel_ros.core.analysis.metrics import (
    ASCENDING,
    DESCENDING,
    HOLD_AFTER_ASCENT,
    HOLD_AFTER_DESCENT,
    INITIAL_HOLD,
    V_THRESHOLD,
    analyze_run,
    chatter_stats,
    effort_stats,
    error_stats,
    segment_ptp,
    steady_state,
)
from barrel_ros.core.control.trajectory import make_trajectory
from barrel_ros.core.errors import SignalError

T = 0.002


def test_error_stats_of_a_sine_error_have_the_known_max_rms_and_range():
    t = np.arange(0.0, 10.0, T)        # 5 whole periods of 0.5 Hz
    e = 0.01 * np.sin(2 * np.pi * 0.5 * t) + 0.002
    s = error_stats(t, e)
    assert s.max_abs == pytest.approx(0.012, rel=1e-6)
    assert s.min == pytest.approx(-0.008, rel=1e-6)
    assert s.max == pytest.approx(0.012, rel=1e-6)
    assert s.rms == pytest.approx(math.sqrt(0.01**2 / 2 + 0.002**2), rel=1e-6)
    assert s.ise == pytest.approx(10.0 * (0.01**2 / 2 + 0.002**2), rel=1e-3)
    assert s.samples == t.size


def test_iae_and_itae_of_a_constant_error():
    t = np.arange(0.0, 2.0, T)
    s = error_stats(t, np.full(t.size, -0.5))
    assert s.iae == pytest.approx(0.5 * 2.0, rel=1e-9)
    assert s.itae == pytest.approx(0.5 * 2.0**2 / 2, rel=1e-2)
    assert s.mean_abs == 0.5


def test_steady_state_uses_the_last_half_of_the_window():
    t = np.arange(0.0, 4.0, T)
    e = np.where(t < 2.0, 1.0, -0.03)   # transient in the first half only
    ss = steady_state(t, e)
    assert ss.mean_abs == pytest.approx(0.03)
    assert ss.max_abs == pytest.approx(0.03)
    assert ss.mean == pytest.approx(-0.03)


def test_effort_counts_saturated_samples():
    t = np.arange(0.0, 1.0, T)
    u = np.where(t < 0.25, 10.0, 2.0)
    eff = effort_stats(t, u)
    assert eff.saturated_fraction == pytest.approx(0.25)
    assert eff.max_abs == 10.0
    assert eff.rms == pytest.approx(math.sqrt(0.25 * 100 + 0.75 * 4), rel=1e-9)
    flags = np.zeros(t.size, dtype=bool)
    assert effort_stats(t, u, saturated=flags).saturated_fraction == 0.0


def test_chatter_of_a_pure_high_frequency_square_wave_versus_a_slow_sine():
    t = np.arange(0.0, 4.0, T)
    square = np.where((np.arange(t.size) // 2) % 2 == 0, 1.0, -1.0)  # 125 Hz, ±1 V
    c = chatter_stats(t, square)
    # Σ|Δu| = 2 V every 2 samples → 2 V / 4 ms = 500 V/s.
    assert c.total_variation_rate == pytest.approx(500.0, rel=0.01)
    assert c.hf_power_fraction > 0.99
    slow = np.sin(2 * np.pi * 0.25 * t)
    cs = chatter_stats(t, slow)
    assert cs.total_variation_rate == pytest.approx(4 * 1.0 / 4.0, rel=0.01)  # 4 V per period
    assert cs.hf_power_fraction < 1e-3


def test_chatter_fraction_of_a_two_tone_signal():
    t = np.arange(0.0, 8.0, T)
    # Tones on Welch bins (fs/256 = 1.953 Hz) 4 and 26; power split 1 : 0.25 → the 50.8 Hz
    # tone carries 0.25/1.25 = 20 %.
    u = np.sin(2 * np.pi * 7.8125 * t) + 0.5 * np.sin(2 * np.pi * 50.78125 * t)
    assert chatter_stats(t, u).hf_power_fraction == pytest.approx(0.2, abs=0.01)


def _ptp_run():
    # hold 2 s, up 3 s, hold 5 s, down 3 s, hold 5 s (symmetric moves; no valve check here)
    traj = make_trajectory('ptp', {'return_time': 3.0})
    t = np.arange(0.0, traj.duration, T)
    refs = [traj.sample(x) for x in t]
    xd = np.array([r.position for r in refs])
    vd = np.array([r.velocity for r in refs])
    return t, xd, vd


def test_ptp_segmentation_from_reference_velocity():
    t, _, vd = _ptp_run()
    phases = segment_ptp(t, vd)
    assert [p.label for p in phases] == [INITIAL_HOLD, ASCENDING, HOLD_AFTER_ASCENT,
                                         DESCENDING, HOLD_AFTER_DESCENT]
    up, hold = phases[1], phases[2]
    # Septic moves: |ẋd| < 1e-3 °/s only within ~1 % of the move at each end.
    assert up.t_start == pytest.approx(2.0, abs=0.1)
    assert up.t_end == pytest.approx(5.0, abs=0.1)
    assert hold.t_end == pytest.approx(10.0, abs=0.1)
    assert phases[-1].stop == t.size


def test_short_blips_are_merged_into_the_preceding_phase():
    t = np.arange(0.0, 3.0, T)
    vd = np.where((t > 1.0) & (t < 2.0), 0.1, 0.0)
    vd[(t > 1.5) & (t < 1.52)] = 0.0       # a 20 ms dip inside the move
    vd[(t > 2.5) & (t < 2.53)] = -0.1      # a 30 ms reverse blip inside the hold
    labels = [p.label for p in segment_ptp(t, vd)]
    assert labels == [INITIAL_HOLD, ASCENDING, HOLD_AFTER_ASCENT]


def test_analyze_run_with_a_known_error_gives_known_phase_metrics():
    t, xd, vd = _ptp_run()
    # Known error: e = +0.3 s·ẋd while moving (barrel ahead going up, behind going down)
    # and a constant 0.001 rad wherever the reference holds (|ẋd| ≤ v_th).
    e = 0.3 * vd
    e[np.abs(vd) <= V_THRESHOLD] = 0.001
    theta = xd + e
    u = np.full(t.size, 1.0)
    rep = analyze_run(t, theta, xd, u, velocity_ref=vd)
    up = rep.phase(ASCENDING)[0]
    peak_v = 2.1875 * (30 * math.pi / 180) / 3.0  # septic peak speed
    assert up.error.max_abs == pytest.approx(0.3 * peak_v, rel=1e-4)
    assert up.error.max > 0  # e = θ − θd positive: barrel ahead
    assert up.error.min >= 0
    down = rep.phase(DESCENDING)[0]
    assert down.error.min == pytest.approx(-0.3 * peak_v, rel=1e-4)
    for label in (HOLD_AFTER_ASCENT, HOLD_AFTER_DESCENT):
        ss = rep.phase(label)[0].steady
        assert ss is not None
        assert ss.mean_abs == pytest.approx(0.001)
    assert rep.effort.rms == pytest.approx(1.0)
    assert rep.chatter.total_variation_rate == 0.0


def test_sine_run_excludes_the_blend_in_window():
    t = np.arange(0.0, 20.0, T)
    e = np.where(t < 4.0, 0.05, 0.001 * np.sin(np.pi * t))
    rep = analyze_run(t, e, np.zeros(t.size), np.zeros(t.size), exclude_before=4.0)
    assert rep.error.max_abs == pytest.approx(0.001, rel=1e-3)
    assert rep.t_start == pytest.approx(4.0)
    assert rep.phases == ()
    assert analyze_run(t, e, np.zeros(t.size), np.zeros(t.size)).error.max_abs == 0.05


def test_bad_inputs_raise_signal_error():
    t = np.arange(0.0, 1.0, T)
    with pytest.raises(SignalError, match='shape'):
        error_stats(t, np.zeros(3))
    bad = np.zeros(t.size)
    bad[5] = np.nan
    with pytest.raises(SignalError, match='NaN'):
        error_stats(t, bad)
    with pytest.raises(SignalError, match='increasing'):
        error_stats(t[::-1], np.zeros(t.size))
    with pytest.raises(SignalError, match='exclude_before'):
        analyze_run(t, np.ones(t.size), np.zeros(t.size), np.zeros(t.size), exclude_before=5.0)
