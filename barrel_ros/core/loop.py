"""The closed loop in one process: plant, observer, controller and trajectory, sample by sample.

This is the same data flow the ROS 2 suite runs across processes, in the same order, so a
lockstep ROS run and an offline run of the same configuration and seed agree:

1. the plant delivers measurement k (encoder, port pressures) stamped ``k·Ts``;
2. the trajectory samples the reference at ``t_k`` (it was built, at k = 0, to blend in from
   the first encoder angle);
3. the stream guard checks measurement k (:mod:`barrel_ros.core.control.safety`: plausible for
   this rig, in sequence); the observer updates with it (initialised from it at k = 0 and after
   a break; an invalid sample gets a NaN estimate and is never integrated);
4. the command gate decides whether sample k may be controlled; if so the controller computes
   command k from reference k, estimate k and the pressures, and the soft angle limits apply;
   otherwise command k is 0 V (and the integrators are zeroed);
5. the plant holds command k (after its I/O delay) and advances to sample k+1.

Steps 3 and 4 are the observer's and the controller node's safety rules, the same code, so a
run that trips them offline trips them in the nodes too.

The observer runs whichever controller is active, so PIVF runs record estimates too.

**Live changes** (``changes``, as recorded in a bag by the nodes: :mod:`barrel_ros.core.control.
tuning`) apply at their sample index exactly as the nodes applied them: the observer's before it
estimates sample k, the controller's before it computes command k; each is checked by the same
rules as a ``ros2 param set`` (a change the nodes would refuse is an error naming it).
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from barrel_ros import __version__
from barrel_ros.core.control.nominal import NominalPlant
from barrel_ros.core.control.observer import Estimate, ExtendedStateObserver
from barrel_ros.core.control.pivf import PivfController
from barrel_ros.core.control.presets import ControllerPreset, load_preset
from barrel_ros.core.control.safety import (
    CommandGate,
    Gate,
    GuardParams,
    SampleLimits,
    StreamGuard,
    Verdict,
    soft_limit,
)
from barrel_ros.core.control.smc import ControlOutput, SlidingModeController
from barrel_ros.core.control.trajectory import (
    Reference,
    Trajectory,
    ValveLimit,
    make_trajectory,
)
from barrel_ros.core.control.tuning import (
    DesignBounds,
    TuningChange,
    controller_tuning,
    observer_tuning,
)
from barrel_ros.core.errors import ParameterError
from barrel_ros.core.rig.params import RigParameters, load_rig_parameters
from barrel_ros.core.rig.plant import Measurement, RigEmulator, Truth

FloatArray = npt.NDArray[np.float64]
CONTROLLERS = ('smc', 'pivf')


def nominal_plant(params: RigParameters) -> NominalPlant:
    """The controller designer's nominal model of the rig described by ``params``.

    Geometry, areas, inertia, valve gain, volumes, sensor resolution and noise are taken as
    they are; the effective bulk modulus is the oil-with-air modulus at a mid pressure (3 MPa)
    in series with the hose wall, and the supply is the relief's cracking pressure.
    """
    oil = params.oil
    p_mid = 3e6
    pa = oil.atmospheric
    n = oil.air_polytropic
    pabs = p_mid + pa
    liquid = oil.bulk_modulus * (1.0 + oil.air_fraction * (pa / pabs) ** (1.0 / n)) / (
        1.0 + oil.air_fraction * oil.bulk_modulus * pa ** (1.0 / n)
        / (n * pabs ** ((n + 1.0) / n)))
    beta = 1.0 / (1.0 / liquid + 1.0 / params.hose.wall_modulus)
    hose = params.hose
    return NominalPlant(
        inertia=params.load.inertia, cap_area=params.cylinder.cap_area,
        rod_area=params.cylinder.rod_area, stroke=params.cylinder.stroke,
        lever_length=params.linkage.lever_length, base_distance=params.linkage.base_distance,
        psi0=params.linkage.psi0, bulk_modulus=beta,
        hose_volume=math.pi / 4.0 * hose.diameter**2 * hose.length,
        dead_volume=params.cylinder.dead_volume_cap, port_volume=params.cylinder.port_volume,
        leakage_coefficient=params.cylinder.internal_leakage,
        valve_flow_gain=params.valve.rated_flow / math.sqrt(0.5 * params.valve.rated_drop)
        / params.valve.input_limit,
        supply_pressure=params.supply.relief_crack,
        return_pressure=params.supply.tank_pressure,
        encoder_quantum=2.0 * math.pi / (1 << params.sensors.encoder_bits),
        pressure_noise_sd=params.sensors.pressure_noise * params.sensors.pressure_range,
        sample_period=params.sensors.sample_period,
    )


def valve_limit(params: RigParameters) -> ValveLimit:
    """The full-valve speeds of the rig described by ``params`` (for the trajectory check).

    The nominal model (:func:`nominal_plant`) at ±``valve.input_limit`` against the friction
    that resists every move: the seals of both cylinders (the drive and the identical balancing
    cylinder: preload plus ``friction_pressure`` × Ps each, the chamber pressures of a full-valve
    move summing to about Ps; ``viscous_friction`` each) and the trunnion's Coulomb torque and
    viscous friction reflected to the rod at the mid-range moment arm. The balancing residual
    (±105 N·m, helping one direction and hindering the other) is left out. With the defaults
    this gives 20.4°/s descending at 36°, what the emulator's open loop reaches at −10 V there
    (20.4°/s; the zero-load model alone says 29.3°/s).
    """
    plant = nominal_plant(params)
    cyl, load = params.cylinder, params.load
    arm = plant.moment_arm(0.5 * params.linkage.angle_max)
    coulomb = (2.0 * (cyl.friction_preload + cyl.friction_pressure * plant.supply_pressure)
               + load.trunnion_coulomb / arm)
    viscous = 2.0 * cyl.viscous_friction + load.trunnion_viscous / arm**2
    return ValveLimit(plant, params.valve.input_limit, coulomb, viscous)


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """What a run is: it is recorded into every bag (``/barrel/run_config``) as JSON.

    Attributes:
        trajectory: ``ptp``, ``sine``, ``multisine`` or ``excitation``.
        controller: ``smc`` or ``pivf``.
        preset: Controller preset name (``tuned``, ``paper``) or a YAML path.
        seed: Sensor noise seed.
        trajectory_params: Overrides of the trajectory's parameters (YAML-style mapping).
        rig_params: Rig parameter YAML path (``None``: the built-in defaults).
        duration: Run length [s] (``None``: the trajectory's own duration).
        run_id: The run's identity, set by the launcher ('' = none): nodes refuse a run
            configuration with another one (two runs on one domain).
    """

    trajectory: str = 'ptp'
    controller: str = 'smc'
    preset: str = 'tuned'
    seed: int = 0
    trajectory_params: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    rig_params: str | None = None
    duration: float | None = None
    run_id: str = ''

    def validate(self) -> None:
        """Reject unknown controllers and non-positive durations, naming the key."""
        if self.controller not in CONTROLLERS:
            msg = f'unknown controller {self.controller!r}; use one of {list(CONTROLLERS)}'
            raise ParameterError('controller', msg)
        if self.duration is not None and not (math.isfinite(self.duration)
                                              and self.duration > 0.0):
            raise ParameterError('duration', f'must be a positive number of seconds, got '
                                             f'{self.duration!r}')

    def samples(self, sample_period: float) -> int:
        """The run's length in samples: ``round(duration / sample_period)``.

        The duration is :attr:`duration`, or the trajectory's own when it is ``None`` (the plant
        node and the offline loop count a run's samples this way).

        Args:
            sample_period: Ts [s].

        Raises:
            ParameterError: If the configuration is invalid (:meth:`validate`).
            TrajectoryError: If the trajectory's parameters are (from the core's check).
        """
        self.validate()
        if self.duration is not None:
            return round(self.duration / sample_period)
        nominal = make_trajectory(self.trajectory, self.trajectory_params, check=False)
        return round(nominal.duration / sample_period)

    def to_json(self) -> str:
        """JSON text of the configuration plus the package version."""
        data = dataclasses.asdict(self)
        data['trajectory_params'] = dict(self.trajectory_params)
        data['barrel_ros_version'] = __version__
        if not self.run_id:
            del data['run_id']  # offline runs: the recorded text stays what it was
        return json.dumps(data, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RunConfig:
        """Parse what :meth:`to_json` wrote (unknown keys are ignored).

        Raises:
            ValueError: If the text is not a JSON object (also for nesting too deep to parse).
        """
        try:
            data = json.loads(text)
        except RecursionError as err:
            raise ValueError('the run configuration is nested too deeply to be one') from err
        if not isinstance(data, dict):
            msg = f'the run configuration is a JSON {type(data).__name__}, not an object'
            raise ValueError(msg)
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


@dataclasses.dataclass(frozen=True)
class SampleRecord:
    """Everything that happened at one sample.

    Attributes:
        measurement: What the rig delivered.
        truth: The emulator's ground truth.
        reference: The desired motion.
        estimate: The observer's output.
        control: The controller's output (its ``u`` went to the plant).
        error_integral: The controller's integral of the error [rad·s].
        tuning: The live changes applied from this sample on (controller's, observer's).
    """

    measurement: Measurement
    truth: Truth
    reference: Reference
    estimate: Estimate
    control: ControlOutput
    error_integral: float
    tuning: tuple[TuningChange, ...] = ()


class ClosedLoop:
    """Plant, observer, controller and trajectory wired together for one run.

    Args:
        config: The run.
        rig_params: Rig parameters (default: loaded from ``config.rig_params``).
        guard: The safety parameters (default: as the nodes' ``safety.*`` defaults).
        changes: Live changes to apply at their sample (see the module docstring).
    """

    def __init__(self, config: RunConfig, *, rig_params: RigParameters | None = None,
                 guard: GuardParams | None = None,
                 changes: Sequence[TuningChange] = ()) -> None:
        config.validate()
        self.config = config
        self.rig_params = rig_params or load_rig_parameters(config.rig_params)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            self.preset: ControllerPreset = load_preset(config.preset,
                                                        plant=nominal_plant(self.rig_params))
        self.warnings = [str(w.message) for w in caught]
        self.rig = RigEmulator(self.rig_params, seed=config.seed)
        self.observer: ExtendedStateObserver = self.preset.make_observer()
        self.controller: SlidingModeController | PivfController = (
            self.preset.make_smc() if config.controller == 'smc' else self.preset.make_pivf())
        start = make_trajectory(config.trajectory, config.trajectory_params)
        self._first = self.rig.reset(start.initial_angle)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            self.trajectory: Trajectory = make_trajectory(
                config.trajectory, config.trajectory_params, initial_angle=self._first.angle,
                valve=valve_limit(self.rig_params))
        for w in caught:  # recorded, and passed on to the caller
            self.warnings.append(str(w.message))
            warnings.warn(w.message, w.category, stacklevel=2)
        duration = config.duration if config.duration is not None else self.trajectory.duration
        self.samples = round(duration / self.rig.sample_period)
        self.guard = guard or GuardParams()
        limits = SampleLimits.for_rig(self.rig_params, self.guard)
        ts = self.rig.sample_period
        #: The observer's stream guard and the controller's command gate (as in the nodes).
        self.observer_guard = StreamGuard(self.guard.stale_periods, ts, limits)
        self.gate = CommandGate(StreamGuard(self.guard.stale_periods, ts, limits),
                                self.guard.recovery_samples)
        bounds = DesignBounds.for_preset(self.preset, self.rig_params.linkage.angle_max)
        self.controller_tuning = controller_tuning(config.controller, self.preset.smc,
                                                   self.preset.pivf, self.guard, bounds)
        self.observer_tuning = observer_tuning(self.preset.observer, bounds)
        self._changes: dict[int, list[TuningChange]] = {}
        for change in changes:
            self._changes.setdefault(change.index, []).append(change)

    def _apply(self, k: int) -> tuple[TuningChange, ...]:
        """Stage and apply the changes of sample ``k`` (observer's and controller's)."""
        applied = []
        for tuning in (self.observer_tuning, self.controller_tuning):
            values = {key: v for c in self._changes[k] for key, v in c.values.items()
                      if key in tuning.keys}
            if not values:
                continue
            reason = tuning.stage(values)
            if reason:
                raise ParameterError(next(iter(values)), f'change at sample {k}: {reason}')
            change = tuning.take(k)
            assert change is not None
            applied.append(change)
        unknown = {key for c in self._changes[k] for key in c.values} - {
            key for c in applied for key in c.values}
        if unknown:
            msg = (f'change at sample {k}: {sorted(unknown)} cannot change during a '
                   f'{self.config.controller} run')
            raise ParameterError(sorted(unknown)[0], msg)
        self.observer.retune(self.observer_tuning.section('observer'))
        law = 'smc' if isinstance(self.controller, SlidingModeController) else 'pivf'
        self.controller.retune(self.controller_tuning.section(law))
        self.guard = self.controller_tuning.section('safety')
        return tuple(applied)

    def records(self) -> Iterator[SampleRecord]:
        """Run the loop, yielding one :class:`SampleRecord` per sample."""
        m = self._first
        ts = self.rig.sample_period
        for k in range(self.samples):
            applied = self._apply(k) if k in self._changes else ()
            g = self.guard
            ref = self.trajectory.sample(k * ts)
            est = self._estimate(k, k * ts, m)
            if self.gate.sample(k, k * ts, m.angle, m.pressure_a, m.pressure_b, est.position,
                                est.velocity, est.acceleration, est.disturbance):
                if self.gate.event == Gate.RECOVERED:
                    self.controller.reset()
                if isinstance(self.controller, SlidingModeController):
                    out = self.controller.update(ref, est, m.pressure_a, m.pressure_b)
                else:
                    out = self.controller.update(ref, m.angle)
                u, limited = soft_limit(out.u, m.angle, g.soft_min_angle, g.soft_max_angle)
                if limited:
                    out = ControlOutput(u, out.s, False, out.unsaturated)
            else:
                if self.gate.event == Gate.FAULT:
                    self.controller.reset()
                out = ControlOutput(0.0, math.nan, False, 0.0)
            yield SampleRecord(m, self.rig.truth(), ref, est, out, self.controller.integral,
                               applied)
            m = self.rig.step(out.u)

    def _estimate(self, k: int, t: float, m: Measurement) -> Estimate:
        """The observer's step for measurement ``m`` (the observer node's rule)."""
        verdict = self.observer_guard.sample(k, t, m.angle, m.pressure_a, m.pressure_b)
        if verdict == Verdict.INVALID:
            self.observer.reset()
            nan = math.nan
            return Estimate(nan, nan, nan, nan, nan, False)
        if verdict == Verdict.RESTART:
            self.observer.reset()
        return self.observer.update(m.angle, m.pressure_a, m.pressure_b)


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A run as arrays, one row per sample (SI units).

    Attributes:
        time: Sample times [s].
        angle: Encoder angle [rad].
        true_angle: True angle [rad].
        reference: xd, ẋd, ẍd, x‴d columns.
        command: Valve command [V].
        sliding: Sliding variable (NaN for PIVF).
        pressure_a: Sensed port A pressure [Pa].
        pressure_b: Sensed port B pressure [Pa].
        estimate: ξ̂1, ξ̂2, ξ̂3, d̂ columns.
        true_velocity: True θ̇ [rad/s].
        true_disturbance: True d1 [rad/s²].
    """

    time: FloatArray
    angle: FloatArray
    true_angle: FloatArray
    reference: FloatArray
    command: FloatArray
    sliding: FloatArray
    pressure_a: FloatArray
    pressure_b: FloatArray
    estimate: FloatArray
    true_velocity: FloatArray
    true_disturbance: FloatArray

    @property
    def error(self) -> FloatArray:
        """Tracking error e = θ − θd [rad] (true angle; the encoder adds ±half a count)."""
        return self.true_angle - self.reference[:, 0]


def run_closed_loop(config: RunConfig, *,
                    sink: Callable[[SampleRecord], None] | None = None,
                    rig_params: RigParameters | None = None,
                    guard: GuardParams | None = None,
                    changes: Sequence[TuningChange] = ()) -> RunResult:
    """Run ``config`` as fast as possible; pass every sample to ``sink`` (e.g. a bag writer).

    ``changes``: live changes applied at their samples (see :class:`ClosedLoop`).
    """
    loop = ClosedLoop(config, rig_params=rig_params, guard=guard, changes=changes)
    rows = np.empty((loop.samples, 17))
    for i, r in enumerate(loop.records()):
        if sink is not None:
            sink(r)
        ref, est, m, t = r.reference, r.estimate, r.measurement, r.truth
        rows[i] = (m.time, m.angle, t.angle, ref.position, ref.velocity, ref.acceleration,
                   ref.jerk, r.control.u, r.control.s, m.pressure_a, m.pressure_b,
                   est.position, est.velocity, est.acceleration, est.disturbance, t.velocity,
                   t.disturbance)
    return RunResult(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3:7], rows[:, 7], rows[:, 8],
                     rows[:, 9], rows[:, 10], rows[:, 11:15], rows[:, 15], rows[:, 16])

