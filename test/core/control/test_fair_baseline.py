"""The tuned PIVF (the fair baseline) and the tuned SMC's holds, on the emulator."""

import math
import warnings

import pytest

from barrel_ros.core.analysis.report import summarize_run
from barrel_ros.core.control.presets import load_preset
from barrel_ros.core.loop import RunConfig, nominal_plant, run_closed_loop
from barrel_ros.core.rig.params import load_rig_parameters
from barrel_ros.core.rig.plant import RigEmulator
from bench.paper_comparison import before_preset

#: One encoder count [deg] (14 bits over a turn).
COUNT = 360.0 / 2**14

DEG = math.pi / 180.0


def emulator_velocity_gain(angle: float, step: float) -> float:
    """Steady θ̇/u [rad/(s·V)] of the emulator after ``step`` V on its hold command."""
    rig = RigEmulator(load_rig_parameters(None), seed=0)
    rig.reset(angle)
    command = rig.hold_point.command + step
    velocities = []
    for k in range(400):
        rig.step(command)
        if k > 150:
            velocities.append(rig.truth().velocity)
    return sum(velocities) / len(velocities) / step


def summary(trajectory: str, controller: str, preset: str, seed: int = 0):
    r = run_closed_loop(RunConfig(trajectory, controller, preset, seed=seed))
    return summarize_run(r.time, r.true_angle, r.reference, r.command, trajectory=trajectory,
                         pressure_b=r.pressure_b)


def test_tuned_pivf_feedforward_inverts_the_emulators_velocity_gain_in_each_direction():
    preset = load_preset('tuned', plant=nominal_plant(load_rig_parameters(None)))
    theta = preset.design_angle
    up = emulator_velocity_gain(theta, 2.0)
    down = emulator_velocity_gain(theta, -2.0)
    # The zero-load model is 13–16 % fast (seal friction, hose loss): within 20 % each way,
    # and the direction ratio (the area ratio's doing) within 5 %.
    assert preset.pivf.kv * up == pytest.approx(1.0, rel=0.2)
    assert preset.pivf.kv_descending * down == pytest.approx(1.0, rel=0.2)
    assert preset.pivf.kv_descending / preset.pivf.kv == pytest.approx(up / down, rel=0.05)


def test_paper_pivf_keeps_one_feedforward_gain():
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        p = load_preset('paper').pivf
    assert p.kv == p.kv_descending


def test_tuned_pivf_beats_the_paper_pivf_on_the_moving_rows():
    paper, tuned = summary('ptp', 'pivf', 'paper'), summary('ptp', 'pivf', 'tuned')
    assert tuned.ascending_max < 0.5 * paper.ascending_max
    assert tuned.descending_max < paper.descending_max
    sine_paper, sine_tuned = summary('sine', 'pivf', 'paper'), summary('sine', 'pivf', 'tuned')
    assert sine_tuned.error_max < sine_paper.error_max
    assert sine_tuned.error_min > sine_paper.error_min


@pytest.mark.parametrize('seed', [0, 3, 4])
def test_tuned_smc_settles_in_holds_instead_of_hunting(seed):
    s = summary('ptp', 'smc', 'tuned', seed)
    # The law without its hold mode cycled 2–4 counts at ~12 Hz: u std 0.55–0.68 V, max |e|
    # 0.05–0.09° over the last half of the holds. With one hold stage (×1/6 only) the integral
    # still cycled between the two counts either side of the reference, and port B follows the
    # level of u at ~10 MPa/V: 0.23–0.31 MPa. The quiet stage keeps it at ≤ 0.1 MPa.
    assert s.hold_u_std_after_ascent <= 0.1
    assert s.hold_u_std_after_descent <= 0.1
    assert s.steady_max_after_ascent <= 0.03
    assert s.steady_max_after_descent <= 0.03
    assert s.hold_pressure_b_std_after_ascent <= 0.1
    assert s.hold_pressure_b_std_after_descent <= 0.1


def test_tuned_smc_descends_with_the_models_descending_input_gain(tmp_path):
    preset = load_preset('tuned')
    ratio = (preset.derivation.velocity_gain_descending
             / preset.derivation.velocity_gain_ascending)
    assert preset.smc.phi10_descending == pytest.approx(preset.smc.phi10 * ratio)
    # the law before issue 11 (one φ10, no hold stages), on the same emulator and seed
    before = before_preset(tmp_path)
    ptp, sine = summary('ptp', 'smc', 'tuned'), summary('sine', 'smc', 'tuned')
    ptp0, sine0 = summary('ptp', 'smc', str(before)), summary('sine', 'smc', str(before))
    # one φ10 (the ascending side's) left the equivalent control ~2.7× too weak descending
    assert ptp.descending_max < 0.5 * ptp0.descending_max
    assert sine.error_min > sine0.error_min
    assert sine.error_max < sine0.error_max
    # the ascent (u > 0: the same φ10) starts from the quiet hold stage instead of the 12 Hz
    # hunting: on seed 0 0.047° against 0.042° (a quarter of an encoder count; seeds 1–4
    # better, docs/paper_comparison.md), never more than half a count worse
    assert ptp.ascending_max < ptp0.ascending_max + 0.5 * COUNT
