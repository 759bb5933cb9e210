# Rig parameters fitted to the paper's PIVF rows (docs/paper_calibration.md);
# a partial file: every other parameter keeps its default.
base: defaults
rig:
  supply:
    relief_crack: {value: 7.45891e+06, unit: 'Pa', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 6.8e+06)'}
  cylinder:
    friction_preload: {value: 159.41, unit: 'N', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 150)'}
    friction_pressure: {value: 1.06273e-05, unit: 'N/Pa', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 1e-05)'}
    viscous_friction: {value: 2125.46, unit: 'N*s/m', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 2000)'}
  load:
    trunnion_viscous: {value: 21.2546, unit: 'N*m*s/rad', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 20)'}
    trunnion_coulomb: {value: 31.8819, unit: 'N*m', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 30)'}
  oil:
    air_fraction: {value: 0.00737961, unit: '1', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py) (default 0.005)'}
