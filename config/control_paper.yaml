# Controller preset "paper": the gains printed in Zou 2020 (IEEE Access 8), section IV.
#
# Units chosen so that the printed numbers mean something (control_design.md §2, plant_model.md §6):
# * PIVF gains are per 14-bit encoder count (2π/16384 rad = 0.02197°): read per degree they give
#   4-8x larger errors than the paper reports on the rig emulator.
# * SMC gains are in rad, s, V and MPa: k0..k2 and ks carry only time units (angle-free); ksw,
#   ε and φ10 are read in radians, φ20 per MPa of (P1 - P2). Read in degrees, ε = 0.15°/s² would be
#   below the ESO's own noise floor (~1°/s²) and the x‴d/φ10 feedforward alone would be 23 V on the
#   sine. No unit system makes every number consistent with the rig: the nominal φ1 is ~130
#   rad/(s³·V), so φ10 = 1 makes the reaching loop ~100x too stiff, and k0..k2 are not Hurwitz.
# * The paper gives no ω0 or L; those are control_design.md §4 defaults. (H3, H2, H1) are the
#   printed (3, 1.3, 1.1), used in the corrected homogeneous form.
preset:
  name: paper
  kind: direct
  allow_non_hurwitz: true
  description: gains as printed in Zou 2020 (not Hurwitz; for comparison only)
  warning: >-
    The paper preset reproduces printed numbers for comparison; use the tuned preset to control the rig.
smc:
  k0: {value: 1.0e-5, unit: 1/s^3, source: paper}
  k1: {value: 0.015, unit: 1/s^2, source: paper}
  k2: {value: 1.0e-4, unit: 1/s, source: paper}
  ks: {value: 1.5, unit: 1/s, source: paper}
  ksw: {value: 5.0, unit: rad/s^3, source: paper (printed "(1+η)" = Δ+η)}
  epsilon: {value: 0.15, unit: rad/s^2, source: paper}
  phi10: {value: 1.0, unit: rad/(s^3*V), source: paper}
  phi20: {value: 0.01, unit: rad/(s^3*MPa), source: paper}
  cv: {value: 0.0, unit: 1/s^2, source: paper (no velocity compensation)}
  u_max: {value: 10.0, unit: V, source: paper}
pivf:
  kp: {value: 0.02, unit: V/count, source: paper}
  ki: {value: 0.005, unit: V/(count*s), source: paper}
  kv: {value: 0.004, unit: V*s/count, source: paper}
  u_max: {value: 10.0, unit: V, source: paper}
observer:
  omega0: {value: 40.0, unit: rad/s, source: control_design.md §4 (paper gives none)}
  levant_gain: {value: 100.0, unit: deg/s^3, source: control_design.md §4 (paper gives none)}
  h1: {value: 1.1, unit: '1', source: paper Remark 2}
  h2: {value: 1.3, unit: '1', source: paper Remark 2}
  h3: {value: 3.0, unit: '1', source: paper Remark 2}
  ramp_time: {value: 0.2, unit: s, source: control_design.md §6}
  max_velocity: {value: 2.0, unit: rad/s, source: estimate}
  max_acceleration: {value: 40.0, unit: rad/s^2, source: estimate}
