"""Parameters: one ROS parameter per spec'd core field, with its descriptor, checked.

:func:`declare_section` declares one ROS parameter per field of a spec'd core dataclass
(:func:`barrel_ros.core.config.spec`) with a ``ParameterDescriptor`` carrying the description,
SI unit and range, so ``ros2 param describe`` shows them and rclpy rejects out-of-range values.
A value out of range or of the wrong type in a ``--params-file`` or a ``-p`` raises at
declaration; it is turned into a :class:`~barrel_ros.nodes.runtime.exits.StartupError` naming
the key and the range, and the node exits with ``EXIT_CONFIG`` before it publishes anything.
:func:`check_overrides` refuses a key no node of the suite declares (a typo).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Collection, Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from barrel_ros.core.config import iter_params, param_info
from barrel_ros.nodes.runtime.exits import StartupError


def _override_text(node: Node, name: str) -> str:
    """What a parameter file or ``-p`` gave for ``name``: its type and value, for messages."""
    override = node._parameter_overrides.get(name)
    if override is None:
        return 'no value'
    kind = override.type_.name.lower().replace('_', ' ')
    return f'{kind} {override.value!r}'


def _suite_keys() -> frozenset[str]:
    """Every parameter key of the suite: the installed ``config/suite.yaml``, flattened."""
    from ament_index_python.packages import (  # noqa: PLC0415
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        path = Path(get_package_share_directory('barrel_ros')) / 'config' / 'suite.yaml'
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except (PackageNotFoundError, OSError, yaml.YAMLError):
        return frozenset()

    def flat(mapping: dict[str, Any], prefix: str = '') -> Iterator[str]:
        for key, value in mapping.items():
            if isinstance(value, dict):
                yield from flat(value, f'{prefix}{key}.')
            else:
                yield f'{prefix}{key}'

    keys: set[str] = set()
    for section in data.values():
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            keys.update(flat(section['ros__parameters']))
    return frozenset(keys)


#: Keys rclpy or barrel_launch set for every node, beyond config/suite.yaml.
_RUNTIME_KEYS = frozenset({'use_sim_time', 'bag', 'start_type_description_service'})


def check_overrides(node: Node) -> None:
    """Refuse a parameter given to this node that no node of the suite knows (a typo).

    A key this node did not declare may belong to another node (``/**`` keys reach every
    node); one that no node of the suite declares (config/suite.yaml lists them all) is an
    error naming it and the closest known key.

    Raises:
        StartupError: Naming the unknown key.
    """
    declared = set(node._parameters)
    unknown = sorted(k for k in node._parameter_overrides
                     if k not in declared)
    if not unknown:
        return
    known = _suite_keys() | _RUNTIME_KEYS | declared
    for key in unknown:
        if key not in known:
            close = difflib.get_close_matches(key, sorted(known), n=1)
            hint = f' (did you mean {close[0]!r}?)' if close else ''
            msg = (f'{node.get_name()}: unknown parameter {key!r}{hint}: no node of barrel_ros '
                   'declares it; fix the key in the params file or on the command line '
                   '(config/suite.yaml lists every parameter)')
            raise StartupError(msg)


def _range_text(low: float, high: float, unit: str) -> str:
    return f'[{low:g}, {high:g}] {unit}'


def declare_number(node: Node, name: str, default: float | int, unit: str,
                   valid: tuple[float, float], description: str, *,
                   integer: bool = False, read_only: bool = True) -> Any:
    """Declare one numeric parameter with a descriptor (description, unit, range) and read it.

    Args:
        node: The node.
        name: Parameter name (dots for sections, ``ptp.target``).
        default: Default value (SI ``unit``).
        unit: SI unit, appended to the description.
        valid: Inclusive range.
        description: One line.
        integer: Integer parameter (``IntegerRange``) instead of double.
        read_only: Refuse changes after start-up (the core objects are built once).

    Returns:
        The value (int or float).

    Raises:
        StartupError: If the value given (params file or command line) is out of range or of
            the wrong type, naming the key, the range and the unit.
    """
    low, high = valid
    desc = ParameterDescriptor(description=f'{description} [{unit}], range '
                                           f'{_range_text(low, high, unit)}',
                               read_only=read_only)
    if integer:
        desc.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        value: Any = int(default)
    else:
        desc.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                        to_value=float(high), step=0.0)]
        value = float(default)
    try:
        param = node.declare_parameter(name, value, desc)
    except InvalidParameterValueException as err:
        msg = (f'{node.get_name()}: parameter {name!r} is out of range: allowed '
               f'{_range_text(low, high, unit)} ({description}); fix it in the params file or '
               f'on the command line ({err})')
        raise StartupError(msg) from err
    except InvalidParameterTypeException as err:
        given = _override_text(node, name)
        kind = 'an integer' if integer else (
            'a floating-point number (write 6.0, not 6)' if given.startswith('integer')
            else 'a floating-point number')
        msg = f'{node.get_name()}: parameter {name!r} must be {kind} in {unit}, got {given}'
        raise StartupError(msg) from err
    got = param.value
    if not integer and not math.isfinite(got):
        msg = f'{node.get_name()}: parameter {name!r} must be finite, got {got}'
        raise StartupError(msg)
    return got


def declare_vector(node: Node, name: str, default: Sequence[float], unit: str,
                   valid: tuple[float, float], description: str) -> tuple[float, ...]:
    """Declare a double-array parameter; every element must lie in ``valid``.

    Raises:
        StartupError: If an element is out of range or not a number.
    """
    low, high = valid
    desc = ParameterDescriptor(
        description=f'{description} [{unit}] per element, range {_range_text(low, high, unit)}',
        read_only=True)
    try:
        param = node.declare_parameter(name, [float(v) for v in default], desc)
    except (InvalidParameterValueException, InvalidParameterTypeException) as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a list of numbers in {unit} ({err})'
        raise StartupError(msg) from err
    values = tuple(float(v) for v in param.value)
    for i, v in enumerate(values):
        if not (math.isfinite(v) and low <= v <= high):
            msg = (f'{node.get_name()}: parameter {name}[{i}] = {v:g} is out of range: allowed '
                   f'{_range_text(low, high, unit)} ({description})')
            raise StartupError(msg)
    return values


def declare_string(node: Node, name: str, default: str, description: str, *,
                   choices: Sequence[str] | None = None, read_only: bool = True) -> str:
    """Declare a string parameter (optionally one of ``choices``) and read it.

    Raises:
        StartupError: If the value is not a string or not one of ``choices``.
    """
    extra = f'one of {list(choices)}' if choices else ''
    desc = ParameterDescriptor(description=description, additional_constraints=extra,
                               read_only=read_only)
    try:
        value = node.declare_parameter(name, default, desc).value
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a string ({err})'
        raise StartupError(msg) from err
    if choices is not None and value not in choices:
        msg = (f'{node.get_name()}: parameter {name!r} is {value!r}; allowed values: '
               f'{list(choices)}')
        raise StartupError(msg)
    return str(value)


def declare_bool(node: Node, name: str, default: bool, description: str) -> bool:
    """Declare a boolean parameter and read it.

    Raises:
        StartupError: If the value is not a boolean.
    """
    desc = ParameterDescriptor(description=description, read_only=True)
    try:
        return bool(node.declare_parameter(name, default, desc).value)
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be true or false ({err})'
        raise StartupError(msg) from err


def declare_string_list(node: Node, name: str, default: Sequence[str],
                        description: str) -> list[str]:
    """Declare a string-array parameter and read it (an empty list is allowed).

    The parameter always has a value, also an empty default: rclpy 7.1 can declare an empty
    string array only as a bare type (``Parameter.Type.STRING_ARRAY``), which leaves it unset,
    and a parameter without a value makes rclpy answer every get request that names it (``ros2
    param dump``, ``ros2 param get``) with nothing. An unset one is given ``[]`` through the
    same path as a declaration (descriptor applied, type checked).

    Raises:
        StartupError: If the value is not a list of strings.
    """
    desc = ParameterDescriptor(description=description, read_only=True)
    try:
        param = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, desc) if not default \
            else node.declare_parameter(name, list(default), desc)
    except InvalidParameterTypeException as err:
        msg = f'{node.get_name()}: parameter {name!r} must be a list of strings ({err})'
        raise StartupError(msg) from err
    if param.type_ == Parameter.Type.NOT_SET or param.value is None:
        node._set_parameters_atomically_common(  # rclpy has no public way (docstring)
            [Parameter(name, Parameter.Type.STRING_ARRAY, [])], {name: desc})
        return []
    return [str(v) for v in param.value]


def declare_section(node: Node, cls: type, prefix: str = '', *,
                    writable: Collection[str] = ()) -> dict[str, Any]:
    """Declare every spec'd field of the core dataclass ``cls`` as ``<prefix>.<field>``.

    Args:
        node: The node.
        cls: The spec'd core dataclass.
        prefix: Section name ('' = none).
        writable: Fields that stay writable after start-up (live tuning: the node checks and
            applies a change itself, :mod:`barrel_ros.core.control.tuning`); the rest are
            read-only.

    Returns:
        ``{field: value}`` in SI units (tuples for vector fields), ready for
        :func:`barrel_ros.core.config.build_section`.

    Raises:
        StartupError: On any out-of-range or mistyped value, naming the key and range.
    """
    out: dict[str, Any] = {}
    for name, info, default in iter_params(cls):
        key = f'{prefix}.{name}' if prefix else name
        if isinstance(default, tuple):
            out[name] = declare_vector(node, key, default, info.unit, (info.low, info.high),
                                       info.description)
        else:
            live = name in writable
            out[name] = declare_number(node, key, default, info.unit, (info.low, info.high),
                                       info.description + (LIVE_NOTE if live else ''),
                                       integer=info.integer, read_only=not live)
    return out


#: Appended to the description of a writable parameter.
LIVE_NOTE = '; writable during a run (ros2 param set), applied from the next sample'


def declare_live(node: Node, prefix: str, values: Any, names: Sequence[str],
                 source: str) -> None:
    """Declare the writable fields ``names`` of the core dataclass instance ``values``.

    Their start-up value is ``values``' (the preset's gains): a value given for one of them in a
    parameter file or with ``-p`` is refused, so a run's gains at sample 0 are always those of
    its recorded preset, and every later change is a recorded live change.

    Args:
        node: The node.
        prefix: Section name (``smc``, ``pivf``, ``observer``).
        values: The dataclass instance holding the start-up values.
        names: Its writable fields.
        source: Where the start-up values come from, for the messages (``preset tuned``).

    Raises:
        StartupError: If a start-up value is given for one of them.
    """
    for name in names:
        key = f'{prefix}.{name}'
        if key in node._parameter_overrides:
            msg = (f'{node.get_name()}: parameter {key!r} comes from the {source} at start-up '
                   'and cannot be given in a params file or with -p; change the preset (a '
                   'preset YAML file), or set it during the run with ros2 param set')
            raise StartupError(msg)
        info = param_info(type(values), name)
        declare_number(node, key, getattr(values, name), info.unit, (info.low, info.high),
                       f'{info.description} (start-up value: the {source})' + LIVE_NOTE,
                       read_only=False)


#: Time modes.
MODES = ('realtime', 'lockstep')



@dataclasses.dataclass(frozen=True)
class Common:
    """The run-level parameters every node of a run shares (the ``/**`` section).

    Attributes:
        mode: ``realtime`` or ``lockstep``.
        seed: Sensor noise seed.
        rig_params_path: Rig parameter YAML ('' = built-in defaults).
        rig: The loaded, validated rig parameters.
        sample_period: Ts [s].
        atmospheric: Atmospheric pressure [Pa] (absolute ⇄ gauge).
        trajectory: Trajectory kind.
        controller: ``smc`` or ``pivf``.
        preset: Controller preset name or YAML path.
        duration: Run length [s] (0 = the trajectory's own).
        run_id: This run's identity ('' = none); a run configuration with another is refused.
    """

    mode: str
    seed: int
    rig_params_path: str
    rig: Any
    sample_period: float
    atmospheric: float
    trajectory: str
    controller: str
    preset: str
    duration: float
    run_id: str = ''


def declare_mode(node: Node) -> str:
    """Declare and read the run's time mode (``realtime`` or ``lockstep``), one key for all."""
    return declare_string(node, 'mode', 'realtime',
                          'Time mode: realtime (2 ms wall clock) or lockstep (the plant steps '
                          'only after each command; sim time on /clock)', choices=MODES)


def declare_common(node: Node) -> Common:
    """Declare and read the shared run parameters and load the rig parameters.

    Raises:
        StartupError: On a bad value, naming the key.
        BarrelError: If the rig parameter file is invalid (the core names the key).
    """
    from barrel_ros.core.control.presets import CONTROLLERS  # noqa: PLC0415
    from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS  # noqa: PLC0415
    from barrel_ros.core.rig.params import load_rig_parameters  # noqa: PLC0415

    mode = declare_mode(node)
    seed = declare_number(node, 'seed', 0, '1', (0, 2**31 - 1), 'Sensor noise seed',
                          integer=True)
    path = declare_string(node, 'rig_params', '',
                          "Rig parameter YAML file ('' = the built-in defaults)")
    trajectory = declare_string(node, 'trajectory', 'ptp', 'Trajectory kind',
                                choices=sorted(TRAJECTORY_KINDS))
    controller = declare_string(node, 'controller', 'smc', 'Controller', choices=CONTROLLERS)
    preset = declare_string(node, 'preset', 'tuned',
                            'Controller preset: a shipped name (tuned, paper) or a YAML path')
    duration = declare_number(node, 'duration', 0.0, 's', (0.0, 86400.0),
                              "Run length (0 = the trajectory's own duration)")
    run_id = declare_run_id(node)
    rig = load_rig_parameters(path or None)
    return Common(run_id=run_id, mode=mode, seed=int(seed), rig_params_path=path, rig=rig,
                  sample_period=rig.sensors.sample_period, atmospheric=rig.oil.atmospheric,
                  trajectory=trajectory, controller=controller, preset=preset,
                  duration=float(duration))


def declare_run_id(node: Node) -> str:
    """Declare and read ``run_id`` (set by barrel_launch; '' = no check)."""
    return declare_string(node, 'run_id', '',
                          "This run's identity (barrel_launch sets it): a run configuration "
                          "with another run_id on the domain stops the node ('' = no check)")


def stage_live_change(node: Node, tuning: Any, params: Sequence[Parameter], done: int,
                      ended: str = '') -> SetParametersResult:
    """A set-parameters callback's answer (``ros2 param set``): check the change, stage it.

    rclpy has refused read-only and out-of-range values already; ``tuning`` (a core
    :class:`~barrel_ros.core.control.tuning.LiveTuning`) checks the rest and stages the change,
    which the node applies from the sample after ``done``, never within one. Once the run's
    last sample was handled (``ended``: what the node says of the run's end) no sample is left
    to apply it to, and the change is refused rather than accepted and never applied.
    """
    changes = {p.name: p.value for p in params}
    reason = (f'{ended}: no sample is left to apply the change to' if ended
              else str(tuning.stage(changes)))
    if reason:
        node.get_logger().warning(f'parameter change {changes}: {reason}')
        return SetParametersResult(successful=False, reason=reason)
    note = f'applies from the sample after {done}'
    node.get_logger().info(f'parameter change {changes} accepted: {note}')
    return SetParametersResult(successful=True, reason=note)
