"""``rig_report``: commission the emulated rig and write a report of its characteristics.

Prints (and writes as JSON) the valve's flow at its rating point, the hold voltage and
pressures across the range, the hydraulic natural frequency, the balancing residual and an
open-loop valve step; writes the balancing torque figure (paper Fig. 2) and the step response.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from barrel_ros.cli.arguments import ArgumentParser, RunArguments, fail, field_number, number
from barrel_ros.core.config import param_info
from barrel_ros.core.errors import BarrelError, ParameterError
from barrel_ros.core.rig.balancing import (
    AccumulatorBand,
    BalanceCurve,
    accumulator_bands,
    balance_curve,
)
from barrel_ros.core.rig.params import RigParameters, Valve, load_rig_parameters

if TYPE_CHECKING:
    from barrel_ros.core.rig.characterize import StepResponse
    from barrel_ros.core.rig.linear import FrequencyRange, LineModes

#: Hold angles at which the hose line modes are reported [deg].
MODE_ANGLES_DEG = (20.0, 36.0, 50.0)


@dataclasses.dataclass(frozen=True)
class RigReport:
    """Commissioning results: a JSON-ready summary and the curves behind the figures."""

    summary: dict[str, object]
    curve: BalanceCurve
    step: StepResponse
    holds: list[dict[str, float]]
    bands: tuple[AccumulatorBand, ...]
    frequency_range: FrequencyRange
    modes: tuple[LineModes, ...]


def build_report(params: RigParameters, *, step: float, seed: int) -> RigReport:
    """Run the commissioning checks (SI inside; the summary's keys name their units)."""
    # the emulator (numba, about half a second) only once the arguments are good, so that
    # --help and a refused option answer at once
    from barrel_ros.core.rig.characterize import step_response, valve_flow  # noqa: PLC0415
    from barrel_ros.core.rig.linear import (  # noqa: PLC0415
        hydraulic_natural_frequency,
        line_modes,
        natural_frequency_range,
    )
    from barrel_ros.core.rig.plant import RigEmulator  # noqa: PLC0415

    half = 0.5 * params.valve.rated_drop
    q_a, _ = valve_flow(params, 1.0, params.valve.rated_drop, half, 0.0)
    rig = RigEmulator(params, seed=seed)
    holds: list[dict[str, float]] = []
    for deg in (0.0, 10.0, 20.0, 36.0, 50.0, 60.0, 75.0):
        hp = rig.hold_equilibrium(math.radians(min(deg, math.degrees(params.linkage.angle_max))))
        holds.append({
            'angle_deg': deg, 'command_V': hp.command, 'port_a_MPa': hp.port_a / 1e6,
            'port_b_MPa': hp.port_b / 1e6, 'supply_MPa': hp.supply / 1e6,
            'natural_frequency_Hz': hydraulic_natural_frequency(
                params, hp.angle, hp.port_a, hp.port_b) / (2.0 * math.pi),
        })
    curve = balance_curve(params)
    resp = step_response(params, math.radians(36.0), step, seed=seed)
    bands = accumulator_bands(params)
    band_rows = [{'from_deg': math.degrees(b.start), 'to_deg': math.degrees(b.end),
                  'flow_share_percent': [100.0 * s for s in b.shares]} for b in bands]
    omega = natural_frequency_range(params)
    two_pi = 2.0 * math.pi
    modes = tuple(line_modes(params, math.radians(deg)) for deg in MODE_ANGLES_DEG)
    summary: dict[str, object] = {
        'valve_flow_at_rating_L_per_min': q_a * 6e4,
        'hold_points': holds,
        'natural_frequency_range': {
            'low_Hz': omega.low / two_pi, 'low_angle_deg': math.degrees(omega.low_angle),
            'high_Hz': omega.high / two_pi, 'high_angle_deg': math.degrees(omega.high_angle)},
        'hose_line_modes': [{'angle_deg': math.degrees(m.angle),
                             'cap_line_Hz': m.cap_line / two_pi,
                             'rod_line_Hz': m.rod_line / two_pi} for m in modes],
        'balancing': {'max_abs_residual_Nm': curve.max_abs_residual,
                      'rms_residual_Nm': curve.rms_residual,
                      'gravity_torque_at_0deg_Nm': float(curve.gravity[0]),
                      'accumulator_bands': band_rows},
        'step_response_36deg': {
            'step_V': step,
            'ringing_frequency_Hz': resp.ringing_frequency / (2.0 * math.pi),
            'linearised_frequency_Hz': resp.predicted_frequency / (2.0 * math.pi),
            'final_velocity_deg_s': math.degrees(float(resp.velocity[-1])),
        },
    }
    return RigReport(summary, curve, resp, holds, bands, omega, modes)


def _check_step(step: float, params: RigParameters) -> None:
    """Refuse a step the valve cannot take: beyond its input range ±valve.input_limit.

    Raises:
        ParameterError: Naming ``--step`` and the range of the rig's valve.
    """
    limit = params.valve.input_limit
    if abs(step) > limit:
        msg = (f'{step:g} V is outside the valve\'s input range [{-limit:g}, {limit:g}] V '
               '(valve.input_limit of the rig parameters)')
        raise ParameterError('--step', msg)


def write_outputs(report: RigReport, out: Path, step: float) -> None:
    """The JSON summary and the two figures into ``out``.

    Raises:
        OSError: If ``out`` cannot be created or written.
    """
    from barrel_ros.viz.rig import plot_balance_curve, plot_step_response  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    plot_balance_curve(report.curve, out / 'balance_torque.png')
    resp = report.step
    plot_step_response(resp.time, resp.angle, resp.velocity, resp.port_a, resp.port_b,
                       path=out / 'step_response.png',
                       title=f'Open-loop valve step {step:+} V from hold at 36°')
    (out / 'rig_report.json').write_text(json.dumps(report.summary, indent=2) + '\n')


def main(argv: list[str] | None = None) -> int:
    """Entry point: ``rig_report [--params rig.yaml] [--out DIR] [--step V] [--seed N]``."""
    parser = ArgumentParser(prog='rig_report', description=__doc__.split('\n\n')[0])
    parser.add_argument('--params', type=Path, help='rig parameter YAML (default: built-in)')
    parser.add_argument('--out', type=Path, default=Path('out/rig_report'),
                        help='output directory for JSON and PNG files')
    limit = param_info(Valve, 'input_limit')
    step = dataclasses.replace(limit, low=-limit.high,
                               description='Valve step above hold, within ±valve.input_limit')
    parser.add_argument('--step', type=number('--step', step), default=0.2,
                        help='valve step above hold [V], within ±valve.input_limit (10 V)')
    parser.add_argument('--seed', type=field_number('--seed', RunArguments, 'seed'), default=0,
                        help='sensor noise seed, 0 … 2147483647')
    args = parser.parse_args(argv)
    try:
        params = load_rig_parameters(args.params)
        _check_step(args.step, params)
        report = build_report(params, step=args.step, seed=args.seed)
        write_outputs(report, args.out, args.step)
    except (BarrelError, OSError) as err:
        return fail('rig_report', str(err))
    except KeyboardInterrupt:
        fail('rig_report', 'interrupted')
        return 130
    resp = report.step
    q_rated = report.summary['valve_flow_at_rating_L_per_min']
    print(f'valve flow at rating (full opening, 3.5 MPa per land): {q_rated:.2f} L/min')
    print('hold points:   angle   command   P1 [MPa]  P2 [MPa]  Ps [MPa]  f_h [Hz]')
    for h in report.holds:
        print(f'             {h["angle_deg"]:5.1f}°  {h["command_V"]:+7.3f} V  '
              f'{h["port_a_MPa"]:8.3f}  {h["port_b_MPa"]:8.3f}  {h["supply_MPa"]:8.3f}  '
              f'{h["natural_frequency_Hz"]:7.2f}')
    omega = report.frequency_range
    two_pi = 2.0 * math.pi
    print(f'f_h over the range free of the end stops: {omega.low / two_pi:.2f} Hz at '
          f'{math.degrees(omega.low_angle):.1f}° … {omega.high / two_pi:.2f} Hz at '
          f'{math.degrees(omega.high_angle):.1f}°')
    print('hose line modes: ' + ', '.join(
        f'{m.cap_line / two_pi:.0f} Hz (cap) / {m.rod_line / two_pi:.0f} Hz (rod) at '
        f'{math.degrees(m.angle):.0f}°' for m in report.modes))
    print(f'balancing residual: max {report.curve.max_abs_residual:.0f} N·m, '
          f'RMS {report.curve.rms_residual:.0f} N·m')
    for band in report.bands:
        shares = '/'.join(f'{100.0 * s:.0f}' for s in band.shares)
        print(f'  accumulators {math.degrees(band.start):4.1f}–{math.degrees(band.end):4.1f}°: '
              f'flow shares {shares} %')
    print(f'step response: ringing {resp.ringing_frequency / (2 * math.pi):.2f} Hz vs '
          f'linearised {resp.predicted_frequency / (2 * math.pi):.2f} Hz')
    print(f'wrote {args.out}/rig_report.json, balance_torque.png, step_response.png')
    return 0


if __name__ == '__main__':
    sys.exit(main())
