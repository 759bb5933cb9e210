# Controller preset "tuned" (the default): gains derived from the NominalPlant by the rule in
# barrel_ros/core/control/presets.py (see its module docstring and ControllerPreset.describe()).
# This file holds only the rule's inputs:
#   k2 = 3λ, k1 = 3λ², k0 = λ³                     (surface poles at (p + λ)³)
#   φ10 = phi10_scale·φ1(θ*), φ20 = phi20_scale·φ2(θ*), c_v = cv_scale·ω_h²(θ*)
#   ω0 = min(omega0_per_lambda·λ, largest ω0 with sd(ξ̂3) ≤ ε/noise_ratio, max_omega0_t/T)
#   L = jerk_factor · max |x‴d| of the default trajectories (or jerk_bound if > 0)
#   holds: ks, ksw × hold_scale once the reference has rested hold_delay (no 12 Hz hunting)
#   descending command while moving: φ10 × phi10_descending_scale·(θ̇/u)↓/(θ̇/u)↑
#   PIVF: kv = kv_scale/(θ̇/u) per direction from the valve/cylinder model at θ*
preset:
  name: tuned
  kind: derived
  allow_non_hurwitz: false
  description: surface (p+20)^3, φ10 from the nominal valve/cylinder model, ω0 from the noise floor
smc:
  surface_bandwidth: {value: 20.0, unit: rad/s, source: control_design.md §3}
  ks: {value: 30.0, unit: 1/s, source: control_design.md §3}
  ksw: {value: 1000.0, unit: deg/s^3, source: control_design.md §3}
  epsilon: {value: 20.0, unit: deg/s^2, source: control_design.md §3}
  design_angle: {value: 37.5, unit: deg, source: mid-range (cylinder ⟂ lever)}
  phi10_scale: {value: 1.0, unit: '1', source: designed}
  phi20_scale: {value: 1.0, unit: '1', source: designed}
  cv_scale: {value: 1.0, unit: '1', source: control_design.md §3 (c_v = ω_h²)}
  u_max: {value: 10.0, unit: V, source: paper}
  max_loop_gain: {value: 0.5, unit: '1', source: designed}
  # In holds a one-count encoder step (0.022°) rings through the ESO into s (~1 rad/s², 3ε);
  # the reaching loop at ks + ksw/ε = 80 1/s (2·ω0) then hunts at ~12 Hz. ×1/6 → 13 1/s.
  hold_scale: {value: 0.1666667, unit: '1', source: 'designed (hold study, issue 11)'}
  # Issue 11: two hold stages. Stage 1 (after hold_delay, ×hold_scale reached over hold_ramp)
  # settles; 0.5 s enters before the full-gain 12 Hz hunting that 1 s let start. Port B follows
  # the level of u at ~10 MPa/V, so the holds need u quiet to ~0.01 V: the quiet stage (after
  # quiet_delay, once |e| is inside the dead zone) starts from the stage-1 command's mean,
  # drops the rate terms (ESO ringing at each count step), has a dead zone of half a count on e
  # (the reference lies between counts, so e is never 0) and ×quiet_scale reaching gains.
  hold_delay: {value: 0.5, unit: s, source: 'designed (issue 11): before the full-gain hunting'}
  hold_ramp: {value: 0.3, unit: s, source: 'designed (issue 11)'}
  quiet_scale: {value: 0.05, unit: '1', source: 'designed (issue 11)'}
  quiet_delay: {value: 0.5, unit: s, source: 'designed (issue 11)'}
  quiet_dead_zone: {value: 0.5, unit: count, source: 'designed: the reference lies between counts'}
  quiet_entry_tau: {value: 0.6, unit: s, source: 'designed (hold study)'}
  # The valve moves the barrel ~2.7× slower per volt into the rod side (area ratio): while the
  # reference moves, a negative command uses φ10·(θ̇/u)↓/(θ̇/u)↑ (as the PIVF's kv_descending).
  # Off (0: one φ10). The model's descending gain (scale 1) halves every moving error but, with
  # the hold command near 0 V, switching φ10 at u = 0 while the reference moves (the blend-in,
  # a hold's slow creep) closed a 2-6 V limit cycle in the blend-in and the first hold (u std
  # 1.5-2.2 V, 0.2-1.4 s) that the hold and moving rows do not see, and saturated the valve
  # after a fault (test_faults.py). A blend of the two gains across u = 0 is the next step.
  phi10_descending_scale: {value: 0.0, unit: '1', source: 'designed (issue 11): off, see above'}
pivf:
  # The fair baseline: the paper's feedback (per encoder count; 2× kp oscillates) and the
  # velocity feed-forward from the model's velocity gain in each direction (the area ratio
  # makes them differ ~2.7×; the paper's one kv is 40 % high ascending, 2.4× low descending).
  kp: {value: 0.02, unit: V/count, source: paper}
  ki: {value: 0.005, unit: V/(count*s), source: paper}
  kv_scale: {value: 1.0, unit: '1', source: 'designed: kv = 1/(θ̇/u) of the model'}
  u_max: {value: 10.0, unit: V, source: paper}
observer:
  omega0_per_lambda: {value: 2.0, unit: '1', source: control_design.md §4}
  noise_ratio: {value: 10.0, unit: '1', source: control_design.md §4}
  max_omega0_t: {value: 0.1, unit: '1', source: control_design.md §4}
  jerk_factor: {value: 1.5, unit: '1', source: control_design.md §4}
  jerk_bound: {value: 0.0, unit: rad/s^3, source: 0 = from the default trajectories}
  h1: {value: 1.1, unit: '1', source: Levant 2003 non-recursive n=2}
  h2: {value: 2.12, unit: '1', source: Levant 2003 non-recursive n=2}
  h3: {value: 2.0, unit: '1', source: Levant 2003 non-recursive n=2}
  ramp_time: {value: 0.2, unit: s, source: control_design.md §6}
  max_velocity: {value: 2.0, unit: rad/s, source: estimate}
  max_acceleration: {value: 40.0, unit: rad/s^2, source: estimate}
  # The 2.8 m hoses ring at 88/130 Hz (cap/rod line, aliased at 500 Hz); fed raw into b_k they close a ~90 Hz
  # limit cycle through the SMC (TV(u) ≈ 400 V/s). A 30 Hz critically damped low-pass removes it
  # (TV ≈ 40 V/s) and keeps the tracking (bench/paper_comparison.py).
  pressure_cutoff: {value: 30.0, unit: Hz, source: designed (emulator study)}
