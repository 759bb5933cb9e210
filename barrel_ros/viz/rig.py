"""Figures of the rig emulator: the balancing torque curve (paper Fig. 2) and step responses."""

from __future__ import annotations

from pathlib import Path

import matplotlib as mpl

mpl.use('Agg')
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt

from barrel_ros.core.rig.balancing import BalanceCurve


def plot_balance_curve(curve: BalanceCurve, path: Path, *, title: str = '') -> Path:
    """Write the gravity / balancing / residual torque figure to ``path`` (PNG).

    Args:
        curve: Computed curves (SI).
        path: Output file.
        title: Figure title (default names the residual bound).

    Returns:
        ``path``.
    """
    deg = np.degrees(curve.angle)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    top.plot(deg, curve.gravity, label='gravity torque m·g·e·cos θ')
    top.plot(deg, curve.balance, '--', label='balancing torque r·A1·p_acc')
    top.set_ylabel('torque [N·m]')
    top.legend()
    top.grid(visible=True)
    bottom.plot(deg, curve.residual, color='tab:red', label='unbalanced (gravity − balance)')
    bottom.axhline(0.0, color='k', lw=0.5)
    bottom.set_xlabel('barrel angle θ [deg]')
    bottom.set_ylabel('residual torque [N·m]')
    ax2 = bottom.twinx()
    ax2.plot(deg, curve.pressure / 1e6, color='tab:gray', lw=0.8, label='accumulator pressure')
    ax2.set_ylabel('accumulator pressure [MPa]')
    bottom.legend(loc='upper left')
    bottom.grid(visible=True)
    fig.suptitle(title or f'Active balancing: max |residual| {curve.max_abs_residual:.0f} N·m, '
                 f'RMS {curve.rms_residual:.0f} N·m')
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_step_response(time: npt.ArrayLike, angle: npt.ArrayLike, velocity: npt.ArrayLike,
                       port_a: npt.ArrayLike, port_b: npt.ArrayLike, *, path: Path,
                       title: str) -> Path:
    """Write an open-loop valve step response (angle, velocity, port pressures) to ``path``.

    Args:
        time: Sample times [s].
        angle: Barrel angle [rad].
        velocity: Angular velocity [rad/s].
        port_a: Port A pressure [Pa].
        port_b: Port B pressure [Pa].
        path: Output PNG file.
        title: Figure title.

    Returns:
        ``path``.
    """
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 7.0), sharex=True)
    axes[0].plot(time, np.degrees(angle))
    axes[0].set_ylabel('angle [deg]')
    axes[1].plot(time, np.degrees(velocity))
    axes[1].set_ylabel('velocity [deg/s]')
    axes[2].plot(time, np.asarray(port_a) / 1e6, label='P1 (port A)')
    axes[2].plot(time, np.asarray(port_b) / 1e6, label='P2 (port B)')
    axes[2].set_ylabel('pressure [MPa]')
    axes[2].set_xlabel('time [s]')
    axes[2].legend()
    for ax in axes:
        ax.grid(visible=True)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
