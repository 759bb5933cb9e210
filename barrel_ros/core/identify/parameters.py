"""Which rig parameters identification can fit, and how they are scaled for the optimiser.

A fitted parameter is named by its dotted key in the rig file (``load.inertia``); its unit,
valid range and description come from the field's :func:`~barrel_ros.core.config.spec`, so the
bounds of the fit are the parameter's own valid range. Two more unknowns are not rig
parameters but are fitted with them whenever pressures are compared: the offset of each
pressure sensor (the emulator draws one per run within ±``sensors.pressure_offset``·FS; a real
sensor has its own), reported but not written into the rig file.

The optimiser sees each parameter as z = value / scale (scale: the starting value, or a
tenth of the range's width for a starting value of zero), so every unknown is of order 1.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from barrel_ros.core.config import ParamInfo, param_info, parse_yaml
from barrel_ros.core.errors import ParameterError
from barrel_ros.core.rig.__main__ import rig_yaml_text
from barrel_ros.core.rig.params import RigParameters, rig_parameters_from_mapping

#: The default set: what one excitation bag determines (see the README's identification
#: section). Trunnion friction is left out: it is nearly collinear with the cylinder's
#: friction (they differ only by the moment arm's small variation over the range).
DEFAULT_KEYS: tuple[str, ...] = (
    'load.inertia',
    'cylinder.viscous_friction',
    'cylinder.friction_preload',
    'cylinder.internal_leakage',
    'valve.rated_flow',
    'valve.null_leakage',
    'oil.air_fraction',
    'supply.relief_crack',
)

#: Every rig parameter the re-simulation depends on smoothly and that may be chosen.
FITTABLE_KEYS: tuple[str, ...] = (
    *DEFAULT_KEYS,
    'load.trunnion_viscous',
    'load.trunnion_coulomb',
    'load.cg_offset',
    'cylinder.friction_pressure',
    'cylinder.breakaway_ratio',
    'cylinder.stribeck_velocity',
    'cylinder.dead_volume_cap',
    'cylinder.dead_volume_rod',
    'oil.bulk_modulus',
    'hose.wall_modulus',
    'valve.natural_frequency',
    'valve.damping',
    'supply.relief_gain',
    'supply.pump_speed',
    'supply.tank_pressure',
)

#: Names of the sensor offsets fitted next to the rig parameters.
OFFSET_KEYS: tuple[str, str] = ('pressure_offset_a', 'pressure_offset_b')
#: Scale of an offset unknown [Pa].
OFFSET_SCALE = 1e4


@dataclasses.dataclass(frozen=True)
class FitParameter:
    """One unknown of the fit.

    Attributes:
        key: Dotted rig-file key (``load.inertia``), or an offset name from :data:`OFFSET_KEYS`.
        unit: SI unit.
        start: Starting value (from the rig file) [unit].
        scale: Scale: the optimiser's unknown is value / scale [unit].
        low: Lower bound [unit].
        high: Upper bound [unit].
        description: What it is.
        in_rig_file: Whether it is a rig parameter (written to the fitted rig file).
    """

    key: str
    unit: str
    start: float
    scale: float
    low: float
    high: float
    description: str
    in_rig_file: bool = True


def _info(key: str) -> ParamInfo:
    section, _, name = key.partition('.')
    field = {f.name: f for f in dataclasses.fields(RigParameters)}.get(section)
    if field is None or not name:
        raise KeyError(key)
    cls = type(getattr(RigParameters(), section))
    return param_info(cls, name)


def value_of(params: RigParameters, key: str) -> float:
    """The value [SI] of dotted key ``key`` in ``params``."""
    section, _, name = key.partition('.')
    return float(getattr(getattr(params, section), name))


def with_values(params: RigParameters, values: Mapping[str, float]) -> RigParameters:
    """``params`` with the dotted keys of ``values`` replaced (no validation: see the fit)."""
    by_section: dict[str, dict[str, float]] = {}
    for key, value in values.items():
        section, _, name = key.partition('.')
        by_section.setdefault(section, {})[name] = value
    changes = {section: dataclasses.replace(getattr(params, section), **fields)
               for section, fields in by_section.items()}
    return dataclasses.replace(params, **changes)


def _upper(params: RigParameters, key: str, high: float) -> float:
    """Cross-field limits the fit must respect (the relief below the port reliefs)."""
    if key == 'supply.relief_crack':
        return min(high, 0.999 * params.supply.port_relief_crack)
    return high


def fit_parameters(params: RigParameters, keys: Sequence[str], *,
                   offsets: bool = True) -> tuple[FitParameter, ...]:
    """The unknowns of a fit of ``keys`` starting from ``params``.

    Args:
        params: Starting rig parameters (the rig file given to ``identify``).
        keys: Dotted keys to fit, each one of :data:`FITTABLE_KEYS`.
        offsets: Fit the two pressure sensor offsets too.

    Raises:
        ParameterError: On a key that is not a fittable rig parameter (naming the known ones),
            or a key given twice.
    """
    out: list[FitParameter] = []
    seen: set[str] = set()
    for key in keys:
        if key not in FITTABLE_KEYS:
            msg = (f'cannot be identified from a bag (the re-simulation does not depend on it '
                   f'smoothly, or it is not a rig parameter); fittable: {", ".join(FITTABLE_KEYS)}')
            raise ParameterError(key, msg)
        if key in seen:
            raise ParameterError(key, 'given twice')
        seen.add(key)
        info = _info(key)
        start = value_of(params, key)
        scale = abs(start) if start != 0.0 else 0.1 * (info.high - info.low)
        out.append(FitParameter(key, info.unit, start, scale, info.low,
                                _upper(params, key, info.high), info.description))
    if offsets:
        bound = params.sensors.pressure_offset * params.sensors.pressure_range
        limit = max(4.0 * bound, 1e5)
        out.extend(FitParameter(name, 'Pa', 0.0, OFFSET_SCALE, -limit, limit,
                                f'Offset of the port {name[-1].upper()} pressure sensor',
                                in_rig_file=False) for name in OFFSET_KEYS)
    return tuple(out)


def perturbed(params: RigParameters, keys: Sequence[str], fraction: float,
              rng: np.random.Generator) -> RigParameters:
    """``params`` with each of ``keys`` scaled by 1 ± ``fraction`` (sign drawn from ``rng``).

    For acceptance runs: a rig whose true values are off the rig file's by ``fraction``.

    Raises:
        ParameterError: If a perturbed value leaves its valid range or breaks a cross-field
            check (the result is validated as a rig file is).
    """
    signs = rng.choice(np.array([-1.0, 1.0]), size=len(keys))
    values = {key: value_of(params, key) * (1.0 + float(s) * fraction)
              for key, s in zip(keys, signs, strict=True)}
    changed = with_values(params, values)
    return rig_parameters_from_mapping(parse_yaml(rig_yaml_text(changed)))
