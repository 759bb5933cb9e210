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

**Two ways to take a run, one loop** (:meth:`ClosedLoop._loop`): :meth:`ClosedLoop.records`
yields a :class:`SampleRecord` per sample (a bag writer's input); :meth:`ClosedLoop.run`, what
:func:`run_closed_loop` calls, writes each sample's signals straight into one array and, without
a ``sink``, builds no record at all (the lean path of a campaign's runs: about half the cost of
a recorded run, ``docs/bench/campaign_throughput.json``). Both give the same numbers, bit for
bit (``test/core/test_loop.py``). A campaign worker calls :func:`warm_up` once.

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

from barrel_ros.core.control.design import nominal_plant, valve_limit
from barrel_ros.core.control.law import Controller, ControlOutput, ControlSample
from barrel_ros.core.control.observer import Estimate, ExtendedStateObserver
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
from barrel_ros.core.control.trajectory import (
    Reference,
    Trajectory,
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
from barrel_ros.core.run_config import RunConfig

FloatArray = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class SampleRecord:
    """Everything that happened at one sample.

    Attributes:
        measurement: What the rig delivered.
        truth: The emulator's ground truth.
        reference: The desired motion.
        estimate: The observer's output.
        control: The controller's output (its ``u`` went to the plant) and internals.
        tuning: The live changes applied from this sample on (controller's, observer's).
    """

    measurement: Measurement
    truth: Truth
    reference: Reference
    estimate: Estimate
    control: ControlOutput
    tuning: tuple[TuningChange, ...] = ()


class ClosedLoop:
    """Plant, observer, controller and trajectory wired together for one run.

    Args:
        config: The run.
        rig_params: The emulated rig's parameters (default: loaded from ``config.rig_params``).
        guard: The safety parameters (default: as the nodes' ``safety.*`` defaults).
        changes: Live changes to apply at their sample (see the module docstring).
        design_params: The rig parameters the suite is configured with, which the controller
            design (the preset's nominal model), the trajectory's valve check and the safety
            limits use (default: ``rig_params``, a rig known exactly). A Monte-Carlo campaign
            passes its nominal rig here and a drawn one as ``rig_params``: the controller is
            designed once, on the nominal rig, and meets a rig that differs from it, as a
            real rig differs from its parameter file.
    """

    def __init__(self, config: RunConfig, *, rig_params: RigParameters | None = None,
                 guard: GuardParams | None = None,
                 changes: Sequence[TuningChange] = (),
                 design_params: RigParameters | None = None) -> None:
        config.validate()
        self.config = config
        self.rig_params = rig_params or load_rig_parameters(config.rig_params)
        #: What the suite is configured with (the design, the valve check, the safety limits).
        self.design_params = design_params or self.rig_params
        design = self.design_params
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            self.preset: ControllerPreset = load_preset(config.preset,
                                                        plant=nominal_plant(design))
        self.warnings = [str(w.message) for w in caught]
        self.rig = RigEmulator(self.rig_params, seed=config.seed)
        self.observer: ExtendedStateObserver = self.preset.make_observer()
        self.controller: Controller = self.preset.make_controller(config.controller)
        self._first = self.rig.reset(nominal_start(config.trajectory,
                                                   config.trajectory_params))
        self.trajectory: Trajectory
        self.trajectory, caught_warnings = checked_trajectory(
            config.trajectory, config.trajectory_params, self._first.angle, design)
        for message, category in caught_warnings:  # recorded, and passed on to the caller
            self.warnings.append(message)
            warnings.warn(message, category, stacklevel=2)
        duration = config.duration if config.duration is not None else self.trajectory.duration
        self.samples = round(duration / self.rig.sample_period)
        self.guard = guard or GuardParams()
        limits = SampleLimits.for_rig(design, self.guard)
        ts = self.rig.sample_period
        #: The observer's stream guard and the controller's command gate (as in the nodes).
        self.observer_guard = StreamGuard(self.guard.stale_periods, ts, limits)
        self.gate = CommandGate(StreamGuard(self.guard.stale_periods, ts, limits),
                                self.guard.recovery_samples)
        bounds = DesignBounds.for_preset(self.preset, design.linkage.angle_max)
        self.controller_tuning = controller_tuning(config.controller, self.preset, self.guard,
                                                   bounds)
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
        self.controller.retune(self.controller_tuning.section(self.controller.name))
        self.guard = self.controller_tuning.section('safety')
        return tuple(applied)

    def records(self) -> Iterator[SampleRecord]:
        """Run the loop, yielding one :class:`SampleRecord` per sample."""
        return self._loop(None, records=True)

    def run(self, sink: Callable[[SampleRecord], None] | None = None) -> RunResult:
        """Run the loop to its end and return its signals; pass every sample to ``sink``.

        Without a ``sink`` no per-sample records are built (no :class:`SampleRecord`, no
        :class:`~barrel_ros.core.rig.plant.Truth`): the signals go straight into one
        preallocated array (the lean path a campaign's runs take). The numbers are the same
        either way, bit for bit: it is the same loop.
        """
        rows: FloatArray = np.empty((self.samples, len(_FIELDS)))
        for record in self._loop(rows, records=sink is not None):
            assert sink is not None
            sink(record)
        return RunResult(**dict(zip(_FIELDS, np.ascontiguousarray(rows.T), strict=True)))

    def _loop(self, rows: FloatArray | None, *, records: bool) -> Iterator[SampleRecord]:
        """The loop (see the module docstring), one implementation for both paths.

        Sample k's signals go into ``rows[k]`` (in the order of :class:`RunResult`'s fields)
        if ``rows`` is given; its :class:`SampleRecord` is yielded if ``records``.
        """
        rig = self.rig
        trajectory = self.trajectory
        controller = self.controller
        gate = self.gate
        changes = self._changes
        ts = rig.sample_period
        m = self._first
        for k in range(self.samples):
            applied = self._apply(k) if k in changes else ()
            g = self.guard
            t = k * ts
            ref = trajectory.sample(t)
            angle, pa, pb = m.angle, m.pressure_a, m.pressure_b
            est = self._estimate(k, t, angle, pa, pb)
            if gate.sample(k, t, angle, pa, pb, est.position, est.velocity, est.acceleration,
                           est.disturbance):
                if gate.event == Gate.RECOVERED:
                    controller.reset()
                out = controller.update(ref, ControlSample(
                    est.position, est.velocity, est.acceleration, est.disturbance, angle, pa,
                    pb))
                u, limited = soft_limit(out.u, angle, g.soft_min_angle, g.soft_max_angle)
                if limited:
                    out = dataclasses.replace(out, u=u, saturated=False)
            else:
                if gate.event == Gate.FAULT:
                    controller.reset()
                out = ControlOutput.zero(controller.integral)
            if rows is not None:
                true_angle, true_velocity, true_disturbance = rig.true_motion()
                rows[k] = (m.time, angle, true_angle, ref.position, ref.velocity,
                           ref.acceleration, ref.jerk, out.u, out.s, float(out.saturated),
                           out.integral, pa, pb, est.position, est.velocity, est.acceleration,
                           est.disturbance, true_velocity, true_disturbance)
            if records:
                yield SampleRecord(m, rig.truth(), ref, est, out, applied)
            m = rig.step(out.u)

    def _estimate(self, k: int, t: float, angle: float, pa: float, pb: float) -> Estimate:
        """The observer's step for the measurement of sample ``k`` (the observer node's rule)."""
        guard = self.observer_guard
        verdict = guard.sample(k, t, angle, pa, pb)
        if verdict == Verdict.INVALID:
            nan = math.nan  # skipped: the next valid sample's update predicts over it
            return Estimate(nan, nan, nan, nan, nan, False)
        if verdict == Verdict.RESTART:
            if guard.resume_periods:
                return self.observer.update(angle, pa, pb, guard.resume_periods)
            self.observer.reset()
        return self.observer.update(angle, pa, pb)


#: :func:`nominal_start` of the configurations seen so far, by their JSON text.
_STARTS: dict[str, float] = {}


def nominal_start(kind: str, params: Mapping[str, Any]) -> float:
    """The initial angle [rad] of trajectory ``kind`` as configured, built and checked.

    Where a run places the rig before its sample 0 (the run's trajectory is then built again,
    blending in from the encoder's first angle, and checked against the rig's valve). The
    nominal trajectory's full check (every 1 ms) depends on the configuration alone, so a
    process does it once per configuration (by its JSON text; parameters JSON cannot hold are
    checked every time).

    Raises:
        TrajectoryError: If the trajectory is infeasible (from its check).
        ParameterError: On an invalid parameter, naming its key.
    """
    try:
        key = json.dumps([kind, params], sort_keys=True)
    except (TypeError, ValueError):
        return make_trajectory(kind, params).initial_angle
    angle = _STARTS.get(key)
    if angle is None:
        if len(_STARTS) >= 256:
            _STARTS.clear()
        angle = _STARTS[key] = make_trajectory(kind, params).initial_angle
    return angle


_CHECKED: dict[tuple[str, float, RigParameters], tuple[Trajectory, tuple[
    tuple[str, type[Warning]], ...]]] = {}


def checked_trajectory(kind: str, params: Mapping[str, Any], initial_angle: float,
                       design: RigParameters
                       ) -> tuple[Trajectory, tuple[tuple[str, type[Warning]], ...]]:
    """The run's trajectory from ``initial_angle``, checked against ``design``'s valve.

    Returns it with the warnings its check gave (message, category). The check (every 1 ms of
    the run against the full-valve speeds: 60–95 ms, a tenth of a 20 s run's cost) depends on
    the configuration, the first encoder angle and the configured rig alone, so a process keeps
    the last 64 it made (trajectories are immutable; a campaign's runs share them: the encoder
    quantises the first angle, and the design rig is the campaign's base).

    Raises:
        TrajectoryError: If the trajectory is infeasible (from its check).
        ParameterError: On an invalid parameter, naming its key.
    """
    try:
        key = (json.dumps([kind, params], sort_keys=True), initial_angle, design)
        hash(key)
    except (TypeError, ValueError):
        key = None
    hit = _CHECKED.get(key) if key is not None else None
    if hit is not None:
        return hit
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        traj = make_trajectory(kind, params, initial_angle=initial_angle,
                               valve=valve_limit(design))
    made = (traj, tuple((str(w.message), w.category) for w in caught))
    if key is not None:
        if len(_CHECKED) >= 64:
            _CHECKED.clear()
        _CHECKED[key] = made
    return made


@dataclasses.dataclass(frozen=True)
class RunResult:
    """A run as named signals, one array per signal and one row per sample (SI units).

    Each field is one signal, named as in :class:`SampleRecord` (as python-control's labelled
    time responses name theirs); :data:`SIGNALS` says where each comes from.

    Attributes:
        time: Sample times [s].
        angle: Encoder angle [rad].
        true_angle: True angle [rad].
        reference_position: xd [rad].
        reference_velocity: ẋd [rad/s].
        reference_acceleration: ẍd [rad/s²].
        reference_jerk: x‴d [rad/s³].
        command: Valve command [V].
        sliding: Sliding variable [rad/s²] (NaN for PIVF and on 0 V samples).
        saturated: 1 where the command was clipped to ±u_max, else 0 [1].
        error_integral: The controller's error integral [rad·s].
        pressure_a: Sensed port A pressure [Pa].
        pressure_b: Sensed port B pressure [Pa].
        estimate_position: ξ̂1 [rad].
        estimate_velocity: ξ̂2 [rad/s].
        estimate_acceleration: ξ̂3 [rad/s²].
        estimate_disturbance: d̂ [rad/s²].
        true_velocity: True θ̇ [rad/s].
        true_disturbance: True d1 [rad/s²].
    """

    time: FloatArray
    angle: FloatArray
    true_angle: FloatArray
    reference_position: FloatArray
    reference_velocity: FloatArray
    reference_acceleration: FloatArray
    reference_jerk: FloatArray
    command: FloatArray
    sliding: FloatArray
    saturated: FloatArray
    error_integral: FloatArray
    pressure_a: FloatArray
    pressure_b: FloatArray
    estimate_position: FloatArray
    estimate_velocity: FloatArray
    estimate_acceleration: FloatArray
    estimate_disturbance: FloatArray
    true_velocity: FloatArray
    true_disturbance: FloatArray

    @property
    def error(self) -> FloatArray:
        """Tracking error e = θ − θd [rad] (true angle; the encoder adds ±half a count)."""
        return self.true_angle - self.reference_position

    @classmethod
    def from_records(cls, records: Sequence[SampleRecord]) -> RunResult:
        """The signals of ``records``, by :data:`SIGNALS`."""
        return cls(**{name: np.fromiter((read(r) for r in records), np.float64, len(records))
                      for name, read in SIGNALS.items()})


#: Where each signal of a :class:`RunResult` comes from in a :class:`SampleRecord`.
SIGNALS: dict[str, Callable[[SampleRecord], float]] = {
    'time': lambda r: r.measurement.time,
    'angle': lambda r: r.measurement.angle,
    'true_angle': lambda r: r.truth.angle,
    'reference_position': lambda r: r.reference.position,
    'reference_velocity': lambda r: r.reference.velocity,
    'reference_acceleration': lambda r: r.reference.acceleration,
    'reference_jerk': lambda r: r.reference.jerk,
    'command': lambda r: r.control.u,
    'sliding': lambda r: r.control.s,
    'saturated': lambda r: float(r.control.saturated),
    'error_integral': lambda r: r.control.integral,
    'pressure_a': lambda r: r.measurement.pressure_a,
    'pressure_b': lambda r: r.measurement.pressure_b,
    'estimate_position': lambda r: r.estimate.position,
    'estimate_velocity': lambda r: r.estimate.velocity,
    'estimate_acceleration': lambda r: r.estimate.acceleration,
    'estimate_disturbance': lambda r: r.estimate.disturbance,
    'true_velocity': lambda r: r.truth.velocity,
    'true_disturbance': lambda r: r.truth.disturbance,
}

#: :class:`RunResult`'s fields in order (the columns :meth:`ClosedLoop.run` writes).
_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(RunResult))


def run_closed_loop(config: RunConfig, *,
                    sink: Callable[[SampleRecord], None] | None = None,
                    rig_params: RigParameters | None = None,
                    guard: GuardParams | None = None,
                    changes: Sequence[TuningChange] = (),
                    design_params: RigParameters | None = None) -> RunResult:
    """Run ``config`` as fast as possible; pass every sample to ``sink`` (e.g. a bag writer).

    ``changes``: live changes applied at their samples; ``design_params``: what the suite is
    configured with, if not the emulated rig (see :class:`ClosedLoop`). Without a ``sink`` the
    run takes the lean path (:meth:`ClosedLoop.run`): the same numbers.
    """
    loop = ClosedLoop(config, rig_params=rig_params, guard=guard, changes=changes,
                      design_params=design_params)
    return loop.run(sink)


def warm_up(config: RunConfig | None = None) -> None:
    """Make this process ready for runs: a campaign worker calls it once, before its first run.

    Runs ``config`` (default: ``RunConfig()``) for 10 samples, which imports the loop's
    modules, compiles the plant's sample step or loads it from numba's cache (a cold start:
    see ``docs/bench/campaign_throughput.json``) and fills the per-process caches of
    :func:`nominal_start`, the balancing table and the preset file. Nothing of the run is kept.
    """
    base = config or RunConfig()
    run_closed_loop(dataclasses.replace(base, duration=10 * 0.002))
