# Rig emulator parameters: every physical parameter of the barrel servo rig.
#
# Each entry: {value, unit, source}. Values may be given in any unit listed in
# barrel_ros/core/config.py UNIT_CONVERSIONS (e.g. {value: 30, unit: "L/min"}); they are
# converted to SI and validated (type, finite, range, consistency) on load.
# source: paper = Zou 2020 section IV; estimate / designed = plant_model.md section 3 reasoning.
# A rig file must give every key (a missing one is an error, not a silent default); a file that
# overrides only some keys says so with a top-level `base: defaults` line next to `rig:`.
# Regenerate from the defaults with: python -m barrel_ros.core.rig --yaml > config/rig.yaml
rig:
  linkage:
    # Trunnion to cylinder rod pin distance l [0.05, 2] m
    lever_length: {value: 0.2564, unit: "m", source: designed}
    # Trunnion to cylinder base pivot distance d [0.1, 5] m
    base_distance: {value: 0.6831, unit: "m", source: designed}
    # Angle between lever and base line at θ = 0 (stroke 0 at θ = 0) [0, 3.14159] rad
    psi0: {value: 0.5314527572322734, unit: "rad", source: designed}
    # Barrel elevation at full stroke (working range 0–75°) [0.174533, 1.55334] rad
    angle_max: {value: 1.3089969389957472, unit: "rad", source: paper}
  load:
    # Barrel and cradle mass m [1, 100000] kg
    mass: {value: 400.0, unit: "kg", source: estimate}
    # Centre of gravity ahead of the trunnion e [0, 10] m
    cg_offset: {value: 0.75, unit: "m", source: estimate}
    # Moment of inertia about the trunnion J ≈ m(2.5²/12 + e²) + cradle [1, 1e+06] kg*m^2
    inertia: {value: 450.0, unit: "kg*m^2", source: estimate}
    # Trunnion viscous friction B [0, 100000] N*m*s/rad
    trunnion_viscous: {value: 20.0, unit: "N*m*s/rad", source: estimate}
    # Trunnion Coulomb friction torque [0, 100000] N*m
    trunnion_coulomb: {value: 30.0, unit: "N*m", source: estimate}
    # Gravitational acceleration [9.7, 9.9] m/s^2
    gravity: {value: 9.80665, unit: "m/s^2", source: standard}
  balancing:
    # Gas precharge (absolute) of each accumulator; minimax fit of the residual, they empty at 44.5° and 62.4° (all three share the flow below 44.5°) [100000, 3e+07] Pa
    precharge: {value: [4250000.0, 3150000.0, 1580000.0], unit: "Pa", source: designed}
    # Gas volume of each accumulator at precharge [1e-06, 0.1] m^3
    gas_volume: {value: [0.000341, 0.000474, 0.00038], unit: "m^3", source: designed}
    # Gas polytropic exponent n [1, 1.67] 1
    polytropic: {value: 1.2, unit: "1", source: estimate}
    # Oil held in the accumulators at θ = 0 [1e-05, 0.1] m^3
    oil_volume_at_zero: {value: 0.00068, unit: "m^3", source: designed}
    # Balancing on (1) or removed (0) to study the bare gravity load [0, 1] 1
    enabled: {value: 1, unit: "1", source: designed}
  oil:
    # Oil density ρ [600, 1200] kg/m^3
    density: {value: 870.0, unit: "kg/m^3", source: estimate}
    # Kinematic viscosity ν (ISO VG46, 40 °C) [1e-06, 0.001] m^2/s
    viscosity: {value: 4.6e-05, unit: "m^2/s", source: estimate}
    # Bulk modulus of the pure liquid E_l [1e+08, 3e+09] Pa
    bulk_modulus: {value: 1600000000.0, unit: "Pa", source: estimate}
    # Entrained air volume fraction α at atmospheric pressure [0, 0.2] 1
    air_fraction: {value: 0.005, unit: "1", source: estimate}
    # Polytropic exponent of the entrained air [1, 1.67] 1
    air_polytropic: {value: 1.4, unit: "1", source: estimate}
    # Atmospheric pressure (gauge pressures are relative to it) [50000, 120000] Pa
    atmospheric: {value: 101325.0, unit: "Pa", source: standard}
    # Pressures are clamped at −atmospheric + this margin [1, 50000] Pa
    cavitation_margin: {value: 2000.0, unit: "Pa", source: estimate}
  hose:
    # Hose length [0.05, 50] m
    length: {value: 2.8, unit: "m", source: paper}
    # Hose inner diameter [0.002, 0.1] m
    diameter: {value: 0.01, unit: "m", source: paper}
    # Equivalent wall modulus of the braided hose (βh ≈ 0.66 GPa) [1e+08, 2e+11] Pa
    wall_modulus: {value: 1200000000.0, unit: "Pa", source: estimate}
    # Lumped segments per line (3.2 ms wave delay; 88/130 Hz cap/rod line modes at 36°) [1, 16] 1
    segments: {value: 4, unit: "1", source: estimate}
  cylinder:
    # Cap-side effective area A1 [1e-05, 0.1] m^2
    cap_area: {value: 0.0019635, unit: "m^2", source: paper}
    # Rod-side effective area A2 [1e-06, 0.1] m^2
    rod_area: {value: 0.0003267, unit: "m^2", source: paper}
    # Stroke S (end stops at 0 and S) [0.01, 5] m
    stroke: {value: 0.311, unit: "m", source: paper}
    # Cap chamber dead volume at stroke 0 [1e-07, 0.01] m^3
    dead_volume_cap: {value: 2.0e-05, unit: "m^3", source: estimate}
    # Rod chamber dead volume at full stroke [1e-07, 0.01] m^3
    dead_volume_rod: {value: 2.0e-05, unit: "m^3", source: estimate}
    # Valve port and manifold volume per side [1e-08, 0.001] m^3
    port_volume: {value: 5.0e-06, unit: "m^3", source: estimate}
    # Equivalent cylinder wall modulus [1e+08, 2e+11] Pa
    wall_modulus: {value: 10000000000.0, unit: "Pa", source: estimate}
    # Cross-piston laminar leakage Ci (0.12 L/min at 10 MPa) [0, 1e-10] m^3/(s*Pa)
    internal_leakage: {value: 2.0e-13, unit: "m^3/(s*Pa)", source: estimate}
    # Seal preload Coulomb force F_pr [0, 100000] N
    friction_preload: {value: 150.0, unit: "N", source: estimate}
    # Coulomb force per Pa of summed chamber pressure f_p [0, 0.01] N/Pa
    friction_pressure: {value: 1.0e-05, unit: "N/Pa", source: estimate}
    # Static/Coulomb friction ratio K_brk [1, 5] 1
    breakaway_ratio: {value: 1.3, unit: "1", source: estimate}
    # Stribeck velocity v_s [1e-05, 1] m/s
    stribeck_velocity: {value: 0.005, unit: "m/s", source: estimate}
    # Viscous friction coefficient b [0, 1e+06] N*s/m
    viscous_friction: {value: 2000.0, unit: "N*s/m", source: estimate}
    # tanh width of the Coulomb term (regularised sign) [1e-07, 0.01] m/s
    friction_smoothing: {value: 0.0001, unit: "m/s", source: estimate}
    # End-stop stiffness [100000, 1e+11] N/m
    stop_stiffness: {value: 200000000.0, unit: "N/m", source: estimate}
    # End-stop damping (acts only while penetrating) [0, 1e+08] N*s/m
    stop_damping: {value: 100000.0, unit: "N*s/m", source: estimate}
    # Penetration over which the end-stop damping builds up from zero (keeps the contact force continuous at impact) [1e-07, 0.01] m
    stop_damping_depth: {value: 0.0001, unit: "m", source: estimate}
  valve:
    # Rated flow at full opening (30 L/min) [1e-06, 0.1] m^3/s
    rated_flow: {value: 0.0005, unit: "m^3/s", source: paper}
    # Total valve drop at rated flow (ISO 10770-1: both lands, 3.5 MPa each) [100000, 5e+07] Pa
    rated_drop: {value: 7000000.0, unit: "Pa", source: paper}
    # Spool natural frequency (100 Hz) [10, 10000] rad/s
    natural_frequency: {value: 628.3185307179587, unit: "rad/s", source: paper}
    # Spool damping ratio [0.05, 5] 1
    damping: {value: 0.7, unit: "1", source: estimate}
    # Command saturation ±u_max [0.1, 100] V
    input_limit: {value: 10.0, unit: "V", source: paper}
    # Equivalent null opening per land (0.36 L/min at 10 MPa) [0, 0.2] 1
    null_leakage: {value: 0.005, unit: "1", source: estimate}
    # δ of the regularised root Δp/(Δp²+δ²)^¼ near Δp = 0 [100, 1e+06] Pa
    regularization: {value: 100000.0, unit: "Pa", source: estimate}
  supply:
    # Pump displacement (5.2 mL/r) [1e-07, 0.001] m^3/r
    pump_displacement: {value: 5.2e-06, unit: "m^3/r", source: paper}
    # Pump shaft speed (2 kW servo motor) [100, 6000] r/min
    pump_speed: {value: 2500.0, unit: "r/min", source: estimate}
    # Pump leakage (12.1 L/min net at 7 MPa) [0, 1e-09] m^3/(s*Pa)
    pump_leakage: {value: 2.14e-12, unit: "m^3/(s*Pa)", source: estimate}
    # Relief valve cracking pressure (Ps ≈ 7 MPa) [1e+06, 4e+07] Pa
    relief_crack: {value: 6800000.0, unit: "Pa", source: estimate}
    # Relief flow per Pa above cracking [1e-12, 1e-06] m^3/(s*Pa)
    relief_gain: {value: 6.7e-10, unit: "m^3/(s*Pa)", source: estimate}
    # Cracking pressure of the port (shock) reliefs, valve ports A and B to tank: they cap the rod-side intensification [1e+06, 5e+07] Pa
    port_relief_crack: {value: 10000000.0, unit: "Pa", source: estimate}
    # Port relief flow per Pa above cracking [1e-13, 1e-06] m^3/(s*Pa)
    port_relief_gain: {value: 1.0e-10, unit: "m^3/(s*Pa)", source: estimate}
    # Return line pressure Pr (gauge) [0, 2e+06] Pa
    tank_pressure: {value: 200000.0, unit: "Pa", source: estimate}
    # Pressure line volume between pump and valve [1e-06, 0.1] m^3
    line_volume: {value: 0.0002, unit: "m^3", source: estimate}
    # Supply accumulator fitted (1) or not (0) [0, 1] 1
    accumulator_enabled: {value: 1, unit: "1", source: estimate}
    # Supply accumulator gas precharge (absolute) [100000, 4e+07] Pa
    accumulator_precharge: {value: 4500000.0, unit: "Pa", source: estimate}
    # Supply accumulator gas volume at precharge [1e-05, 0.1] m^3
    accumulator_volume: {value: 0.001, unit: "m^3", source: estimate}
  sensors:
    # Sampling period Ts [0.0001, 0.1] s
    sample_period: {value: 0.002, unit: "s", source: paper}
    # Samples between a command and the hold interval it drives (PLC output written at the next tick) [0, 5] samples
    command_delay: {value: 1, unit: "samples", source: estimate}
    # 14-bit absolute encoder over one turn (0.022°) [8, 24] bit
    encoder_bits: {value: 14, unit: "bit", source: paper}
    # Pressure sensor full scale (gauge) [1e+06, 1e+08] Pa
    pressure_range: {value: 25000000.0, unit: "Pa", source: paper}
    # Offset bound per sensor as a fraction of full scale (±0.25 % FSO), drawn once per run [0, 0.05] 1
    pressure_offset: {value: 0.0025, unit: "1", source: paper}
    # White noise standard deviation as a fraction of full scale [0, 0.05] 1
    pressure_noise: {value: 0.0005, unit: "1", source: estimate}
    # Pressure acquisition resolution over full scale [8, 24] bit
    pressure_adc_bits: {value: 16, unit: "bit", source: estimate}
  integration:
    # Integration steps per sample (10 → 0.2 ms at Ts = 2 ms) [1, 200] 1
    substeps: {value: 10, unit: "1", source: designed}
    # Exponential RK4 (ETDRK4-B) on the stiff supply and valve-port pressure nodes (1) or classical RK4 throughout (0) [0, 1] 1
    exponential: {value: 1, unit: "1", source: designed}
    # Shorter steps that the exponential scheme retakes a step as when it crosses a kink of the model (end-stop contact, spool limit, accumulator empty, relief opening); 1 = never [1, 64] 1
    kink_refinement: {value: 8, unit: "1", source: designed}
