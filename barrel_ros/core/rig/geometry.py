"""Linkage geometry: barrel angle θ ↔ cylinder length, stroke and moment arm.

The cylinder, the lever and the base line form a triangle with the trunnion at one corner::

    L(θ) = sqrt(l² + d² − 2·l·d·cos(ψ0 + θ))      cylinder pin-to-pin length [m]
    x(θ) = L(θ) − L(0)                           stroke [m]
    r(θ) = l·d·sin(ψ0 + θ) / L(θ)                moment arm = dx/dθ [m]

so that the rod speed is ẋ = r(θ)·θ̇ and a cylinder force F gives the torque r(θ)·F.
"""

from __future__ import annotations

import math

from barrel_ros.core.rig.params import Linkage


class LinkageGeometry:
    """Closed-form triangle geometry of one cylinder (drive and balancing are identical).

    Args:
        linkage: Lever length, base distance and ψ0.
    """

    def __init__(self, linkage: Linkage) -> None:
        self.lever = linkage.lever_length
        self.base = linkage.base_distance
        self.psi0 = linkage.psi0
        self.length_min = self.length(0.0)

    def length(self, theta: float) -> float:
        """Cylinder pin-to-pin length L(θ) [m] at barrel angle ``theta`` [rad]."""
        lv, d = self.lever, self.base
        return math.sqrt(lv * lv + d * d - 2.0 * lv * d * math.cos(self.psi0 + theta))

    def stroke_at(self, theta: float) -> float:
        """Rod stroke x(θ) = L(θ) − L(0) [m]."""
        return self.length(theta) - self.length_min

    def moment_arm(self, theta: float) -> float:
        """Moment arm r(θ) = dx/dθ [m/rad] (the paper's a = l·sin β)."""
        return self.lever * self.base * math.sin(self.psi0 + theta) / self.length(theta)

    def angle_at(self, stroke: float) -> float:
        """Barrel angle θ [rad] at rod stroke ``stroke`` [m] (inverse of :meth:`stroke_at`)."""
        lv, d = self.lever, self.base
        length = stroke + self.length_min
        cos_psi = (lv * lv + d * d - length * length) / (2.0 * lv * d)
        return math.acos(max(-1.0, min(1.0, cos_psi))) - self.psi0
