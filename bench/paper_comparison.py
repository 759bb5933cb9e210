"""Reproduce the paper's comparison (Zou 2020, section IV) on the emulator.

Runs the three trajectories (PTP, sine, multi-sine) with the SMC and the PIVF, each with the
``paper`` and the ``tuned`` preset, and prints JSON with every figure; ``--markdown FILE`` also
writes the comparison table (committed as ``docs/paper_comparison.md``).

Targets: the ``paper`` PIVF lands within ±30 % of the paper's PIVF figures, and the ``tuned``
SMC beats the paper's SMC on every row.

Usage: python bench/paper_comparison.py [--seed N] [--markdown docs/paper_comparison.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

from barrel_ros.core.analysis.report import RunSummary, summarize_run
from barrel_ros.core.loop import RunConfig, run_closed_loop

#: The paper's figures [deg]: (PIVF, SMC).
PAPER = {
    'ptp_ascending_max': (0.65, 0.63),
    'ptp_steady_after_ascent': (0.15, 0.03),
    'ptp_descending_max': (5.8, 1.9),
    'ptp_steady_after_descent': (0.9, 0.03),
    'sine_error_min': (-2.0, -1.5),
    'sine_error_max': (1.6, 0.8),
}
ROW_TITLES = {
    'ptp_ascending_max': 'PTP ascending, max \\|e\\|',
    'ptp_steady_after_ascent': 'PTP steady error after ascent',
    'ptp_descending_max': 'PTP descending, max \\|e\\|',
    'ptp_steady_after_descent': 'PTP steady error after descent',
    'sine_error_min': 'sine, most negative e',
    'sine_error_max': 'sine, most positive e',
}
RUNS = (('pivf', 'paper'), ('smc', 'tuned'), ('smc', 'paper'), ('pivf', 'tuned'))


def run(trajectory: str, controller: str, preset: str, seed: int) -> tuple[RunSummary, float]:
    """One run; returns its summary and the wall time it took [s]."""
    start = time.perf_counter()
    result = run_closed_loop(RunConfig(trajectory, controller, preset, seed=seed))
    summary = summarize_run(result.time, result.true_angle, result.reference, result.command,
                            trajectory=trajectory)
    return summary, time.perf_counter() - start


def figures(ptp: RunSummary, sine: RunSummary) -> dict[str, float]:
    """The paper's rows from a PTP and a sine summary."""
    return {
        'ptp_ascending_max': ptp.ascending_max,
        'ptp_steady_after_ascent': ptp.steady_after_ascent,
        'ptp_descending_max': ptp.descending_max,
        'ptp_steady_after_descent': ptp.steady_after_descent,
        'sine_error_min': sine.error_min,
        'sine_error_max': sine.error_max,
    }


def _fmt(value: float) -> str:
    return '—' if math.isnan(value) else f'{value:+.2f}' if value < 0 else f'{value:.2f}'


def markdown(results: dict[str, dict[str, RunSummary]], rows: dict[str, dict[str, float]],
             seed: int) -> str:
    """The comparison table and the per-run detail table, as Markdown."""
    lines = [
        '# Paper comparison on the emulator',
        '',
        f'Output of `python bench/paper_comparison.py --seed {seed}` (default rig parameters,'
        ' default trajectories: PTP 20°→50°→20° with 3 s septic moves, the paper\'s sine and '
        'multi-sine). Errors in degrees, e = θ − θd (true angle); sine figures after the 4 s '
        'blend-in; steady error = mean |e| over the last half of each hold.',
        '',
        '| figure | paper PIVF | emulator PIVF (`paper`) | ratio | paper SMC | emulator SMC '
        '(`tuned`) | beats paper | emulator SMC (`paper`) |',
        '|---|---|---|---|---|---|---|---|',
    ]
    pivf, smc, smc_paper = rows['pivf/paper'], rows['smc/tuned'], rows['smc/paper']
    for key, title in ROW_TITLES.items():
        p_pivf, p_smc = PAPER[key]
        ratio = pivf[key] / p_pivf
        beats = abs(smc[key]) < abs(p_smc)
        lines.append(
            f'| {title} | {_fmt(p_pivf)} | {_fmt(pivf[key])} | {ratio:.2f} '
            f'{"✓" if 0.7 <= ratio <= 1.3 else "✗"} | {_fmt(p_smc)} | {_fmt(smc[key])} | '
            f'{"✓" if beats else "✗"} | {_fmt(smc_paper[key])} |')
    improvement = 100.0 * (1.0 - smc['ptp_descending_max'] / pivf['ptp_descending_max'])
    lines += [
        f'| descending improvement SMC vs PIVF | — | — | — | 67.24 % | {improvement:.1f} % | '
        f'{"✓" if improvement > 67.24 else "✗"} | — |',
        '',
        '## Every run',
        '',
        '| trajectory | controller / preset | max \\|e\\| | RMS e | e range | RMS u [V] | '
        'saturated | TV(u) [V/s] | power > 20 Hz |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for traj, by_run in results.items():
        for name, s in by_run.items():
            lines.append(
                f'| {traj} | {name} | {s.overall_max_abs:.3f} | {s.rms:.3f} | '
                f'{s.error_min:+.3f} … {s.error_max:+.3f} | {s.u_rms:.2f} | '
                f'{100 * s.saturated_fraction:.1f} % | {s.tv_rate:.1f} | '
                f'{100 * s.hf_fraction:.1f} % |')
    return '\n'.join(lines) + '\n'


def main() -> None:
    """Run the comparison and print JSON (and the Markdown table on request)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--markdown', type=Path, help='write the Markdown tables here')
    args = parser.parse_args()
    results: dict[str, dict[str, RunSummary]] = {}
    timing: dict[str, float] = {}
    for traj in ('ptp', 'sine', 'multisine'):
        results[traj] = {}
        for controller, preset in RUNS:
            name = f'{controller}/{preset}'
            summary, wall = run(traj, controller, preset, args.seed)
            results[traj][name] = summary
            timing[f'{traj}/{name}'] = wall
    rows = {name: figures(results['ptp'][name], results['sine'][name])
            for name in results['ptp']}
    out = {
        'benchmark': 'paper_comparison',
        'seed': args.seed,
        'paper': {k: {'pivf': v[0], 'smc': v[1]} for k, v in PAPER.items()},
        'emulator': rows,
        'runs': {traj: {name: {k: v for k, v in dataclasses.asdict(s).items()
                               if k != 'segments'}
                        for name, s in by_run.items()} for traj, by_run in results.items()},
        'wall_time_s': timing,
    }
    print(json.dumps(out, indent=2, allow_nan=True))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(markdown(results, rows, args.seed))


if __name__ == '__main__':
    main()
