# PTP profile fitted to the paper's PIVF rows (docs/paper_calibration.md):
#   simulate --trajectory ptp --trajectory-params config/ptp_paper_fit.yaml --rig-params config/rig_paper_fit.yaml
valve_check: {value: 1, unit: '1', source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py): warn, the fitted return may saturate the valve'}
move_time: {value: 4.038, unit: s, source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py)'}
return_time: {value: 2.943, unit: s, source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py)'}
dwell: {value: 5.764, unit: s, source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py)'}
final_dwell: {value: 5.764, unit: s, source: 'calibrated to the paper PIVF rows (bench/paper_calibration.py)'}
