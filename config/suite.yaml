# ros__parameters of every node of the barrel_ros suite, SI units throughout.
# Load with: <exe> --ros-args --params-file config/suite.yaml [--params-file run.yaml]
# (scripts/barrel_launch loads this file, then a generated one with the run's /** keys).
# Generated from the nodes' spec'd parameter classes; every key has a ParameterDescriptor
# with description, unit and range (ros2 param describe <node> <key>).

# Run-level keys every node shares (the trajectory node records them in /barrel/run_config).
/**:
  ros__parameters:
    # Time mode: realtime (2 ms wall clock) or lockstep (plant steps after each command)
    mode: realtime
    # Sensor noise seed
    seed: 0
    # Rig parameter YAML ('' = built-in defaults, same as config/rig.yaml)
    rig_params: ''
    # Trajectory kind: ptp | sine | multisine | excitation
    trajectory: ptp
    # Controller: smc | pivf
    controller: smc
    # Controller preset: tuned | paper | path to a preset YAML
    preset: tuned
    # Run length [s] (0 = the trajectory's own duration)
    duration: 0.0
    # Nodes of this run: the plant starts once the links among them are matched; a second
    # node of one of these names on the domain stops the run (runs never mix)
    suite_nodes: [plant, trajectory, observer, controller, recorder]
    # This run's identity (barrel_launch sets it): a run config with another stops the run
    run_id: ''
    # Stream supervision (observer and controller) and soft angle limits (controller)
    safety:
      # No sample for this many periods: the stream is stale [2, 10000] samples
      stale_periods: 25
      # Consecutive valid samples before control resumes [1, 100000] samples
      recovery_samples: 5
      # Soft lower angle limit (inside the 0° end stop) [0, 1.3] rad
      soft_min_angle: 0.017453292519943295
      # Soft upper angle limit (inside the 75° end stop) [0.02, 1.309] rad
      soft_max_angle: 1.2915436464758039
      # Encoder angles beyond 0…linkage.angle_max by more than this are impossible [0, 0.5] rad
      angle_margin: 0.03490658503988659
      # Top speed of the rig: a larger angle step per period is impossible [0.01, 100] rad/s
      max_rate: 2.0
      # Pressure readings above full scale by more than this fraction are impossible [0, 1]
      pressure_margin: 0.05
      # Largest possible |ξ̂3| and |d̂| of an estimate [1, 1e6] rad/s^2
      max_acceleration: 1000.0

# Live tuning (README "Live tuning"): writable during a run with `ros2 param set`, checked
# (range, Hurwitz surface, loop-gain bound, soft-limit order, ω0·T) and applied from the next
# sample. Their start-up values come from the preset and may not be given here or with -p:
#   controller (smc):  smc.k0 [1/s^3], smc.k1 [1/s^2], smc.k2 [1/s], smc.ks [1/s],
#                      smc.ksw [rad/s^3], smc.epsilon [rad/s^2], smc.phi10 [rad/(s^3*V)],
#                      smc.phi20 [rad/(s^3*Pa)], smc.cv [1/s^2]
#   controller (pivf): pivf.kp [V/rad], pivf.ki [V/(rad*s)], pivf.kv [V*s/rad]
#   observer:          observer.omega0 [rad/s], observer.levant_gain [rad/s^3],
#                      observer.h1, observer.h2, observer.h3 [1]
# The controller's safety.soft_min_angle and safety.soft_max_angle (above) are writable too.

plant:
  ros__parameters:
    # Start as a node of a launched run (barrel_launch sets it true in its run.yaml): wait
    # for the run config and the other nodes of suite_nodes; false: stream at once from
    # initial_angle, holding 0 V until commanded, as the rig does
    start_handshake: false
    # With start_handshake: wait for /barrel/run_config and start where its trajectory
    # starts, for its duration (false: initial_angle and duration)
    initial_angle_from_run_config: true
    # Benchmark probe: per-sample latency log JSON ('' = off)
    latency_log: ''
    # Initial barrel angle at rest (without a run config) [0, 1.309] rad
    initial_angle: 0.6283185307179586
    # No valid valve command for this long: hold 0 V [0.001, 60] s
    watchdog_timeout: 0.05
    # Valve commands beyond ±this are clamped and counted [0.01, 100] V
    command_limit: 10.0
    # Lockstep: longest wait for the command of a sample [0.01, 3600] s
    lockstep_timeout: 10.0
    # With start_handshake: longest wait for the run config and the other nodes [0, 3600] s
    start_timeout: 60.0
    # With start_handshake: wait after every subscriber is matched before sample 0 [0, 60] s
    start_settle: 0.2
    # Lockstep: publish /clock every this many samples [1, 1000] samples
    clock_every: 50
    # /diagnostics period [0.05, 60] s
    diagnostics_period: 1.0

trajectory:
  ros__parameters:
    # Exit (status 0) once the encoder sample of the run's last sample arrived
    exit_when_done: true
    # References kept published ahead of the latest encoder sample (refilled when fewer
    # than half remain) [2, 50] samples
    preview: 20
    # Real time: take the encoder stream this often; must stay under preview/2 samples
    # [0.001, 0.05] s
    poll_period: 0.01
    # Lockstep: take the encoder stream this often (wall clock) [0.0005, 0.05] s
    lockstep_poll_period: 0.002
    ptp:
      # Start angle [-3.14159, 3.14159] rad
      start: 0.3490658503988659
      # Target [-3.14159, 3.14159] rad
      target: 0.8726646259971648
      # Hold before the first move [0, 600] s
      settle: 2.0
      # Move time out [0.05, 600] s
      move_time: 3.0
      # Hold at the target [0, 600] s
      dwell: 5.0
      # Move time back (3 s is faster than full valve opening descending) [0.05, 600] s
      return_time: 4.0
      # Hold after the return [0, 600] s
      final_dwell: 5.0
      # Blend-in from rig angle [0, 600] s
      blend_time: 1.5
      # A move faster than full valve opening: 2 refuse, 1 warn, 0 ignore [0, 2] 1
      valve_check: 2
    sine:
      # Mean angle [-3.14159, 3.14159] rad
      offset: 0.6283185307179586
      # Amplitude [0, 3.14159] rad
      amplitude: 0.10471975511965978
      # Angular frequency [0, 100] rad/s
      omega: 1.5707963267948966
      # Phase [-6.28319, 6.28319] rad
      phase: 0.0
      # Run length [0.01, 3600] s
      duration: 20.0
      # Blend-in (one period) [0, 600] s
      blend_time: 4.0
      # Faster than full valve opening: 2 refuse, 1 warn (paper trajectory), 0 ignore [0, 2] 1
      valve_check: 1
    multisine:
      # Mean angle [-3.14159, 3.14159] rad
      offset: 0.6283185307179586
      # Component amplitudes [0, 3.14159] rad
      amplitudes: [0.10471975511965978, 0.10471975511965978, 0.10471975511965978]
      # Component angular frequencies [0, 100] rad/s
      omegas: [1.5707963267948966, 1.8849555921538759, 0.6283185307179586]
      # Component phases [-6.28319, 6.28319] rad
      phases: [0.0, 1.5707963267948966, 0.0]
      # Run length [0.01, 3600] s
      duration: 20.0
      # Blend-in (one period) [0, 600] s
      blend_time: 4.0
      # Faster than full valve opening: 2 refuse, 1 warn (paper trajectory), 0 ignore [0, 2] 1
      valve_check: 1
    excitation:
      # Mean angle [-3.14159, 3.14159] rad
      offset: 0.6544984694978736
      # Slow sweep amplitude (covers most of the range) [0, 3.14159] rad
      sweep_amplitude: 0.3839724354387525
      # Slow sweep angular frequency (one period in 20 s) [0, 100] rad/s
      sweep_omega: 0.3141592653589793
      # Multi-sine component amplitudes at envelope level 1 [0, 3.14159] rad
      amplitudes: [0.08726646259971647, 0.05235987755982989, 0.026179938779914945]
      # Multi-sine component angular frequencies (0.12, 0.23, 0.37 Hz) [0, 100] rad/s
      omegas: [0.7539822368615503, 1.4451326206513049, 2.324778563656447]
      # Multi-sine component phases (spread: low crest factor) [-6.28319, 6.28319] rad
      phases: [0.0, 2.0, 4.5]
      # Envelope levels visited in turn (several amplitudes) [0, 10] 1
      levels: [0.35, 0.7, 1.0]
      # Time at each level [0.1, 3600] s
      level_time: 5.0
      # Septic ramp between levels (within level_time) [0.05, 3600] s
      ramp_time: 2.0
      # Run length [0.01, 3600] s
      duration: 20.0
      # Blend-in from rig angle [0, 600] s
      blend_time: 4.0

recorder:
  ros__parameters:
    # bag: the bag directory to create, required, set per run (scripts/barrel_launch writes
    # it into its run YAML). It is not given here: a parameter file overrides a later
    # `-p bag:=...` on the command line, so an empty value here would hide it.
    # Close the pending MCAP chunk this often (wall clock) [0.05, 60] s
    flush_period: 1.0
    # Take and write what DDS has queued this often (wall clock) [0.001, 1] s
    batch_period: 0.02
    # On stop: keep recording until no sample or command arrived for this long [0.01, 10] s
    drain_quiet: 0.3
    # On stop: longest time spent draining [0, 600] s
    drain_timeout: 10.0
